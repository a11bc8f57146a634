"""STLC verdicts of Chen 2007 sec. 3.3 for the horizontal 3R arm and the Lai arm."""

import numpy as np
import pytest
from arm_analysis.errors import NotAnEquilibriumError, QueryError
from arm_analysis.models import build_model
from arm_analysis.stlc import accessibility, is_bad, isotropic_basis, stlc_test


def rest(*q: float) -> np.ndarray:
    return np.concatenate([np.array(q), np.zeros(len(q))])


def test_bad_brackets_follow_sussmann() -> None:
    assert is_bad((1, 2, 0))          # [g1, [f, g1]]
    assert is_bad((1, 0, 0))          # f itself
    assert not is_bad((1, 1, 1))      # [g1, [f, g2]]
    assert not is_bad((2, 2, 0))
    assert not is_bad((0, 1, 0))


@pytest.mark.parametrize("q", [(0.0, 0.5, 0.7), (0.3, -2.0, 1.2), (0.0, 0.5, np.pi / 2)])
def test_joint_3_passive_is_stlc_off_the_singular_set(q: tuple[float, ...]) -> None:
    model = build_model("chen2007_table1", [3], False)
    result = stlc_test(model, rest(*q))
    assert result.verdict == "stlc", result.reason
    assert result.linear_rank == 4
    assert result.accessibility_rank == 6
    assert result.strong_accessibility.holds          # condition (7) with k* = 2
    assert result.second_order.classification == "indefinite"
    # In the paper's input basis the degree-3 bad brackets are *not* neutralized.
    assert not result.sussmann.holds
    assert result.sussmann_transformed is not None and result.sussmann_transformed.holds


def test_joint_3_passive_with_links_1_2_aligned_is_not_decided() -> None:
    model = build_model("chen2007_table1", [3], False)
    result = stlc_test(model, rest(0.0, 0.0, 0.7))
    assert result.verdict == "inconclusive"
    assert result.second_order.classification == "semidefinite"
    # The paper's argument (bad brackets are multiples of [g1,[f,g2]]) would accept it.
    assert result.paper_condition is not None and result.paper_condition["holds"]


@pytest.mark.parametrize("q", [(0.0, 0.5, 0.7), (1.0, 2.5, -1.0)])
def test_joint_2_passive_is_stlc(q: tuple[float, ...]) -> None:
    result = stlc_test(build_model("chen2007_table1", [2], False), rest(*q))
    assert result.verdict == "stlc", result.reason
    assert result.accessibility_rank == 6


@pytest.mark.parametrize("q", [(0.0, 0.5, 0.7), (2.0, -1.0, 2.5)])
def test_joint_1_passive_is_not_stlc_and_g1_f_g2_vanishes(q: tuple[float, ...]) -> None:
    result = stlc_test(build_model("chen2007_table1", [1], False), rest(*q))
    assert result.verdict == "not_stlc"
    values = {b.name: b for b in result.accessibility.brackets}
    assert values["[[f, g2], g1]"].norm < 1e-12          # = -[g1, [f, g2]]
    assert values["[f, g1]"].norm > 0.5                  # the other brackets are not small
    assert not result.strong_accessibility.holds         # condition (7) fails
    assert result.accessibility_rank == 5
    assert result.invariant is not None and result.invariant["all_brackets_tangent"]


def test_joint_1_passive_rank_stays_5_at_depth_5() -> None:
    model = build_model("chen2007_table1", [1], False)
    assert accessibility(model, rest(0.0, 0.5, 0.7), depth=5).rank == 5


def test_lai_upright_is_stlc_through_the_linearization() -> None:
    result = stlc_test(build_model("lai2011_table1", None, True), np.zeros(6))
    assert result.verdict == "stlc"
    assert result.linear_rank == 6


def test_accessibility_rank_off_equilibrium() -> None:
    model = build_model("chen2007_table1", [3], False)
    x = np.array([0.1, 0.5, 0.7, 0.3, -0.2, 0.4])
    assert accessibility(model, x, depth=4).rank == 6


def test_isotropic_basis_is_a_basis_of_null_vectors() -> None:
    form = np.array([[2.0, 1.0, 0.0], [1.0, -3.0, 0.5], [0.0, 0.5, 1.0]])
    w = isotropic_basis(form)
    assert abs(np.linalg.det(w)) > 1e-3
    np.testing.assert_allclose(np.einsum("ik,ij,jk->k", w, form, w), 0.0, atol=1e-12)
    with pytest.raises(QueryError):
        isotropic_basis(np.eye(2))


def test_stlc_needs_an_equilibrium_and_a_valid_depth() -> None:
    model = build_model("chen2007_table1", [3], False)
    with pytest.raises(NotAnEquilibriumError, match="velocities"):
        stlc_test(model, np.array([0.0, 0.5, 0.7, 0.1, 0.0, 0.0]))
    with pytest.raises(QueryError, match="depth"):
        stlc_test(model, rest(0.0, 0.5, 0.7), depth=9)
    gravity = build_model("chen2007_table1", [3], True)
    with pytest.raises(NotAnEquilibriumError, match="gravity loads"):
        stlc_test(gravity, rest(0.3, 0.5, 0.7))


@pytest.mark.parametrize("passive", [1, 2, 3])
def test_brackets_skipped_by_homogeneity_really_vanish_at_rest(passive: int) -> None:
    model = build_model("chen2007_table1", [passive], False)
    x = rest(0.4, 1.1, -0.8)
    full = {b.name: b for b in accessibility(model, x, depth=4).brackets}   # no pruning
    result = stlc_test(model, x)
    skipped = [b for b in result.accessibility.brackets if b.zero_by_homogeneity]
    assert len(skipped) > 10
    scale = max(b.norm for b in full.values())
    for b in skipped:
        assert full[b.name].norm <= 1e-12 * scale, b.name
    for b in result.accessibility.brackets:
        if not b.zero_by_homogeneity:
            np.testing.assert_allclose(b.value, full[b.name].value, atol=1e-12 * scale)
