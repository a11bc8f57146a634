"""``torque_limited``: a swing-up + balance controller that plans within the actuator limits.

Why not the printed law
-----------------------
Lai 2011 swings up with tau1 = -eta2 x4 (E - E0) (eq. (19)) once link 3 is straight (eqs. (10),
(13)), and catches with LQR (eqs. (21)-(24)) inside the fixed lambda box (eq. (8)). Measured
(docs/torque-limited.md): with the printed rho1 = 1e-4, rho2 = 1e-6 the posture phase never
ends (x3 obeys x3'' = -x3 - eta1 x3', a decay rate of eta1 / 2 = 0.029 1/s), and eq. (19) at
E - E0 = -96 J (Table 1, hanging) asks for 480 |x4| N m, sixteen times the 30 N m limit. A
saturated energy pump with a link-1 regulation term (Fantoni-Lozano-Spong style, V = kE/2
(E - E0)^2 + kD/2 x4^2 + kP/2 x1^2, link 3 held by eq. (13)) failed in our exploration too:
with tau1 clipped at 30 N m link 1 is not held near the upright against the swinging links
2+3 (a rough estimate of the reaction torque is about 50 N m), the motion stays irregular on
the E ~ E0 surface, and none of 4 starts x 3 gain settings was caught within 40 s.
The saturated pump alone *does* reach E0 within about 2 s; what is missing is the
coordination that brings all three links to the upright at once.

Design (three modes, named as the paper's regions so that episode summaries line up)
------------------------------------------------------------------------------------
``posture``  Bring the arm to the hanging rest x_h = [pi, 0, 0, 0, 0, 0] with an LQR designed
             on the linearization about x_h (u = -K_h (x - x_h), wrapped angles, clipped). This
             replaces the paper's sub-area Sigma11 (it straightens link 3 *and* removes the
             swing of the passive link, which the swing-up plan needs).
``pumping``  Track one swing-up trajectory (x*(t), u*(t)), t in [0, T], planned offline from
             x_h to the upright by direct (multiple-shooting) collocation with |u*| <= margin
             * limits, by time-varying LQR: u = u*(t) - K(t) (x - x*(t)). The initial guess of
             the planner is the paper's own structure: eq. (13) (stiffened) for tau3 and the
             saturated energy pump eq. (19) for tau1, which reaches E0 in about 2 s; the
             collocation turns its closest pass by the upright into an exact arrival.
``balance``  LQR about the upright (eqs. (21)-(24), A, B from ``ArmModel.linearize``), entered
             when the cost-to-go x^T P x <= c, with c the largest level set verified by
             simulation of the *saturated* closed loop (``estimate_roa_level``), or at the end
             of the plan. It is left (back to ``posture``) only if x^T P x > exit_factor * c.

Every command is clipped at the limits by the controller itself (the plant saturating too is
harmless), the plan keeps (1 - margin) of each limit for the feedback. The hanging rest needs
no special kick: it *is* the start of the plan. The law is deterministic (no randomness).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from arm_model import ArmModel, fast3, rigid, wrap_angle
from numpy.typing import NDArray

from . import torque_limited_plans as plans
from .base import (
    Array,
    BatchLaw,
    Controller,
    ControllerError,
    ControllerStatus,
    Transition,
    register_controller,
)

MODES: tuple[str, ...] = ("posture", "pumping", "balance")
_POSTURE, _PUMPING, _BALANCE = 0, 1, 2
_HANGING = np.array([math.pi, 0.0, 0.0])


# -- batched dynamics helpers -------------------------------------------------------------
def _dynamics(c: rigid.ChainCoefficients, x: NDArray[Any], u: NDArray[Any]) -> NDArray[Any]:
    """dx/dt for x (..., 6) and active torques u (..., 2), Lai 2011 eq. (6) (complex-safe)."""
    tau = np.zeros((*x.shape[:-1], 3), dtype=np.result_type(x, u))
    tau[..., 0] = u[..., 0]
    tau[..., 2] = u[..., 1]
    return np.concatenate([x[..., 3:], rigid.accelerations(c, x[..., :3], x[..., 3:], tau)],
                          axis=-1)


def _rk4(c: rigid.ChainCoefficients, x: NDArray[Any], u: NDArray[Any], h: float,
         substeps: int = 1) -> NDArray[Any]:
    """``substeps`` RK4 steps of h / substeps with u held (ZOH), batched, complex-safe."""
    d = h / substeps
    for _ in range(substeps):
        k1 = _dynamics(c, x, u)
        k2 = _dynamics(c, x + 0.5 * d * k1, u)
        k3 = _dynamics(c, x + 0.5 * d * k2, u)
        k4 = _dynamics(c, x + d * k3, u)
        x = x + (d / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _rk4_jacobians(c: rigid.ChainCoefficients, x: Array, u: Array, h: float,
                   substeps: int) -> tuple[Array, Array, Array]:
    """The step map and its Jacobians d x+/d x (B, 6, 6), d x+/d u (B, 6, 2) by complex step
    (exact to rounding; all 8 directions of all B points in one batched call)."""
    step = 1e-30
    z = np.concatenate([x, u], axis=-1).astype(complex)
    zp = z[:, None, :] + 1j * step * np.eye(8)[None]
    out = _rk4(c, zp[..., :6], zp[..., 6:], h, substeps)
    jac = np.transpose(out.imag / step, (0, 2, 1))
    return out.real[:, 0], jac[:, :, :6], jac[:, :, 6:]


def _wrapped_error(x: Array, ref: Array) -> Array:
    """x - ref with the angle part wrapped to (-pi, pi] (the upright is any 2 pi multiple)."""
    e = x - ref
    e[..., :3] = wrap_angle(e[..., :3])
    return e


# -- the swing-up plan ---------------------------------------------------------------------
@dataclass(frozen=True)
class SwingUpPlan:
    """A swing-up trajectory sampled every ``dt`` and its time-varying LQR gains."""

    dt: float
    x: Array            # (K, 6) reference state at t = j dt (x[0] = hanging rest)
    u: Array            # (K, 2) feedforward active torques held over [j dt, (j+1) dt)
    gains: Array        # (K, 2, 6) TVLQR gains
    goal: Array         # (6,) the upright reached at t = K dt (angles multiples of 2 pi)
    bounds: Array       # (2,) |u| <= bounds was imposed on the plan
    defect: float       # largest multiple-shooting defect left by the solver
    knots: Array        # (N+1, 6) the collocation knots (x = their resampling at dt)
    knot_u: Array       # (N, 2) the torque held over each knot interval

    @property
    def duration(self) -> float:
        return self.x.shape[0] * self.dt


def pumping_guess(model: ArmModel, bounds: Array, gains: Sequence[float], duration: float,
                  dt: float = 2e-3, kp3: float = 100.0, kd3: float = 20.0,
                  push_time: float = 0.3) -> Array:
    """Trajectories (K, G, 6) from the hanging rest under the paper's swing-up structure.

    tau1 = sat(-k x4 (E - E0)) (Lai 2011 eq. (19), eta2 = k, saturated at the bound, plus a
    push at the bound for ``push_time`` s because eq. (19) vanishes at rest) and tau3 from
    Lai 2011 eq. (13) with x3'' = -kp3 x3 - kd3 x6 instead of x3'' = -x3 - eta1 x6 (stiffer:
    the printed gains take minutes to straighten link 3). One row per gain k, all at once.
    """
    c = model.coefficients
    k = np.asarray(gains, dtype=float)
    x = np.tile(np.concatenate([_HANGING, np.zeros(3)]), (k.size, 1))
    steps = round(duration / dt)
    out = np.empty((steps + 1, k.size, 6))
    out[0] = x
    e0 = model.upright_energy
    for j in range(steps):
        q, dq = x[:, :3], x[:, 3:]
        de = rigid.kinetic_energy(c, q, dq) + rigid.potential_energy(c, q) - e0
        push = bounds[0] if j * dt < push_time else 0.0
        tau1 = np.clip(-k * dq[:, 0] * de + push, -bounds[0], bounds[0])
        m = rigid.mass_matrix(c, q)
        minv = np.linalg.inv(m)
        drift = -np.einsum("bij,bj->bi", minv, rigid.coriolis(c, q, dq) + rigid.gravity(c, q))
        v3 = -kp3 * wrap_angle(q[:, 2]) - kd3 * dq[:, 2]
        tau3 = np.clip((v3 - drift[:, 2] - minv[:, 2, 0] * tau1) / minv[:, 2, 2],
                       -bounds[1], bounds[1])
        x = _rk4(c, x, np.stack([tau1, tau3], axis=-1), dt)
        out[j + 1] = x
    return out


def collocate(model: ArmModel, x_start: Array, x_goal: Array, x_guess: Array, u_guess: Array,
              duration: float, bounds: Array, substeps: int = 4, weight_u: float = 1e-4,
              weight_du: float = 1e-3, weight_v: float = 0.0, max_rate: float = math.inf,
              weight_turn: float = 0.0, iterations: int = 80) -> tuple[Array, Array, float]:
    """Multiple-shooting collocation of a swing-up within |u| <= bounds.

    Unknowns: the knot states X_1..X_{N-1} (X_0 = x_start, X_N = x_goal fixed) and the
    piecewise-constant torques u_k = bounds * tanh(w_k), so the bounds hold by construction.
    Residuals: the defects X_{k+1} - Phi(X_k, u_k) (Phi: ``substeps`` RK4 steps over one
    interval) and small regularizers sqrt(weight_u) u_k / bounds, sqrt(weight_du) (u_{k+1} -
    u_k) / bounds (smooth, modest torques keep room for the tracking feedback); and the
    rotation cost sqrt(weight_turn) (phi_{k+1} - phi_k) on the absolute
    link angles phi = cumsum(q) (its square sums to h int |dphi/dt|^2 dt, which bounds the
    total rotation: (int |dphi/dt| dt)^2 <= T int |dphi/dt|^2 dt). Solved by
    Levenberg-Marquardt with the exact sparse Jacobian (complex step).
    With a finite ``max_rate`` the joint velocities of the free knots are max_rate * tanh(z)
    (the bound |dq_i| <= max_rate holds at every knot by construction, as for the torques).
    Returns the knots (N+1, 6), the torques (N, 2) and the largest defect.
    """
    import scipy.sparse as sp  # planning only: kept off the import path
    from scipy.sparse.linalg import spsolve

    c = model.coefficients
    n_int = u_guess.shape[0]
    h = duration / n_int
    n_free = 6 * (n_int - 1)
    sw, sd, sv = math.sqrt(weight_u), math.sqrt(weight_du), math.sqrt(weight_v)
    st = math.sqrt(weight_turn)
    bounded = math.isfinite(max_rate)
    # Sparsity pattern (fixed): rows of defect k touch X_k, X_{k+1}, w_k.
    k_idx = np.arange(n_int)
    r6 = 6 * k_idx[:, None] + np.arange(6)[None, :]

    def assemble(xf: Array, w: Array, jac: bool) -> tuple[Array, Any]:
        xs = np.vstack([x_start, xf, x_goal])
        th = np.tanh(w)
        u = bounds * th
        if jac:
            nxt, jx, ju = _rk4_jacobians(c, xs[:-1], u, h, substeps)
        else:
            nxt, jx, ju = _rk4(c, xs[:-1], u, h, substeps), None, None
        phi = np.cumsum(xs[:, :3], axis=1)
        res = np.concatenate([(xs[1:] - nxt).ravel(), sw * th.ravel(),
                              sd * (th[1:] - th[:-1]).ravel(), sv * xf[:, 3:].ravel(),
                              st * (phi[1:] - phi[:-1]).ravel()])
        if not jac or jx is None or ju is None:
            return res, None
        du = bounds * (1.0 - th ** 2)
        rows: list[NDArray[Any]] = []
        cols: list[NDArray[Any]] = []
        vals: list[NDArray[Any]] = []
        # d defect_k / d X_{k+1} = I for k <= N-2
        kk = k_idx[:-1]
        rows.append(r6[kk].ravel())
        cols.append((6 * kk[:, None] + np.arange(6)).ravel())
        vals.append(np.ones(6 * kk.size))
        # d defect_k / d X_k = -Phi_x for k >= 1
        kk = k_idx[1:]
        rows.append(np.repeat(r6[kk], 6, axis=1).ravel())
        cols.append(np.tile(6 * (kk[:, None] - 1) + np.arange(6), (1, 6)).ravel())
        vals.append((-jx[kk]).ravel())
        # d defect_k / d w_k = -Phi_u diag(du_k)
        rows.append(np.repeat(r6, 2, axis=1).ravel())
        cols.append(np.tile(n_free + 2 * k_idx[:, None] + np.arange(2), (1, 6)).ravel())
        vals.append((-ju * du[:, None, :]).ravel())
        # regularizers
        wcol = n_free + 2 * k_idx[:, None] + np.arange(2)
        dth = (1.0 - th ** 2)
        rows.append(6 * n_int + np.arange(2 * n_int))
        cols.append(wcol.ravel())
        vals.append(sw * dth.ravel())
        base = 8 * n_int
        rr = base + np.arange(2 * (n_int - 1))
        rows += [rr, rr]
        cols += [wcol[1:].ravel(), wcol[:-1].ravel()]
        vals += [sd * dth[1:].ravel(), -sd * dth[:-1].ravel()]
        # velocity regularizer on the free knots (prefers slow, trackable swings)
        rows.append(base + 2 * (n_int - 1) + np.arange(3 * (n_int - 1)))
        cols.append((6 * np.arange(n_int - 1)[:, None] + 3 + np.arange(3)).ravel())
        vals.append(np.full(3 * (n_int - 1), sv))
        # rotation: d(phi_{k+1} - phi_k)_j / d q_i = +1 (X_{k+1}) / -1 (X_k) for i <= j
        base_t = base + 2 * (n_int - 1) + 3 * (n_int - 1)
        for j in range(3):
            for i in range(j + 1):
                kk = k_idx[:-1]                      # X_{k+1} free for k <= N-2
                rows.append(base_t + 3 * kk + j)
                cols.append(6 * kk + i)
                vals.append(np.full(kk.size, st))
                kk = k_idx[1:]                       # X_k free for k >= 1
                rows.append(base_t + 3 * kk + j)
                cols.append(6 * (kk - 1) + i)
                vals.append(np.full(kk.size, -st))
        matrix = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                       np.concatenate(cols))),
                               shape=(res.size, n_free + 2 * n_int))
        return res, matrix

    def physical(zf: Array) -> Array:
        """Free knots from the unknowns (velocities max_rate tanh(z) when bounded)."""
        if not bounded:
            return zf
        out = zf.copy()
        out[:, 3:] = max_rate * np.tanh(zf[:, 3:])
        return out

    def evaluate(zf: Array, w: Array, jac: bool) -> tuple[Array, Any]:
        res, matrix = assemble(physical(zf), w, jac)
        if matrix is not None and bounded:
            scale = np.ones(n_free + 2 * n_int)
            scale[:n_free].reshape(n_int - 1, 6)[:, 3:] = max_rate * (
                1.0 - np.tanh(zf[:, 3:]) ** 2)
            matrix = matrix @ sp.diags(scale)
        return res, matrix

    zf = np.array(x_guess[1:n_int], dtype=float)
    if bounded:
        zf[:, 3:] = np.arctanh(np.clip(zf[:, 3:] / max_rate, -0.999, 0.999))
    w = np.arctanh(np.clip(u_guess / bounds, -0.999, 0.999))
    res, jac = evaluate(zf, w, True)
    cost = float(res @ res)
    mu = 1e-2
    eye = sp.identity(n_free + 2 * n_int, format="csc")
    for _ in range(iterations):
        assert jac is not None
        grad = jac.T @ res
        step = -spsolve((jac.T @ jac).tocsc() + mu * eye, grad)
        zn = zf + step[:n_free].reshape(n_int - 1, 6)
        wn = w + step[n_free:].reshape(n_int, 2)
        rn, _ = evaluate(zn, wn, False)
        cn = float(rn @ rn)
        if cn < cost:
            zf, w, cost = zn, wn, cn
            mu = max(mu / 3.0, 1e-10)
            res, jac = evaluate(zf, w, True)
            if np.abs(res[:6 * n_int]).max() < 1e-9:
                break
        else:
            mu *= 5.0
            if mu > 1e8:
                break
    xf = physical(zf)
    knots = np.vstack([x_start, xf, x_goal])
    return knots, bounds * np.tanh(w), float(np.abs(res[:6 * n_int]).max())


def _discrete_lqr(model: ArmModel, q_weight: Array, r_weight: Array,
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
    a, b = _rk4_jacobians(model.coefficients, x_ref, u_ref, dt, 1)[1:]
    gains = np.empty((x_ref.shape[0], 2, 6))
    p = p_final
    for j in range(x_ref.shape[0] - 1, -1, -1):
        bt_p = b[j].T @ p
        k = np.linalg.solve(r_weight + bt_p @ b[j], bt_p @ a[j])
        gains[j] = k
        p = q_weight + a[j].T @ p @ (a[j] - b[j] @ k)
        p = 0.5 * (p + p.T)
    return gains


def pendulum_rate(model: ArmModel) -> float:
    """omega0 = sqrt(E0 / M11(0)): the small-swing rate of the straight arm about joint 1 if it
    were a pendulum (rad/s); the planner's time scales are multiples of 1 / omega0."""
    return math.sqrt(model.upright_energy / float(model.mass_matrix(np.zeros(3))[0, 0]))


