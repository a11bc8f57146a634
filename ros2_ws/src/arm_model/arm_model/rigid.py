"""Rigid planar N-link chain dynamics by a general algorithm, vectorized over a leading batch.

Coordinates (Lai 2011 section 1): q1 is link 1's angle from the upward vertical, q2..qN are
relative angles, so the absolute angle of link j is phi_j = q1 + ... + qj (phi = S q with S the
lower-triangular matrix of ones). In absolute angles the kinetic energy of a planar chain is

    T = 1/2 sum_jk a_jk cos(phi_j - phi_k) dphi_j dphi_k,
    a_jj = J_j + m_j lc_j^2 + (sum_{i>j} m_i) l_j^2,   a_jk = l_j b_k  (j < k),
    b_k  = m_k lc_k + (sum_{i>k} m_i) l_k,

and the potential is P = g sum_j b_j cos(phi_j) (Lai 2011 eq. (3): beta_j = g b_j). Lagrange's
equations in phi give H(phi) ddphi + c + dP/dphi = Q with c_j = sum_k a_jk sin(phi_j - phi_k)
dphi_k^2, and since tau . dq = Q . dphi the relative-coordinate form is (Lai 2011 eq. (1))

    M(q) = S^T H S,   C(q, dq) = S^T c,   G(q) = S^T dP/dphi.

Every function takes arrays of shape (..., N) and broadcasts over the leading axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._typing import Array
from .parameters import ArmParameters


@dataclass(frozen=True)
class ChainCoefficients:
    """Configuration-independent coefficients of the chain (computed once per model)."""

    a: Array          # (N, N) symmetric kinetic coefficients a_jk
    beta: Array       # (N,) gravity coefficients g b_j (Lai 2011's beta_j)
    friction: Array   # (N,) viscous friction per joint

    @classmethod
    def from_parameters(cls, params: ArmParameters) -> ChainCoefficients:
        m = np.array([k.mass for k in params.links])
        length = np.array([k.length for k in params.links])
        lc = np.array([k.com for k in params.links])
        inertia = np.array([k.inertia for k in params.links])
        tail = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])   # sum_{i>j} m_i
        b = m * lc + tail * length
        n = len(m)
        a = np.empty((n, n))
        for j in range(n):
            a[j, j] = inertia[j] + m[j] * lc[j] ** 2 + tail[j] * length[j] ** 2
            for k in range(j + 1, n):
                a[j, k] = a[k, j] = length[j] * b[k]
        friction = np.zeros(n) if params.friction is None else np.asarray(params.friction, float)
        return cls(a=a, beta=params.gravity * b, friction=friction)


def reverse_cumsum(v: Array) -> Array:
    """(S^T v)_i = sum_{j >= i} v_j along the last axis."""
    return np.flip(np.cumsum(np.flip(v, axis=-1), axis=-1), axis=-1)


def absolute_angles(q: Array) -> Array:
    return np.cumsum(q, axis=-1)


def mass_matrix(c: ChainCoefficients, q: Array) -> Array:
    """M(q) = S^T H(phi) S, shape (..., N, N)."""
    phi = absolute_angles(q)
    h = c.a * np.cos(phi[..., :, None] - phi[..., None, :])
    # S^T H S without forming S: cumulative sums over rows (from the tip) and columns.
    m = np.flip(np.cumsum(np.flip(np.flip(np.cumsum(np.flip(h, -1), -1), -1), -2), -2), -2)
    # The two summation orders round differently; make M exactly symmetric.
    return 0.5 * (m + np.swapaxes(m, -1, -2))


def coriolis(c: ChainCoefficients, q: Array, dq: Array) -> Array:
    """Coriolis and centrifugal vector C(q, dq) = S^T c, shape (..., N)."""
    phi = absolute_angles(q)
    dphi = absolute_angles(dq)
    s = c.a * np.sin(phi[..., :, None] - phi[..., None, :])
    return reverse_cumsum(np.einsum("...jk,...k->...j", s, dphi * dphi))


def gravity(c: ChainCoefficients, q: Array) -> Array:
    """G(q) = dP/dq = S^T (-beta_j sin phi_j), shape (..., N)."""
    return reverse_cumsum(-c.beta * np.sin(absolute_angles(q)))


def potential_energy(c: ChainCoefficients, q: Array) -> Array:
    """P(q) = sum_j beta_j cos(phi_j), Lai 2011 eq. (3)."""
    return np.sum(c.beta * np.cos(absolute_angles(q)), axis=-1)


def kinetic_energy(c: ChainCoefficients, q: Array, dq: Array) -> Array:
    """1/2 dq^T M dq = 1/2 dphi^T H dphi."""
    phi = absolute_angles(q)
    dphi = absolute_angles(dq)
    h = c.a * np.cos(phi[..., :, None] - phi[..., None, :])
    return 0.5 * np.einsum("...j,...jk,...k->...", dphi, h, dphi)


def solve(m: Array, rhs: Array) -> Array:
    """M^-1 rhs for a batch of SPD matrices (closed-form 2x2/3x3, LAPACK otherwise)."""
    n = m.shape[-1]
    if n == 3:
        a, b, cc = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
        d, e, f = m[..., 1, 1], m[..., 1, 2], m[..., 2, 2]
        # Cofactors of the symmetric matrix [[a b c] [b d e] [c e f]].
        A = d * f - e * e
        B = cc * e - b * f
        C = b * e - cc * d
        D = a * f - cc * cc
        E = b * cc - a * e
        F = a * d - b * b
        det = a * A + b * B + cc * C
        r0, r1, r2 = rhs[..., 0], rhs[..., 1], rhs[..., 2]
        return np.stack([(A * r0 + B * r1 + C * r2) / det,
                         (B * r0 + D * r1 + E * r2) / det,
                         (C * r0 + E * r1 + F * r2) / det], axis=-1)
    if n == 2:
        a, b, d = m[..., 0, 0], m[..., 0, 1], m[..., 1, 1]
        det = a * d - b * b
        return np.stack([(d * rhs[..., 0] - b * rhs[..., 1]) / det,
                         (a * rhs[..., 1] - b * rhs[..., 0]) / det], axis=-1)
    if n == 1:
        return rhs / m[..., 0, :]
    return np.linalg.solve(m, rhs[..., None])[..., 0]


def accelerations(c: ChainCoefficients, q: Array, dq: Array, tau: Array) -> Array:
    """ddq = M^-1 (tau - C - G - friction dq), unchecked (works for complex-step too)."""
    rhs = tau - coriolis(c, q, dq) - gravity(c, q) - c.friction * dq
    return solve(mass_matrix(c, q), rhs)
