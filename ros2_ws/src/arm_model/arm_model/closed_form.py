"""Lai 2011's closed-form three-link dynamics (section 1, theta_1..6 and beta_1..3).

Transcribed term by term from the paper, with one correction: the printed
M23 = theta4 + 2 theta6 cos q3 is a misprint; the Lagrangian (and the symmetry of M with the
printed M32 = M23 and the kinetic energy) gives M23 = theta4 + theta6 cos q3. Everything else
(M11..M33, C1..C3, G1..G3) is as printed. Used to cross-check the general algorithm in
``rigid.py`` (they agree to rounding, see the tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._typing import Array
from .errors import ParameterError
from .parameters import ArmParameters


@dataclass(frozen=True)
class LaiCoefficients:
    """theta_1..theta_6 and beta_1..beta_3 of Lai 2011 section 1."""

    theta: tuple[float, float, float, float, float, float]
    beta: tuple[float, float, float]

    @classmethod
    def from_parameters(cls, params: ArmParameters) -> LaiCoefficients:
        if params.n != 3:
            raise ParameterError(f"the Lai 2011 closed form is for 3 links (model has {params.n})")
        (m1, m2, m3) = (k.mass for k in params.links)
        (l1, l2, _) = (k.length for k in params.links)
        (lc1, lc2, lc3) = (k.com for k in params.links)
        (J1, J2, J3) = (k.inertia for k in params.links)
        g = params.gravity
        theta = (
            J1 + m1 * lc1**2 + (m2 + m3) * l1**2,
            J2 + m2 * lc2**2 + m3 * l2**2,
            (m2 * lc2 + m3 * l2) * l1,
            J3 + m3 * lc3**2,
            m3 * l1 * lc3,
            m3 * l2 * lc3,
        )
        beta = ((m1 * lc1 + m2 * l1 + m3 * l1) * g, (m2 * lc2 + m3 * l2) * g, m3 * lc3 * g)
        return cls(theta, beta)

    @property
    def upright_energy(self) -> float:
        """E0 = beta1 + beta2 + beta3, Lai 2011 eq. (5)."""
        return float(sum(self.beta))


def mass_matrix(k: LaiCoefficients, q: Array) -> Array:
    """M(q) of Lai 2011 section 1 (M23 corrected), shape (..., 3, 3)."""
    t1, t2, t3, t4, t5, t6 = k.theta
    c2, c3, c23 = np.cos(q[..., 1]), np.cos(q[..., 2]), np.cos(q[..., 1] + q[..., 2])
    m11 = t1 + t2 + t4 + 2 * t3 * c2 + 2 * t5 * c23 + 2 * t6 * c3
    m12 = t2 + t4 + t3 * c2 + t5 * c23 + 2 * t6 * c3
    m13 = t4 + t5 * c23 + t6 * c3
    m22 = t2 + t4 + 2 * t6 * c3
    m23 = t4 + t6 * c3                    # printed: t4 + 2 t6 cos q3 (misprint)
    m33 = np.full_like(m11, t4)
    return np.stack([np.stack([m11, m12, m13], -1),
                     np.stack([m12, m22, m23], -1),
                     np.stack([m13, m23, m33], -1)], -2)


def coriolis(k: LaiCoefficients, q: Array, dq: Array) -> Array:
    """C1..C3 of Lai 2011 section 1, shape (..., 3)."""
    _, _, t3, _, t5, t6 = k.theta
    s2, s3, s23 = np.sin(q[..., 1]), np.sin(q[..., 2]), np.sin(q[..., 1] + q[..., 2])
    d1, d2, d3 = dq[..., 0], dq[..., 1], dq[..., 2]
    c1 = (-t3 * (2 * d1 + d2) * d2 * s2 - t5 * (2 * d1 + d2 + d3) * (d2 + d3) * s23
          - t6 * (2 * d1 + 2 * d2 + d3) * d3 * s3)
    c2 = t3 * d1**2 * s2 + t5 * d1**2 * s23 - t6 * (2 * d1 + 2 * d2 + d3) * d3 * s3
    c3 = t5 * d1**2 * s23 + t6 * (d1 + d2) ** 2 * s3
    return np.stack([c1, c2, c3], -1)


def gravity(k: LaiCoefficients, q: Array) -> Array:
    """G1..G3 of Lai 2011 section 1, shape (..., 3)."""
    b1, b2, b3 = k.beta
    s1 = np.sin(q[..., 0])
    s12 = np.sin(q[..., 0] + q[..., 1])
    s123 = np.sin(q[..., 0] + q[..., 1] + q[..., 2])
    return np.stack([-b1 * s1 - b2 * s12 - b3 * s123, -b2 * s12 - b3 * s123, -b3 * s123], -1)


def potential_energy(k: LaiCoefficients, q: Array) -> Array:
    """P(q), Lai 2011 eq. (3)."""
    b1, b2, b3 = k.beta
    return (b1 * np.cos(q[..., 0]) + b2 * np.cos(q[..., 0] + q[..., 1])
            + b3 * np.cos(q[..., 0] + q[..., 1] + q[..., 2]))
