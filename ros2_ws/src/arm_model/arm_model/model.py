"""``ArmModel``: the public face of the arm dynamics (rigid links).

Call forms::

    model = ArmModel.from_preset("lai2011_table1")   # or ArmModel.from_yaml(path), ArmModel(params)
    model.n, model.passive_joints, model.active_joints   # joints are 1-based
    M = model.mass_matrix(q)                 # q: (N,) or (B, N)  -> (N, N) or (B, N, N)
    C = model.coriolis(q, dq); G = model.gravity(q); h = model.bias(q, dq)   # h = C + G
    ddq = model.forward_dynamics(q, dq, tau) # tau: full N-vector, 0 on passive joints
    tau = model.inverse_dynamics(q, dq, ddq)
    E = model.energy(q, dq); model.upright_energy
    F, Gin = model.control_affine(q, dq)     # Lai 2011 eq. (6): ddq = F + Gin @ tau_active
    A, B = model.linearize()                 # about the upright; or (q_eq, dq_eq, tau_eq)
    tau_hold = model.holding_torque(q)       # EquilibriumError if a passive joint is loaded
    model.state_size                         # 2N: x = [q, dq]
    dx = model.state_derivative(x, tau); x1 = model.rk4_step(x, tau, dt)   # (..., 2N), batched
    h = model.stable_step(damping)           # largest stable RK4 step for a joint damping
    other = model.with_parameters(params)    # the same kind of model, other parameters

The last four are what the plant (``arm_model.plant``) asks of a model; a flexible arm's model
answers them with its own state (joints and modes) and step rule.

Angles in rad, SI units. Every method broadcasts over leading batch axes (no Python loop).
"""

from __future__ import annotations

import weakref
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from . import fast3, rigid
from ._typing import Array
from .errors import EquilibriumError, StateError
from .parameters import ArmParameters
from .presets import load_model_source, load_preset

# Complex-step differentiation: f'(x) = Im f(x + i h) / h has no subtractive cancellation, so
# the derivative is exact to rounding for any h this small.
_COMPLEX_STEP = 1e-30
#: RK4 is stable on the negative real axis up to dt * rate = 2.785; the plant keeps a margin
RK4_REAL_AXIS_LIMIT = 2.5

# Each 3-link model's closed-form kernels (fast3), built on first use. Kept out of the
# instance so that a model pickles (Dask) without the numba-bound functions.
_CHAIN3: weakref.WeakKeyDictionary[ArmModel, fast3.Chain3] = weakref.WeakKeyDictionary()