#: omega0 (rad/s), E0 (J) and the planning bound on tau1 (N m) of Lai 2011 Table 1 with
#: 0.85 x 30 N m: the planner's defaults below were tuned on it.
_OMEGA_TABLE1 = 3.8818259901036085
_E0_TABLE1 = 48.023332
_BOUND_TABLE1 = 25.5
_LIMITS_TABLE1 = np.array([30.0, 40.0])
#: (gain k, duration T) of the planner's initial guesses, tried in this order (Table 1 units).
_CANDIDATES: tuple[tuple[float, float], ...] = tuple(
    (gain, duration) for duration in (5.0, 6.0, 4.0, 5.5, 4.5)
    for gain in (10.0, 2.0, 5.0, 20.0, 50.0, 100.0))


_KNOT_DT = 0.05
_KNOT_DT_BOUNDED = 0.02     # s, knot step when the joint rates are bounded (max_rate)
_TOLERANCE = 1e-3
#: fractions of margin x limits the planner tries in turn (see _Setup._compute)
_BOUND_SCALES = (1.0, 0.8, 0.64)


def plan_swing_up(model: ArmModel, bounds: Array, dt: float, q_track: Array, r_track: Array,
                  p_final: Array, knot_dt: float = _KNOT_DT,
                  candidates: Sequence[tuple[float, float]] = _CANDIDATES,
                  tolerance: float = _TOLERANCE,
                  progress: Callable[[int], object] | None = None,
                  accept: Callable[[SwingUpPlan], bool] | None = None,
                  max_rate: float = math.inf) -> SwingUpPlan:
    """Plan the swing-up from the hanging rest within |u| <= bounds, with its TVLQR gains.

    Each candidate (k, T) takes the first T s of the ``pumping_guess`` trajectory with gain k,
    bends its end onto the nearest upright (a cubic blend) and collocates it: first coarse
    (RK4 at knot_dt / 2, with regularizers), then with tiny regularizers, then refined with
    RK4 at knot_dt / 10 so that resampling at ``dt`` reproduces the knots. The first
    candidate whose largest defect is below ``tolerance`` (the tracking feedback absorbs
    defects of that size) and that ``accept`` takes (the controller passes its closed-loop
    check ``_Setup.flies``) is kept; ControllerError if none is.

    With a finite ``max_rate`` (rad/s) the plan keeps every joint rate |dq_i| <= max_rate:
    knots every ``_KNOT_DT_BOUNDED`` s whose velocities are bounded by 0.9 max_rate (the
    rest is left for the motion between knots), the goal upright within half a turn of the
    start for every link (each link turns at most once), the rotation cost weight_turn =
    1e-4, RK4 at knot_dt / 4; a candidate whose 1 ms reference exceeds max_rate anywhere is
    rejected.

    The defaults are for Lai 2011 Table 1 with 0.85 x (30, 40) N m; for another arm or other
    bounds every time (T, knot_dt, guess step, push) is scaled by the ratio of pendulum
    rates s = omega0(Table 1) / omega0 and the gain k so that k |x4| |E - E0| / bound1 keeps
    its Table 1 value (k x (E0 omega0 / bound1) is invariant).
    """
    omega = pendulum_rate(model)
    s = _OMEGA_TABLE1 / omega
    k_scale = (_BOUND_TABLE1 / (_E0_TABLE1 * _OMEGA_TABLE1)) / (
        bounds[0] / (model.upright_energy * omega))
    guess_dt = 2e-3 * s
    bounded = math.isfinite(max_rate)
    if bounded:
        knot_dt = min(knot_dt, _KNOT_DT_BOUNDED)
    knot_dt = knot_dt * s
    scaled = [(k * k_scale, round(t * s / knot_dt) * knot_dt) for k, t in candidates]
    gains = sorted({k for k, _ in scaled})
    horizon = max(t for _, t in scaled)
    trajs = pumping_guess(model, bounds, gains, horizon + knot_dt, guess_dt,
                          kp3=100.0 / s ** 2, kd3=20.0 / s, push_time=0.3 * s)
    best: tuple[Array, Array, float, float] | None = None
    untracked = too_fast = 0
    for gain, duration in scaled:
        g = gains.index(gain)
        n_int = round(duration / knot_dt)
        times = np.linspace(0.0, duration, n_int + 1)
        x_guess = trajs[np.round(times / guess_dt).astype(int), g]
        goal = np.zeros(6)
        if bounded:
            # The upright nearest to the guess's end in absolute angles phi = cumsum(q),
            # but within half a turn of the start for every link.
            phi_end = np.cumsum(x_guess[-1, :3])
            phi_start = np.cumsum(x_guess[0, :3])
            phi_goal = np.clip(phi_end - wrap_angle(phi_end), phi_start - math.pi,
                               phi_start + math.pi)
            goal[:3] = np.diff(np.concatenate([[0.0], phi_goal]))
        else:
            goal[:3] = x_guess[-1, :3] - wrap_angle(x_guess[-1, :3])
        x_guess = x_guess + (times / duration)[:, None] ** 3 * (goal - x_guess[-1])
        if bounded:
            rate = dict(max_rate=0.9 * max_rate, weight_turn=1e-4)
            knots, u, defect = collocate(model, x_guess[0], goal, x_guess,
                                         np.zeros((n_int, 2)), duration, bounds, substeps=4,
                                         iterations=80, **rate)
            knots, u, defect = collocate(model, x_guess[0], goal, knots, u, duration, bounds,
                                         substeps=4, weight_u=1e-7, weight_du=1e-6,
                                         iterations=60, **rate)
        else:
            knots, u, defect = collocate(model, x_guess[0], goal, x_guess,
                                         np.zeros((n_int, 2)), duration, bounds, substeps=2,
                                         iterations=60)
            knots, u, defect = collocate(model, x_guess[0], goal, knots, u, duration, bounds,
                                         substeps=2, weight_u=1e-7, weight_du=1e-6,
                                         iterations=40)
            knots, u, defect = collocate(model, x_guess[0], goal, knots, u, duration, bounds,
                                         substeps=10, weight_u=1e-7, weight_du=1e-6,
                                         iterations=40)
        if best is None or defect < best[2]:
            best = (knots, u, defect, duration)
        if progress is not None:
            progress(1)
        if defect < tolerance:
            plan = _finish(model, knots, u, defect, knot_dt, dt, bounds, q_track, r_track,
                           p_final)
            if bounded and np.abs(plan.x[:, 3:]).max() > max_rate:
                too_fast += 1
            elif accept is None or accept(plan):
                return plan
            else:
                untracked += 1
    assert best is not None
    raise ControllerError(f"torque_limited: no swing-up plan within torque bounds "
                          f"{bounds.tolist()} N m (best defect {best[2]:.2e}; {untracked} "
                          f"converged but not tracked, {too_fast} above max_rate={max_rate} "
                          "rad/s); raise the torque limits, 'margin' or 'max_rate'")


