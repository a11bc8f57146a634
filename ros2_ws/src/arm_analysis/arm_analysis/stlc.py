"""Nonlinear local controllability of the partially feedback-linearized arm (Chen 2007 sec. 3).

At an equilibrium x0 of the system (6) this module evaluates the Lyndon-basis Lie brackets up
to a depth (exact, see ``lie``), their rank (the accessibility rank), the paper's strong-
accessibility condition (7), and Sussmann's sufficient condition for small-time local
controllability (STLC): a bracket B is *bad* when f occurs an odd number of times and every g_i
an even number of times (delta^0(B) odd, delta^i(B) even), *good* otherwise; the system is STLC
at x0 if the brackets span T_x0 M and every bad bracket is a linear combination of good
brackets of lower degree (Sussmann 1987, Thm. 7.3, theta = 1; the paper's refs. [13]-[17]).

The condition depends on the input basis. For the arms here the degree-3 bad brackets
[g_i, [f, g_i]] are never combinations of lower-degree brackets in the basis u = (ddq_a), so the
condition *as the paper states it* cannot be met; the paper's proof argues instead that the bad
brackets are multiples of the good [g1, [f, g2]]. What does hold, and is implemented here, is
the second-order test (a change of input basis u = W v): the symmetric quadratic form

    Q(u) = sum_ij u_i u_j [g_i, [f, g_j]](x0)   modulo span{g_i(x0), [f, g_i](x0)}

is, for one passive joint, a scalar form on R^m. If it is indefinite there is a basis W of
isotropic vectors (Q(w_k) = 0 modulo the lower span): in the inputs v every degree-3 bad
bracket is neutralized, and if the brackets up to degree 4 span T_x0 M (no bad brackets have
degree 4) Sussmann's condition holds, so the system is STLC. If Q is definite modulo the
linearization's controllable subspace the system is not STLC (second-order necessary
condition: Sussmann 1983 for one input, Hirschorn & Lewis 2002 for several) -- this goes beyond
the paper, which does not examine the sign of the form.

A certificate of *not* STLC that needs no bracket depth: with no gravity and joint 1 passive,
q1 is cyclic (M does not depend on q1), so the momentum p1 = (M(q) dq)_1 is conserved for every
input; the reachable set lies in {p1 = p1(x0)} and the system is not even accessible. Every
bracket is tangent to that level set, which is checked numerically and reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from arm_model import ArmModel
from numpy.typing import NDArray

from . import lie
from .errors import QueryError
from .linear import (
    DEFAULT_RTOL,
    LinearControllability,
    controllability_matrix,
    equilibrium_linearization,
    numerical_rank,
)
from .models import require_equilibrium

Array = NDArray[np.floating[Any]]

DEFAULT_DEPTH = 4
STLC = "stlc"
NOT_STLC = "not_stlc"
INCONCLUSIVE = "inconclusive"


def is_bad(letters: tuple[int, ...]) -> bool:
    """Sussmann's bad bracket: delta^0 odd and every delta^i (i >= 1) even (Chen 2007 sec. 3.3)."""
    return letters[0] % 2 == 1 and all(d % 2 == 0 for d in letters[1:])


@dataclass(frozen=True)
class BracketValue:
    """One bracket, its letter counts (delta^0, delta^1, ...) and its value at x."""

    name: str
    letters: tuple[int, ...]
    value: tuple[float, ...]
    zero_by_homogeneity: bool = False   # not evaluated: vanishes at rest (see homogeneous_zero)

    @property
    def degree(self) -> int:
        return sum(self.letters)

    @property
    def bad(self) -> bool:
        return is_bad(self.letters)

    @property
    def norm(self) -> float:
        return float(np.linalg.norm(self.value))

    def to_dict(self) -> dict[str, Any]:
        return {"bracket": self.name, "letters": list(self.letters), "degree": self.degree,
                "kind": "bad" if self.bad else "good", "value": list(self.value),
                "zero_by_homogeneity": self.zero_by_homogeneity}


def _orthonormal_span(vectors: Array, tolerance: float) -> Array:
    """Rows: an orthonormal basis of the span of the rows of ``vectors`` (SVD, threshold)."""
    if vectors.shape[0] == 0:
        return np.zeros((0, vectors.shape[-1]))
    _, sv, vt = np.linalg.svd(vectors, full_matrices=False)
    return vt[sv > tolerance]


