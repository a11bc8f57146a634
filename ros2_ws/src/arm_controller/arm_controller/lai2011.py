"""Lai, Zhang & Wu (2011): region-switching energy-decoupling swing-up and LQR balance.

Three modes, one per region of section 2 (see :mod:`arm_controller.regions`):

* ``posture`` (Sigma11, eq. (9)): tau1 = 0 (eq. (14)) and tau3 from eq. (13), which makes the
  link-3 error obey x3'' = -x3 - eta1 x3' exactly, so V1 = (x3^2 + x6^2)/2 (eq. (11)) has
  dV1/dt = -eta1 x6^2 (below eq. (14)).
* ``pumping`` (Sigma12, eq. (10)): tau1 = -eta2 x4 (E - E0) (eq. (19)) with tau3 from eq. (13),
  so V2 = (E - E0)^2/2 (eq. (15)) has dV2/dt = -eta2 x4^2 (E - E0)^2 + x6 terms (eq. (17)).
* ``balance`` (Sigma2, eq. (8)): u = [tau1, tau3] = -K x with K = R^-1 B^T P from the Riccati
  equation (23) of the linearization (21) at the upright (eqs. (21)-(24)); A, B come from
  ``ArmModel.linearize()``. The paper prints F = -K (its u = -F x uses the opposite sign).

Switching policies:

* ``paper``: the region is re-evaluated at every control step, exactly as printed (so the
  pumping mode is left as soon as |x6| > rho2 again).
* ``latched``: hysteresis, the paper's structure without its sampled-time chattering. Once
  pumping, stay pumping until the balance region (8) is entered; once balancing, stay balancing
  (Lai 2011 section 2 has no transition out of Sigma2 back to Sigma1: the LQR (24) is the last
  phase). Optional, NOT in the paper: a safety exit back to swing-up when the state leaves the
  "safety region" (an absolute angle farther than ``safety_angle`` from the upright, or
  |E - E0| > ``safety_energy``). Both default to inf, i.e. no exit.

Deviations, both identical to the printed law wherever the printed law is well defined:
x3 in eq. (13) and V1 is q3 wrapped to (-pi, pi] (the region (10) measures it modulo 2 pi), and
the balance feedback uses every angle wrapped to (-pi, pi] (the upright is any multiple of 2 pi).
When a torque limit is given, eq. (13) uses the *saturated* tau1, so the link-3 cancellation
stays exact while tau1 saturates; tau3 is then saturated itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from arm_model import ArmModel, fast3

from arm_controller.errors import ControllerError
from arm_controller.interface import Array, BatchLaw, Controller, ControllerStatus, Transition
from arm_controller.registry import register_controller

from .regions import (
    BALANCE,
    MODE_NAMES,
    POSTURE,
    PUMPING,
    TWO_PI,
    RegionParameters,
    angle_distance,
    wrap,
)

POLICIES = ("paper", "latched")


def _distances(q1: float, q2: float, q3: float) -> tuple[float, float, float]:
    """Distances of the absolute angles from the upright (Lai 2011 eq. (8)), scalars."""
    out = []
    for phi in (q1, q1 + q2, q1 + q2 + q3):
        r = phi % TWO_PI
        out.append(r if r < TWO_PI - r else TWO_PI - r)
    return out[0], out[1], out[2]

_PI = math.pi


def _positive_number(params: Mapping[str, Any], key: str, allow_inf: bool = False) -> float:
    value = params[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ControllerError(f"{key} must be a number > 0 (got {value!r})")
    number = float(value)
    if math.isnan(number) or number <= 0.0 or (math.isinf(number) and not allow_inf):
        bound = "> 0 (inf allowed)" if allow_inf else "finite and > 0"
        raise ControllerError(f"{key} must be {bound} (got {value!r})")
    return number


def _weight_matrix(value: Any, size: int, key: str, definite: bool) -> Array:
    """Q or R from None (identity), a scalar, a diagonal list or a full matrix."""
    if value is None:
        return np.eye(size)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ControllerError(f"{key} must be a number, {size} diagonal entries or a "
                              f"{size}x{size} matrix (got {value!r})") from exc
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape == (size,):
        array = np.diag(array)
    if array.shape != (size, size) or not np.all(np.isfinite(array)):
        raise ControllerError(f"{key} must be a finite number, {size} diagonal entries or a "
                              f"{size}x{size} matrix (got shape {array.shape})")
    if not np.allclose(array, array.T):
        raise ControllerError(f"{key} must be symmetric")
    eig = np.linalg.eigvalsh(array)
    if (definite and eig.min() <= 0) or (not definite and eig.min() < -1e-12):
        kind = "positive definite" if definite else "positive semidefinite"
        raise ControllerError(f"{key} must be {kind} (eigenvalues {eig.tolist()})")
    return array


def check_lai_model(model: ArmModel) -> None:
    """The Lai 2011 laws need 3 links with joint 2 passive and joints 1, 3 active."""
    if model.n != 3:
        raise ControllerError(f"model: controller 'lai2011' needs a 3-link arm (model "
                              f"{model.params.name!r} has {model.n} links)")
    if tuple(model.passive_joints) != (2,):
        raise ControllerError(f"model.passive_joints must be [2] for controller 'lai2011' "
                              f"(model {model.params.name!r} has {list(model.passive_joints)})")


def lqr_gain(model: ArmModel, q_weight: Array, r_weight: Array) -> tuple[Array, Array, Array]:
    """K, A, B of Lai 2011 eqs. (21)-(24): A, B = model.linearize() at the upright, K from
    the continuous-time Riccati equation (23) via python-control ``lqr``; u = -K x."""
    import control  # lazily: importing python-control costs ~1.3 s of every process start

    a, b = model.linearize()
    gain, _, _ = control.lqr(a, b, q_weight, r_weight)
    return np.asarray(gain, dtype=np.float64), np.asarray(a, np.float64), np.asarray(b, np.float64)


class _LaiSetup:
    """Validated parameters, LQR gain and closed-form terms shared by scalar and batch laws."""

    def __init__(self, model: ArmModel, params: Mapping[str, Any]) -> None:
        check_lai_model(model)
        self.eta1 = _positive_number(params, "eta1")
        self.eta2 = _positive_number(params, "eta2")
        self.regions = RegionParameters(
            *(_positive_number(params, key) for key in
              ("lambda1", "lambda2", "lambda3", "lambda4", "rho1", "rho2")))
        self.safety_angle = _positive_number(params, "safety_angle", allow_inf=True)
        self.safety_energy = _positive_number(params, "safety_energy", allow_inf=True)
        policy = params["policy"]
        if policy not in POLICIES:
            raise ControllerError(f"policy must be one of {list(POLICIES)} (got {policy!r})")
        self.policy: str = policy
        self.q_weight = _weight_matrix(params["Q"], 6, "Q", definite=False)
        self.r_weight = _weight_matrix(params["R"], 2, "R", definite=True)
        try:
            self.gain, self.a, self.b = lqr_gain(model, self.q_weight, self.r_weight)
        except Exception as exc:  # python-control raises several types for a bad Q/R pair
            raise ControllerError(f"Q, R: the LQR problem has no stabilizing solution ({exc})"
                                  ) from exc
        self.e0 = model.upright_energy
        self.coefficients = fast3.Coefficients3.from_model(model)


@register_controller("lai2011")
class Lai2011Controller(Controller):
    """Lai 2011 swing-up (eqs. (13), (14), (19)) and LQR balance (eqs. (21)-(24)) with the
    region switching of eqs. (7)-(10). Parameters (defaults from Lai 2011 section 5):

    eta1, eta2        gains of eqs. (13) and (19), > 0
    lambda1..lambda4  balance region (8) (rad, rad, rad, J), > 0
    rho1, rho2        pumping region (10) (rad, rad/s), > 0
    Q, R              LQR weights of eq. (22): None = I6, I2; a scalar, a diagonal or a matrix
    policy            "paper" (re-evaluate every step) or "latched" (hysteresis)
    safety_angle      latched, opt-in, NOT in Lai 2011: leave balance when an absolute angle is
                      farther than this from the upright (rad, > 0; default inf = never)
    safety_energy     latched, opt-in, NOT in Lai 2011: ... or when |E - E0| exceeds this
                      (J, > 0; default inf = never)
    """

    defaults: ClassVar[Mapping[str, Any]] = {
        "eta1": 0.058, "eta2": 5.0,
        "lambda1": _PI / 6, "lambda2": _PI / 6, "lambda3": _PI / 6, "lambda4": 0.5,
        "rho1": 1e-4, "rho2": 1e-6, "Q": None, "R": None, "policy": "paper",
        "safety_angle": math.inf, "safety_energy": math.inf,
    }

    def __init__(self, model: ArmModel, params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        super().__init__(model, params, torque_limits)
        setup = _LaiSetup(model, self.params)
        self.setup = setup
        self.gain = setup.gain
        self.linearization = (setup.a, setup.b)
        self._terms = fast3.make_lai_terms(setup.coefficients)
        self._k = tuple(float(v) for v in setup.gain.ravel())
        p = setup.regions
        self._consts = (setup.e0, setup.eta1, setup.eta2, p.lambda1, p.lambda2, p.lambda3,
                        p.lambda4, p.rho1, p.rho2, setup.policy == "paper", setup.safety_angle,
                        setup.safety_energy, float(self.limits[0]), float(self.limits[1]))
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.mode = -1            # no mode before the first compute
        self.last_condition = ""
        self._last: tuple[float, float, float, float, bool, bool] = (
            math.nan, math.nan, math.nan, math.nan, False, False)

    # -- the per-step path ------------------------------------------------------------------
    def compute(self, t: float, q: Array, dq: Array) -> Array:
        """[tau1, tau3] for the measured state (Lai 2011 eqs. (13), (14), (19), (24))."""
        return np.array(self.compute_fast(t, q.tolist() if isinstance(q, np.ndarray) else q,
                                          dq.tolist() if isinstance(dq, np.ndarray) else dq))

    def compute_fast(self, t: float, q: Sequence[float], dq: Sequence[float]
                     ) -> tuple[float, float]:
        """:meth:`compute` on plain float sequences, returning a tuple (the episode hot path)."""
        try:
            q1, q2, q3 = q
            v1, v2, v3 = dq
            total = q1 + q2 + q3 + v1 + v2 + v3 + t
        except (TypeError, ValueError) as exc:
            raise ControllerError(f"q and dq must each hold 3 numbers (got {q!r}, {dq!r})"
                                  ) from exc
        if total - total != 0.0:    # NaN or inf anywhere
            raise ControllerError(f"state must be finite (got t={t}, q={list(q)}, "
                                  f"dq={list(dq)})")
        (e0, eta1, eta2, lam1, lam2, lam3, lam4, rho1, rho2, paper, safety_angle,
         safety_energy, limit1, limit3) = self._consts
        f3, a3, b3, energy = self._terms(q1, q2, q3, v1, v2, v3)
        err = energy - e0
        x3 = q3 if -_PI < q3 <= _PI else _PI - (_PI - q3) % TWO_PI
        # eq. (8), evaluated lazily (most steps fail on the first test); Python's % has the
        # divisor's sign, as the paper's mod.
        in_balance = False
        r = q1 % TWO_PI
        if (r if r < TWO_PI - r else TWO_PI - r) <= lam1 and -lam4 <= err <= lam4:
            r = (q1 + q2) % TWO_PI
            if (r if r < TWO_PI - r else TWO_PI - r) <= lam2:
                r = (q1 + q2 + q3) % TWO_PI
                in_balance = (r if r < TWO_PI - r else TWO_PI - r) <= lam3
        in_pumping = -rho1 <= x3 <= rho1 and -rho2 <= v3 <= rho2          # eq. (10)
        mode = self.mode
        if paper:
            new = BALANCE if in_balance else (PUMPING if in_pumping else POSTURE)
        elif mode == BALANCE:
            # latched: Sigma2 is kept (the paper has no exit); the opt-in safety exit only
            # when a finite safety_angle / safety_energy was given.
            safe = (safety_angle == math.inf and safety_energy == math.inf) or (
                -safety_energy <= err <= safety_energy
                and max(_distances(q1, q2, q3)) <= safety_angle)
            new = BALANCE if safe else (PUMPING if in_pumping else POSTURE)
        elif in_balance:
            new = BALANCE
        else:
            new = PUMPING if (mode == PUMPING or in_pumping) else POSTURE
        if new != mode:
            self._record(t, mode, new, _distances(q1, q2, q3), x3, v3, err)
        if new == BALANCE:
            w1 = q1 if -_PI < q1 <= _PI else _PI - (_PI - q1) % TWO_PI
            w2 = q2 if -_PI < q2 <= _PI else _PI - (_PI - q2) % TWO_PI
            k = self._k
            tau1 = -(k[0] * w1 + k[1] * w2 + k[2] * x3 + k[3] * v1 + k[4] * v2 + k[5] * v3)
            tau3 = -(k[6] * w1 + k[7] * w2 + k[8] * x3 + k[9] * v1 + k[10] * v2 + k[11] * v3)
            sat1 = tau1 > limit1 or tau1 < -limit1
            if sat1:
                tau1 = limit1 if tau1 > 0 else -limit1
        else:
            tau1 = -eta2 * v1 * err if new == PUMPING else 0.0            # eq. (19) / (14)
            sat1 = tau1 > limit1 or tau1 < -limit1
            if sat1:
                tau1 = limit1 if tau1 > 0 else -limit1
            tau3 = (-x3 - f3 - a3 * tau1 - eta1 * v3) / b3                   # eq. (13)
        sat3 = tau3 > limit3 or tau3 < -limit3
        if sat3:
            tau3 = limit3 if tau3 > 0 else -limit3
        self.steps += 1
        if sat1 or sat3:
            self.saturated_steps += (sat1, sat3)
        self._last = (energy, err, x3, v3, sat1, sat3)
        return tau1, tau3

    def _record(self, t: float, old: int, new: int, distances: tuple[float, float, float],
                x3: float, v3: float, err: float) -> None:
        p = self.setup.regions
        if new == BALANCE:
            condition = "entered Sigma2: eq. (8) holds"
        elif old == BALANCE and self.setup.policy == "latched":
            condition = (f"left the safety region (|angle| <= {self.setup.safety_angle:.4g}, "
                         f"|E-E0| <= {self.setup.safety_energy:.4g})")
        elif old == BALANCE:
            failed = [f"dist(phi{j + 1}) = {d:.4g} > lambda{j + 1}"
                      for j, (d, lam) in enumerate(zip(distances, (p.lambda1, p.lambda2,
                                                                   p.lambda3), strict=True))
                      if d > lam]
            if abs(err) > p.lambda4:
                failed.append(f"|E-E0| = {abs(err):.4g} > lambda4")
            condition = "left Sigma2: " + ", ".join(failed)
        elif new == PUMPING:
            condition = "entered Sigma12: eq. (10) holds"
        elif old == -1:
            condition = "initial state in Sigma11 (eq. (9))"
        else:
            condition = (f"left Sigma12: |q3| = {abs(x3):.3g} (rho1 {p.rho1:.3g}), "
                         f"|dq3| = {abs(v3):.3g} (rho2 {p.rho2:.3g})")
        self.transitions.append(Transition(
            float(t), MODE_NAMES[old] if old >= 0 else "", MODE_NAMES[new], condition,
            float(err)))
        self.last_condition = condition
        self.mode = new

    # -- diagnostics --------------------------------------------------------------------------
    def status(self) -> ControllerStatus:
        energy, err, x3, v3, sat1, sat3 = self._last
        return ControllerStatus(
            controller=self.name, mode=MODE_NAMES[self.mode] if self.mode >= 0 else "",
            last_transition=self.last_condition, energy=energy, energy_error=err,
            v1=0.5 * (x3 * x3 + v3 * v3), v2=0.5 * err * err, saturated=(sat1, sat3))

    def batch_law(self) -> Lai2011Batch:
        return Lai2011Batch(self.setup, self.limits)


class Lai2011Batch(BatchLaw):
    """The same law and switching for B trajectories at once (per-trajectory mode arrays)."""

    mode_names = MODE_NAMES

    def __init__(self, setup: _LaiSetup, limits: Array) -> None:
        self.setup = setup
        self.limits = np.asarray(limits, dtype=float)
        self._terms = fast3.make_lai_terms(setup.coefficients, np.cos, np.sin)
        self.reset(0)

    def reset(self, batch: int) -> None:
        super().reset(batch)
        self.energy_error = np.zeros(batch)

    def compute(self, t: float, q: Array, dq: Array) -> Array:
        s = self.setup
        p = s.regions
        q1, q2, q3 = q.T
        v1, v2, v3 = dq.T
        f3, a3, b3, energy = self._terms(q1, q2, q3, v1, v2, v3)
        err = energy - s.e0
        d = angle_distance(np.stack([q1, q1 + q2, q1 + q2 + q3]))
        x3 = wrap(q3)
        in_balance = ((d[0] <= p.lambda1) & (d[1] <= p.lambda2) & (d[2] <= p.lambda3)
                      & (np.abs(err) <= p.lambda4))
        in_pumping = (np.abs(x3) <= p.rho1) & (np.abs(v3) <= p.rho2)
        mode = self.modes
        swing = np.where(in_pumping, PUMPING, POSTURE)
        if s.policy == "paper":
            new = np.where(in_balance, BALANCE, swing)
        else:
            safe = np.all(d <= s.safety_angle, axis=0) & (np.abs(err) <= s.safety_energy)
            latched_swing = np.where(mode == PUMPING, PUMPING, swing)
            new = np.where(mode == BALANCE, np.where(safe, BALANCE, swing),
                           np.where(in_balance, BALANCE, latched_swing))
        self.note_modes(t, new)
        limit1, limit3 = self.limits
        raw1 = np.where(new == PUMPING, -s.eta2 * v1 * err, 0.0)             # (19) / (14)
        tau1 = np.clip(raw1, -limit1, limit1)
        raw3 = (-x3 - f3 - a3 * tau1 - s.eta1 * v3) / b3                      # (13)
        balancing = new == BALANCE
        if np.any(balancing):
            xw = np.stack([wrap(q1), wrap(q2), x3, v1, v2, v3], axis=-1)[balancing]
            u = -xw @ s.gain.T                                                # (24)
            raw1[balancing] = u[:, 0]
            raw3[balancing] = u[:, 1]
            tau1 = np.clip(raw1, -limit1, limit1)
        tau = np.stack([tau1, np.clip(raw3, -limit3, limit3)], axis=-1)
        self.saturated = np.stack([np.abs(raw1) > limit1, np.abs(raw3) > limit3], axis=-1)
        self.energy_error = err
        return tau

