"""Exact Lie brackets of the partially feedback-linearized arm (Chen 2007 eqs. (4)-(6)).

With the active joint accelerations as inputs (partial feedback linearization, eq. (5)) the
passive accelerations follow from the passive rows of the dynamics (4):

    ddq_a = u,   ddq_p = J(q) u + R(q, dq),   J = -D_pp^-1 D_pa,   R = -D_pp^-1 b_p(q, dq),

and with x = (q, dq) the system is control-affine, eq. (6):

    dx/dt = f(x) + sum_i g_i(x) u_i,   f = (dq, 0_a, R),   g_i = (0, e_i, J_i).

b_p holds the Coriolis/centrifugal terms, gravity (when on) and viscous friction of the passive
joints. Everything is built symbolically (sympy) with the chain coefficients a_jk, beta_j and
the passive friction as *symbols*, so one symbolic system serves every parameter set of the
same shape: it is cached per (N, passive placement, gravity on/off). Brackets are computed by
exact symbolic differentiation and evaluated through ``lambdify`` (numpy, common
subexpressions shared); no finite differences anywhere.

Bracket convention (the paper's: [f, g1] = (-1, 0, -J1, 0, 0, *) in its proof of Theorem 1):

    [X, Y](x) = DY(x) X(x) - DX(x) Y(x).

Brackets are named by words over the letters f, g1, ..., gm. The spanning set used is the
Lyndon basis of the free Lie algebra (every Lie polynomial in f, g_i of a given length is a
combination of Lyndon brackets with the same letter counts), so the accessibility rank up to
a length and Sussmann's condition, which depends on letter counts only, are checked completely.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import sympy as sp
from arm_model import ArmModel
from numpy.typing import NDArray

Array = NDArray[np.floating[Any]]

# A bracket: a letter index (0 = f, i = g_i) or a pair (left, right) meaning [left, right].
Bracket = int | tuple["Bracket", "Bracket"]

MAX_DEPTH = 6


def lyndon_words(alphabet_size: int, max_length: int) -> list[tuple[int, ...]]:
    """All Lyndon words over {0..alphabet_size-1} up to ``max_length``, by length then
    lexicographically (Duval's generation algorithm)."""
    words: list[tuple[int, ...]] = []
    word = [-1]
    while word:
        word[-1] += 1
        words.append(tuple(word))
        m = len(word)
        while len(word) < max_length:
            word.append(word[len(word) - m])
        while word and word[-1] == alphabet_size - 1:
            word.pop()
    return sorted(words, key=lambda w: (len(w), w))


def standard_bracketing(word: tuple[int, ...]) -> Bracket:
    """The Lyndon bracket of a Lyndon word: w = u v with v the longest proper Lyndon suffix,
    b(w) = [b(u), b(v)]."""
    if len(word) == 1:
        return word[0]
    for split in range(1, len(word)):
        suffix = word[split:]
        if _is_lyndon(suffix):
            return (standard_bracketing(word[:split]), standard_bracketing(suffix))
    raise AssertionError(f"{word} has no proper Lyndon suffix")  # unreachable for Lyndon words


def _is_lyndon(word: tuple[int, ...]) -> bool:
    return all(word < word[i:] for i in range(1, len(word)))


def bracket_name(bracket: Bracket) -> str:
    """'f', 'g1', '[g1, [f, g2]]', ..."""
    if isinstance(bracket, int):
        return "f" if bracket == 0 else f"g{bracket}"
    return f"[{bracket_name(bracket[0])}, {bracket_name(bracket[1])}]"


def letter_counts(bracket: Bracket, m: int) -> tuple[int, ...]:
    """(delta^0, delta^1, ..., delta^m): how often f, g_1, ..., g_m occur (Chen 2007 sec. 3.3)."""
    counts = [0] * (m + 1)

    def walk(b: Bracket) -> None:
        if isinstance(b, int):
            counts[b] += 1
        else:
            walk(b[0])
            walk(b[1])

    walk(bracket)
    return tuple(counts)


@dataclass(frozen=True)
class SystemShape:
    """What the symbolic system depends on: the cache key."""

    n: int
    passive: tuple[int, ...]     # 0-based passive joint indices, sorted
    gravity: bool


class SymbolicPflSystem:
    """The control-affine system (6) of an N-link chain with given passive joints, symbolic in
    the state and the chain coefficients. Use ``pfl_system(shape)`` (cached) to get one."""

    def __init__(self, shape: SystemShape) -> None:
        self.shape = shape
        n = shape.n
        passive = list(shape.passive)
        active = [j for j in range(n) if j not in passive]
        self.m = len(active)
        self.q = sp.symbols(f"q1:{n + 1}", real=True)
        self.dq = sp.symbols(f"dq1:{n + 1}", real=True)
        self.state = sp.Matrix([*self.q, *self.dq])
        kinetic = {}
        for j in range(n):
            for k in range(j, n):
                kinetic[j, k] = kinetic[k, j] = sp.Symbol(f"a{j + 1}_{k + 1}")
        self.kinetic_symbols = [kinetic[j, k] for j in range(n) for k in range(j, n)]
        self.gravity_symbols = (list(sp.symbols(f"beta1:{n + 1}"))
                                if shape.gravity else [])
        self.friction_symbols = [sp.Symbol(f"c{j + 1}") for j in passive]
        phi = [sum(self.q[: j + 1]) for j in range(n)]
        dphi = [sum(self.dq[: j + 1]) for j in range(n)]
        # Chain form of the dynamics (see arm_model.rigid): M = S^T H S, b = S^T (c + dP/dphi).
        H = sp.Matrix(n, n, lambda j, k: kinetic[j, k] * sp.cos(phi[j] - phi[k]))
        S = sp.Matrix(n, n, lambda i, j: 1 if i >= j else 0)
        D = S.T * H * S
        centrifugal = sp.Matrix([sum(kinetic[j, k] * sp.sin(phi[j] - phi[k]) * dphi[k] ** 2
                                     for k in range(n)) for j in range(n)])
        gravity = (sp.Matrix([-self.gravity_symbols[j] * sp.sin(phi[j]) for j in range(n)])
                   if shape.gravity else sp.zeros(n, 1))
        bias = S.T * (centrifugal + gravity)
        d_pp = D.extract(passive, passive)
        d_pa = D.extract(passive, active)
        b_p = bias.extract(passive, [0]) + sp.Matrix(
            [c * self.dq[j] for c, j in zip(self.friction_symbols, passive, strict=True)])
        self._numeric_functions: dict[str, Callable[..., Any]] = {}
        if len(passive) > 1:
            d_pp_inv = d_pp.inv(method="ADJ")
        else:
            d_pp_inv = sp.Matrix([[self._reciprocal(d_pp[0, 0])]])
        J = -d_pp_inv * d_pa                      # Chen 2007 eq. (5)
        R = -d_pp_inv * b_p
        drift_acc = [sp.Integer(0)] * n
        for row, j in enumerate(passive):
            drift_acc[j] = R[row]
        self.fields: list[sp.Matrix] = [sp.Matrix([*self.dq, *drift_acc])]
        for col, j in enumerate(active):
            acc = [sp.Integer(0)] * n
            acc[j] = sp.Integer(1)
            for row, p in enumerate(passive):
                acc[p] = J[row, col]
            self.fields.append(sp.Matrix([*([sp.Integer(0)] * n), *acc]))
        self._expressions: dict[Bracket, sp.Matrix] = {}
        self._evaluators: dict[tuple[Bracket, ...], Callable[..., Any]] = {}

    def _reciprocal(self, expression: sp.Expr) -> sp.Expr:
        """1/expression as an opaque function W(q, params) whose derivative is
        -W^2 d(expression): differentiating it never nests quotients, which keeps the bracket
        expressions (and the cold compile time) small. Numerically W = 1/expression."""
        arguments = sorted(expression.free_symbols, key=lambda v: v.name)
        name = "inverse_passive_inertia"

        def fdiff(this: sp.Function, argindex: int = 1) -> sp.Expr:
            variable = arguments[argindex - 1]
            return -this**2 * sp.diff(expression, variable)

        reciprocal = type(name, (sp.Function,), {"fdiff": fdiff})
        self._numeric_functions[name] = sp.lambdify(arguments, 1 / expression, "numpy")
        return reciprocal(*arguments)

    @property
    def parameter_symbols(self) -> list[sp.Symbol]:
        return [*self.kinetic_symbols, *self.gravity_symbols, *self.friction_symbols]

    def parameters_of(self, model: ArmModel) -> Array:
        """The numeric values of ``parameter_symbols`` for a model of this shape."""
        c = model.coefficients
        n = self.shape.n
        values = [c.a[j, k] for j in range(n) for k in range(j, n)]
        if self.shape.gravity:
            values += list(c.beta)
        values += [c.friction[j] for j in self.shape.passive]
        return np.asarray(values, dtype=float)

    def expression(self, bracket: Bracket) -> sp.Matrix:
        """The symbolic vector field of a bracket, [X, Y] = DY X - DX Y (the convention of
        Chen 2007's proof of Theorem 1, sec. 3.3); memoized, sub-brackets shared."""
        if bracket in self._expressions:
            return self._expressions[bracket]
        if isinstance(bracket, int):
            value = self.fields[bracket]
        else:
            x = self.expression(bracket[0])
            y = self.expression(bracket[1])
            value = self._directional(y, x) - self._directional(x, y)
        self._expressions[bracket] = value
        return value

    def _directional(self, field: sp.Matrix, direction: sp.Matrix) -> sp.Matrix:
        """D(field) . direction, differentiating only along the nonzero direction entries
        (the input fields have no position components, so half the derivatives are skipped)."""
        terms: list[list[sp.Expr]] = [[] for _ in range(field.rows)]
        for k, weight in enumerate(direction):
            if weight == 0:
                continue
            variable = self.state[k]
            for row, entry in enumerate(field):
                if entry.has(variable):
                    terms[row].append(weight * sp.diff(entry, variable))
        return sp.Matrix([sp.Add(*t) for t in terms])

    def evaluator(self, brackets: Sequence[Bracket]) -> Callable[[Array, Array], Array]:
        """A numeric function (x, params) -> values of shape (..., len(brackets), 2N).

        x may carry leading batch axes; one lambdified function per bracket tuple (cached).
        """
        key = tuple(brackets)
        if key not in self._evaluators:
            components = [e for b in key for e in self.expression(b)]
            self._evaluators[key] = sp.lambdify(
                [list(self.state), self.parameter_symbols], components,
                modules=[self._numeric_functions, "numpy"], cse=True)
        raw = self._evaluators[key]
        size = 2 * self.shape.n

        def evaluate(x: Array, params: Array) -> Array:
            xs = np.asarray(x, dtype=float)
            columns = raw(np.moveaxis(xs, -1, 0), params)
            stacked = np.stack(np.broadcast_arrays(*columns, np.empty(xs.shape[:-1])), axis=-1)
            return stacked[..., : len(key) * size].reshape(*xs.shape[:-1], len(key), size)

        return evaluate


@lru_cache(maxsize=32)
def pfl_system(shape: SystemShape) -> SymbolicPflSystem:
    """The cached symbolic system for a shape (N, passive joints, gravity)."""
    return SymbolicPflSystem(shape)


def shape_of(model: ArmModel) -> SystemShape:
    return SystemShape(model.n, tuple(int(j) for j in model.passive_index),
                       model.params.gravity != 0.0)


@lru_cache(maxsize=16)
def lyndon_brackets(m: int, depth: int) -> tuple[Bracket, ...]:
    """The Lyndon basis brackets in f, g_1..g_m up to ``depth`` letters (f is letter 0)."""
    return tuple(standard_bracketing(w) for w in lyndon_words(m + 1, depth))


def bracket_values(model: ArmModel, x: Array, brackets: Sequence[Bracket]) -> Array:
    """Values of the given brackets of the model's system (6) at x (shape (..., 2N)):
    shape (..., len(brackets), 2N). Exact (symbolic derivatives), cached per shape."""
    system = pfl_system(shape_of(model))
    return system.evaluator(brackets)(x, system.parameters_of(model))