def _residual(vector: Array, basis: Array) -> Array:
    """The component of ``vector`` orthogonal to the row span of ``basis``."""
    return vector - basis.T @ (basis @ vector)


@dataclass(frozen=True)
class SussmannCheck:
    """Sussmann's sufficient condition in one input basis (columns of ``input_basis``)."""

    holds: bool
    full_rank_degree: int | None       # smallest degree at which good brackets span T_x M
    neutralized: tuple[str, ...]       # nonzero bad brackets that are lower-degree combinations
    unneutralized: tuple[str, ...]     # nonzero bad brackets that are not
    input_basis: tuple[tuple[float, ...], ...]

    def to_dict(self) -> dict[str, Any]:
        return {"holds": self.holds, "full_rank_degree": self.full_rank_degree,
                "neutralized_bad_brackets": list(self.neutralized),
                "unneutralized_bad_brackets": list(self.unneutralized),
                "input_basis_columns": [list(c) for c in self.input_basis]}


def sussmann_check(brackets: list[BracketValue], dimension: int, tolerance: float,
                   input_basis: Array | None = None) -> SussmannCheck:
    """Chen 2007 sec. 3.3 (Sussmann/Bianchini-Stefani): every bad bracket must be a linear
    combination of good brackets of lower degree, and the good brackets must span.

    Complete for the given brackets: bad brackets of higher degree than the one at which the
    good brackets first span are combinations of lower-degree good brackets automatically.
    """
    degrees = sorted({b.degree for b in brackets})
    good = [b for b in brackets if not b.bad]
    full_rank_degree = None
    for d in degrees:
        rows = np.array([b.value for b in good if b.degree <= d]).reshape(-1, dimension)
        if _orthonormal_span(rows, tolerance).shape[0] == dimension:
            full_rank_degree = d
            break
    limit = full_rank_degree if full_rank_degree is not None else max(degrees)
    neutralized, unneutralized = [], []
    for b in brackets:
        if not b.bad or b.degree > limit or b.norm <= tolerance:
            continue
        rows = np.array([g.value for g in good if g.degree < b.degree]).reshape(-1, dimension)
        basis = _orthonormal_span(rows, tolerance)
        if np.linalg.norm(_residual(np.array(b.value), basis)) <= tolerance:
            neutralized.append(b.name)
        else:
            unneutralized.append(b.name)
    m = len(brackets[0].letters) - 1 if brackets else 0
    w = np.eye(m) if input_basis is None else input_basis
    return SussmannCheck(full_rank_degree is not None and not unneutralized, full_rank_degree,
                         tuple(neutralized), tuple(unneutralized),
                         tuple(tuple(float(v) for v in col) for col in w.T))


@dataclass(frozen=True)
class StrongAccessibility:
    """Chen 2007 condition (7): dim span{X(x0) : X in G_2 u ... u G_k*} = n - m."""

    k_star: int
    dimension: int
    required: int
    brackets: tuple[BracketValue, ...]

    @property
    def holds(self) -> bool:
        return self.dimension == self.required

    def to_dict(self) -> dict[str, Any]:
        return {"k_star": self.k_star, "dimension": self.dimension, "required": self.required,
                "holds": self.holds, "brackets": [b.to_dict() for b in self.brackets]}


def g_sets(m: int, k_star: int) -> dict[int, list[lie.Bracket]]:
    """Chen 2007 sec. 3.3: G_1 = {g_i}, G_k = {[X, [f, Y]] : X in G_i, Y in G_j, i + j = k}."""
    sets: dict[int, list[lie.Bracket]] = {1: list(range(1, m + 1))}
    for k in range(2, k_star + 1):
        sets[k] = [(x, (0, y)) for i in range(1, k) for x in sets[i] for y in sets[k - i]]
    return sets


@dataclass(frozen=True)
class SecondOrderTest:
    """The quadratic form Q(u) = sum u_i u_j [g_i, [f, g_j]](x0) modulo lower brackets."""

    matrix: tuple[tuple[float, ...], ...]      # m x m, along the one quotient direction
    eigenvalues: tuple[float, ...]
    quotient_dimension: int                     # modulo span{g_i, [f, g_i]}
    classification: str                         # indefinite/definite/semidefinite/zero/...
    isotropic_basis: tuple[tuple[float, ...], ...] | None
    definite_modulo_linear: bool                # definite modulo the controllable subspace

    def to_dict(self) -> dict[str, Any]:
        return {"matrix": [list(r) for r in self.matrix], "eigenvalues": list(self.eigenvalues),
                "quotient_dimension": self.quotient_dimension,
                "classification": self.classification,
                "isotropic_basis_columns": (None if self.isotropic_basis is None
                                            else [list(c) for c in self.isotropic_basis]),
                "definite_modulo_linear": self.definite_modulo_linear}


