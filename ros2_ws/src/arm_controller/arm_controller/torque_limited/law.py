"""The ``torque_limited`` law: the per-step controller, its batch law, and the plan it flies.

The law does not plan: :func:`law_plan_for` takes the plan from the store (:mod:`.store`),
which asks the designer (:mod:`.design`) only when there is none, handing it a way to build
this controller around a candidate plan for the acceptance flight.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from arm_model import ArmModel, fast3

from arm_controller.errors import ControllerError
from arm_controller.interface import BatchLaw, Controller, ControllerStatus, Transition
from arm_controller.registry import register_controller

from . import design, parameters, store
from .dynamics import HANGING_STATE, Array, wrapped_error
from .parameters import DEFAULTS, Switching
from .store import StoredPlan

MODES: tuple[str, ...] = ("posture", "pumping", "balance")
_POSTURE, _PUMPING, _BALANCE = 0, 1, 2


@dataclass(frozen=True)
class LawPlan:
    """What one torque_limited controller flies: its checked switching thresholds and
    limits, the stored plan (reference, TVLQR gains, the two LQR gains, the verified level
    set) with its key, and the file it came from (None for a candidate being designed)."""

    switching: Switching
    limits: Array
    key: str
    stored: StoredPlan
    plan_file: Path | None = None
    params: Mapping[str, Any] | None = None     # the checked parameters it was made for

    @cached_property
    def tables(self) -> LawTables:
        """The per-step controller's float tables (built once, on first use)."""
        return LawTables(self)

    def with_stored(self, stored: StoredPlan) -> LawPlan:
        """The same thresholds and limits flying ``stored`` (a candidate of the designer)."""
        return replace(self, stored=stored, plan_file=None)

    def with_limits(self, limits: Sequence[float]) -> LawPlan:
        """The same plan flown within other limits (the law clips its commands at them)."""
        return replace(self, limits=np.asarray(limits, dtype=float))


#: law plans by (model coefficients, limits, parameters): built once per process
_LAW_PLANS: dict[tuple[Any, ...], LawPlan] = {}


def law_plan_for(model: ArmModel, params: Mapping[str, Any], limits: Array,
                 replan: bool = False) -> LawPlan:
    """The law plan of ``params`` (the controller's checked parameters) for ``model`` within
    ``limits``: stored (shipped or cached), else designed now and cached (``plan_source``
    ``auto``); ``replan`` designs again. Built once per process for the same inputs."""
    if model.n != 3 or model.passive_joints != (2,):
        raise ControllerError(f"model: torque_limited needs a 3-link arm with passive "
                              f"joint 2 (got n={model.n}, passive={list(model.passive_joints)})")
    c = model.coefficients
    cache_key = (c.a.tobytes(), c.beta.tobytes(), c.friction.tobytes(), limits.tobytes(),
                 tuple(sorted((k, repr(v)) for k, v in params.items())))
    if replan or cache_key not in _LAW_PLANS:
        _LAW_PLANS[cache_key] = _make_law_plan(model, params, limits, replan)
    return _LAW_PLANS[cache_key]


def _make_law_plan(model: ArmModel, params: Mapping[str, Any], limits: Array,
                   replan: bool) -> LawPlan:
    switching = parameters.switching(params)
    settings = parameters.plan_settings(params)
    key = store.plan_key(model, limits, settings)

    def controller_for(candidate: StoredPlan) -> TorqueLimitedController:
        plan = LawPlan(switching, limits, key, candidate, None, params)
        return TorqueLimitedController(model, params, limits.tolist(), law_plan=plan)

    stored, path = store.obtain(
        model, limits, key,
        lambda: design.design_plan(model, settings, limits, key, controller_for),
        stored_only=switching.plan_source == "stored", replan=replan)
    return LawPlan(switching, limits, key, stored, path, params)


