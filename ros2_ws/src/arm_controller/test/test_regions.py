"""Lai 2011 eqs. (8) and (10): the balance region and the pumping condition on crafted states,
including wrap-around."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_controller.regions import (
    RegionParameters,
    angle_distance,
    in_balance_region,
    in_pumping_condition,
)

P = RegionParameters()
TWO_PI = 2 * math.pi


@pytest.mark.parametrize(("angle", "distance"), [
    (0.0, 0.0), (0.1, 0.1), (-0.1, 0.1), (TWO_PI - 0.1, 0.1), (-TWO_PI + 0.1, 0.1),
    (math.pi, math.pi), (-math.pi, math.pi), (7 * TWO_PI + 0.2, 0.2), (3 * math.pi, math.pi),
])
def test_angle_distance_is_distance_to_nearest_multiple_of_two_pi(angle: float,
                                                                  distance: float) -> None:
    assert angle_distance(angle) == pytest.approx(distance, abs=1e-12)


@pytest.mark.parametrize(("q", "error", "expected"), [
    ([0.0, 0.0, 0.0], 0.0, True),
    ([TWO_PI - 0.1, 0.0, 0.0], 0.0, True),                 # q1 = 2 pi - 0.1 is near upright
    ([-TWO_PI + 0.1, 0.2, -0.1], 0.3, True),
    ([0.1, 3 * TWO_PI - 0.1, 0.0], 0.0, True),             # absolute angle q1 + q2 = 6 pi
    ([math.pi / 6 + 1e-3, 0.0, 0.0], 0.0, False),          # just outside lambda1
    ([0.0, math.pi / 6 + 1e-3, 0.0], 0.0, False),          # q1 + q2 outside lambda2
    ([0.4, -0.4, 0.4], 0.0, True),                         # absolute angles 0.4, 0, 0.4
    ([0.4, 0.0, -0.8], 0.0, True),                         # absolute 0.4, 0.4, -0.4
    ([0.0, 0.0, 0.0], 0.51, False),                        # |E - E0| > lambda4
    ([0.0, 0.0, 0.0], -0.5, True),
    ([math.pi, 0.0, 0.0], 0.0, False),                     # hanging
])
def test_balance_region_eq8(q: list[float], error: float, expected: bool) -> None:
    assert bool(in_balance_region(np.array(q), error, P)) is expected


def test_pumping_condition_eq10() -> None:
    q3 = np.array([5e-5, TWO_PI + 5e-5, 5e-5, 2e-4, 0.0])
    dq3 = np.array([5e-7, -5e-7, 2e-6, 0.0, TWO_PI])
    # |q3| <= rho1 and |dq3| <= rho2 (q3 wraps); |dq3| = 2e-6 > rho2; |q3| > rho1; dq3 = 2 pi
    # is a velocity, not an angle
    assert in_pumping_condition(q3, dq3, P).tolist() == [True, True, False, False, False]