def _classify(eigenvalues: Array, rtol: float) -> str:
    scale = float(np.max(np.abs(eigenvalues))) if eigenvalues.size else 0.0
    if scale == 0.0:
        return "zero"
    positive = eigenvalues > rtol * scale
    negative = eigenvalues < -rtol * scale
    if positive.any() and negative.any():
        return "indefinite"
    if positive.all() or negative.all():
        return "definite"
    return "semidefinite"


def isotropic_basis(form: Array, rtol: float = 1e-9) -> Array:
    """Columns w_k, a basis of R^m with w_k^T form w_k = 0, for an indefinite symmetric form.

    Eigenvectors of zero eigenvalues are isotropic; each other eigenvector is paired with an
    eigenvector of the opposite sign (e_k/sqrt|l_k| + e_o/sqrt|l_o|), and the pair of extreme
    eigenvalues gives two independent ones (+ and -).
    """
    values, vectors = np.linalg.eigh(form)
    scale = float(np.max(np.abs(values)))
    top, bottom = int(np.argmax(values)), int(np.argmin(values))
    if not (values[top] > rtol * scale and values[bottom] < -rtol * scale):
        raise QueryError("isotropic_basis needs an indefinite form")
    columns = []
    for k, value in enumerate(values):
        e = vectors[:, k]
        if abs(value) <= rtol * scale:
            w = e
        elif k == bottom:
            w = vectors[:, top] / np.sqrt(values[top]) - e / np.sqrt(-value)
        elif value > 0:
            w = e / np.sqrt(value) + vectors[:, bottom] / np.sqrt(-values[bottom])
        else:
            w = e / np.sqrt(-value) + vectors[:, top] / np.sqrt(values[top])
        columns.append(w / np.linalg.norm(w))
    return np.array(columns).T


def second_order_test(q_values: Array, lower_span: Array, linear_span: Array,
                      tolerance: float, rtol: float) -> SecondOrderTest:
    """Classify Q (Chen 2007 Theorem 1's beta_1, beta_2, beta_3 for m = 2; see module doc).

    ``q_values`` has shape (m, m, n): [g_i, [f, g_j]](x0). ``lower_span`` and ``linear_span``
    are orthonormal rows of span{g_i, [f, g_i]} and of the controllable subspace.
    """
    m = q_values.shape[0]
    sym = 0.5 * (q_values + q_values.transpose(1, 0, 2))
    projected = sym - np.einsum("ijk,lk,lm->ijm", sym, lower_span, lower_span)
    quotient = _orthonormal_span(projected.reshape(m * m, -1), tolerance)
    projected_linear = sym - np.einsum("ijk,lk,lm->ijm", sym, linear_span, linear_span)
    quotient_linear = _orthonormal_span(projected_linear.reshape(m * m, -1), tolerance)
    definite_linear = False
    for direction in quotient_linear:
        values = np.linalg.eigvalsh(projected_linear @ direction)
        definite_linear |= _classify(values, rtol) == "definite"
    if quotient.shape[0] == 0:
        return SecondOrderTest(tuple(tuple(0.0 for _ in range(m)) for _ in range(m)),
                               tuple(0.0 for _ in range(m)), 0, "zero", None, definite_linear)
    if quotient.shape[0] > 1:
        return SecondOrderTest((), (), quotient.shape[0], "vector-valued", None, definite_linear)
    # Orient the one quotient direction so that the largest |entry| of the form is positive.
    form = projected @ quotient[0]
    form *= np.sign(form.flat[np.argmax(np.abs(form))])
    values = np.linalg.eigvalsh(form)
    kind = _classify(values, rtol)
    basis = isotropic_basis(form) if kind == "indefinite" else None
    return SecondOrderTest(tuple(tuple(float(v) for v in row) for row in form),
                           tuple(float(v) for v in values), 1, kind,
                           None if basis is None else tuple(tuple(float(v) for v in c)
                                                            for c in basis.T),
                           definite_linear)