def as_state(value: ArrayLike, n: int, name: str) -> Array:
    """A float array of shape (..., n) with finite entries, or StateError naming ``name``."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0 or array.shape[-1] != n:
        raise StateError(f"{name} must have shape (..., {n}) (got {array.shape})")
    if not np.all(np.isfinite(array)):
        raise StateError(f"{name} must be finite (got {array.tolist()})")
    return array


class ArmModel:
    """Planar N-link arm with passive joints (see the module docstring for every call form)."""

    def __init__(self, params: ArmParameters) -> None:
        self.params = params
        self.coefficients = rigid.ChainCoefficients.from_parameters(params)
        self.n = params.n
        self.passive_joints: tuple[int, ...] = tuple(sorted(params.passive_joints))
        self.active_joints: tuple[int, ...] = tuple(
            j for j in range(1, self.n + 1) if j not in self.passive_joints)
        self.passive_index = np.array([j - 1 for j in self.passive_joints], dtype=int)
        self.active_index = np.array([j - 1 for j in self.active_joints], dtype=int)

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_preset(cls, name: str) -> ArmModel:
        return cls(load_preset(name))

    @classmethod
    def from_yaml(cls, path: str | Path) -> ArmModel:
        return cls(ArmParameters.from_yaml(path))

    @classmethod
    def from_source(cls, source: str) -> ArmModel:
        """A preset name or a YAML path."""
        return cls(load_model_source(source))

    def __repr__(self) -> str:
        return (f"ArmModel({self.params.name!r}, n={self.n}, passive={list(self.passive_joints)}, "
                f"g={self.params.gravity})")

    # -- dynamics (Lai 2011 eq. (1)) ------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> Array:
        return rigid.mass_matrix(self.coefficients, as_state(q, self.n, "q"))

    def coriolis(self, q: ArrayLike, dq: ArrayLike) -> Array:
        return rigid.coriolis(self.coefficients, as_state(q, self.n, "q"),
                              as_state(dq, self.n, "dq"))

    def gravity(self, q: ArrayLike) -> Array:
        return rigid.gravity(self.coefficients, as_state(q, self.n, "q"))

    def bias(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """C(q, dq) + G(q) (viscous friction, if any, is kept separate: ``friction_torque``)."""
        qa, dqa = as_state(q, self.n, "q"), as_state(dq, self.n, "dq")
        return rigid.coriolis(self.coefficients, qa, dqa) + rigid.gravity(self.coefficients, qa)

    def friction_torque(self, dq: ArrayLike) -> Array:
        return self.coefficients.friction * as_state(dq, self.n, "dq")

    def check_torque(self, tau: ArrayLike) -> Array:
        """Full torque vector, validated: finite, shape (..., N), zero on passive joints."""
        t = as_state(tau, self.n, "tau")
        if self.passive_index.size and np.any(t[..., self.passive_index] != 0.0):
            raise StateError(f"tau must be 0 on passive joint(s) {list(self.passive_joints)} "
                             f"(got {t[..., self.passive_index].tolist()})")
        return t

    def full_torque(self, tau_active: ArrayLike) -> Array:
        """Scatter active-joint torques (..., m) into a full (..., N) vector."""
        ta = as_state(tau_active, len(self.active_joints), "tau_active")
        out = np.zeros((*ta.shape[:-1], self.n))
        out[..., self.active_index] = ta
        return out

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> Array:
        """ddq = M^-1 (tau - C - G - friction dq); tau is the full N-vector."""
        return rigid.accelerations(self.coefficients, as_state(q, self.n, "q"),
                                   as_state(dq, self.n, "dq"), self.check_torque(tau))

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> Array:
        """tau = M ddq + C + G + friction dq (passive entries are what the motion would need)."""
        qa, dqa = as_state(q, self.n, "q"), as_state(dq, self.n, "dq")
        acc = as_state(ddq, self.n, "ddq")
        c = self.coefficients
        return (np.einsum("...jk,...k->...j", rigid.mass_matrix(c, qa), acc)
                + rigid.coriolis(c, qa, dqa) + rigid.gravity(c, qa) + c.friction * dqa)

    # -- energy (Lai 2011 eqs. (2), (3), (5)) ---------------------------------------------
    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> Array:
        return rigid.kinetic_energy(self.coefficients, as_state(q, self.n, "q"),
                                    as_state(dq, self.n, "dq"))

    def potential_energy(self, q: ArrayLike) -> Array:
        return rigid.potential_energy(self.coefficients, as_state(q, self.n, "q"))

    def energy(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """E = 1/2 dq^T M dq + P(q), Lai 2011 eq. (2)."""
        return self.kinetic_energy(q, dq) + self.potential_energy(q)

    @cached_property
    def upright_energy(self) -> float:
        """E0 = sum_j beta_j, the energy at rest at the upright, Lai 2011 eq. (5)."""
        return float(np.sum(self.coefficients.beta))

    # -- control-affine form (Lai 2011 eq. (6)) -------------------------------------------
    def control_affine(self, q: ArrayLike, dq: ArrayLike) -> tuple[Array, Array]:
        """(F, Gin): ddq = F(x) + Gin(x) @ tau_active, Lai 2011 eq. (6).

        F = M^-1 (-C - G - friction dq) has shape (..., N); Gin = M^-1[:, active] has shape
        (..., N, m): for the Lai arm its columns are (A_1, A_2, A_3) and (B_1, B_2, B_3).
        """
        qa, dqa = as_state(q, self.n, "q"), as_state(dq, self.n, "dq")
        c = self.coefficients
        m = rigid.mass_matrix(c, qa)
        drift = rigid.solve(m, -(rigid.coriolis(c, qa, dqa) + rigid.gravity(c, qa)
                                 + c.friction * dqa))
        inverse = np.linalg.inv(m)
        return drift, inverse[..., :, self.active_index]

    # -- equilibria and linearization -----------------------------------------------------
    def holding_torque(self, q: ArrayLike, atol: float = 1e-9) -> Array:
        """Torque holding q at rest (tau = G(q)); EquilibriumError if a passive joint is loaded."""
        g = self.gravity(q)
        load = g[..., self.passive_index]
        if self.passive_index.size and np.any(np.abs(load) > atol):
            raise EquilibriumError(
                f"q={np.asarray(q).tolist()} is not an equilibrium: gravity loads passive joint(s) "
                f"{list(self.passive_joints)} with {load.tolist()} N m (tolerance {atol}); "
                "a passive joint can only be held where its gravity torque vanishes")
        out = np.array(g, copy=True)
        out[..., self.passive_index] = 0.0
        return out

    def linearize(self, q_eq: ArrayLike | None = None, dq_eq: ArrayLike | None = None,
                  tau_eq: ArrayLike | None = None) -> tuple[Array, Array]:
        """(A, B) of dx = A dx + B du about (q_eq, dq_eq, tau_eq), x = [q, dq], u = tau_active.

        Defaults: the upright q = 0, dq = 0, and tau_eq = the holding torque (zero at the
        upright). Derivatives are exact to rounding (complex-step differentiation of the
        forward dynamics). A is (2N, 2N), B is (2N, m). With A, B from here, an LQR gain
        u = -K x (K = R^-1 B^T P) is Lai 2011 eqs. (21)-(24).
        """
        n = self.n
        q0 = np.zeros(n) if q_eq is None else as_state(q_eq, n, "q_eq")
        dq0 = np.zeros(n) if dq_eq is None else as_state(dq_eq, n, "dq_eq")
        if q0.ndim != 1 or dq0.ndim != 1:
            raise StateError("linearize takes one point: q_eq and dq_eq of shape (N,)")
        tau0 = self.holding_torque(q0) if tau_eq is None else self.check_torque(tau_eq)
        c = self.coefficients
        # Perturb each of the 2N state coordinates along the imaginary axis, all at once.
        eye = np.eye(2 * n) * (1j * _COMPLEX_STEP)
        x = np.concatenate([q0, dq0])[None, :] + eye
        ddq = rigid.accelerations(c, x[:, :n], x[:, n:], tau0.astype(complex)[None, :])
        jac = (ddq.imag / _COMPLEX_STEP).T                 # (N, 2N): d ddq / d x
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :] = jac
        b = np.zeros((2 * n, len(self.active_joints)))
        b[n:, :] = np.linalg.inv(rigid.mass_matrix(c, q0))[:, self.active_index]
        return a, b

    # -- time stepping (what the plant asks of a model) -------------------------------------
    @property
    def state_size(self) -> int:
        """Length of the state x = [q1..qN, dq1..dqN]."""
        return 2 * self.n

    def chain3(self) -> fast3.Chain3:
        """The closed-form 3-link kernels of this model (``fast3``; N = 3 only)."""
        chain = _CHAIN3.get(self)
        if chain is None:
            chain = _CHAIN3[self] = fast3.Chain3(self)
        return chain

    def state_derivative(self, x: Array, tau: Array) -> Array:
        """dx/dt = [dq, ddq] (Lai 2011 eq. (1)) for a validated x (..., 2N) and full torque
        (..., N). Three-link chains take the written-out kernel of ``fast3`` (same equations,
        fewer array passes); other chains the general algorithm of ``rigid``."""
        n = self.n
        if n == 3:
            ddq = self.chain3().accelerations_array(x[..., :3], x[..., 3:], tau)
        else:
            ddq = rigid.accelerations(self.coefficients, x[..., :n], x[..., n:], tau)
        return np.concatenate([x[..., n:], ddq], axis=-1)

    def rk4_step(self, x: ArrayLike, tau: ArrayLike, dt: float, *,
                 external: bool = False) -> Array:
        """One classical RK4 step of length dt with tau held constant over the step (ZOH).

        x: (..., 2N) state; tau: (..., N) full torque, 0 on passive joints unless
        ``external`` (then tau is any generalized joint torque: the plant adds external
        pulses on passive joints too). Batched. Three-link chains run the compiled kernel
        ``fast3.rollout`` when numba is installed (same equations, results equal to
        rounding), otherwise the numpy path below.
        """
        xs = as_state(x, 2 * self.n, "x")
        t = as_state(tau, self.n, "tau") if external else self.check_torque(tau)
        if not dt > 0 or not np.isfinite(dt):
            raise ValueError(f"dt must be a finite positive step in s (got {dt})")
        if self.n == 3 and fast3.COMPILED and xs.dtype == np.float64 and t.dtype == np.float64:
            # The compiled kernel of the same equations (fast3.rk4), batch spread over the cores.
            shape = np.broadcast_shapes(xs.shape[:-1], t.shape[:-1])
            flat = np.broadcast_to(xs, (*shape, 6)).reshape(-1, 6)
            torque = np.broadcast_to(t, (*shape, 3)).reshape(-1, 3)
            out = fast3.rollout(self.chain3().coefficients, flat, torque, dt, 1)
            return out.reshape(*shape, 6)
        k1 = self.state_derivative(xs, t)
        k2 = self.state_derivative(xs + 0.5 * dt * k1, t)
        k3 = self.state_derivative(xs + 0.5 * dt * k2, t)
        k4 = self.state_derivative(xs + dt * k3, t)
        return xs + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def stable_step(self, damping: ArrayLike) -> float:
        """The largest RK4 step (s) for which a linear joint damping ``damping`` (N m s/rad
        per joint, e.g. the slope f_c / eps of regularized Coulomb friction) stays inside RK4's
        stability interval: dt * lambda_max(M(q)^-1 diag(damping)) <= 2.5 (the real-axis
        limit is 2.785), M sampled over q2, q3 in [-pi, pi] (M does not depend on q1). inf
        when the damping is zero."""
        rates = as_state(damping, self.n, "damping")
        if not np.any(rates):
            return float("inf")
        grid = np.linspace(-np.pi, np.pi, 25)
        q = np.zeros((grid.size ** 2, self.n))
        if self.n >= 2:
            q[:, 1] = np.repeat(grid, grid.size)
        if self.n >= 3:
            q[:, 2] = np.tile(grid, grid.size)
        inverse = np.linalg.inv(self.mass_matrix(q))
        rate = float(np.max(np.linalg.eigvals(inverse * rates[None, None, :]).real))
        return RK4_REAL_AXIS_LIMIT / rate

    def with_parameters(self, params: ArmParameters) -> ArmModel:
        """The same kind of model with other parameters (the plant's mismatch)."""
        return ArmModel(params)

    # -- helpers ---------------------------------------------------------------------------
    def torque_limits(self) -> Array:
        """Per-joint limits (inf where unlimited or unset; 0 or inf in YAML both mean none)."""
        if self.params.torque_limits is None:
            return np.full(self.n, np.inf)
        limits = np.asarray(self.params.torque_limits, dtype=float)
        return np.where(limits > 0, limits, np.inf)
