"""Vibration controllability of the underactuated flexible arm (Chen 2007 sections 4 and 5).

Eliminating the passive accelerations with eq. (8) gives the reduced inertia of eq. (9)-(10)
(M_fa = D_fa - D_fp D_pp^-1 D_pa: the printed D_pf is a misprint, see
``arm_model.flexible.Partition.eliminate_passive``). With Coriolis/centrifugal terms dropped
and the inertia frozen at q_f = 0 (the paper's two assumptions, eq. (11)), the elastic
coordinates obey eq. (13):

    d/dt (dq_f, q_f) = A (dq_f, q_f) + B tau_a,
    A = [[0, -(M^-1)_ff K_f], [I, 0]],  B = [[(M^-1)_fa], [0]],

and the vibration controllability matrix is Gamma = [B AB ... A^(2l-1) B] (eq. (14)); the
modes are all controllable iff rank Gamma = 2l. In modal coordinates (eqs. (19)-(21)),
(M^-1)_ff K_f = xi diag(omega^2) xi^-1 and Lambda = xi^-1 (M^-1)_fa; the modal reachability
index of mode i is alpha_i = |row i of Lambda| (eq. (22)). The eigenvectors xi are scaled to
unit Euclidean norm (the paper does not fix a scale; with one mode xi = 1 and alpha equals the
singular values of Gamma, as the paper states). Everything is batched over configurations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from arm_model import ArmParameters
from arm_model.errors import ArmModelError
from arm_model.flexible import FlexibleArmModel, all_flexible
from numpy.typing import ArrayLike, NDArray

from .errors import NoFlexibleLinkError, QueryError
from .linear import DEFAULT_RTOL, controllability_matrix

Array = NDArray[np.floating[Any]]


def flexible_model(params: ArmParameters, all_links_flexible: bool = False) -> FlexibleArmModel:
    """The assumed-modes model of ``params`` (boundary conditions per Chen 2007 sec. 4.2);
    ``all_links_flexible`` gives the section-5 arm (every link a beam, one mode each).
    NoFlexibleLinkError when no link is flexible (and the section-5 arm is not asked for)."""
    if all_links_flexible:
        try:
            params = all_flexible(params)
        except ArmModelError as exc:
            raise NoFlexibleLinkError(f"section-5 arm: {exc}") from exc
    if not any(link.flexible is not None for link in params.links):
        raise NoFlexibleLinkError(
            f"the vibration test needs a model with at least one flexible link; none of the "
            f"{params.n} links of {params.name!r} has 'flexible' data (e.g. use the "
            "chen2007_table1 preset, or all_links_flexible for the section-5 arm)")
    try:
        return FlexibleArmModel(params)
    except ArmModelError as exc:
        raise QueryError(f"flexible model: {exc}") from exc


def reduced_inverse_blocks(model: FlexibleArmModel, q: ArrayLike) -> tuple[Array, Array]:
    """((M^-1)_ff, (M^-1)_fa) of the reduced inertia M of Chen 2007 eqs. (9)-(10), batched.

    Shapes (..., l, l) and (..., l, m).
    """
    reduced = model.partition(q).eliminate_passive()
    inverse = np.linalg.inv(reduced)
    m = len(model.active_joints)
    return inverse[..., m:, m:], inverse[..., m:, :m]


def vibration_state_space(minv_ff: Array, minv_fa: Array, stiffness: Array) -> tuple[Array, Array]:
    """(A, B) of Chen 2007 eq. (13) in the state (dq_f, q_f), batched over leading axes."""
    l = minv_ff.shape[-1]
    m = minv_fa.shape[-1]
    batch = minv_ff.shape[:-2]
    a = np.zeros((*batch, 2 * l, 2 * l))
    a[..., :l, l:] = -minv_ff @ stiffness
    a[..., l:, :l] = np.eye(l)
    b = np.zeros((*batch, 2 * l, m))
    b[..., :l, :] = minv_fa
    return a, b


def gamma_singular_values(gamma: Array) -> Array:
    """All 2l singular values of Gamma (..., 2l, 2l m), descending, via eigvalsh(Gamma Gamma^T)
    (a small symmetric problem per configuration instead of a full SVD)."""
    gram = gamma @ np.swapaxes(gamma, -1, -2)
    values = np.linalg.eigvalsh(0.5 * (gram + np.swapaxes(gram, -1, -2)))
    return np.sqrt(np.clip(values, 0.0, None))[..., ::-1]


def modal_reachability(minv_ff: Array, minv_fa: Array,
                       stiffness: Array) -> tuple[Array, Array]:
    """(omega, alpha): modal frequencies (rad/s, ascending) and reachability indices alpha_i of
    Chen 2007 eqs. (19)-(22), batched. (M^-1)_ff K_f is similar to the symmetric
    K^1/2 (M^-1)_ff K^1/2 = U diag(omega^2) U^T, so xi = K^-1/2 U (columns scaled to unit norm).
    """
    root = np.sqrt(np.diag(stiffness))
    sym = root[:, None] * minv_ff * root[None, :]
    omega_sq, u = np.linalg.eigh(0.5 * (sym + np.swapaxes(sym, -1, -2)))
    xi = u / root[:, None]
    xi = xi / np.linalg.norm(xi, axis=-2, keepdims=True)
    lam = np.linalg.solve(xi, minv_fa)                   # Lambda = xi^-1 (M^-1)_fa, eq. (19)
    return np.sqrt(np.clip(omega_sq, 0.0, None)), np.linalg.norm(lam, axis=-1)


@dataclass(frozen=True)
class VibrationResult:
    """Chen 2007 sec. 4 at one configuration."""

    configuration: tuple[float, ...]
    passive_joints: tuple[int, ...]
    boundary_conditions: dict[int, str]
    modes: int
    rank: int
    singular_values: tuple[float, ...]
    tolerance: float
    modal_frequencies: tuple[float, ...]
    modal_reachability: tuple[float, ...]
    remark: str

    @property
    def controllable(self) -> bool:
        return self.rank == 2 * self.modes

    @property
    def min_singular_value(self) -> float:
        return self.singular_values[-1]

    def to_dict(self) -> dict[str, Any]:
        return {"configuration": list(self.configuration),
                "passive_joints": list(self.passive_joints),
                "boundary_conditions": {str(k): v for k, v in self.boundary_conditions.items()},
                "modes": self.modes, "gamma_rank": self.rank,
                "gamma_shape": [2 * self.modes, 2 * self.modes * (
                    len(self.configuration) - len(self.passive_joints))],
                "vibration_controllable": self.controllable,
                "singular_values": list(self.singular_values),
                "min_singular_value": self.min_singular_value, "tolerance": self.tolerance,
                "modal_frequencies_rad_s": list(self.modal_frequencies),
                "modal_reachability": list(self.modal_reachability), "remark": self.remark}


def vibration_test(model: FlexibleArmModel, q: ArrayLike,
                   rtol: float = DEFAULT_RTOL) -> VibrationResult:
    """Gamma's rank and singular values and alpha_i at the joint angles q (Chen 2007 eqs.
    (8)-(22); the section-5 arm is just a model with every link flexible, eqs. (23)-(26))."""
    angles = np.asarray(q, dtype=float)
    if angles.shape != (model.n,) or not np.all(np.isfinite(angles)):
        raise QueryError(f"configuration must be {model.n} finite joint angles (rad) for the "
                         f"vibration test (got {angles.tolist()})")
    minv_ff, minv_fa = reduced_inverse_blocks(model, angles)
    stiffness = model.stiffness
    a, b = vibration_state_space(minv_ff, minv_fa, stiffness)
    gamma = controllability_matrix(a, b)
    sv = np.linalg.svd(gamma, compute_uv=False)
    # With one mode both singular values vanish together, so the threshold cannot be relative
    # to Gamma alone: it is also scaled by the reduced inverse inertia, B's natural size.
    scale = max(float(sv[0]), float(np.linalg.norm(np.concatenate([minv_fa, minv_ff], -1), 2)))
    tolerance = rtol * scale
    rank = int(np.count_nonzero(sv > tolerance))
    omega, alpha = modal_reachability(minv_ff, minv_fa, stiffness)
    remark = ""
    if 1 in model.passive_joints:
        remark = ("joint 1 is passive: the horizontal rigid arm is not STLC, so the paper calls "
                  "rank Gamma 'uncertain and meaningless' here (Chen 2007 sec. 4.2 and 5); "
                  "shown anyway")
    return VibrationResult(tuple(float(v) for v in angles), model.passive_joints,
                           {int(k): str(v) for k, v in model.boundary.items()}, model.n_flexible,
                           rank, tuple(float(s) for s in sv), tolerance,
                           tuple(float(w) for w in omega), tuple(float(v) for v in alpha), remark)