class TorqueLimitedBatch(BatchLaw):
    """The torque_limited law over B trajectories at once (modes per trajectory)."""

    mode_names = MODES

    def __init__(self, law_plan: LawPlan) -> None:
        self.law_plan = law_plan
        self.reset(1)

    def reset(self, batch: int) -> None:
        super().reset(batch)
        self.modes = np.full(batch, _POSTURE, dtype=np.int64)
        self.modes[:] = -1
        self.t_start = np.zeros(batch)
        self.value = np.zeros(batch)          # x^T P x at the upright (wrapped)

    def compute(self, t: float, q: Array, dq: Array) -> Array:
        s = self.law_plan
        plan = s.stored
        options = s.switching
        x = np.concatenate([np.atleast_2d(q), np.atleast_2d(dq)], axis=-1)
        e_up = wrapped_error(x, np.zeros(6))
        v = np.einsum("bi,ij,bj->b", e_up, plan.p_bal, e_up)
        self.value = v
        mode = np.where(self.modes < 0, _POSTURE, self.modes)
        # Balance: enter on the verified level set, leave only well outside it.
        leave = (mode == _BALANCE) & (v > options.exit_factor * plan.roa)
        mode = np.where(leave, _POSTURE, mode)
        mode = np.where(v <= plan.roa, _BALANCE, mode)
        # Posture -> pumping once close enough to the hanging rest.
        e_h = wrapped_error(x, HANGING_STATE)
        rest = (np.max(np.abs(e_h[:, :3]), axis=1) <= options.start_angle) & \
               (np.max(np.abs(e_h[:, 3:]), axis=1) <= options.start_rate)
        start = (mode == _POSTURE) & rest
        self.t_start = np.where(start & (self.modes != _PUMPING), t, self.t_start)
        mode = np.where(start, _PUMPING, mode)
        # Pumping: index into the plan; past its end hand over to the balance LQR.
        j = np.floor((t - self.t_start) / plan.dt + 1e-9).astype(np.int64)
        done = (mode == _PUMPING) & (j >= plan.x.shape[0])
        mode = np.where(done, _BALANCE, mode)
        jc = np.clip(j, 0, plan.x.shape[0] - 1)
        e_tr = wrapped_error(x, plan.x[jc])
        lost = (mode == _PUMPING) & (np.max(np.abs(e_tr[:, :3]), axis=1) > options.abort)
        mode = np.where(lost, _POSTURE, mode)
        u_post = -e_h @ plan.k_hang.T
        u_pump = plan.u[jc] - np.einsum("bij,bj->bi", plan.gains[jc], e_tr)
        u_bal = -e_up @ plan.k_bal.T
        u = np.where((mode == _BALANCE)[:, None], u_bal,
                     np.where((mode == _PUMPING)[:, None], u_pump, u_post))
        out = np.clip(u, -s.limits, s.limits)
        self.saturated = out != u
        self.note_modes(t, mode)
        return out


_PI = math.pi
_TWO_PI = 2.0 * math.pi
_WHY = {_POSTURE: "away from the plan: settle at the hanging rest",
        _PUMPING: "at the hanging rest: start the swing-up plan",
        _BALANCE: "x^T P x <= roa_level or end of plan"}


class LawTables:
    """The per-step law's constants as plain Python floats (no numpy on scalars in the hot
    path): the plan and its TVLQR gains indexed by step, the two LQR gains, the cost-to-go
    matrix and the bounds that decide when x^T P x can change the mode."""

    def __init__(self, law_plan: LawPlan) -> None:
        plan = law_plan.stored
        options = law_plan.switching
        self.plan_x: list[list[float]] = plan.x.tolist()
        self.plan_u: list[list[float]] = plan.u.tolist()
        self.plan_k: list[list[float]] = plan.gains.reshape(-1, 12).tolist()
        self.steps = plan.x.shape[0]
        self.plan_dt = plan.dt
        self.k_bal: list[float] = plan.k_bal.ravel().tolist()
        self.k_hang: list[float] = plan.k_hang.ravel().tolist()
        self.p_bal: tuple[float, ...] = tuple(plan.p_bal.ravel().tolist())
        eig = np.linalg.eigvalsh(0.5 * (plan.p_bal + plan.p_bal.T))
        # lam_min |e|^2 <= e^T P e <= lam_max |e|^2, loosened by 1e-9 against rounding: the
        # exact x^T P x is evaluated only when these bounds cannot decide the mode test.
        self.lam_min = float(eig[0]) * (1.0 - 1e-9)
        self.lam_max = float(eig[-1]) * (1.0 + 1e-9)
        self.roa = plan.roa
        self.exit_level = options.exit_factor * plan.roa
        self.start_angle = options.start_angle
        self.start_rate = options.start_rate
        self.abort = options.abort
        lim = law_plan.limits.tolist()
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
    See the package docstring (:mod:`arm_controller.torque_limited`) for the equations and
    the reasoning.

    The per-step law (:meth:`compute_fast`) is the batch law written on floats: the same
    tests in the same order, tables indexed by step, x^T P x only where it can change the
    mode; both agree to rounding (tested).
    """

    defaults: ClassVar[Mapping[str, Any]] = DEFAULTS

    def __init__(self, model: ArmModel, params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None, *,
                 law_plan: LawPlan | None = None) -> None:
        """``law_plan``: fly this plan (its limits and thresholds) instead of the one found or
        designed for (model, params, torque_limits); the planner's acceptance test uses it."""
        super().__init__(model, params, torque_limits)
        if law_plan is None:
            law_plan = law_plan_for(model, self.params, np.asarray(self.limits, dtype=float))
        self.law_plan = law_plan
        self._tab = law_plan.tables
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
                    "roa_level": self.law_plan.stored.roa,
                    "plan_time": float(self._t - self._t_start)
                    if mode == "pumping" else float("nan")})

    def batch_law(self) -> TorqueLimitedBatch:
        return TorqueLimitedBatch(self.law_plan)