@dataclass(frozen=True)
class AccessibilityResult:
    """The Lyndon brackets up to ``depth`` at x and the dimension of their span."""

    state: tuple[float, ...]
    depth: int
    rank: int
    state_dimension: int
    tolerance: float
    brackets: tuple[BracketValue, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"state": list(self.state), "depth": self.depth, "rank": self.rank,
                "state_dimension": self.state_dimension, "tolerance": self.tolerance,
                "brackets": [b.to_dict() for b in self.brackets]}


def check_depth(depth: int) -> int:
    if isinstance(depth, bool) or not isinstance(depth, int) or not 2 <= depth <= lie.MAX_DEPTH:
        raise QueryError(f"depth must be an integer in [2, {lie.MAX_DEPTH}] (got {depth!r})")
    return depth


def homogeneous_zero(model: ArmModel, x: Array, letters: tuple[int, ...]) -> bool:
    """True when a bracket with these letter counts vanishes at x by homogeneity alone.

    With no gravity and no passive friction the drift acceleration is quadratic in dq, so f
    is homogeneous of degree 1 and g_i of degree -1 (position part of degree k, velocity part
    of degree k + 1 in dq; brackets add degrees). At dq = 0 a bracket of degree
    k = delta^0 - sum delta^i can be nonzero only for k = 0 (position directions) or k = -1
    (velocity directions) -- the paper's two bracket classes. Such brackets are reported as
    zero without being differentiated (the cold query then compiles fewer expressions).
    """
    n = model.n
    homogeneous = (model.params.gravity == 0.0
                   and not np.any(model.coefficients.friction[model.passive_index]))
    degree = letters[0] - sum(letters[1:])
    return bool(homogeneous and not np.any(x[n:]) and degree not in (0, -1))


def _values(model: ArmModel, x: Array, brackets: list[lie.Bracket],
            prune: bool = False) -> list[BracketValue]:
    m = len(model.active_joints)
    letters = [lie.letter_counts(b, m) for b in brackets]
    skip = [prune and homogeneous_zero(model, x, c) for c in letters]
    wanted = [b for b, s in zip(brackets, skip, strict=True) if not s]
    computed = lie.bracket_values(model, x, wanted) if wanted else np.zeros((0, 2 * model.n))
    values = iter(computed)
    zero = tuple(0.0 for _ in range(2 * model.n))
    return [BracketValue(lie.bracket_name(b), c, zero, True) if s
            else BracketValue(lie.bracket_name(b), c, tuple(float(v) for v in next(values)))
            for b, c, s in zip(brackets, letters, skip, strict=True)]


def _rank_tolerance(rows: Array, rtol: float) -> tuple[int, float]:
    sv = np.linalg.svd(rows, compute_uv=False)
    return numerical_rank(sv, rtol)


def accessibility(model: ArmModel, x: Array, depth: int = DEFAULT_DEPTH,
                  rtol: float = DEFAULT_RTOL) -> AccessibilityResult:
    """Accessibility rank at any state x: dim span of the Lyndon brackets of f, g_i up to
    ``depth`` letters (Chen 2007 sec. 3.3, the distribution E and the LARC)."""
    check_depth(depth)
    brackets = _values(model, x, list(lie.lyndon_brackets(len(model.active_joints), depth)))
    rank, tolerance = _rank_tolerance(np.array([b.value for b in brackets]), rtol)
    return AccessibilityResult(tuple(float(v) for v in x), depth, rank, 2 * model.n, tolerance,
                               tuple(brackets))


@dataclass(frozen=True)
class StlcResult:
    """Verdict of the STLC test at an equilibrium, with everything it rests on."""

    verdict: str
    reason: str
    accessibility: AccessibilityResult
    strong_accessibility: StrongAccessibility
    sussmann: SussmannCheck
    sussmann_transformed: SussmannCheck | None
    second_order: SecondOrderTest
    linear_rank: int
    invariant: dict[str, Any] | None = field(default=None)
    paper_condition: dict[str, Any] | None = field(default=None)

    @property
    def accessibility_rank(self) -> int:
        return self.accessibility.rank

    def to_dict(self) -> dict[str, Any]:
        return {"verdict": self.verdict, "reason": self.reason,
                "accessibility": self.accessibility.to_dict(),
                "strong_accessibility_condition_7": self.strong_accessibility.to_dict(),
                "sussmann_given_basis": self.sussmann.to_dict(),
                "sussmann_isotropic_basis": (None if self.sussmann_transformed is None
                                             else self.sussmann_transformed.to_dict()),
                "second_order_form": self.second_order.to_dict(),
                "linear_rank": self.linear_rank, "conserved_momentum": self.invariant,
                "paper_condition_theorem_1": self.paper_condition}


