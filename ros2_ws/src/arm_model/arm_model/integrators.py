"""Time integration: fixed-step RK4 with zero-order-hold input, and an adaptive reference.

State layout everywhere: x = [q, dq] with shape (..., 2N).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ._typing import Array
from .model import ArmModel, as_state


def wrap_angle(angle: ArrayLike) -> Array:
    """Wrap to (-pi, pi] (pi maps to pi, -pi maps to pi)."""
    a = np.asarray(angle, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def wrap_state(x: ArrayLike, n: int) -> Array:
    """Angles of x = [q, dq] wrapped to (-pi, pi]; velocities untouched."""
    out = np.array(x, dtype=float, copy=True)
    out[..., :n] = wrap_angle(out[..., :n])
    return out


def state_derivative(model: ArmModel, x: Array, tau: Array) -> Array:
    """dx/dt = [dq, ddq] for a validated full torque (..., N): ``model.state_derivative``."""
    return model.state_derivative(x, tau)


def rk4_step(model: ArmModel, x: ArrayLike, tau: ArrayLike, dt: float) -> Array:
    """One classical RK4 step of length dt with tau held constant over the step (ZOH):
    ``model.rk4_step`` (x: (..., 2N) state; tau: (..., N) full torque, 0 on passive joints;
    batched; three-link chains run the compiled kernel when numba is installed)."""
    return model.rk4_step(x, tau, dt)


def simulate_rk4(model: ArmModel, x0: ArrayLike, duration: float, dt: float,
                 torque: Callable[[float, Array], Array] | None = None) -> tuple[Array, Array]:
    """Fixed-step trajectory: times (K+1,) and states (K+1, ..., 2N).

    ``torque(t, x)`` returns the full torque held over [t, t + dt); None means zero torque.
    """
    xs = as_state(x0, 2 * model.n, "x0")
    steps = round(duration / dt)
    times = np.arange(steps + 1) * dt
    out = np.empty((steps + 1, *xs.shape))
    out[0] = xs
    zero = np.zeros((*xs.shape[:-1], model.n))
    for k in range(steps):
        tau = zero if torque is None else torque(times[k], out[k])
        out[k + 1] = rk4_step(model, out[k], tau, dt)
    return times, out


def simulate_reference(model: ArmModel, x0: ArrayLike, duration: float,
                       torque: Callable[[float, Array], Array] | None = None,
                       rtol: float = 1e-12, atol: float = 1e-12,
                       t_eval: ArrayLike | None = None) -> tuple[Array, Array]:
    """Adaptive reference solution (scipy DOP853, tight tolerances) for one trajectory.

    ``torque(t, x)`` must be smooth in t for the error control to mean anything.
    Returns times (K,) and states (K, 2N).
    """
    from scipy.integrate import solve_ivp  # a slow import, only needed here

    xs = as_state(x0, 2 * model.n, "x0")
    if xs.ndim != 1:
        raise ValueError("simulate_reference integrates one trajectory: x0 of shape (2N,)")
    zero = np.zeros(model.n)

    def rhs(t: float, x: Array) -> Array:
        tau = zero if torque is None else model.check_torque(torque(t, x))
        return state_derivative(model, x, tau)

    sol = solve_ivp(rhs, (0.0, duration), xs, method="DOP853", rtol=rtol, atol=atol,
                    t_eval=None if t_eval is None else np.asarray(t_eval, dtype=float))
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return sol.t, sol.y.T
