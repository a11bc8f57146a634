"""Fast path for three-link chains: the dynamics written out entry by entry.

A numpy call costs microseconds of overhead regardless of size, so the general ``rigid``
module spends most of a single-state step in dispatch, and on a batch it builds (B, 3, 3)
arrays. This module evaluates the same equations (``rigid``'s absolute-angle form:
M = S^T H S, C = S^T c, G = S^T dP/dphi, then a cofactor solve) once, written for any
arithmetic type: on Python floats with ``math`` for per-step loops (simulator node, headless
episodes), and on numpy arrays of any shape for batches. Results agree with ``rigid`` to
rounding (tested to 1e-12), not bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from ._typing import Array
from .errors import ParameterError
from .model import ArmModel

State = tuple[float, float, float, float, float, float]
T = TypeVar("T", float, Any)


class Chain3:
    """Forward dynamics and RK4 of a 3-link chain, on Python floats."""

    def __init__(self, model: ArmModel) -> None:
        if model.n != 3:
            raise ParameterError(f"fast3 is for 3-link chains (model has {model.n} links)")
        a = model.coefficients.a
        self.a11, self.a22, self.a33 = float(a[0, 0]), float(a[1, 1]), float(a[2, 2])
        self.a12, self.a13, self.a23 = float(a[0, 1]), float(a[0, 2]), float(a[1, 2])
        self.b1, self.b2, self.b3 = (float(v) for v in model.coefficients.beta)
        self.f1, self.f2, self.f3 = (float(v) for v in model.coefficients.friction)

    def accelerations(self, q1: float, q2: float, q3: float, d1: float, d2: float, d3: float,
                      t1: float, t2: float, t3: float) -> tuple[float, float, float]:
        """ddq = M^-1 (tau - C - G - friction dq) (Lai 2011 eq. (1)) on floats."""
        return self._kernel(math.cos, math.sin, q1, q2, q3, d1, d2, d3, t1, t2, t3)

    def accelerations_array(self, q: Array, dq: Array, tau: Array) -> Array:
        """The same on arrays of shape (..., 3) (batched; complex input works too)."""
        a = self._kernel(np.cos, np.sin, q[..., 0], q[..., 1], q[..., 2], dq[..., 0],
                         dq[..., 1], dq[..., 2], tau[..., 0], tau[..., 1], tau[..., 2])
        return np.stack(a, axis=-1)

    def _kernel(self, cos: Callable[[T], T], sin: Callable[[T], T], q1: T, q2: T, q3: T,
                d1: T, d2: T, d3: T, t1: T, t2: T, t3: T) -> tuple[T, T, T]:
        p1 = q1
        p2 = p1 + q2
        p3 = p2 + q3
        w1 = d1 * d1
        w2 = (d1 + d2) * (d1 + d2)
        w3 = (d1 + d2 + d3) * (d1 + d2 + d3)
        c12, s12 = cos(p1 - p2), sin(p1 - p2)
        c13, s13 = cos(p1 - p3), sin(p1 - p3)
        c23, s23 = cos(p2 - p3), sin(p2 - p3)
        h12, h13, h23 = self.a12 * c12, self.a13 * c13, self.a23 * c23
        # absolute-angle Coriolis and gravity, then S^T (sums from the tip)
        v1 = self.a12 * s12 * w2 + self.a13 * s13 * w3 - self.b1 * sin(p1)
        v2 = -self.a12 * s12 * w1 + self.a23 * s23 * w3 - self.b2 * sin(p2)
        v3 = -self.a13 * s13 * w1 - self.a23 * s23 * w2 - self.b3 * sin(p3)
        r3 = t3 - v3 - self.f3 * d3
        r2 = t2 - (v2 + v3) - self.f2 * d2
        r1 = t1 - (v1 + v2 + v3) - self.f1 * d1
        m33 = self.a33
        m23 = h23 + m33
        m22 = self.a22 + 2.0 * h23 + m33
        m13 = h13 + m23
        m12 = h12 + h13 + m22
        m11 = self.a11 + m22 + 2.0 * (h12 + h13)
        # cofactors of the symmetric matrix
        k11 = m22 * m33 - m23 * m23
        k12 = m13 * m23 - m12 * m33
        k13 = m12 * m23 - m13 * m22
        k22 = m11 * m33 - m13 * m13
        k23 = m12 * m13 - m11 * m23
        k33 = m11 * m22 - m12 * m12
        inv_det = 1.0 / (m11 * k11 + m12 * k12 + m13 * k13)
        return ((k11 * r1 + k12 * r2 + k13 * r3) * inv_det,
                (k12 * r1 + k22 * r2 + k23 * r3) * inv_det,
                (k13 * r1 + k23 * r2 + k33 * r3) * inv_det)

    def rk4_step(self, x: State, tau: tuple[float, float, float], dt: float) -> State:
        """One RK4 step with tau held over the step (ZOH); x = (q1, q2, q3, dq1, dq2, dq3)."""
        t1, t2, t3 = tau
        acc = self.accelerations
        q1, q2, q3, d1, d2, d3 = x
        h = 0.5 * dt
        a1 = acc(q1, q2, q3, d1, d2, d3, t1, t2, t3)
        e1, e2, e3 = d1 + h * a1[0], d2 + h * a1[1], d3 + h * a1[2]
        a2 = acc(q1 + h * d1, q2 + h * d2, q3 + h * d3, e1, e2, e3, t1, t2, t3)
        f1, f2, f3 = d1 + h * a2[0], d2 + h * a2[1], d3 + h * a2[2]
        a3 = acc(q1 + h * e1, q2 + h * e2, q3 + h * e3, f1, f2, f3, t1, t2, t3)
        g1, g2, g3 = d1 + dt * a3[0], d2 + dt * a3[1], d3 + dt * a3[2]
        a4 = acc(q1 + dt * f1, q2 + dt * f2, q3 + dt * f3, g1, g2, g3, t1, t2, t3)
        s = dt / 6.0
        return (q1 + s * (d1 + 2.0 * e1 + 2.0 * f1 + g1),
                q2 + s * (d2 + 2.0 * e2 + 2.0 * f2 + g2),
                q3 + s * (d3 + 2.0 * e3 + 2.0 * f3 + g3),
                d1 + s * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0]),
                d2 + s * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1]),
                d3 + s * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2]))