def _momentum_invariant(model: ArmModel, x: Array, brackets: list[BracketValue],
                        tolerance: float) -> dict[str, Any] | None:
    """With g = 0, joint 1 passive and no friction on it, p1 = (M dq)_1 is a first integral
    (q1 is cyclic). Its differential at x = (q, 0) is (0, M(q)_1); report how far every
    bracket is from tangent to the level set (it must be 0 to rounding)."""
    if (model.params.gravity != 0.0 or 0 not in model.passive_index
            or model.coefficients.friction[0] != 0.0):
        return None
    n = model.n
    row = model.mass_matrix(x[:n])[0]
    # d p1 = (dq^T dM_1/dq, M_1): the first block vanishes at rest.
    differential = np.concatenate([np.zeros(n), row])
    worst = max(abs(float(differential @ np.array(b.value))) for b in brackets)
    return {"quantity": "p1 = (M(q) dq)_1 (joint 1 passive, no gravity: q1 is cyclic)",
            "max_abs_dp1_on_brackets": worst, "tolerance": tolerance,
            "all_brackets_tangent": worst <= tolerance}


def stlc_test(model: ArmModel, x: Array, depth: int = DEFAULT_DEPTH,
              rtol: float = DEFAULT_RTOL,
              linear: LinearControllability | None = None) -> StlcResult:
    """STLC verdict of the system (6) at the equilibrium x (Chen 2007 sec. 3.3, Theorem 1).

    Verdict order: linearization controllable -> stlc; conserved momentum -> not_stlc;
    second-order form definite modulo the controllable subspace -> not_stlc; accessibility
    rank < 2N up to ``depth`` -> inconclusive; Sussmann in the given inputs -> stlc;
    Sussmann in an isotropic input basis -> stlc; otherwise inconclusive (reason given).
    """
    check_depth(depth)
    require_equilibrium(model, x, "stlc")
    n = 2 * model.n
    m = len(model.active_joints)
    k_star = (depth + 1) // 2
    gs = g_sets(m, k_star)
    g_extra = [b for k in range(2, k_star + 1) for b in gs[k]]
    lyndon = list(lie.lyndon_brackets(m, depth))
    values = _values(model, x, lyndon + g_extra, prune=True)
    brackets, extra = values[: len(lyndon)], values[len(lyndon):]
    rows = np.array([b.value for b in brackets])
    rank, tolerance = _rank_tolerance(rows, rtol)
    access = AccessibilityResult(tuple(float(v) for v in x), depth, rank, n, tolerance,
                                 tuple(brackets))
    g_rank = (_rank_tolerance(np.array([b.value for b in extra]), rtol)[0]
              if np.abs([b.value for b in extra]).max() > tolerance else 0)
    strong = StrongAccessibility(k_star, g_rank, model.n - m, tuple(extra[: m * m]))
    A, B = equilibrium_linearization(model, x[: model.n])
    ctrb = controllability_matrix(A, B)
    if linear is None:
        linear_rank, lin_tol = numerical_rank(np.linalg.svd(ctrb, compute_uv=False), rtol)
    else:
        linear_rank, lin_tol = linear.rank, linear.tolerance
    linear_span = _orthonormal_span(ctrb.T, lin_tol)
    # span{g_i, [f, g_i]}: the brackets with one g and at most one f.
    lower = np.array([b.value for b in brackets
                      if sum(b.letters[1:]) == 1 and b.letters[0] <= 1])
    lower_span = _orthonormal_span(lower, tolerance)
    q_values = np.array([b.value for b in extra[: m * m]]).reshape(m, m, n)
    second = second_order_test(q_values, lower_span, linear_span, tolerance, 1e-9)
    sussmann = sussmann_check(brackets, n, tolerance)
    transformed = None
    invariant = _momentum_invariant(model, x, brackets, tolerance)

    if linear_rank == n:
        verdict, reason = STLC, (f"the linearization is controllable (Kalman rank {n}), which "
                                 "is sufficient for STLC")
    elif invariant is not None:
        verdict, reason = NOT_STLC, (
            "joint 1 is passive and there is no gravity: q1 is cyclic, so the momentum "
            "p1 = (M dq)_1 is conserved for every input and the reachable set lies in one "
            f"level set (every bracket is tangent to it: max |dp1.X| = "
            f"{invariant['max_abs_dp1_on_brackets']:.1e}); accessibility rank {rank} < {n}")
    elif second.definite_modulo_linear:
        verdict, reason = NOT_STLC, (
            "the second-order form sum u_i u_j [g_i,[f,g_j]] is definite modulo the "
            "linearization's controllable subspace (second-order necessary condition fails)")
    elif rank < n:
        verdict, reason = INCONCLUSIVE, (
            f"accessibility rank {rank} < {n} with brackets up to depth {depth}: the Lie "
            "algebra rank condition (necessary for STLC) is not shown; deeper brackets may "
            "raise the rank")
    elif sussmann.holds:
        verdict, reason = STLC, ("Sussmann's condition holds in the given inputs: every bad "
                                 "bracket is a combination of lower-degree good brackets")
    else:
        verdict, reason = INCONCLUSIVE, (
            f"brackets span ({rank} = {n}) but bad bracket(s) "
            f"{', '.join(sussmann.unneutralized)} are not combinations of lower-degree good "
            f"brackets, and the second-order form is {second.classification}")
        if second.isotropic_basis is not None:
            w = np.array(second.isotropic_basis).T
            transformed = _sussmann_in_basis(brackets, q_values, w, lower_span, n, tolerance)
            if transformed.holds:
                verdict, reason = STLC, (
                    "brackets span and the second-order form is indefinite: in the input "
                    "basis u = W v of isotropic vectors every bad bracket of degree <= "
                    f"{transformed.full_rank_degree} is a combination of lower-degree good "
                    "brackets (Sussmann's condition)")
            else:
                reason += ("; in the isotropic input basis the brackets of degree <= 4 do not "
                           "span, so bad brackets of degree >= 5 would have to be checked")
    return StlcResult(verdict, reason, access, strong, sussmann, transformed, second,
                      linear_rank, invariant, paper_condition(list(extra), tolerance))


