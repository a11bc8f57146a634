"""Design of a ``torque_limited`` swing-up: the initial guess, the planner, the region of
attraction of the balance LQR, and the acceptance flight of a finished plan.

``design_plan`` is the whole design for one (model, limits, settings): the LQR gains
(:mod:`.lqr`), the verified level set (:func:`estimate_roa_level`), then plans within
shrinking torque bounds (:func:`plan_swing_up`, :mod:`.collocation`) until one passes
:func:`accepts_plan`: the complete controller flies it on the plant from the hanging rest into
balance. The acceptance flight drives the plant directly (``arm_model.plant.Plant``, the one
the episodes and sim_node step), a short loop of the controller's ``compute_fast`` and one
period of the plant saturating at the limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from arm_model import ArmModel, rigid, wrap_angle
from arm_model.plant import Plant, PlantConfig

from arm_controller.errors import ControllerError
from arm_controller.interface import Controller

from . import lqr
from .collocation import collocate, resample
from .dynamics import HANGING_ANGLES, HANGING_STATE, Array, rk4, wrapped_error
from .store import StoredPlan, json_floats, plan_metrics

#: s flown after the plan's end by the acceptance test
ACCEPTANCE_MARGIN_S = 5.0
#: the acceptance flight's plant step (s), the episode's default
ACCEPTANCE_DT = 1e-3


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
    x = np.tile(np.concatenate([HANGING_ANGLES, np.zeros(3)]), (k.size, 1))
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
        x = rk4(c, x, np.stack([tau1, tau3], axis=-1), dt)
        out[j + 1] = x
    return out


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
#: fractions of margin x limits the planner tries in turn (see design_plan)
_BOUND_SCALES = (1.0, 0.8, 0.64)
#: the planner's own settings, part of every plan key (:func:`.store.plan_key`)
PLANNER_SETTINGS: Mapping[str, Any] = {
    "knot_dt": _KNOT_DT, "knot_dt_bounded": _KNOT_DT_BOUNDED, "tolerance": _TOLERANCE,
    "bound_scales": list(_BOUND_SCALES),
    "candidates": [v for pair in _CANDIDATES for v in pair]}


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
    check :func:`accepts_plan`) is kept; ControllerError if none is.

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
    k = lqr.tvlqr(model, x_ref, u_ref, dt, q_track, r_track, p_final)
    return SwingUpPlan(dt=dt, x=x_ref, u=u_ref, gains=k, goal=knots[-1], bounds=bounds,
                       defect=defect, knots=knots, knot_u=u)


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
        xw = wrapped_error(x, np.zeros(6))
        u = np.clip(-xw @ gain.T, -limits, limits)
        x = rk4(c, x, u, dt)
    xw = wrapped_error(x, np.zeros(6))
    v = np.einsum("bi,ij,bj->b", xw, p, xw).reshape(lv.size, directions)
    ok = np.all(np.isfinite(v) & (v < 1e-4 * lv[:, None]), axis=1)
    good = 0.0
    for level, passed in zip(lv, ok, strict=True):
        if not passed:
            break
        good = float(level)
    return good


def accepts_plan(model: ArmModel, stored: StoredPlan, controller: Controller,
                 limits: Array) -> bool:
    """The planner's acceptance test (issue 11: a plan that converged but is not tracked is
    not returned): ``controller``, the complete law flying ``stored``, on the nominal plant
    (``arm_model.plant``) saturating at ``limits`` (all of them, or none if one is infinite,
    as the episode's plant options), from the exact hanging rest for the plan's duration +
    5 s, ends in ``balance`` with every wrapped coordinate below 1e-2 and without diverging."""
    saturation = (tuple(float(v) for v in limits) if np.all(np.isfinite(limits)) else None)
    plant = Plant(model, PlantConfig(torque_limits=saturation), HANGING_STATE.tolist(),
                  ACCEPTANCE_DT)
    actuate, integrate = plant.actuate, plant.integrate
    dt = ACCEPTANCE_DT
    steps = round((stored.plan_duration + ACCEPTANCE_MARGIN_S) / dt)
    controller.reset()
    compute = controller.compute_fast
    for k in range(steps + 1):
        t = k * dt
        state = plant.state
        command = compute(t, state[:3], state[3:])
        if k == steps:
            break
        if not integrate(actuate(command, t)):
            return False            # diverged
    state = plant.state
    final = np.concatenate([wrap_angle(state[:3]), state[3:]])
    return bool(controller.status().mode == "balance" and np.max(np.abs(final)) < 1e-2)


def design_plan(model: ArmModel, settings: Mapping[str, Any], limits: Array, key: str,
                controller_for: Callable[[StoredPlan], Controller]) -> StoredPlan:
    """The stored plan for ``key``: gains, verified level set and a swing-up that
    ``controller_for(candidate)`` flies (:func:`accepts_plan`); a progress bar on stderr.
    ``settings``: :func:`.parameters.plan_settings`. ControllerError if no plan is flown."""
    from ..progress import progress_bar  # planning only: imports tqdm

    dt = settings["plan_dt"]
    e0 = model.upright_energy
    # No finite limits: plan as if each joint had E0 N m (a natural scale of the arm).
    planning = np.where(np.isfinite(limits), limits, e0)
    # R weights are given for Table 1's 30 / 40 N m; scaled by (30 / limit)^2 so that
    # another arm or other limits get the same relative use of the torque (Bryson).
    r_scale = np.diag((_LIMITS_TABLE1 / planning) ** 2)
    q_bal = np.diag(settings["q_balance"])
    r_bal = np.diag(settings["r_balance"]) @ r_scale
    k_bal, p_bal = lqr.discrete_lqr(model, q_bal, r_bal, dt)
    k_h = lqr.hanging_lqr(model, np.diag(settings["q_hanging"]),
                          np.diag(settings["r_hanging"]) @ r_scale)

    def stored_plan(plan: SwingUpPlan, level: float, meta: dict[str, Any]) -> StoredPlan:
        return StoredPlan(key=key, knots=plan.knots, knot_u=plan.knot_u, dt=plan.dt, x=plan.x,
                          u=plan.u, gains=plan.gains, goal=plan.goal, bounds=plan.bounds,
                          defect=plan.defect, k_bal=k_bal, p_bal=p_bal, k_hang=k_h,
                          roa=float(level), meta=meta)

    def flown(plan: SwingUpPlan, level: float) -> bool:
        candidate = stored_plan(plan, level, {})
        return accepts_plan(model, candidate, controller_for(candidate), limits)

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
                    p_bal, progress=bar.update, accept=lambda p: flown(p, level),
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
    meta = {"model": model.params.name, "limits": json_floats(limits),
            "bounds": plan.bounds.tolist(), "duration": plan.duration,
            "defect": plan.defect, "roa_level": float(level),
            **plan_metrics(plan.x, plan.dt)}
    return stored_plan(plan, level, meta)
