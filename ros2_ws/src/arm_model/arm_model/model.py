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

Angles in rad, SI units. Every method broadcasts over leading batch axes (no Python loop).
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from . import rigid
from ._typing import Array
from .errors import EquilibriumError, StateError
from .parameters import ArmParameters
from .presets import load_model_source, load_preset

# Complex-step differentiation: f'(x) = Im f(x + i h) / h has no subtractive cancellation, so
# the derivative is exact to rounding for any h this small.
_COMPLEX_STEP = 1e-30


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

    # -- helpers ---------------------------------------------------------------------------
    def torque_limits(self) -> Array:
        """Per-joint limits (inf where unlimited or unset; 0 or inf in YAML both mean none)."""
        if self.params.torque_limits is None:
            return np.full(self.n, np.inf)
        limits = np.asarray(self.params.torque_limits, dtype=float)
        return np.where(limits > 0, limits, np.inf)
