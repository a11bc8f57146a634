"""Vibration controllability (Chen 2007 sec. 4-5)."""

import numpy as np
import pytest
from arm_analysis.errors import NoFlexibleLinkError
from arm_analysis.maps import degree_grid, vibration_map
from arm_analysis.models import build_model
from arm_analysis.vibration import flexible_model, vibration_test
from arm_model import FlexibleLink
from arm_model.flexible import FlexibleArmModel


def chen(passive: int, **changes: object) -> FlexibleArmModel:
    params = build_model("chen2007_table1", [passive], False).params
    return flexible_model(params.with_changes(**changes) if changes else params)


@pytest.mark.parametrize("passive", [2, 3])
def test_one_mode_singular_values_equal_the_row_norm_and_alpha(passive: int) -> None:
    # Independent route: with tau = (tau_a, 0 on the passive joint, 0 modal force), the modal
    # acceleration is (D^-1)_{f,a} tau_a; eliminating the passive joint first must give the
    # same map, so (M^-1)_{f,a} = (D^-1)_{f,a}. With one mode Gamma = [[b, 0], [0, b]],
    # Gamma Gamma^T = |b|^2 I: both singular values are |b|, and alpha = |b| (xi = 1).
    model = chen(passive)
    rng = np.random.default_rng(passive)
    for q in rng.uniform(-np.pi, np.pi, size=(5, 3)):
        row = np.linalg.inv(model.mass_matrix(q))[model.flexible_index[0], model.active_index]
        result = vibration_test(model, q)
        assert result.rank == 2
        np.testing.assert_allclose(result.singular_values, [np.linalg.norm(row)] * 2,
                                   rtol=1e-10)
        np.testing.assert_allclose(result.modal_reachability, [np.linalg.norm(row)], rtol=1e-10)


def test_pinned_link_perpendicular_to_aligned_links_is_vibration_uncontrollable() -> None:
    # Links 1-2 aligned: every reachable pin acceleration is along link 3 when link 3 is at
    # 90 degrees, so no active torque bends it.
    model = chen(3)
    result = vibration_test(model, np.array([0.0, 0.0, np.pi / 2]))
    assert result.rank == 0 and not result.controllable
    assert vibration_test(model, np.array([0.0, 0.3, np.pi / 2])).rank == 2


def test_two_modes_alpha_from_an_independent_eigendecomposition() -> None:
    params = build_model("chen2007_table1", [2], False).params
    link3 = params.links[2]
    assert link3.flexible is not None
    beam = FlexibleLink(link3.flexible.youngs_modulus, link3.flexible.area_moment,
                        link3.flexible.linear_density, modes=2)
    two = flexible_model(params.with_changes(
        links=(*params.links[:2], type(link3)(link3.mass, link3.length, link3.com,
                                              link3.inertia, beam))))
    q = np.array([0.0, 0.4, 1.1])
    result = vibration_test(two, q)
    assert result.modes == 2 and result.rank == 4
    inverse = np.linalg.inv(two.mass_matrix(q))
    f, a = two.flexible_index, two.active_index
    values, vectors = np.linalg.eig(inverse[np.ix_(f, f)] @ two.stiffness)
    order = np.argsort(values.real)
    xi = vectors[:, order].real
    xi /= np.linalg.norm(xi, axis=0)
    lam = np.linalg.solve(xi, inverse[np.ix_(f, a)])
    np.testing.assert_allclose(result.modal_reachability, np.linalg.norm(lam, axis=1),
                               rtol=1e-8)
    np.testing.assert_allclose(result.modal_frequencies, np.sqrt(values.real[order]), rtol=1e-10)


def test_section_5_arm_is_vibration_controllable_for_any_passive_joint() -> None:
    params = build_model("chen2007_table1", [2], False).params
    for passive in (1, 2, 3):
        model = flexible_model(params.with_changes(passive_joints=(passive,)),
                               all_links_flexible=True)
        result = vibration_test(model, np.array([0.2, 0.9, -0.6]))
        assert result.modes == 3 and result.rank == 6


def test_map_matches_pointwise_results() -> None:
    model = chen(3)
    grid = degree_grid(45.0)
    sv_map, alpha_map = vibration_map(model, grid, grid)
    assert sv_map.values.shape == (9, 9)
    for i, j in [(1, 3), (4, 5), (7, 2)]:
        q = np.deg2rad([0.0, grid[i], grid[j]])
        result = vibration_test(model, q)
        assert sv_map.values[i, j] == pytest.approx(result.min_singular_value, rel=1e-9)
        assert alpha_map.values[i, j] == pytest.approx(min(result.modal_reachability), rel=1e-9)
    singular = set(sv_map.singular_configurations())
    assert {(0.0, 90.0), (180.0, 270.0)} <= singular
    assert sv_map.global_minimum()[2] < 1e-12


def test_vibration_needs_a_flexible_link() -> None:
    params = build_model("lai2011_table1", None, True).params
    with pytest.raises(NoFlexibleLinkError, match="flexible link"):
        flexible_model(params)
