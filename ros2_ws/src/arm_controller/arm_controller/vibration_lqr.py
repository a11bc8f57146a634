"""Vibration damping of a flexible arm by LQR on Chen 2007's reduced linear model.

Two laws, registered as ``vibration_lqr`` and ``vibration_lqr_rigid``, hold a commanded
configuration ``target`` of the horizontal arm (gravity 0, so every configuration with
q_f = 0 is a rest point):

* ``vibration_lqr`` feeds back the active joints *and the modal states*. Its model is
  Chen 2007 eqs. (9)-(13): eliminating the passive acceleration with eq. (8) (Coriolis terms
  b dropped and D frozen at q_f = 0, the paper's assumptions 1 and 2) gives
  M [ddq_a; ddq_f] + [0; K_f q_f] + C [dq_a; dq_f] = P_a tau_a with the Schur complement
  M = [[M_aa, M_af], [M_fa, M_ff]] of eq. (10) (M_fa = D_fa - D_fp D_pp^-1 D_pa: the printed
  D_pf is a misprint), C = diag(joint friction of the active joints, modal damping c_k) and
  P_a the active columns of ``torque_map`` ([I; 0] with Chen's boundary rule). The LQR state
  is z = [q_a - q_a*, q_f, dq_a, dq_f] (2 (m + l)), z' = A z + B tau_a with
  A = [[0, I], [-M^-1 diag(0, K_f), -M^-1 C]], B = [[0], [M^-1 P_a]] -- eq. (12), whose q_f
  rows are eq. (13), extended by the active joints (their states must be regulated too, or
  damping the modes would let the arm drift). The passive joint is in the model as far as its
  linearization holds: its inertia coupling enters M exactly (eq. (10)); its own angle and
  rate are not states, because at first order its momentum p_p = D_pa dq_a + D_pp dq_p +
  D_pf dq_f is conserved by every input (the uncontrollable double integrator of Chen 2007
  sec. 3.2, rank 4 < 6), so q_p follows q_a and q_f and cannot be commanded at first order;
  ``target`` gives its linearization point only. Passive-joint friction is left out of the
  design (it would break that conservation).
* ``vibration_lqr_rigid`` is the same design with the modal states left out: LQR on the rigid
  reduced model (the same D with q_f removed, eq. (10) without f rows), state
  [q_a - q_a*, dq_a], the same weights. It needs no elastic measurement.

Gains u = -K z from the discrete Riccati equation of the model sampled at ``period`` (the
control period, 1 ms for the 1 kHz sim; torque held over it), designed once at ``target``
(``lqr_gain`` says why discrete). Weights: Q = diag(weight_angle I_m, weight_elastic K_f,
weight_rate I_m, weight_elastic diag(m_k)) (the elastic block is weight_elastic times twice
the modal energy 1/2 q_f^T K_f q_f + 1/2 dq_f^T diag(m_k) dq_f, m_k the beam's modal masses),
R = weight_torque I_m. Where a mode is not reachable at first order (Chen 2007's vibration
controllability matrix Gamma loses rank: the PBH test fails for its eigenvalues, e.g. joint 3
passive at (q2, q3) = (0, 90) deg), the Riccati equation is solved on the controllable subspace (the
complement of the mode's left eigenvectors, A-invariant), so the law leaves that mode alone at
first order; ``uncontrollable_modes`` counts them. Whatever damping it then gets comes from the
nonlinear coupling, in the simulation.

The modal state is *measured*: the law is given (q_f, dq_f) as a strain gauge on the beam
would report it (in the model's modal coordinates: with the tip normalization, q_f is the tip
deflection of each mode). Call forms::

    law = make_controller("vibration_lqr", model, {"target": [0.0, 1.0, 0.8]})
    law.measure_elastic(q_f, dq_f)          # from the elastic-state topic (latest kept)
    tau_a = law.compute(t, q, dq)           # q, dq: the N encoder angles and rates
    tau_a = law.compute(t, x[:N+l], x[N+l:])      # or the full coordinates [q_r, q_f]
    tau_a = law.compute_elastic(t, q, dq, q_f, dq_f)
    law.uses_elastic_state                  # True (False for vibration_lqr_rigid)

``model`` is an ``ArmModel`` whose parameters have a flexible link (the sim/controller nodes
build one from the same preset) or a ``FlexibleArmModel``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from arm_model import ArmModel
from arm_model.errors import ArmModelError
from arm_model.flexible import FlexibleArmModel
from numpy.typing import ArrayLike

from arm_controller.errors import ControllerError
from arm_controller.interface import Array, Controller, ControllerStatus
from arm_controller.registry import register_controller

#: relative size of |w^H B| below which a mode counts as unreachable at first order
PBH_TOLERANCE = 1e-9


def _flexible(model: ArmModel | FlexibleArmModel) -> FlexibleArmModel:
    if isinstance(model, FlexibleArmModel):
        return model
    try:
        return FlexibleArmModel(model.params)
    except ArmModelError as exc:
        raise ControllerError(f"model {model.params.name!r}: {exc}") from exc


def _rigid(model: ArmModel | FlexibleArmModel) -> ArmModel:
    return model if isinstance(model, ArmModel) else ArmModel(model.params)


def lqr_gain(a: Array, b: Array, q_weight: Array, r_weight: Array, period: float
             ) -> tuple[Array, int]:
    """(K, u): the discrete LQR gain for the control period (ZOH), u = -K z, of the cost
    sum (z^T Q z + tau^T R tau) period (the sampled continuous cost), designed on the
    controllable subspace when u > 0 oscillatory eigenvalue pairs of A fail the PBH test
    (rank [A - lambda I, B] < n); K then has no first-order effect on them.

    Discrete, not continuous: the continuous design puts a pole at about -5500 rad/s for
    joint 2 passive (link 3's light root and its mode), which a 1 kHz loop holding the
    torque over the period would turn unstable; the discrete Riccati equation of the sampled
    model (A_d = e^(A period), B_d = int_0^period e^(A s) ds B) never does."""
    from scipy.linalg import expm, null_space, solve_discrete_are  # lazily: slow imports

    eigenvalues, left = np.linalg.eig(a.T)          # columns w: w^T A = lambda w^T
    scale = np.linalg.norm(b)
    blocked = []
    for k, lam in enumerate(eigenvalues):
        if lam.imag <= 1e-9 * max(1.0, abs(lam)):
            continue                                 # one of each conjugate pair; not rigid
        w = left[:, k]
        if np.linalg.norm(w.conj() @ b) <= PBH_TOLERANCE * np.linalg.norm(w) * scale:
            blocked.extend([w.real, w.imag])
    size, inputs = a.shape[0], b.shape[1]
    block = np.zeros((size + inputs, size + inputs))
    block[:size, :size] = a
    block[:size, size:] = b
    sampled = expm(block * period)
    a_d, b_d = sampled[:size, :size], sampled[:size, size:]
    # {x : w^H x = 0} is invariant under A, hence under e^(A t), and holds B and B_d.
    basis = null_space(np.array(blocked)) if blocked else np.eye(size)
    a_c, b_c = basis.T @ a_d @ basis, basis.T @ b_d
    q_c, r_c = basis.T @ q_weight @ basis * period, r_weight * period
    p = solve_discrete_are(a_c, b_c, q_c, r_c)
    gain = np.linalg.solve(r_c + b_c.T @ p @ b_c, b_c.T @ p @ a_c) @ basis.T
    return np.asarray(gain), len(blocked) // 2


def _number(params: Mapping[str, Any], key: str, allow_zero: bool = False) -> float:
    value = params[key]
    bound = ">= 0" if allow_zero else "> 0"
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value) or value < 0 or (value == 0 and not allow_zero):
        raise ControllerError(f"{key} must be a finite number {bound} (got {value!r})")
    return float(value)


class _HoldLQR(Controller):
    """Shared parts of the two laws: parameters, target, status."""

    defaults: ClassVar[Mapping[str, Any]] = {
        "target": [0.0, 1.0471975511965976, 0.7853981633974483],   # (0, 60, 45) deg
        "weight_angle": 100.0,
        "weight_rate": 1.0,
        "weight_elastic": 100.0,
        "weight_torque": 1.0,
        "period": 1e-3,
    }
    swing_up: ClassVar[bool] = False

    def __init__(self, model: ArmModel | FlexibleArmModel,
                 params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        super().__init__(_rigid(model), params, torque_limits)
        self.flexible = _flexible(model)
        if self.flexible.params.gravity != 0.0:
            raise ControllerError(
                f"{self.name} holds the horizontal arm of Chen 2007: the model's gravity must "
                f"be 0 (got {self.flexible.params.gravity} m/s^2; a vertical arm has no rest "
                "point at an arbitrary target)")
        n = self.flexible.n
        target = self.params["target"]
        if (not isinstance(target, Sequence) or isinstance(target, str) or len(target) != n
                or any(isinstance(v, bool) or not isinstance(v, int | float)
                       or not math.isfinite(v) for v in target)):
            raise ControllerError(f"target must be {n} finite joint angles in rad, one per "
                                  f"joint (got {target!r})")
        self.target = np.array(target, dtype=float)
        self.weights = {key: _number(self.params, key, allow_zero=key != "weight_torque")
                        for key in ("weight_angle", "weight_rate", "weight_elastic",
                                    "weight_torque")}
        self.period = _number(self.params, "period")
        self.active = self.flexible.active_index
        self.uncontrollable_modes = 0
        # q_r = alpha - q_f @ slopes (FlexibleArmModel.joint_coordinates), encoder = q @ tmap
        tmap = self.flexible.torque_map()
        self._slopes = tmap[self.flexible.n:]
        self._tmap = tmap
        self._stiffness_diag = np.diag(self.flexible.stiffness).copy()
        self._last_tau = np.zeros(len(self.active))
        self._last_elastic_energy = math.nan
        self._q_f: Array | None = None
        self._dq_f: Array | None = None

    def measure_elastic(self, q_f: ArrayLike, dq_f: ArrayLike) -> None:
        """The latest measured modal amplitudes and rates (l each), as a strain gauge reads
        them; ``compute(t, q, dq)`` with N joint values uses them."""
        self._q_f, self._dq_f = self._elastic(q_f, dq_f)

    def _elastic(self, q_f: ArrayLike, dq_f: ArrayLike) -> tuple[Array, Array]:
        l = self.flexible.n_flexible
        out = []
        for name, value in (("q_f", q_f), ("dq_f", dq_f)):
            array = np.asarray(value, dtype=float)
            if array.shape != (l,) or not math.isfinite(float(array.sum())):
                raise ControllerError(f"{name} must be {l} finite modal values (the elastic "
                                      f"state of {self.flexible.coordinate_names[self.flexible.n:]}"
                                      f"; got shape {array.shape})")
            out.append(array)
        return out[0], out[1]

    def compute(self, t: float, q: Array, dq: Array) -> Array:
        n, nq = self.flexible.n, self.flexible.n_coordinates
        qa, va = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        if qa.shape == (nq,) and va.shape == (nq,):
            return self.compute_elastic(t, qa @ self._tmap, va @ self._tmap, qa[n:], va[n:])
        if qa.shape != (n,) or va.shape != (n,):
            raise ControllerError(f"q and dq must have {n} entries (encoder angles and rates) "
                                  f"or {nq} (joint and modal coordinates) (got {qa.shape})")
        if self._q_f is None or self._dq_f is None:
            if self.uses_elastic_state:
                raise ControllerError(f"{self.name} needs the measured elastic state: call "
                                      "measure_elastic(q_f, dq_f) first (the elastic-state "
                                      "topic), or pass the full coordinates")
            zeros = np.zeros(self.flexible.n_flexible)
            return self.compute_elastic(t, qa, va, zeros, zeros)
        return self.compute_elastic(t, qa, va, self._q_f, self._dq_f)

    def compute_elastic(self, t: float, q: ArrayLike, dq: ArrayLike, q_f: ArrayLike,
                        dq_f: ArrayLike) -> Array:
        """Active torques from the N encoder angles and rates and the measured modal state."""
        f, df = self._elastic(q_f, dq_f)
        n = self.flexible.n
        alpha, rate = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        if alpha.shape != (n,) or rate.shape != (n,) or not math.isfinite(
                float(alpha.sum() + rate.sum())):
            raise ControllerError(f"q and dq must be {n} finite encoder angles and rates")
        # Encoder angles -> the model's joint coordinates (they differ on a pinned link).
        qr = alpha - f @ self._slopes
        vr = rate - df @ self._slopes
        self._last_elastic_energy = float(0.5 * (self._stiffness_diag * f) @ f)
        tau = self.saturate(-self._feedback(qr, vr, f, df))
        self._last_tau = tau
        return tau

    def _feedback(self, qr: Array, vr: Array, f: Array, df: Array) -> Array:
        raise NotImplementedError

    def status(self) -> ControllerStatus:
        return ControllerStatus(
            controller=self.name, mode="hold", energy=self._last_elastic_energy,
            saturated=tuple(bool(v) for v in np.abs(self._last_tau) >= self.limits),
            extras={"elastic_energy": self._last_elastic_energy,
                    "uncontrollable_modes": float(self.uncontrollable_modes)})


@register_controller("vibration_lqr")
class VibrationLQR(_HoldLQR):
    """LQR on [q_a - q_a*, q_f, dq_a, dq_f] of Chen 2007 eqs. (10)-(13) (module docstring)."""

    uses_elastic_state: ClassVar[bool] = True

    def __init__(self, model: ArmModel | FlexibleArmModel,
                 params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        super().__init__(model, params, torque_limits)
        self.a, self.b = reduced_model(self.flexible, self.target)
        m = len(self.active)
        w = self.weights
        modal_mass = np.concatenate([np.diag(self.flexible.modes[i].gram())[2:]
                                     for i in self.flexible.flexible_links])
        q_weight = np.diag(np.concatenate([
            np.full(m, w["weight_angle"]), w["weight_elastic"] * np.diag(self.flexible.stiffness),
            np.full(m, w["weight_rate"]), w["weight_elastic"] * modal_mass]))
        self.gain, self.uncontrollable_modes = lqr_gain(self.a, self.b, q_weight,
                                                        w["weight_torque"] * np.eye(m),
                                                        self.period)

    def _feedback(self, qr: Array, vr: Array, f: Array, df: Array) -> Array:
        z = np.concatenate([qr[self.active] - self.target[self.active], f, vr[self.active], df])
        return np.asarray(self.gain @ z)


@register_controller("vibration_lqr_rigid")
class VibrationLQRRigid(_HoldLQR):
    """vibration_lqr with the modal states left out: LQR on the rigid reduced model."""

    def __init__(self, model: ArmModel | FlexibleArmModel,
                 params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        super().__init__(model, params, torque_limits)
        self.a, self.b = reduced_model(self.flexible, self.target, modes=False)
        m = len(self.active)
        w = self.weights
        q_weight = np.diag(np.concatenate([np.full(m, w["weight_angle"]),
                                           np.full(m, w["weight_rate"])]))
        self.gain, self.uncontrollable_modes = lqr_gain(self.a, self.b, q_weight,
                                                        w["weight_torque"] * np.eye(m),
                                                        self.period)

    def _feedback(self, qr: Array, vr: Array, f: Array, df: Array) -> Array:
        z = np.concatenate([qr[self.active] - self.target[self.active], vr[self.active]])
        return np.asarray(self.gain @ z)


def reduced_model(model: FlexibleArmModel, target: Array, modes: bool = True
                  ) -> tuple[Array, Array]:
    """(A, B) of the reduced linear model at the joint angles ``target`` (module docstring):
    Chen 2007 eqs. (10)-(12) in the state [q_a, q_f, dq_a, dq_f], or with ``modes=False`` the
    rigid reduced model in [q_a, dq_a] (the same D without its q_f rows and columns)."""
    part = model.partition(np.asarray(target, dtype=float))
    m = len(model.active_joints)
    friction = (np.zeros(model.n) if model.params.friction is None
                else np.asarray(model.params.friction, dtype=float))[model.active_index]
    if modes:
        inertia = part.eliminate_passive()                       # eq. (10), order [a, f]
        l = model.n_flexible
        stiffness = np.zeros((m + l, m + l))
        stiffness[m:, m:] = model.stiffness
        damping = np.diag(np.concatenate([friction, model.damping_coefficients]))
        torque = model.torque_map()[np.concatenate([model.active_index, model.flexible_index])]
        torque = torque[:, model.active_index]
    else:
        inertia = part.aa - part.ap @ np.linalg.solve(part.pp, part.pa)
        stiffness = np.zeros((m, m))
        damping = np.diag(friction)
        torque = np.eye(m)
    size = inertia.shape[0]
    inverse = np.linalg.inv(inertia)
    a = np.zeros((2 * size, 2 * size))
    a[:size, size:] = np.eye(size)
    a[size:, :size] = -inverse @ stiffness
    a[size:, size:] = -inverse @ damping
    b = np.zeros((2 * size, m))
    b[size:] = inverse @ torque
    return a, b
