"""The planner's integrator: batched, complex-safe RK4 of the 3-link arm with its two active
torques u = [tau1, tau3] held over each step (zero-order hold).

Why a kernel of its own and not ``arm_model.rk4_step``: collocation and TVLQR need the step
map's Jacobians, taken here by complex step (exact to rounding, all 8 directions of all knots
in one batched call), so the state must be allowed to be complex; ``arm_model.rk4_step``
validates and computes in float64 (and dispatches to the compiled real kernel). The
derivative itself is arm_model's: ``rigid.accelerations`` (Lai 2011 eq. (6)), so there is
one set of dynamics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from arm_model import rigid, wrap_angle
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: the hanging rest x_h = [pi, 0, 0, 0, 0, 0]: where every plan starts
HANGING_ANGLES = np.array([math.pi, 0.0, 0.0])
HANGING_STATE = np.concatenate([HANGING_ANGLES, np.zeros(3)])


def derivative(c: rigid.ChainCoefficients, x: NDArray[Any], u: NDArray[Any]) -> NDArray[Any]:
    """dx/dt for x (..., 6) and active torques u (..., 2), Lai 2011 eq. (6) (complex-safe)."""
    tau = np.zeros((*x.shape[:-1], 3), dtype=np.result_type(x, u))
    tau[..., 0] = u[..., 0]
    tau[..., 2] = u[..., 1]
    return np.concatenate([x[..., 3:], rigid.accelerations(c, x[..., :3], x[..., 3:], tau)],
                          axis=-1)


def rk4(c: rigid.ChainCoefficients, x: NDArray[Any], u: NDArray[Any], h: float,
        substeps: int = 1) -> NDArray[Any]:
    """``substeps`` RK4 steps of h / substeps with u held (ZOH), batched, complex-safe."""
    d = h / substeps
    for _ in range(substeps):
        k1 = derivative(c, x, u)
        k2 = derivative(c, x + 0.5 * d * k1, u)
        k3 = derivative(c, x + 0.5 * d * k2, u)
        k4 = derivative(c, x + d * k3, u)
        x = x + (d / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def rk4_jacobians(c: rigid.ChainCoefficients, x: Array, u: Array, h: float,
                  substeps: int) -> tuple[Array, Array, Array]:
    """The step map and its Jacobians d x+/d x (B, 6, 6), d x+/d u (B, 6, 2) by complex step
    (exact to rounding; all 8 directions of all B points in one batched call)."""
    step = 1e-30
    z = np.concatenate([x, u], axis=-1).astype(complex)
    zp = z[:, None, :] + 1j * step * np.eye(8)[None]
    out = rk4(c, zp[..., :6], zp[..., 6:], h, substeps)
    jac = np.transpose(out.imag / step, (0, 2, 1))
    return out.real[:, 0], jac[:, :, :6], jac[:, :, 6:]


def wrapped_error(x: Array, ref: Array) -> Array:
    """x - ref with the angle part wrapped to (-pi, pi] (the upright is any 2 pi multiple)."""
    e = x - ref
    e[..., :3] = wrap_angle(e[..., :3])
    return e
