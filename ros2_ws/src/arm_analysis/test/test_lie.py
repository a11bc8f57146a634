"""Lie brackets of the PFL system (Chen 2007 eqs. (5)-(6)) against an independent numeric
evaluation built directly on arm_model's dynamics (complex-step directional derivatives)."""

from collections.abc import Callable

import numpy as np
import pytest
from arm_analysis import lie
from arm_analysis.models import build_model
from arm_model import ArmModel, rigid

Field = Callable[[np.ndarray], np.ndarray]
STEP = 1e-30


def numeric_fields(model: ArmModel) -> list[Field]:
    """f, g_1..g_m of eq. (6) from the numeric mass matrix and bias (complex-safe)."""
    n, c = model.n, model.coefficients
    p, a = model.passive_index, model.active_index

    def parts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, dq = x[:n], x[n:]
        D = rigid.mass_matrix(c, q)
        b = rigid.coriolis(c, q, dq) + rigid.gravity(c, q) + c.friction * dq
        inv = np.linalg.inv(D[np.ix_(p, p)])
        return -inv @ D[np.ix_(p, a)], -inv @ b[p], dq

    def drift(x: np.ndarray) -> np.ndarray:
        _, R, dq = parts(x)
        acc = np.zeros(n, dtype=x.dtype)
        acc[p] = R
        return np.concatenate([dq, acc])

    def input_field(i: int) -> Field:
        def g(x: np.ndarray) -> np.ndarray:
            J, _, _ = parts(x)
            acc = np.zeros(n, dtype=x.dtype)
            acc[a[i]] = 1.0
            acc[p] = J[:, i]
            return np.concatenate([np.zeros(n, dtype=x.dtype), acc])
        return g

    return [drift] + [input_field(i) for i in range(len(a))]


def complex_step_jvp(field: Field, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.asarray(field(x + 1j * STEP * v).imag / STEP)


def central_jvp(field: Field, x: np.ndarray, v: np.ndarray, h: float = 1e-5) -> np.ndarray:
    return (field(x + h * v) - field(x - h * v)) / (2 * h)


def numeric_bracket(x_field: Field, y_field: Field, exact: bool) -> Field:
    jvp = complex_step_jvp if exact else central_jvp

    def value(x: np.ndarray) -> np.ndarray:
        return jvp(y_field, x, x_field(x).real) - jvp(x_field, x, y_field(x).real)
    return value


CASES = [("chen2007_table1", [1], False), ("chen2007_table1", [2], False),
         ("chen2007_table1", [3], False), ("lai2011_table1", None, True)]


@pytest.mark.parametrize(("preset", "passive", "gravity"), CASES)
def test_depth_two_brackets_match_complex_step(preset: str, passive: list[int] | None,
                                              gravity: bool) -> None:
    model = build_model(preset, passive, gravity)
    f, *gs = numeric_fields(model)
    rng = np.random.default_rng(7)
    brackets: list[lie.Bracket] = [1, 2, (0, 1), (0, 2), (1, 2)]
    for _ in range(3):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)])
        symbolic = lie.bracket_values(model, x, brackets)
        expected = [gs[0](x), gs[1](x), numeric_bracket(f, gs[0], True)(x),
                    numeric_bracket(f, gs[1], True)(x), numeric_bracket(gs[0], gs[1], True)(x)]
        for got, want in zip(symbolic, expected, strict=True):
            np.testing.assert_allclose(got, want.real, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(("preset", "passive", "gravity"), CASES)
def test_depth_three_brackets_match_nested_numeric_derivatives(
        preset: str, passive: list[int] | None, gravity: bool) -> None:
    model = build_model(preset, passive, gravity)
    f, g1, g2 = numeric_fields(model)
    rng = np.random.default_rng(11)
    x = np.concatenate([rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)])
    f_g2 = numeric_bracket(f, g2, True)
    f_g1 = numeric_bracket(f, g1, True)
    expected = [numeric_bracket(g1, f_g2, False)(x), numeric_bracket(g1, f_g1, False)(x),
                numeric_bracket(f, f_g1, False)(x)]
    symbolic = lie.bracket_values(model, x, [(1, (0, 2)), (1, (0, 1)), (0, (0, 1))])
    scale = max(1.0, max(float(np.abs(w).max()) for w in expected))
    for got, want in zip(symbolic, expected, strict=True):
        # Central differences of a complex-step derivative: ~1e-9 accurate, not exact.
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7 * scale)


@pytest.mark.parametrize("passive", [1, 2, 3])
def test_second_order_brackets_at_rest_are_symmetric_products(passive: int) -> None:
    # At dq = 0 with no gravity: [g_j,[f,g_i]] = (0, Dv_i v_j + Dv_j v_i - B(v_i, v_j)), with
    # B the polarization of the quadratic drift acceleration Phi(w) = phi(q, w) (exact).
    model = build_model("chen2007_table1", [passive], False)
    f, *gs = numeric_fields(model)
    n = model.n
    rng = np.random.default_rng(passive)
    q = rng.uniform(-np.pi, np.pi, 3)
    x = np.concatenate([q, np.zeros(3)])

    def v(i: int) -> Callable[[np.ndarray], np.ndarray]:
        return lambda qq: gs[i](np.concatenate([qq, np.zeros(n, dtype=qq.dtype)]))[n:]

    def phi(w: np.ndarray) -> np.ndarray:
        return f(np.concatenate([q, w]))[n:]

    for i in range(2):
        for j in range(2):
            vi, vj = v(i)(q), v(j)(q)
            d_vi = complex_step_jvp(v(i), q, vj)
            d_vj = complex_step_jvp(v(j), q, vi)
            polar = phi(vi + vj) - phi(vi) - phi(vj)
            expected = np.concatenate([np.zeros(n), d_vi + d_vj - polar])
            got = lie.bracket_values(model, x, [(j + 1, (0, i + 1))])[0]
            np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10)


def _witt(alphabet: int, length: int) -> int:
    def mobius(k: int) -> int:
        result, d = 1, 2
        while d * d <= k:
            if k % d == 0:
                k //= d
                if k % d == 0:
                    return 0
                result = -result
            d += 1
        return -result if k > 1 else result
    total = sum(mobius(d) * alphabet ** (length // d) for d in range(1, length + 1)
                if length % d == 0)
    return total // length


def test_lyndon_basis_has_the_dimensions_of_the_free_lie_algebra() -> None:
    words = lie.lyndon_words(3, 5)
    for length in range(1, 6):
        assert sum(len(w) == length for w in words) == _witt(3, length)
