"""Linear controllability at an equilibrium: Kalman rank, singular values, PBH test.

Chen 2007 eq. (3) and the rank test below it: dx = A dx + B du about an equilibrium is
controllable iff rank [B AB ... A^(n-1) B] = n (n = 2N states). The rank is numerical: singular
values at or below ``tolerance`` count as zero, with

    tolerance = rtol * sigma_max            (rtol defaults to DEFAULT_RTOL)

stated in every result, so a reader can see how far the decision was from the threshold.

The PBH (Popov-Belevitch-Hautus) test complements it: an eigenvalue lambda of A is an
uncontrollable mode iff rank [A - lambda I, B] < n. It names *which* modes are lost (the Kalman
rank says only how many dimensions are).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from arm_model import ArmModel
from numpy.typing import ArrayLike, NDArray

from .errors import QueryError
from .models import require_equilibrium

Array = NDArray[np.floating[Any]]

# Relative singular-value threshold of every rank decision. The controllability matrices met
# here are either exactly rank deficient (singular values at rounding level, ~1e-16 relative)
# or clearly full rank (Lai 2011 upright: smallest/largest ~1e-6), so 1e-10 separates them.
DEFAULT_RTOL = 1e-10

# Eigenvalues of A closer than this (relative to max(1, |lambda|)) are one PBH cluster:
# defective eigenvalues (Jordan blocks) split by ~eps^(1/k) under rounding.
_EIGENVALUE_CLUSTER_RTOL = 1e-5


def check_rtol(rtol: float) -> float:
    """``rtol`` must be a finite number in (0, 1)."""
    if not isinstance(rtol, int | float) or not np.isfinite(rtol) or not 0.0 < rtol < 1.0:
        raise QueryError(f"rtol must be a number in (0, 1) (got {rtol!r})")
    return float(rtol)


def check_system(A: ArrayLike, B: ArrayLike) -> tuple[Array, Array]:
    """(A, B) as float arrays with A (..., n, n) and B (..., n, m), finite, or QueryError."""
    a = np.asarray(A, dtype=float)
    b = np.asarray(B, dtype=float)
    if a.ndim < 2 or a.shape[-1] != a.shape[-2]:
        raise QueryError(f"A must be square, shape (..., n, n) (got {a.shape})")
    if b.ndim < 2 or b.shape[-2] != a.shape[-1]:
        raise QueryError(f"B must have shape (..., {a.shape[-1]}, m) (got {b.shape})")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise QueryError("A and B must be finite (got NaN or inf entries)")
    return a, b


def controllability_matrix(A: ArrayLike, B: ArrayLike) -> Array:
    """[B AB ... A^(n-1) B], Chen 2007 below eq. (3); batched over leading axes of A and B.

    Shape (..., n, n*m). Equal to ``control.ctrb(A, B)`` for one system (tested).
    """
    a, b = check_system(A, B)
    n = a.shape[-1]
    blocks = [b]
    for _ in range(n - 1):
        blocks.append(a @ blocks[-1])
    return np.concatenate(blocks, axis=-1)


def numerical_rank(singular_values: Array, rtol: float = DEFAULT_RTOL) -> tuple[int, float]:
    """(rank, tolerance): singular values above ``rtol * max(singular_values)`` count."""
    sv = np.asarray(singular_values, dtype=float)
    tolerance = rtol * float(sv.max()) if sv.size else 0.0
    return int(np.count_nonzero(sv > tolerance)), tolerance


@dataclass(frozen=True)
class PbhMode:
    """One eigenvalue cluster of A and its PBH rank."""

    eigenvalue: complex
    multiplicity: int        # algebraic (size of the cluster)
    pbh_rank: int            # rank [A - lambda I, B]
    deficiency: int          # n - pbh_rank: independent uncontrollable eigenvectors
    smallest_singular_value: float

    @property
    def controllable(self) -> bool:
        return self.deficiency == 0

    def to_dict(self) -> dict[str, Any]:
        return {"eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
                "multiplicity": self.multiplicity, "pbh_rank": self.pbh_rank,
                "deficiency": self.deficiency, "controllable": self.controllable,
                "smallest_singular_value": self.smallest_singular_value}


def _eigenvalue_clusters(eigenvalues: NDArray[Any]) -> list[tuple[complex, int]]:
    """Group near-equal eigenvalues; each cluster is represented by its mean (the mean of a
    split Jordan block is accurate to rounding even when its members are not)."""
    remaining = sorted((complex(z) for z in eigenvalues.tolist()),
                       key=lambda z: (z.real, z.imag))
    clusters: list[tuple[complex, int]] = []
    while remaining:
        seed = remaining[0]
        scale = _EIGENVALUE_CLUSTER_RTOL * max(1.0, abs(seed))
        members = [z for z in remaining if abs(z - seed) <= scale]
        remaining = [z for z in remaining if abs(z - seed) > scale]
        clusters.append((sum(members) / len(members), len(members)))
    return clusters


def pbh_test(A: ArrayLike, B: ArrayLike, rtol: float = DEFAULT_RTOL) -> tuple[PbhMode, ...]:
    """PBH rank test per eigenvalue of A: lambda is uncontrollable iff rank [A - lambda I, B] < n.

    The threshold is ``rtol * max(1, ||[A B]||_F)`` on the singular values of [A - lambda I, B]
    (the Frobenius norm bounds the spectral norm and costs no SVD). All eigenvalue clusters are
    tested in one batched SVD.
    """
    a, b = check_system(A, B)
    if a.ndim != 2:
        raise QueryError("pbh_test takes one system: A of shape (n, n)")
    n = a.shape[0]
    scale = max(1.0, float(np.sqrt(np.sum(a * a) + np.sum(b * b))))
    clusters = _eigenvalue_clusters(np.linalg.eigvals(a))
    eigenvalues = np.array([c[0] for c in clusters])
    pencils = np.empty((len(clusters), n, n + b.shape[1]), dtype=complex)
    pencils[:, :, :n] = a[None] - eigenvalues[:, None, None] * np.eye(n)[None]
    pencils[:, :, n:] = b[None]
    sv = np.linalg.svd(pencils, compute_uv=False)
    ranks = np.count_nonzero(sv > rtol * scale, axis=-1)
    modes = [PbhMode(complex(eigenvalue), multiplicity, int(rank), n - int(rank),
                     float(values[-1]))
             for (eigenvalue, multiplicity), rank, values in zip(clusters, ranks, sv,
                                                                 strict=True)]
    return tuple(modes)


@dataclass(frozen=True)
class LinearControllability:
    """Kalman and PBH results for one linear system (Chen 2007 eq. (3) and its rank test)."""

    state_dimension: int
    input_dimension: int
    rank: int
    singular_values: tuple[float, ...]
    tolerance: float
    rtol: float
    pbh_modes: tuple[PbhMode, ...]

    @property
    def controllable(self) -> bool:
        return self.rank == self.state_dimension

    @property
    def controllable_subspace_dimension(self) -> int:
        """dim of the image of the controllability matrix (= the Kalman rank)."""
        return self.rank

    @property
    def condition_number(self) -> float:
        """sigma_max / sigma_min of the controllability matrix (inf when rank deficient)."""
        smallest = self.singular_values[self.state_dimension - 1]
        if self.rank < self.state_dimension or smallest == 0.0:
            return float("inf")
        return self.singular_values[0] / smallest

    @property
    def uncontrollable_modes(self) -> tuple[PbhMode, ...]:
        return tuple(m for m in self.pbh_modes if not m.controllable)

    def to_dict(self) -> dict[str, Any]:
        return {"state_dimension": self.state_dimension,
                "input_dimension": self.input_dimension, "rank": self.rank,
                "controllable": self.controllable,
                "controllable_subspace_dimension": self.controllable_subspace_dimension,
                "singular_values": list(self.singular_values), "tolerance": self.tolerance,
                "rtol": self.rtol, "condition_number": self.condition_number,
                "pbh_modes": [m.to_dict() for m in self.pbh_modes],
                "uncontrollable_eigenvalues": [[m.eigenvalue.real, m.eigenvalue.imag]
                                               for m in self.uncontrollable_modes]}


def linear_controllability(A: ArrayLike, B: ArrayLike,
                           rtol: float = DEFAULT_RTOL) -> LinearControllability:
    """Kalman rank (explicit SVD tolerance), singular values, condition number and the PBH
    test of dx = A x + B u (Chen 2007 eq. (3) and the rank condition below it)."""
    rtol = check_rtol(rtol)
    a, b = check_system(A, B)
    if a.ndim != 2:
        raise QueryError("linear_controllability takes one system: A of shape (n, n)")
    sv = np.linalg.svd(controllability_matrix(a, b), compute_uv=False)
    rank, tolerance = numerical_rank(sv, rtol)
    return LinearControllability(state_dimension=a.shape[0], input_dimension=b.shape[1],
                                 rank=rank, singular_values=tuple(float(s) for s in sv),
                                 tolerance=tolerance, rtol=rtol, pbh_modes=pbh_test(a, b, rtol))


def linear_at_equilibrium(model: ArmModel, x: Array,
                          rtol: float = DEFAULT_RTOL) -> LinearControllability:
    """Linear controllability of the arm (torque inputs) linearized at the equilibrium x.

    x = (q, 0) must be an equilibrium (NotAnEquilibriumError otherwise); (A, B) come from
    ``ArmModel.linearize`` (exact, complex step) with the holding torque as tau_eq. Partial
    feedback linearization (Chen 2007 eq. (5)) is an invertible feedback, so the rank is the
    same for the system (6) with accelerations as inputs.
    """
    require_equilibrium(model, x, "linear")
    A, B = equilibrium_linearization(model, x[: model.n])
    return linear_controllability(A, B, rtol)


def equilibrium_linearization(model: ArmModel, q: Array) -> tuple[Array, Array]:
    """(A, B) of Chen 2007 eq. (3) (torque inputs) at the equilibrium (q, 0), in closed form.

    At rest with the holding torque, tau - C - G = 0, so the derivative of M^-1 multiplies
    zero and the Coriolis terms are quadratic in dq: only gravity and friction survive,

        A = [[0, I], [-M^-1 dG/dq, -M^-1 F]],   B = [[0], [M^-1 E_a]],
        dG/dq = -S^T diag(beta_j cos phi_j) S   (G = S^T (-beta_j sin phi_j), phi = S q).

    Equal to ``ArmModel.linearize`` (complex step) to rounding -- tested -- at a fraction of
    the cost. The caller checks that q is an equilibrium.
    """
    n = model.n
    c = model.coefficients
    chain = np.tril(np.ones((n, n)))
    phi = np.cumsum(q)
    d_gravity = -(chain.T * (c.beta * np.cos(phi))) @ chain
    inverse = np.linalg.inv(model.mass_matrix(q))
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -inverse @ d_gravity
    a[n:, n:] = -inverse * c.friction
    b = np.zeros((2 * n, len(model.active_joints)))
    b[n:, :] = inverse[:, model.active_index]
    return a, b