def paper_condition(g_brackets: list[BracketValue], tolerance: float) -> dict[str, Any]:
    """The argument of Chen 2007's proof of Theorem 1, reported beside the verdict (not used
    for it): condition (7) holds and every bad bracket of G is a combination of the good
    brackets of G at x^e (for m = 2: [g_i,[f,g_i]] are multiples of [g1,[f,g2]], i.e.
    beta_1 != 0). Sussmann's condition asks for *lower-degree* good brackets instead."""
    good = np.array([b.value for b in g_brackets if not b.bad]).reshape(
        -1, len(g_brackets[0].value) if g_brackets else 0)
    basis = _orthonormal_span(good, tolerance)
    bad = [b for b in g_brackets if b.bad and b.norm > tolerance]
    combinations = all(np.linalg.norm(_residual(np.array(b.value), basis)) <= tolerance
                       for b in bad)
    holds = basis.shape[0] > 0 and combinations
    return {"holds": bool(holds), "good_G_span_dimension": int(basis.shape[0]),
            "bad_G_brackets_nonzero": [b.name for b in bad],
            "note": "the paper's argument; not Sussmann's condition (see stlc module doc)"}


def _sussmann_in_basis(brackets: list[BracketValue], q_values: Array, w: Array,
                       lower_span: Array, n: int, tolerance: float) -> SussmannCheck:
    """Sussmann's condition in the inputs v with u = W v, through degree 4.

    Brackets are multilinear in the g's, so the degree-3 bad brackets in the new basis are
    Q(w_k) = sum_ij W_ik W_jk [g_i,[f,g_j]]; all other brackets of degree <= 4 are good in
    either basis and their span (per letter-count class of f) does not depend on the basis.
    """
    neutralized, unneutralized = [], []
    for k in range(w.shape[1]):
        value = np.einsum("i,j,ijn->n", w[:, k], w[:, k], q_values)
        name = f"[v{k + 1}, [f, v{k + 1}]]"
        if np.linalg.norm(_residual(value, lower_span)) <= tolerance:
            neutralized.append(name)
        else:
            unneutralized.append(name)
    low = np.array([b.value for b in brackets if b.degree <= 4])
    full = _orthonormal_span(low, tolerance).shape[0] == n
    return SussmannCheck(full and not unneutralized, 4 if full else None, tuple(neutralized),
                         tuple(unneutralized), tuple(tuple(float(v) for v in c) for c in w.T))
