"""Motion-space regions of Lai 2011 section 2, eqs. (7)-(10), vectorized over a leading batch.

    Sigma   = Sigma1 + Sigma2                         (whole state space)
    Sigma1  = Sigma - Sigma2                          eq. (7)   swing-up area
    Sigma2  : balance region                          eq. (8)
    Sigma11 = Sigma1 - Sigma12                        eq. (9)   posture adjustment ("posture")
    Sigma12 : energy pumping subspace                 eq. (10)  ("pumping")

"mod(x / y)" in eqs. (8) and (10) is x modulo y with the sign of y, so
``min(mod(x, 2 pi), 2 pi - mod(x, 2 pi))`` is the distance of x from the nearest multiple of
2 pi, i.e. |arm_model.wrap_angle(x)| (wrap to (-pi, pi]). Eq. (8) applies it to the
*absolute* link angles q1, q1 + q2, q1 + q2 + q3. Eq. (10) applies it to x3 = q3 and, as
printed, to the velocity x6 = dq3 as well; an angular *velocity* has no 2 pi periodicity, so
the velocity condition is read as |x6| <= rho2 (identical whenever |x6| < pi, which holds
wherever it can be true).

Precedence follows from the set differences: balance (Sigma2) first, then pumping (Sigma12 of
the swing-up area), otherwise posture (Sigma11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

POSTURE, PUMPING, BALANCE = 0, 1, 2
MODE_NAMES: tuple[str, str, str] = ("posture", "pumping", "balance")
TWO_PI = 2.0 * math.pi


def angle_distance(angle: ArrayLike) -> Array:
    """min{mod(x, 2 pi), 2 pi - mod(x, 2 pi)}: distance to the nearest multiple of 2 pi.

    Lai 2011 eqs. (8) and (10); numpy's ``mod`` has the sign of the divisor, as in the paper.
    """
    r = np.mod(np.asarray(angle, dtype=float), TWO_PI)
    return np.minimum(r, TWO_PI - r)


@dataclass(frozen=True)
class RegionParameters:
    """lambda1..lambda4 of eq. (8) and rho1, rho2 of eq. (10) (Lai 2011 section 5 values)."""

    lambda1: float = math.pi / 6
    lambda2: float = math.pi / 6
    lambda3: float = math.pi / 6
    lambda4: float = 0.5
    rho1: float = 1e-4
    rho2: float = 1e-6


def absolute_angle_distances(q: ArrayLike) -> Array:
    """Distances of q1, q1 + q2, q1 + q2 + q3 from the upright, shape (..., 3)."""
    return angle_distance(np.cumsum(np.asarray(q, dtype=float)[..., :3], axis=-1))


def in_balance_region(q: ArrayLike, energy_error: ArrayLike, p: RegionParameters) -> NDArray[
        np.bool_]:
    """x in Sigma2, Lai 2011 eq. (8): each absolute angle within lambda_j of the upright and
    |E - E0| <= lambda4. q: (..., 3), energy_error: (...)."""
    d = absolute_angle_distances(q)
    return ((d[..., 0] <= p.lambda1) & (d[..., 1] <= p.lambda2) & (d[..., 2] <= p.lambda3)
            & (np.abs(np.asarray(energy_error, dtype=float)) <= p.lambda4))


def in_pumping_condition(q3: ArrayLike, dq3: ArrayLike, p: RegionParameters) -> NDArray[np.bool_]:
    """The conditions of Sigma12, Lai 2011 eq. (10): dist(x3, 2 pi Z) <= rho1 and |x6| <= rho2."""
    return (angle_distance(q3) <= p.rho1) & (np.abs(np.asarray(dq3, dtype=float)) <= p.rho2)