def _finish(model: ArmModel, knots: Array, u: Array, defect: float, knot_dt: float, dt: float,
            bounds: Array, q_track: Array, r_track: Array, p_final: Array) -> SwingUpPlan:
    """The collocated plan resampled at dt with its TVLQR gains."""
    sub = round(knot_dt / dt)
    x_ref = resample(model, knots, u, dt, sub)
    u_ref = np.repeat(u, sub, axis=0)
    k = tvlqr(model, x_ref, u_ref, dt, q_track, r_track, p_final)
    return SwingUpPlan(dt=dt, x=x_ref, u=u_ref, gains=k, goal=knots[-1], bounds=bounds,
                       defect=defect, knots=knots, knot_u=u)


def resample(model: ArmModel, knots: Array, u: Array, dt: float, substeps: int) -> Array:
    """The plan at dt: every knot interval integrated from its knot with ``substeps`` RK4
    steps of dt under its torque (the defects are ~0, so the pieces join up); (N substeps, 6)."""
    x = knots[:-1].copy()
    pieces = np.empty((u.shape[0], substeps, 6))
    for j in range(substeps):
        pieces[:, j] = x
        x = _rk4(model.coefficients, x, u, dt)
    return pieces.reshape(-1, 6)


def estimate_roa_level(model: ArmModel, gain: Array, p: Array, limits: Array,
                       levels: Sequence[float] | Array, directions: int = 32, duration: float = 3.0,
                       dt: float = 2e-3) -> float:
    """The largest level c (from ``levels``) such that the *saturated* LQR u = sat(-K x)
    brings every sampled state on x^T P x = c to the upright (x^T P x < 1e-4 c at the end).

    Directions: ``directions`` fixed quasi-random unit vectors (a deterministic lattice),
    scaled onto each ellipsoid, all levels simulated in one batch. Simulation, not a
    Lyapunov proof: it is an estimate, checked again by the sweeps.
    """
    c = model.coefficients
    rng = np.random.default_rng(12345)      # fixed: the estimate is reproducible
    d = rng.normal(size=(directions, 6))
    d /= np.sqrt(np.einsum("bi,ij,bj->b", d, p, d))[:, None]
    lv = np.asarray(levels, dtype=float)
    x = (np.sqrt(lv)[:, None, None] * d[None]).reshape(-1, 6)
    for _ in range(round(duration / dt)):
        xw = _wrapped_error(x, np.zeros(6))
        u = np.clip(-xw @ gain.T, -limits, limits)
        x = _rk4(c, x, u, dt)
    xw = _wrapped_error(x, np.zeros(6))
    v = np.einsum("bi,ij,bj->b", xw, p, xw).reshape(lv.size, directions)
    ok = np.all(np.isfinite(v) & (v < 1e-4 * lv[:, None]), axis=1)
    good = 0.0
    for level, passed in zip(lv, ok, strict=True):
        if not passed:
            break
        good = float(level)
    return good


