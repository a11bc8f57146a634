"""The LQR gains of ``torque_limited``: the balance LQR at the upright (discrete, Lai 2011
eqs. (21)-(24)), the posture LQR at the hanging rest, and the time-varying LQR along a plan.
"""

from __future__ import annotations

import numpy as np
from arm_model import ArmModel

from .dynamics import HANGING_ANGLES, Array, rk4_jacobians


def discrete_lqr(model: ArmModel, q_weight: Array, r_weight: Array,
                  dt: float) -> tuple[Array, Array]:
    """Discrete-time LQR (K, P) at the upright for the ZOH sampling dt (Lai 2011 eqs. (21)-(24)
    with the continuous model discretized, since the controller runs sampled)."""
    import control  # planning only: a slow import

    a, b = model.linearize()
    sysd = control.c2d(control.ss(a, b, np.eye(6), np.zeros((6, 2))), dt)
    k, p, _ = control.dlqr(sysd.A, sysd.B, q_weight, r_weight)
    return np.asarray(k), np.asarray(p)


def tvlqr(model: ArmModel, x_ref: Array, u_ref: Array, dt: float, q_weight: Array,
          r_weight: Array, p_final: Array) -> Array:
    """Gains K_j of the finite-horizon discrete LQR along (x_ref, u_ref) (Riccati backward
    from p_final, the balance LQR's cost-to-go, so the plan hands over smoothly)."""
    a, b = rk4_jacobians(model.coefficients, x_ref, u_ref, dt, 1)[1:]
    gains = np.empty((x_ref.shape[0], 2, 6))
    p = p_final
    for j in range(x_ref.shape[0] - 1, -1, -1):
        bt_p = b[j].T @ p
        k = np.linalg.solve(r_weight + bt_p @ b[j], bt_p @ a[j])
        gains[j] = k
        p = q_weight + a[j].T @ p @ (a[j] - b[j] @ k)
        p = 0.5 * (p + p.T)
    return gains


def hanging_lqr(model: ArmModel, q_weight: Array, r_weight: Array) -> Array:
    """Continuous-time LQR gain K_h about the hanging rest (u = -K_h (x - x_h)): the posture
    mode's law (Riccati equation as Lai 2011 eq. (23), on the linearization about x_h)."""
    import control  # planning only: a slow import

    a_h, b_h = model.linearize(q_eq=HANGING_ANGLES)
    gain, _, _ = control.lqr(a_h, b_h, q_weight, r_weight)
    return np.asarray(gain)
