"""Lai 2011 eqs. (7)-(10): region classification on crafted states, including wrap-around."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_controller.regions import (
    BALANCE,
    POSTURE,
    PUMPING,
    RegionParameters,
    angle_distance,
    classify,
    in_balance_region,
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


def test_classify_precedence_and_pumping_conditions() -> None:
    q = np.array([
        [0.0, 0.0, 0.0],              # balance wins over pumping (Sigma1 = Sigma - Sigma2)
        [math.pi, 0.0, 5e-5],         # |q3| <= rho1 and |dq3| <= rho2: pumping
        [math.pi, 0.0, TWO_PI + 5e-5],  # q3 wraps
        [math.pi, 0.0, 5e-5],         # |dq3| = 2e-6 > rho2: posture
        [math.pi, 0.0, 2e-4],         # |q3| > rho1: posture
        [math.pi, 0.0, 0.0],          # dq3 = 2 pi is a velocity, not an angle: posture
    ])
    dq = np.zeros_like(q)
    dq[1, 2] = 5e-7
    dq[2, 2] = -5e-7
    dq[3, 2] = 2e-6
    dq[5, 2] = TWO_PI
    error = np.array([0.0, -90.0, -90.0, -90.0, -90.0, -90.0])
    assert classify(q, dq, error, P).tolist() == [BALANCE, PUMPING, PUMPING, POSTURE, POSTURE,
                                                  POSTURE]
