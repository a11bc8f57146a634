"""Linear controllability: Kalman rank, PBH, the paper's rank statements (Chen 2007 sec. 3.2)."""

import control
import numpy as np
import pytest
from arm_analysis.errors import NotAnEquilibriumError, QueryError
from arm_analysis.linear import (
    controllability_matrix,
    equilibrium_linearization,
    linear_at_equilibrium,
    linear_controllability,
    pbh_test,
)
from arm_analysis.models import build_model


def test_controllability_matrix_matches_python_control() -> None:
    rng = np.random.default_rng(1)
    A = rng.normal(size=(5, 5))
    B = rng.normal(size=(5, 2))
    np.testing.assert_allclose(controllability_matrix(A, B), control.ctrb(A, B), rtol=1e-12)


def test_controllability_matrix_is_batched() -> None:
    rng = np.random.default_rng(2)
    A = rng.normal(size=(4, 3, 3))
    B = rng.normal(size=(4, 3, 1))
    batch = controllability_matrix(A, B)
    for k in range(4):
        np.testing.assert_allclose(batch[k], control.ctrb(A[k], B[k]), rtol=1e-12)


def test_pbh_names_the_uncontrollable_mode_of_a_constructed_system() -> None:
    # Modes -1 and -2 are driven by the input; mode -3 is decoupled from it.
    A = np.diag([-1.0, -2.0, -3.0])
    B = np.array([[1.0], [1.0], [0.0]])
    result = linear_controllability(A, B)
    assert result.rank == 2 and not result.controllable
    lost = result.uncontrollable_modes
    assert len(lost) == 1
    assert lost[0].eigenvalue == pytest.approx(-3.0)
    assert lost[0].deficiency == 1
    assert result.condition_number == float("inf")


def test_pbh_hidden_in_a_similarity_transform() -> None:
    # The same structure in scrambled coordinates: PBH must still find lambda = 0.5.
    rng = np.random.default_rng(3)
    T = rng.normal(size=(4, 4))
    A0 = np.array([[0.0, 1.0, 0.0, 0.0], [-2.0, -0.3, 0.0, 0.0], [0.0, 0.0, 0.5, 0.0],
                   [0.0, 0.0, 0.0, -1.5]])
    B0 = np.array([[0.0], [1.0], [0.0], [1.0]])
    A = T @ A0 @ np.linalg.inv(T)
    B = T @ B0
    lost = [m for m in pbh_test(A, B) if not m.controllable]
    assert [round(m.eigenvalue.real, 8) for m in lost] == [0.5]
    assert linear_controllability(A, B).rank == 3


def test_controllable_double_integrator_has_finite_condition_number() -> None:
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    result = linear_controllability(A, B)
    assert result.controllable
    assert result.condition_number == pytest.approx(1.0)   # [B AB] is a permutation


@pytest.mark.parametrize("passive", [1, 2, 3])
def test_horizontal_3r_has_rank_4_at_equilibria(passive: int) -> None:
    model = build_model("chen2007_table1", [passive], False)
    rng = np.random.default_rng(passive)
    for q in rng.uniform(-np.pi, np.pi, size=(5, 3)):
        result = linear_at_equilibrium(model, np.concatenate([q, np.zeros(3)]))
        assert result.rank == 4
        assert result.controllable_subspace_dimension == 4
        # The passive joint is a double integrator: eigenvalue 0 is the lost mode.
        assert [abs(m.eigenvalue) < 1e-9 for m in result.uncontrollable_modes] == [True]


def test_lai_arm_with_gravity_is_linearly_controllable_at_the_upright() -> None:
    model = build_model("lai2011_table1", None, True)
    result = linear_at_equilibrium(model, np.zeros(6))
    assert result.rank == 6
    assert result.uncontrollable_modes == ()
    assert np.isfinite(result.condition_number)
    A, B = model.linearize()
    assert np.linalg.matrix_rank(control.ctrb(A, B)) == 6


def test_non_equilibrium_is_rejected() -> None:
    model = build_model("lai2011_table1", None, True)
    with pytest.raises(NotAnEquilibriumError, match="gravity loads passive joint"):
        linear_at_equilibrium(model, np.array([0.3, 0.2, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(NotAnEquilibriumError, match="velocities must be 0"):
        linear_at_equilibrium(model, np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0]))


def test_bad_matrices_are_rejected() -> None:
    with pytest.raises(QueryError, match="square"):
        linear_controllability(np.ones((2, 3)), np.ones((2, 1)))
    with pytest.raises(QueryError, match="finite"):
        linear_controllability(np.array([[np.nan]]), np.ones((1, 1)))
    with pytest.raises(QueryError, match="rtol"):
        linear_controllability(np.eye(2), np.ones((2, 1)), rtol=2.0)


@pytest.mark.parametrize(("preset", "passive", "gravity", "q"), [
    ("chen2007_table1", [1], False, (0.3, -1.2, 2.0)),
    ("chen2007_table1", [3], False, (1.0, 0.4, -0.7)),
    ("lai2011_table1", None, True, (0.0, 0.0, 0.0)),
    ("lai2011_table1", None, True, (np.pi, 0.0, 0.0)),      # hanging
    ("lai2011_table2", None, True, (0.0, np.pi, 0.0)),      # links 2-3 folded down
])
def test_closed_form_linearization_equals_complex_step(preset: str, passive: list[int] | None,
                                                       gravity: bool,
                                                       q: tuple[float, ...]) -> None:
    model = build_model(preset, passive, gravity)
    A, B = equilibrium_linearization(model, np.array(q))
    A_ref, B_ref = model.linearize(np.array(q), np.zeros(3))
    np.testing.assert_allclose(A, A_ref, rtol=1e-10, atol=1e-10 * np.abs(A_ref).max())
    np.testing.assert_allclose(B, B_ref, rtol=1e-12, atol=1e-14)