# -- the controller ----------------------------------------------------------------------
def _diag(value: Any, size: int, key: str) -> Array:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.shape != (size,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ControllerError(f"{key} must be {size} finite positive weights (or one) "
                              f"(got {value!r})")
    return np.diag(arr)


def _positive(params: Mapping[str, Any], key: str, upper: float = math.inf) -> float:
    try:
        value = float(params[key])
    except (TypeError, ValueError) as exc:
        raise ControllerError(f"{key} must be a number (got {params[key]!r})") from exc
    if not (math.isfinite(value) and 0 < value <= upper):
        raise ControllerError(f"{key} must be in (0, {upper}] (got {value})")
    return value


#: controller parameters that the stored plan and gains depend on (part of the plan key)
_PLAN_PARAMS = ("margin", "plan_dt", "q_track", "r_track", "q_balance", "r_balance",
                "q_hanging", "r_hanging", "roa_level")


def _rate_bound(params: Mapping[str, Any]) -> float:
    """``max_rate``: a joint-rate bound in rad/s, > 0 (``.inf`` for none)."""
    try:
        value = float(params["max_rate"])
    except (TypeError, ValueError) as exc:
        raise ControllerError(f"max_rate must be a number of rad/s > 0 or inf (got "
                              f"{params['max_rate']!r})") from exc
    if not value > 0:
        raise ControllerError(f"max_rate must be in (0, inf] rad/s (got {value})")
    return value


class _Setup:
    """Everything computed once per (model, limits, parameters): gains, plan, ROA level.

    Taken from a stored plan when there is a valid one (shipped with the package or cached,
    :mod:`arm_controller.torque_limited_plans`); otherwise planned here (with a progress
    line) and cached, unless ``plan_source`` is ``stored``.
    """

    def __init__(self, model: ArmModel, params: Mapping[str, Any], limits: Array,
                 replan: bool = False) -> None:
        self.model = model
        self.exit_factor = _positive(params, "exit_factor")
        self.start_angle = _positive(params, "start_angle_tol")
        self.start_rate = _positive(params, "start_rate_tol")
        self.abort = _positive(params, "abort_angle")
        source = params["plan_source"]
        if source not in ("auto", "stored"):
            raise ControllerError(f"plan_source must be 'auto' or 'stored' (got {source!r})")
        self.limits = limits
        settings = self._settings(params)
        self.key = plans.plan_key(model, limits, settings)
        found = None if replan else plans.find(self.key, model)
        if found is None:
            if source == "stored":
                raise ControllerError(
                    f"plan_source=stored: no stored torque_limited plan for model "
                    f"{model.params.name!r}, limits {limits.tolist()} and these parameters "
                    f"(key {self.key}; looked in {plans.SHIPPED_DIR} and {plans.cache_dir()}); "
                    f"build it with `armctl plan --preset {model.params.name} "
                    f"--torque-limit {','.join(f'{v:g}' for v in limits)}` or set "
                    "plan_source=auto")
            # A search that found nothing is remembered too (it can take minutes).
            marker = plans.cache_dir() / f"noplan-{self.key}.txt"
            if not replan and marker.is_file():
                raise ControllerError(f"{marker.read_text().strip()} (remembered in {marker}; "
                                      "`armctl plan ... --force` searches again)")
            print(plans.planning_notice(model.params.name, limits.tolist(), self.key),
                  file=sys.stderr, flush=True)
            try:
                stored = self._compute(model, settings, limits)
            except ControllerError as exc:
                try:
                    marker.parent.mkdir(parents=True, exist_ok=True)
                    marker.write_text(f"{exc}\n")
                except OSError:
                    pass
                raise
            marker.unlink(missing_ok=True)
            self.plan_file = plans.cache_dir() / f"plan-{self.key}.npz"
            try:
                plans.save(self.plan_file, stored)
            except OSError as exc:     # a read-only cache is not fatal: plan next time again
                print(f"torque_limited: cannot cache the plan in {self.plan_file}: {exc}",
                      file=sys.stderr)
        else:
            stored, self.plan_file = found
        self._adopt(stored)

    def _adopt(self, stored: plans.StoredPlan) -> None:
        """Take the gains, plan and level of ``stored``."""
        self.stored = stored
        self.k_bal, self.p_bal, self.k_hang = stored.k_bal, stored.p_bal, stored.k_hang
        self.plan = SwingUpPlan(dt=stored.dt, x=stored.x, u=stored.u, gains=stored.gains,
                                goal=stored.goal, bounds=stored.bounds, defect=stored.defect,
                                knots=stored.knots, knot_u=stored.knot_u)
        self.roa = stored.roa
        self.hanging = np.concatenate([_HANGING, np.zeros(3)])
        self._tables: _Tables | None = None

    def flies(self, model: ArmModel, stored: plans.StoredPlan) -> bool:
        """The planner's acceptance test (issue 11: a plan that converged but is not tracked
        is not returned): the complete controller with ``stored``, on the nominal plant
        saturating at the limits, from the exact hanging rest for the plan's duration + 5 s,
        ends in ``balance`` with every wrapped coordinate below 1e-2."""
        import copy

        from arm_experiments.episode import EpisodeConfig, PlantOptions, simulate

        trial = copy.copy(self)
        trial._adopt(stored)
        ctrl = object.__new__(TorqueLimitedController)
        Controller.__init__(ctrl, model, None, self.limits.tolist())
        ctrl._attach(trial)
        limits = self.limits
        plant = PlantOptions(torque_limits=tuple(limits.tolist())
                             if np.all(np.isfinite(limits)) else None)
        result = simulate(model, ctrl, trial.hanging.tolist(),
                          EpisodeConfig(duration=stored.plan_duration + 5.0), plant)
        final = np.concatenate([wrap_angle(result.q[-1]), result.dq[-1]])
        return bool(result.diverged_at is None and ctrl._mode == _BALANCE
                    and np.max(np.abs(final)) < 1e-2)

    @staticmethod
    def _settings(params: Mapping[str, Any]) -> dict[str, Any]:
        """The validated parameters that enter the plan, plus the planner's own settings."""
        level = params["roa_level"]
        return {"margin": _positive(params, "margin", 1.0),
                "plan_dt": _positive(params, "plan_dt", 0.01),
                **{name: np.diag(_diag(params[name], size, name)).tolist()
                   for name, size in (("q_track", 6), ("r_track", 2), ("q_balance", 6),
                                      ("r_balance", 2), ("q_hanging", 6), ("r_hanging", 2))},
                "roa_level": None if level is None else
                _positive({"roa_level": level}, "roa_level"),
                **{name: _positive(params, name) for name in
                   ("abort_angle", "exit_factor", "start_angle_tol", "start_rate_tol")},
                "max_rate": _rate_bound(params),
                "knot_dt": _KNOT_DT, "knot_dt_bounded": _KNOT_DT_BOUNDED,
                "tolerance": _TOLERANCE,
                "bound_scales": list(_BOUND_SCALES),
                "candidates": [v for pair in _CANDIDATES for v in pair]}

    def _compute(self, model: ArmModel, settings: Mapping[str, Any],
                 limits: Array) -> plans.StoredPlan:
        import control  # planning only: a slow import

        from .progress import progress_bar  # planning only: imports tqdm

        dt = settings["plan_dt"]
        e0 = model.upright_energy
        # No finite limits: plan as if each joint had E0 N m (a natural scale of the arm).
        planning = np.where(np.isfinite(limits), limits, e0)
        # R weights are given for Table 1's 30 / 40 N m; scaled by (30 / limit)^2 so that
        # another arm or other limits get the same relative use of the torque (Bryson).
        r_scale = np.diag((_LIMITS_TABLE1 / planning) ** 2)
        q_bal = np.diag(settings["q_balance"])
        r_bal = np.diag(settings["r_balance"]) @ r_scale
        k_bal, p_bal = _discrete_lqr(model, q_bal, r_bal, dt)
        a_h, b_h = model.linearize(q_eq=_HANGING)
        k_h, _, _ = control.lqr(a_h, b_h, np.diag(settings["q_hanging"]),
                                np.diag(settings["r_hanging"]) @ r_scale)
        label = (f"planning {model.params.name} at "
                 f"{', '.join(f'{v:.4g}' for v in planning)} N m")
        with progress_bar(total=len(_CANDIDATES) + 1, desc=label, unit="step") as bar:
            bar.set_postfix_str("region of attraction")
            level = settings["roa_level"]
            if level is None:
                scale = float(p_bal[0, 0])
                # Unlimited: verify with the planning scale as a (conservative) saturation.
                level = estimate_roa_level(model, k_bal, p_bal, planning,
                                           scale * np.geomspace(1e-3, 0.3, 12))
                if level <= 0:
                    raise ControllerError("roa_level: no verified level set of the saturated "
                                          "balance LQR; set roa_level explicitly")
            bar.update(1)
            # Monotonic in the limits: if no candidate within margin x limits is flown, plan
            # within smaller bounds (a plan that respects smaller bounds respects these
            # limits too, with more room for the feedback).
            failures: list[str] = []
            plan = None
            for scale in _BOUND_SCALES:
                bar.set_postfix_str(f"collocation within {scale:g} x margin x limits")
                try:
                    plan = plan_swing_up(
                        model, scale * settings["margin"] * planning, dt,
                        np.diag(settings["q_track"]), np.diag(settings["r_track"]) @ r_scale,
                        p_bal, progress=bar.update,
                        accept=lambda p: self.flies(model, self._store(
                            p, k_bal, p_bal, k_h, level, {})),
                        max_rate=settings["max_rate"])
                    break
                except ControllerError as exc:
                    failures.append(f"{scale:g}: {exc}")
                    bar.reset(total=len(_CANDIDATES) + 1)
            bar.n = bar.total
            bar.refresh()
        if plan is None:
            raise ControllerError("torque_limited: no swing-up plan that the controller flies "
                                  f"for {model.params.name!r} at limits {limits.tolist()} N m, "
                                  f"bound scales tried: {'; '.join(failures)}")
        meta = {"model": model.params.name, "limits": plans._floats(limits),
                "bounds": plan.bounds.tolist(), "duration": plan.duration,
                "defect": plan.defect, "roa_level": float(level),
                **plans.plan_metrics(plan.x, plan.dt)}
        return self._store(plan, k_bal, p_bal, k_h, level, meta)

    def _store(self, plan: SwingUpPlan, k_bal: Array, p_bal: Array, k_hang: Any,
               level: float, meta: dict[str, Any]) -> plans.StoredPlan:
        return plans.StoredPlan(key=self.key, knots=plan.knots, knot_u=plan.knot_u,
                                dt=plan.dt, x=plan.x, u=plan.u, gains=plan.gains,
                                goal=plan.goal, bounds=plan.bounds, defect=plan.defect,
                                k_bal=k_bal, p_bal=p_bal, k_hang=np.asarray(k_hang),
                                roa=float(level), meta=meta)

    def tables(self) -> _Tables:
        """The per-step controller's float tables (built once, on first use)."""
        if self._tables is None:
            self._tables = _Tables(self)
        return self._tables


_SETUP_CACHE: dict[tuple[Any, ...], _Setup] = {}


def _setup_for(model: ArmModel, params: Mapping[str, Any], limits: Array,
               replan: bool = False) -> _Setup:
    if model.n != 3 or model.passive_joints != (2,):
        raise ControllerError(f"model: torque_limited needs a 3-link arm with passive "
                              f"joint 2 (got n={model.n}, passive={list(model.passive_joints)})")
    c = model.coefficients
    key = (c.a.tobytes(), c.beta.tobytes(), c.friction.tobytes(), limits.tobytes(),
           tuple(sorted((k, repr(v)) for k, v in params.items())))
    if replan or key not in _SETUP_CACHE:
        _SETUP_CACHE[key] = _Setup(model, params, limits, replan)
    return _SETUP_CACHE[key]


class TorqueLimitedBatch(BatchLaw):
    """The torque_limited law over B trajectories at once (modes per trajectory)."""

    mode_names = MODES

    def __init__(self, setup: _Setup) -> None:
        self.setup = setup
        self.reset(1)

    def reset(self, batch: int) -> None:
        super().reset(batch)
        self.modes = np.full(batch, _POSTURE, dtype=np.int64)
        self.modes[:] = -1
        self.t_start = np.zeros(batch)
        self.value = np.zeros(batch)          # x^T P x at the upright (wrapped)

    def compute(self, t: float, q: Array, dq: Array) -> Array:
        s = self.setup
        plan = s.plan
        x = np.concatenate([np.atleast_2d(q), np.atleast_2d(dq)], axis=-1)
        e_up = _wrapped_error(x, np.zeros(6))
        v = np.einsum("bi,ij,bj->b", e_up, s.p_bal, e_up)
        self.value = v
        mode = np.where(self.modes < 0, _POSTURE, self.modes)
        # Balance: enter on the verified level set, leave only well outside it.
        leave = (mode == _BALANCE) & (v > s.exit_factor * s.roa)
        mode = np.where(leave, _POSTURE, mode)
        mode = np.where(v <= s.roa, _BALANCE, mode)
        # Posture -> pumping once close enough to the hanging rest.
        e_h = _wrapped_error(x, s.hanging)
        rest = (np.max(np.abs(e_h[:, :3]), axis=1) <= s.start_angle) & \
               (np.max(np.abs(e_h[:, 3:]), axis=1) <= s.start_rate)
        start = (mode == _POSTURE) & rest
        self.t_start = np.where(start & (self.modes != _PUMPING), t, self.t_start)
        mode = np.where(start, _PUMPING, mode)
        # Pumping: index into the plan; past its end hand over to the balance LQR.
        j = np.floor((t - self.t_start) / plan.dt + 1e-9).astype(np.int64)
        done = (mode == _PUMPING) & (j >= plan.x.shape[0])
        mode = np.where(done, _BALANCE, mode)
        jc = np.clip(j, 0, plan.x.shape[0] - 1)
        e_tr = _wrapped_error(x, plan.x[jc])
        lost = (mode == _PUMPING) & (np.max(np.abs(e_tr[:, :3]), axis=1) > s.abort)
        mode = np.where(lost, _POSTURE, mode)
        u_post = -e_h @ s.k_hang.T
        u_pump = plan.u[jc] - np.einsum("bij,bj->bi", plan.gains[jc], e_tr)
        u_bal = -e_up @ s.k_bal.T
        u = np.where((mode == _BALANCE)[:, None], u_bal,
                     np.where((mode == _PUMPING)[:, None], u_pump, u_post))
        out = np.clip(u, -s.limits, s.limits)
        self.saturated = out != u
        self._note_modes(t, mode)
        return out


_PI = math.pi
_TWO_PI = 2.0 * math.pi
_WHY = {_POSTURE: "away from the plan: settle at the hanging rest",
        _PUMPING: "at the hanging rest: start the swing-up plan",
        _BALANCE: "x^T P x <= roa_level or end of plan"}


class _Tables:
    """The per-step law's constants as plain Python floats (no numpy on scalars in the hot
    path): the plan and its TVLQR gains indexed by step, the two LQR gains, the cost-to-go
    matrix and the bounds that decide when x^T P x can change the mode."""

    def __init__(self, setup: _Setup) -> None:
        plan = setup.plan
        self.plan_x: list[list[float]] = plan.x.tolist()
        self.plan_u: list[list[float]] = plan.u.tolist()
        self.plan_k: list[list[float]] = plan.gains.reshape(-1, 12).tolist()
        self.steps = plan.x.shape[0]
        self.plan_dt = plan.dt
        self.k_bal: list[float] = setup.k_bal.ravel().tolist()
        self.k_hang: list[float] = setup.k_hang.ravel().tolist()
        self.p_bal: tuple[float, ...] = tuple(setup.p_bal.ravel().tolist())
        eig = np.linalg.eigvalsh(0.5 * (setup.p_bal + setup.p_bal.T))
        # lam_min |e|^2 <= e^T P e <= lam_max |e|^2, loosened by 1e-9 against rounding: the
        # exact x^T P x is evaluated only when these bounds cannot decide the mode test.
        self.lam_min = float(eig[0]) * (1.0 - 1e-9)
        self.lam_max = float(eig[-1]) * (1.0 + 1e-9)
        self.roa = setup.roa
        self.exit_level = setup.exit_factor * setup.roa
        self.start_angle = setup.start_angle
        self.start_rate = setup.start_rate
        self.abort = setup.abort
        lim = setup.limits.tolist()
        self.lim1, self.lim3 = float(lim[0]), float(lim[1])


def _cost_to_go(p: Sequence[float], e: Sequence[float]) -> float:
    """e^T P e for a 6-vector e and P (36 floats, row-major): the balance LQR's value."""
    total = 0.0
    for i in range(6):
        ei = e[i]
        row = 6 * i
        total += ei * (p[row] * e[0] + p[row + 1] * e[1] + p[row + 2] * e[2]
                       + p[row + 3] * e[3] + p[row + 4] * e[4] + p[row + 5] * e[5])
    return total


@register_controller("torque_limited")
class TorqueLimitedController(Controller):
    """Swing-up within the torque limits: hanging-rest LQR (``posture``), a collocated
    swing-up tracked by TVLQR (``pumping``), LQR catch on a verified level set (``balance``).
    See the module docstring for the equations and the reasoning.

    The per-step law (:meth:`compute_fast`) is the batch law written on floats: the same
    tests in the same order, tables indexed by step, x^T P x only where it can change the
    mode; both agree to rounding (tested).
    """

    defaults: ClassVar[Mapping[str, Any]] = {
        "margin": 0.85,              # the plan uses this fraction of each limit
        "plan_dt": 1e-3,             # s, sampling of the plan and of the TVLQR gains
        "q_track": [10, 10, 10, 1, 1, 1],
        "r_track": [0.01, 0.01],
        "q_balance": [10, 10, 10, 1, 1, 1],
        "r_balance": [0.05, 0.05],
        "q_hanging": [1, 1, 1, 3, 3, 3],
        "r_hanging": [0.01, 0.01],
        "roa_level": None,           # None: estimated by simulation (estimate_roa_level)
        "exit_factor": 20.0,         # leave balance when x^T P x > exit_factor * roa_level
        "start_angle_tol": 0.05,     # rad: how close to the hanging rest the plan may start
        "start_rate_tol": 0.2,       # rad/s
        "abort_angle": 0.6,          # rad: tracking error that aborts the plan
        "plan_source": "auto",       # auto: stored plan, else plan now and cache; stored: only
        "max_rate": 20.0,            # rad/s: the plan keeps every |dq_i| below this (inf: none)
    }

    def __init__(self, model: ArmModel, params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        super().__init__(model, params, torque_limits)
        self._attach(_setup_for(model, self.params, np.asarray(self.limits, dtype=float)))

    def _attach(self, setup: _Setup) -> None:
        self.setup = setup
        self._tab = setup.tables()
        # energy for transitions and status only: plain Python (no numba start-up)
        self._terms = fast3.python_lai_terms(fast3.Coefficients3.from_model(self.model))
        self.reset()

    def reset(self) -> None:
        super().reset()
        self._mode = -1
        self._t_start = 0.0
        self._t = 0.0
        self._x: tuple[float, ...] = (math.nan,) * 6
        self._e_up: tuple[float, ...] = (math.nan,) * 6
        self._sat = (False, False)

    def compute(self, t: float, q: Array, dq: Array) -> Array:
        qa = np.asarray(q, dtype=float)
        dqa = np.asarray(dq, dtype=float)
        if qa.shape != (3,) or dqa.shape != (3,):
            raise ControllerError(f"q and dq must be 3 finite values each (got q={qa.tolist()}, "
                                  f"dq={dqa.tolist()})")
        return np.array(self.compute_fast(t, qa.tolist(), dqa.tolist()))

    def compute_fast(self, t: float, q: Sequence[float], dq: Sequence[float]
                     ) -> tuple[float, float]:
        """The law on plain floats (the episode's hot path): same modes and commands as
        :class:`TorqueLimitedBatch` for one trajectory."""
        try:
            q1, q2, q3 = q
            v1, v2, v3 = dq
            total = q1 + q2 + q3 + v1 + v2 + v3 + t
        except (TypeError, ValueError) as exc:
            raise ControllerError(f"q and dq must be 3 finite values each (got q={q!r}, "
                                  f"dq={dq!r})") from exc
        if total - total != 0.0:        # NaN or inf anywhere
            raise ControllerError(f"q and dq must be 3 finite values each (got q={list(q)}, "
                                  f"dq={list(dq)})")
        tab = self._tab
        # Errors to the upright (wrapped angles), the balance LQR's state.
        w1 = _PI - (_PI - q1) % _TWO_PI
        w2 = _PI - (_PI - q2) % _TWO_PI
        w3 = _PI - (_PI - q3) % _TWO_PI
        e_up = (w1, w2, w3, v1, v2, v3)
        prev = self._mode
        mode = _POSTURE if prev < 0 else prev
        # Balance: enter when x^T P x <= roa, leave when > exit_factor roa; the exact value
        # only where the eigenvalue bounds cannot decide.
        sq = w1 * w1 + w2 * w2 + w3 * w3 + v1 * v1 + v2 * v2 + v3 * v3
        low, high = tab.lam_min * sq, tab.lam_max * sq
        if (mode == _BALANCE and high > tab.exit_level
                and _cost_to_go(tab.p_bal, e_up) > tab.exit_level):
            mode = _POSTURE
        if low <= tab.roa and (high <= tab.roa or _cost_to_go(tab.p_bal, e_up) <= tab.roa):
            mode = _BALANCE
        h1 = h2 = h3 = 0.0
        if mode == _POSTURE:
            h1 = _PI - (_PI - (q1 - _PI)) % _TWO_PI      # wrap(q1 - pi)
            h2, h3 = w2, w3
            ang, rate = tab.start_angle, tab.start_rate
            if (-ang <= h1 <= ang and -ang <= h2 <= ang and -ang <= h3 <= ang
                    and -rate <= v1 <= rate and -rate <= v2 <= rate and -rate <= v3 <= rate):
                self._t_start = t
                mode = _PUMPING
        if mode == _PUMPING:
            j = math.floor((t - self._t_start) / tab.plan_dt + 1e-9)
            if j >= tab.steps:
                mode = _BALANCE
            else:
                r1, r2, r3, r4, r5, r6 = tab.plan_x[j if j > 0 else 0]
                e1 = _PI - (_PI - (q1 - r1)) % _TWO_PI
                e2 = _PI - (_PI - (q2 - r2)) % _TWO_PI
                e3 = _PI - (_PI - (q3 - r3)) % _TWO_PI
                ab = tab.abort
                if -ab <= e1 <= ab and -ab <= e2 <= ab and -ab <= e3 <= ab:
                    e4, e5, e6 = v1 - r4, v2 - r5, v3 - r6
                    k = tab.plan_k[j if j > 0 else 0]
                    uf1, uf3 = tab.plan_u[j if j > 0 else 0]
                    u1 = uf1 - (k[0] * e1 + k[1] * e2 + k[2] * e3 + k[3] * e4 + k[4] * e5
                                + k[5] * e6)
                    u3 = uf3 - (k[6] * e1 + k[7] * e2 + k[8] * e3 + k[9] * e4 + k[10] * e5
                                + k[11] * e6)
                else:
                    mode = _POSTURE
                    h1 = _PI - (_PI - (q1 - _PI)) % _TWO_PI
                    h2, h3 = w2, w3
        if mode == _BALANCE:
            k = tab.k_bal
            u1 = -(k[0] * w1 + k[1] * w2 + k[2] * w3 + k[3] * v1 + k[4] * v2 + k[5] * v3)
            u3 = -(k[6] * w1 + k[7] * w2 + k[8] * w3 + k[9] * v1 + k[10] * v2 + k[11] * v3)
        elif mode == _POSTURE:
            k = tab.k_hang
            u1 = -(k[0] * h1 + k[1] * h2 + k[2] * h3 + k[3] * v1 + k[4] * v2 + k[5] * v3)
            u3 = -(k[6] * h1 + k[7] * h2 + k[8] * h3 + k[9] * v1 + k[10] * v2 + k[11] * v3)
        lim1, lim3 = tab.lim1, tab.lim3
        c1 = lim1 if u1 > lim1 else (-lim1 if u1 < -lim1 else u1)
        c3 = lim3 if u3 > lim3 else (-lim3 if u3 < -lim3 else u3)
        self.steps += 1
        s1, s3 = c1 != u1, c3 != u3
        if s1 or s3:
            self.saturated_steps += (s1, s3)
        self._sat = (s1, s3)
        self._t = t
        self._x = (q1, q2, q3, v1, v2, v3)
        self._e_up = e_up
        if mode != prev:
            self._transition(t, prev, mode)
        return c1, c3

    def _transition(self, t: float, prev: int, mode: int) -> None:
        energy = self._terms(*self._x)[3]
        old = MODES[prev] if prev >= 0 else "start"
        self.transitions.append(Transition(t, old, MODES[mode], _WHY[mode],
                                           energy - self.model.upright_energy))
        self._mode = mode

    def status(self) -> ControllerStatus:
        mode = MODES[self._mode] if self._mode >= 0 else "posture"
        last = self.transitions[-1] if self.transitions else None
        energy = self._terms(*self._x)[3]        # Lai 2011 eq. (2)
        return ControllerStatus(
            controller=self.name, mode=mode,
            last_transition=f"{last.from_mode}->{last.to_mode}" if last else "",
            energy=energy, energy_error=energy - self.model.upright_energy,
            saturated=tuple(bool(b) for b in self._sat),
            extras={"cost_to_go": _cost_to_go(self._tab.p_bal, self._e_up),
                    "roa_level": self.setup.roa,
                    "plan_time": float(self._t - self._t_start)
                    if mode == "pumping" else float("nan")})

    def batch_law(self) -> TorqueLimitedBatch:
        return TorqueLimitedBatch(self.setup)
