"""Time integration: fixed-step RK4 with zero-order-hold input, and an adaptive reference.

State layout everywhere: x = [q, dq] with shape (..., 2N).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from . import fast3, rigid
from ._typing import Array
from .fast3 import Chain3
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
    """dx/dt = [dq, ddq] for a validated full torque (..., N).

    Three-link chains take the written-out kernel of ``fast3`` (same equations, fewer array
    passes); other chains the general algorithm of ``rigid``.
    """
    n = model.n
    if n == 3:
        ddq = _chain3(model).accelerations_array(x[..., :3], x[..., 3:], tau)
    else:
        ddq = rigid.accelerations(model.coefficients, x[..., :n], x[..., n:], tau)
    return np.concatenate([x[..., n:], ddq], axis=-1)


_CHAIN3_CACHE: weakref.WeakKeyDictionary[ArmModel, Chain3] = weakref.WeakKeyDictionary()


def _chain3(model: ArmModel) -> Chain3:
    chain = _CHAIN3_CACHE.get(model)
    if chain is None:
        chain = _CHAIN3_CACHE[model] = Chain3(model)
    return chain


def rk4_step(model: ArmModel, x: ArrayLike, tau: ArrayLike, dt: float) -> Array:
    """One classical RK4 step of length dt with tau held constant over the step (ZOH).

    x: (..., 2N) state; tau: (..., N) full torque (0 on passive joints). Batched. Three-link
    chains run the compiled kernel ``fast3.rollout`` when numba is installed (same equations,
    results equal to rounding), otherwise the numpy path below.
    """
    xs = as_state(x, 2 * model.n, "x")
    t = model.check_torque(tau)
    if not dt > 0 or not np.isfinite(dt):
        raise ValueError(f"dt must be a finite positive step in s (got {dt})")
    if model.n == 3 and fast3.COMPILED and xs.dtype == np.float64 and t.dtype == np.float64:
        # The compiled kernel of the same equations (fast3.rk4), batch spread over the cores.
        shape = np.broadcast_shapes(xs.shape[:-1], t.shape[:-1])
        flat = np.broadcast_to(xs, (*shape, 6)).reshape(-1, 6)
        torque = np.broadcast_to(t, (*shape, 3)).reshape(-1, 3)
        out = fast3.rollout(_chain3(model).coefficients, flat, torque, dt, 1)
        return out.reshape(*shape, 6)
    k1 = state_derivative(model, xs, t)
    k2 = state_derivative(model, xs + 0.5 * dt * k1, t)
    k3 = state_derivative(model, xs + 0.5 * dt * k2, t)
    k4 = state_derivative(model, xs + dt * k3, t)
    return xs + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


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
