"""Euler-Bernoulli modes against textbook beam values (Chen 2007 section 4.2 boundary cases)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_model.beam import BeamModes, boundary_for_joint, characteristic, eigenvalues, mode_shape
from arm_model.errors import ParameterError, StateError
from scipy.integrate import quad

# Textbook roots b_k l (e.g. Blevins, "Formulas for natural frequency and mode shape", table 8-1),
# the independent reference for the root finder.
CLAMPED_FREE = [1.875104068711961, 4.694091132974175, 7.854757438237613, 10.995540734875467,
                14.137168391046471]
PINNED_FREE = [3.926602312047919, 7.068582745628732, 10.210176122813030, 13.351768777756622,
               16.493361431346415]

# Chen 2007 Table 1, link 3: aluminium, E = 0.677e5 MPa, I = 6.1728 mm^4, 0.1 kg over 0.5 m.
YOUNG, AREA, LENGTH, RHO = 0.677e5 * 1e6, 6.1728e-12, 0.5, 0.1 / 0.5


def test_clamped_free_roots_match_textbook_values() -> None:
    roots = eigenvalues("clamped-free", 10)
    np.testing.assert_allclose(roots[:5], CLAMPED_FREE, rtol=1e-12)
    # High modes approach (2k - 1) pi / 2 with an error ~ 2 e^-z.
    k = np.arange(6, 11)
    np.testing.assert_allclose(roots[5:], (2 * k - 1) * math.pi / 2, atol=1e-6)
    # The unscaled equation 1 + cos z cosh z = 0 holds to rounding of a number of size cosh z.
    residual = 1 + np.cos(roots) * np.cosh(roots)
    assert np.all(np.abs(residual) < 1e-13 * np.cosh(roots))


def test_pinned_free_roots_match_textbook_values_and_skip_the_rigid_mode() -> None:
    roots = eigenvalues("pinned-free", 10)
    np.testing.assert_allclose(roots[:5], PINNED_FREE, rtol=1e-12)
    k = np.arange(6, 11)
    np.testing.assert_allclose(roots[5:], (4 * k + 1) * math.pi / 4, atol=1e-6)
    np.testing.assert_allclose(np.tan(roots), np.tanh(roots), atol=1e-12)
    assert roots[0] > 3.0      # z = 0 (rotation about the pin) is not an elastic mode


def test_characteristic_changes_sign_exactly_once_between_roots() -> None:
    for bc in ("clamped-free", "pinned-free"):
        z = np.linspace(0.5, 30.0, 200001)
        f = characteristic(bc, z)
        crossings = z[:-1][np.sign(f[:-1]) != np.sign(f[1:])]
        expected = eigenvalues(bc, 10)
        expected = expected[expected < 30.0]
        np.testing.assert_allclose(crossings, expected, atol=2e-4)


@pytest.mark.parametrize("bc", ["clamped-free", "pinned-free"])
def test_mode_shapes_satisfy_boundary_conditions(bc: str) -> None:
    beam = BeamModes.compute(bc, LENGTH, YOUNG * AREA, RHO, modes=10)
    beta = beam.eigenvalues / LENGTH
    ends = np.array([0.0, LENGTH])
    values = [beam.shape(ends, n) / beta**n for n in range(4)]   # O(1) when nonzero
    # Free end: no moment, no shear.
    np.testing.assert_allclose(values[2][1], 0.0, atol=1e-9)
    np.testing.assert_allclose(values[3][1], 0.0, atol=1e-9)
    # Tip normalization.
    np.testing.assert_allclose(values[0][1], 1.0, rtol=1e-12)
    np.testing.assert_allclose(values[0][0], 0.0, atol=1e-12)
    if bc == "clamped-free":
        np.testing.assert_allclose(values[1][0], 0.0, atol=1e-12)   # clamped: zero slope
    else:
        np.testing.assert_allclose(values[2][0], 0.0, atol=1e-12)   # pinned: zero moment
        assert np.all(np.abs(values[1][0]) > 0.1)


@pytest.mark.parametrize("bc", ["clamped-free", "pinned-free"])
def test_derivatives_are_derivatives_and_obey_the_beam_equation(bc: str) -> None:
    beam = BeamModes.compute(bc, LENGTH, YOUNG * AREA, RHO, modes=4)
    beta = beam.eigenvalues / LENGTH
    x = np.linspace(0.01, LENGTH - 0.01, 7)
    h = 1e-6
    for n in range(4):
        numeric = (beam.shape(x + h, n) - beam.shape(x - h, n)) / (2 * h)
        np.testing.assert_allclose(numeric, beam.shape(x, n + 1),
                                   atol=1e-6 * np.max(np.abs(beam.shape(x, n + 1))))
    np.testing.assert_allclose(beam.shape(x, 4), beta**4 * beam.shape(x), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("bc", ["clamped-free", "pinned-free"])
def test_orthogonality_modal_mass_and_rayleigh_quotient(bc: str) -> None:
    beam = BeamModes.compute(bc, LENGTH, YOUNG * AREA, RHO, modes=4)

    def integral(f: object, size: float = 1.0) -> float:
        # Absolute tolerance relative to the integrand's size: off-diagonal terms are ~0.
        return quad(f, 0.0, LENGTH, epsabs=1e-12 * size, epsrel=1e-11,
                    limit=200)[0]

    mass = np.array([[RHO * integral(lambda x, j=j, k=k: beam.shape(np.array(x))[j]
                                     * beam.shape(np.array(x))[k]) for k in range(4)]
                     for j in range(4)])
    bend = np.array([[YOUNG * AREA * integral(lambda x, j=j, k=k: beam.shape(np.array(x), 2)[j]
                                       * beam.shape(np.array(x), 2)[k], 1e4) for k in range(4)]
                     for j in range(4)])
    np.testing.assert_allclose(mass - np.diag(np.diag(mass)), 0.0, atol=1e-10)
    np.testing.assert_allclose(bend - np.diag(np.diag(bend)), 0.0, atol=1e-7 * bend.max())
    # Rayleigh quotient of an exact mode is its frequency squared.
    np.testing.assert_allclose(np.diag(bend) / np.diag(mass), beam.natural_frequencies**2,
                               rtol=1e-9)
    np.testing.assert_allclose(beam.stiffness(), bend, rtol=1e-9, atol=1e-7 * bend.max())
    np.testing.assert_allclose(beam.gram()[2:, 2:], mass, rtol=1e-9, atol=1e-12)
    if bc == "clamped-free":
        # The textbook cantilever shape (tip value 2) has int phi^2 = l: tip-normalized, m / 4.
        np.testing.assert_allclose(np.diag(mass), RHO * LENGTH / 4, rtol=1e-10)
    else:
        # Pinned-free modes are orthogonal to the rigid rotation about the pin (shape x).
        first_moment = [integral(lambda x, k=k: x * beam.shape(np.array(x))[k])
                        for k in range(4)]
        np.testing.assert_allclose(first_moment, 0.0, atol=1e-12)


def test_first_cantilever_mode_stiffness_bounds_the_static_tip_stiffness() -> None:
    # Static tip stiffness of a cantilever is 3 EI / l^3; the one-mode Rayleigh-Ritz value
    # (b1 l)^4 EI / (4 l^3) = 3.0906 EI / l^3 is an upper bound, 3 % above.
    beam = BeamModes.compute("clamped-free", LENGTH, YOUNG * AREA, RHO)
    k1 = beam.stiffness()[0, 0]
    static = 3 * YOUNG * AREA / LENGTH**3
    assert static < k1 < 1.031 * static


def test_mass_normalization_gives_unit_modal_mass_and_omega_squared_stiffness() -> None:
    beam = BeamModes.compute("clamped-free", LENGTH, YOUNG * AREA, RHO, modes=3,
                             normalization="mass")
    np.testing.assert_allclose(beam.gram()[2:, 2:], np.eye(3), atol=1e-10)
    np.testing.assert_allclose(np.diag(beam.stiffness()), beam.natural_frequencies**2, rtol=1e-9)


def test_chen2007_table1_link3_frequencies() -> None:
    # omega = (b l)^2 sqrt(EI / (rho l^4)) with Table 1 data: EI = 0.4179 N m^2, rho = 0.2 kg/m.
    scale = math.sqrt(YOUNG * AREA / (RHO * LENGTH**4))
    clamped = BeamModes.compute("clamped-free", LENGTH, YOUNG * AREA, RHO, modes=2)
    pinned = BeamModes.compute("pinned-free", LENGTH, YOUNG * AREA, RHO, modes=2)
    np.testing.assert_allclose(clamped.natural_frequencies,
                               np.array(CLAMPED_FREE[:2]) ** 2 * scale, rtol=1e-12)
    np.testing.assert_allclose(pinned.natural_frequencies,
                               np.array(PINNED_FREE[:2]) ** 2 * scale, rtol=1e-12)
    # The numbers reported in the closing note.
    assert clamped.natural_frequencies[0] == pytest.approx(20.330, abs=1e-3)
    assert clamped.natural_frequencies_hz[0] == pytest.approx(3.2356, abs=1e-4)
    assert pinned.natural_frequencies[0] == pytest.approx(89.149, abs=1e-3)
    assert pinned.natural_frequencies_hz[0] == pytest.approx(14.188, abs=1e-3)


def test_boundary_rule_of_chen2007() -> None:
    assert boundary_for_joint(passive=True) == "pinned-free"
    assert boundary_for_joint(passive=False) == "clamped-free"


def test_validation_errors_name_the_field() -> None:
    with pytest.raises(ParameterError, match="boundary"):
        BeamModes.compute("free-free", LENGTH, YOUNG * AREA, RHO)
    with pytest.raises(ParameterError, match=r"modes must be an integer in \[1, 10\]"):
        eigenvalues("clamped-free", 0)
    with pytest.raises(ParameterError, match="modes"):
        eigenvalues("clamped-free", 11)
    with pytest.raises(ParameterError, match="length"):
        BeamModes.compute("clamped-free", -1.0, YOUNG * AREA, RHO)
    with pytest.raises(ParameterError, match="flexural_rigidity"):
        BeamModes.compute("clamped-free", LENGTH, float("nan"), RHO)
    with pytest.raises(ParameterError, match="linear_density"):
        BeamModes.compute("clamped-free", LENGTH, YOUNG * AREA, 0.0)
    with pytest.raises(ParameterError, match="normalization"):
        BeamModes.compute("clamped-free", LENGTH, YOUNG * AREA, RHO, normalization="unit")
    with pytest.raises(ParameterError, match="derivative"):
        mode_shape("clamped-free", 1.875, 0.5, derivative=5)
    beam = BeamModes.compute("clamped-free", LENGTH, YOUNG * AREA, RHO)
    with pytest.raises(StateError, match=r"x must lie in \[0, length"):
        beam.shape(np.array([0.6]))
