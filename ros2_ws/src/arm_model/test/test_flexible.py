"""Assumed-modes flexible arm (Chen 2007): inertia, stiffness, frequencies, partition, errors."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any, cast

import numpy as np
import pytest
from arm_model import ArmModel, ArmParameters, FlexibleLink, Link, load_preset
from arm_model.errors import ParameterError, StateError
from arm_model.flexible import (
    FlexibleArmModel,
    JointReference,
    all_flexible,
    uniform_flexible_arm,
)
from numpy.typing import NDArray
from scipy.integrate import quad, simpson

Array = NDArray[np.float64]
RNG = np.random.default_rng(20070391)

# Textbook roots b_k l, the independent reference (Blevins table 8-1).
CLAMPED_FREE = [1.875104068711961, 4.694091132974175]
PINNED_FREE = [3.926602312047919, 7.068582745628732]
# Chen 2007 Table 1, link 3.
YOUNG, AREA, LENGTH, RHO = 0.677e5 * 1e6, 6.1728e-12, 0.5, 0.2


def chen(modes: int = 1, passive: tuple[int, ...] = (3,)) -> ArmParameters:
    params = load_preset("chen2007_table1")
    links = list(params.links)
    beam = links[2].flexible
    assert beam is not None
    links[2] = replace(links[2], flexible=replace(beam, modes=modes))
    return params.with_changes(links=tuple(links), passive_joints=passive)


# -- an independent brute-force kinetic energy -------------------------------------------------
def textbook_shape(bc: str, z: float, length: float) -> Callable[[Array, int], Array]:
    """Textbook mode shape (unit tip deflection) and its first derivative, written as printed."""
    if bc == "clamped-free":
        s = (math.cosh(z) + math.cos(z)) / (math.sinh(z) + math.sin(z))

        def raw(x: Array, d: int) -> Array:
            u = z * x / length
            if d == 0:
                return np.cosh(u) - np.cos(u) - s * (np.sinh(u) - np.sin(u))
            return (z / length) * (np.sinh(u) + np.sin(u) - s * (np.cosh(u) - np.cos(u)))
    else:
        g = math.sin(z) / math.sinh(z)

        def raw(x: Array, d: int) -> Array:
            u = z * x / length
            if d == 0:
                return np.sin(u) + g * np.sinh(u)
            return (z / length) * (np.cos(u) + g * np.cosh(u))
    tip = float(raw(np.array(length), 0))
    return lambda x, d: raw(x, d) / tip


def brute_force_points(params: ArmParameters, boundaries: Mapping[int, str],
                       q: NDArray[np.complex128], reference: str = "tip",
                       samples: int = 2001) -> list[tuple[Array, Any, Any]]:
    """Per link: sample abscissae x, the deflected points (2, len(x)) and the link angle,
    from the documented kinematics written out link by link (complex q allowed)."""
    shapes: dict[int, list[Callable[[Array, int], Array]]] = {}
    for i, link in enumerate(params.links):
        if link.flexible is not None:
            roots = CLAMPED_FREE if boundaries[i + 1] == "clamped-free" else PINNED_FREE
            shapes[i] = [textbook_shape(boundaries[i + 1], z, link.length)
                         for z in roots[: link.flexible.modes]]
    origin = np.zeros(2, dtype=complex)
    theta: Any = 0.0
    offset = params.n
    previous_slope: Any = 0.0
    out = []
    for i, link in enumerate(params.links):
        theta = theta + q[i] + (previous_slope if reference == "tip" else 0.0)
        e = np.array([-np.sin(theta), np.cos(theta)])
        normal = np.array([-np.cos(theta), -np.sin(theta)])
        x = np.linspace(0.0, link.length, samples)
        if i in shapes:
            amplitudes = q[offset: offset + len(shapes[i])]
            offset += len(shapes[i])
            pairs = list(zip(amplitudes, shapes[i], strict=True))
            w = sum(a * f(x, 0) for a, f in pairs)
            tip_w = sum(a * f(np.array(link.length), 0) for a, f in pairs)
            previous_slope = sum(a * f(np.array(link.length), 1) for a, f in pairs)
        else:
            w = np.zeros_like(x)
            tip_w = 0.0
            previous_slope = 0.0
        out.append((x, origin[:, None] + x * e[:, None] + w * normal[:, None], theta))
        origin = origin + link.length * e + tip_w * normal
    return out


def brute_force_kinetic_energy(params: ArmParameters, boundaries: Mapping[int, str],
                               q: Array, dq: Array, reference: str = "tip") -> float:
    """1/2 sum int rho |v|^2 dx (beams) + 1/2 (m |v_c|^2 + J w^2) (rigid links), with the
    velocity of every sampled point from complex-step differentiation of its position."""
    h = 1e-20
    links = brute_force_points(params, boundaries, q.astype(complex) + 1j * h * dq, reference)
    energy = 0.0
    for link, (x, points, theta) in zip(params.links, links, strict=True):
        velocity = points.imag / h
        if link.flexible is not None:
            speed2 = np.sum(velocity**2, axis=0)
            energy += 0.5 * link.flexible.linear_density * simpson(speed2, x=x)
        else:
            # Points are linear in x on a rigid link: interpolate the centre of mass.
            v_c = velocity[:, 0] + (velocity[:, -1] - velocity[:, 0]) * link.com / link.length
            energy += 0.5 * (link.mass * np.sum(v_c**2) + link.inertia * (theta.imag / h) ** 2)
    return float(energy)


@pytest.mark.parametrize("reference", ["tip", "axis"])
def test_point_position_matches_the_documented_kinematics(reference: JointReference) -> None:
    lai = load_preset("lai2011_table1")
    beams = [FlexibleLink(7e10, 2e-10, k.mass / k.length, modes=2) for k in lai.links]
    # Flexible, rigid (non-uniform), flexible: exercises both kinds of joint-to-joint step.
    links = (replace(lai.links[0], flexible=beams[0]), lai.links[1],
             replace(lai.links[2], flexible=beams[2]))
    params = lai.with_changes(links=links)
    model = FlexibleArmModel(params, joint_reference=reference)
    for _ in range(3):
        q = np.concatenate([RNG.uniform(-3, 3, 3), RNG.normal(scale=0.02, size=4)])
        expected = brute_force_points(params, model.boundary, q.astype(complex), reference, 11)
        for j, (x, points, _theta) in enumerate(expected, start=1):
            np.testing.assert_allclose(model.point_position(q, j, x), points.real.T,
                                       atol=1e-14)


# -- frequencies and boundary conditions --------------------------------------------------------
def test_chen_table1_boundary_follows_passive_joint_and_frequencies() -> None:
    scale = math.sqrt(YOUNG * AREA / (RHO * LENGTH**4))
    model = FlexibleArmModel.from_preset("chen2007_table1")
    assert model.boundary == {3: "pinned-free"}          # joint 3 passive
    np.testing.assert_allclose(model.natural_frequencies(), [PINNED_FREE[0] ** 2 * scale],
                               rtol=1e-12)
    assert model.natural_frequencies()[0] == pytest.approx(89.149, abs=1e-3)
    assert model.natural_frequencies_hz()[0] == pytest.approx(14.188, abs=1e-3)
    for passive in ([2], [1]):
        other = model.with_passive(passive)
        assert other.boundary == {3: "clamped-free"}      # joint 3 active
        np.testing.assert_allclose(other.natural_frequencies(), [CLAMPED_FREE[0] ** 2 * scale],
                                   rtol=1e-12)
        assert other.natural_frequencies()[0] == pytest.approx(20.330, abs=1e-3)
        assert other.natural_frequencies_hz()[0] == pytest.approx(3.2356, abs=1e-4)
    # An explicit override beats the rule (a clamped root on the passive joint 3).
    forced = FlexibleArmModel(chen(), boundary_conditions={3: "clamped-free"})
    assert forced.boundary == {3: "clamped-free"}
    np.testing.assert_allclose(forced.natural_frequencies(), [CLAMPED_FREE[0] ** 2 * scale],
                               rtol=1e-12)
    assert forced.with_passive([3]).boundary == {3: "pinned-free"}   # with_passive re-derives
    two = FlexibleArmModel(chen(modes=2))
    np.testing.assert_allclose(two.natural_frequencies(), np.array(PINNED_FREE) ** 2 * scale,
                               rtol=1e-12)


def beam_formula(beta_l: float, flexural_rigidity: float = YOUNG * AREA,
                 density: float = RHO, length: float = LENGTH) -> float:
    """(beta L)^2 sqrt(EI / (rho A L^4)) in rad/s, written out independently of arm_model."""
    return beta_l**2 * math.sqrt(flexural_rigidity / (density * length**4))


def test_locking_holds_the_encoder_angles_and_gives_the_beam_formulas() -> None:
    """Issue 19 "Locking": the clamped and the pinned cases give the beam formulas with
    beta L = 1.875104 (clamped-free) and 3.926602 (pinned-free, first flexible mode)."""
    q = RNG.uniform(-math.pi, math.pi, (6, 3))
    clamped_value = beam_formula(1.875104)
    pinned_value = beam_formula(3.926602)
    # Joint 3 active (link 3 clamped-free), every joint locked: a cantilever on a fixed clamp.
    cantilever = FlexibleArmModel(chen(passive=(2,)))
    np.testing.assert_allclose(cantilever.vibration_frequencies(q, locked="all")[:, 0],
                               clamped_value, rtol=1e-6)
    # Joint 3 passive (pinned-free), joints 1 and 2 locked: link 3 swings on a fixed pin.
    pinned = FlexibleArmModel(chen(passive=(3,)))
    np.testing.assert_allclose(pinned.vibration_frequencies(q, locked="active")[:, 0],
                               pinned_value, rtol=1e-6)
    # Joint 3 passive and locked too: the encoder holds the root tangent, so the beam is
    # clamped. One pinned-free shape with its root slope cancelled by q3 is the Rayleigh-Ritz
    # trial function phi(x) - phi'(0) x: its quotient, written out with the textbook shape.
    z = PINNED_FREE[0]
    shape = textbook_shape("pinned-free", z, LENGTH)

    def curvature(x: float) -> float:
        g = math.sin(z) / math.sinh(z)
        u = z * x / LENGTH
        return (z / LENGTH) ** 2 * (-math.sin(u) + g * math.sinh(u)) / (2 * math.sin(z))

    slope0 = float(shape(np.array(0.0), 1))
    stiffness = YOUNG * AREA * quad(lambda x: curvature(x) ** 2, 0.0, LENGTH)[0]
    mass = RHO * quad(lambda x: (float(shape(np.array(x), 0)) - slope0 * x) ** 2, 0.0,
                      LENGTH)[0]
    held = pinned.vibration_frequencies(q, locked="all")[:, 0]
    np.testing.assert_allclose(held, math.sqrt(stiffness / mass), rtol=1e-9)
    assert held[0] == pytest.approx(27.226, abs=1e-3)
    assert abs(held[0] - pinned_value) > 60.0        # the old answer (89.15) held q3, not alpha3
    # More pinned-free shapes converge to the clamped value from above (Rayleigh-Ritz).
    values = [float(FlexibleArmModel(chen(modes=k, passive=(3,))).vibration_frequencies(
        q[0], locked="all")[0]) for k in (1, 2, 3, 5, 10)]
    assert all(a > b > clamped_value for a, b in itertools.pairwise(values))
    assert values[-1] < 1.05 * clamped_value
    # Releasing constraints lowers the effective modal mass, so frequencies only rise.
    for model in (cantilever, pinned):
        locked = model.vibration_frequencies(q, locked="all")
        partial = model.vibration_frequencies(q, locked="active")
        free = model.vibration_frequencies(q, locked="none")
        assert np.all(partial >= locked * (1 - 1e-12))
        assert np.all(free >= partial * (1 - 1e-12))
        assert np.all(free[:, 0] > locked[:, 0] * 1.001)


def test_locking_does_not_depend_on_the_joint_reference() -> None:
    # "tip" and "axis" are two coordinate choices for the same arm: the physical constraint
    # "encoder angle held" gives the same frequencies (holding q_j did not, under "axis").
    params = all_flexible(chen(), modes=2)
    tip = FlexibleArmModel(params, joint_reference="tip")
    axis = FlexibleArmModel(params, joint_reference="axis")
    q = RNG.uniform(-3, 3, (8, 3))
    for locked in ("all", "active", "none"):
        np.testing.assert_allclose(axis.vibration_frequencies(q, locked=locked),
                                   tip.vibration_frequencies(q, locked=locked), rtol=1e-10)


def test_encoder_angles_read_the_tangents_at_each_joint() -> None:
    # Pinned-free link 3 (joint 3 passive): alpha3 = q3 + phi'(0) delta, with the textbook
    # tip-normalized shape (sin u + g sinh u) / (2 sin z): phi'(0) = (z / l)(1 + g) / (2 sin z).
    model = FlexibleArmModel(chen())
    z = PINNED_FREE[0]
    slope0 = (z / LENGTH) * (1 + math.sin(z) / math.sinh(z)) / (2 * math.sin(z))
    q = np.array([0.3, -1.1, 0.7, 2e-3])
    np.testing.assert_allclose(model.encoder_angles(q), [0.3, -1.1, 0.7 + slope0 * 2e-3],
                               rtol=1e-13)
    np.testing.assert_allclose(model.encoder_matrix() @ q, model.encoder_angles(q), rtol=1e-15)
    np.testing.assert_allclose(model.joint_coordinates(model.encoder_angles(q), q[3:]), q[:3],
                               rtol=1e-14)
    # Clamped roots: the encoders of active joints read q_j (tip convention).
    clamped = FlexibleArmModel(chen(passive=(2,)))
    np.testing.assert_array_equal(clamped.encoder_angles(q), q[:3])
    # Against the geometry of the bent centre lines (atan2 of the tangents), for both
    # references and a flexible link followed by others: equal to the slope^3 of the
    # small-slope kinematics (atan(w') = w' - w'^3 / 3).
    for reference in ("tip", "axis"):
        params = all_flexible(chen(), modes=2)
        arm = FlexibleArmModel(params, joint_reference=reference)
        state = np.concatenate([RNG.uniform(-2, 2, 3), RNG.normal(scale=2e-4, size=6)])
        measured = geometric_joint_angles(params, arm.boundary, state, reference)
        gap = np.angle(np.exp(1j * (arm.encoder_angles(state) - measured)))   # mod 2 pi
        np.testing.assert_allclose(gap, 0.0, atol=1e-7)   # slopes ~ 3e-3: slope^3 / 3 ~ 1e-8
    with pytest.raises(StateError, match="q_f must be finite"):
        model.joint_coordinates([0.0, 0.0, 0.0], [np.nan])
    with pytest.raises(StateError, match=r"alpha must be finite with shape \(\.\.\., 3\)"):
        model.joint_coordinates([0.0, 0.0], [0.0])


def test_stiffness_is_omega_squared_times_modal_mass() -> None:
    model = FlexibleArmModel(chen(modes=2, passive=(2,)))
    k = model.stiffness
    assert k.shape == (2, 2)
    np.testing.assert_allclose(k, np.diag(np.diag(k)), atol=0)
    d_ff = model.partition(np.zeros(3)).ff
    np.testing.assert_allclose(np.diag(k), model.natural_frequencies() ** 2 * np.diag(d_ff),
                               rtol=1e-9)
    # Tip normalization: cantilever modal mass m / 4 for every mode.
    np.testing.assert_allclose(np.diag(d_ff), 0.1 / 4, rtol=1e-10)
    full = model.stiffness_matrix()
    assert full.shape == (5, 5)
    np.testing.assert_allclose(full[3:, 3:], k)
    assert np.all(full[:3] == 0) and np.all(full[:, :3] == 0)


def test_elastic_energy_is_the_beam_strain_energy() -> None:
    model = FlexibleArmModel(chen(modes=2, passive=(2,)))
    beam = model.modes[3]
    qf = np.array([0.01, -0.002])
    x = np.linspace(0.0, LENGTH, 20001)
    curvature = beam.shape(x, 2) @ qf
    strain = 0.5 * YOUNG * AREA * simpson(curvature**2, x=x)
    q = np.concatenate([RNG.normal(size=3), qf])
    assert float(model.elastic_energy(q)) == pytest.approx(strain, rel=1e-8)


# -- the inertia matrix --------------------------------------------------------------------------
@pytest.mark.parametrize("reference", ["tip", "axis"])
def test_mass_matrix_symmetric_positive_definite(reference: JointReference) -> None:
    arms = [FlexibleArmModel(chen(modes=2), joint_reference=reference),
            FlexibleArmModel(all_flexible(chen(), modes=2), joint_reference=reference),
            FlexibleArmModel(uniform_flexible_arm(5, length=0.4, linear_density=0.3,
                                                  youngs_modulus=7e10, area_moment=1e-11,
                                                  passive_joints=[3]),
                             joint_reference=reference)]
    for model in arms:
        q = RNG.uniform(-4, 4, (500, model.n))
        d = model.mass_matrix(q)
        assert d.shape == (500, model.n_coordinates, model.n_coordinates)
        np.testing.assert_array_equal(d, np.swapaxes(d, -1, -2))
        assert np.linalg.eigvalsh(d).min() > 0


def test_batch_axes_and_full_coordinates_are_accepted() -> None:
    model = FlexibleArmModel(all_flexible(chen()))
    q = RNG.uniform(-3, 3, (4, 5, 3))
    d = model.mass_matrix(q)
    assert d.shape == (4, 5, 6, 6)
    np.testing.assert_allclose(d[2, 3], model.mass_matrix(q[2, 3]), rtol=0, atol=1e-15)
    full = np.concatenate([q, RNG.normal(size=(4, 5, 3))], axis=-1)
    np.testing.assert_array_equal(model.mass_matrix(full), d)   # q_f ignored (assumption 2)


def test_rigid_block_equals_the_rigid_arm_model() -> None:
    # The Chen preset's rigid data for link 3 are the beam's (0.1 kg, l/2, m l^2 / 12).
    q = RNG.uniform(-4, 4, (300, 3))
    flexible = FlexibleArmModel(chen(modes=3))
    rigid = ArmModel.from_preset("chen2007_table1")
    np.testing.assert_allclose(flexible.mass_matrix(q)[:, :3, :3], rigid.mass_matrix(q),
                               rtol=1e-13, atol=1e-15)
    for reference in ("tip", "axis"):
        lai = load_preset("lai2011_table1")
        beams = [FlexibleLink(7e10, 1e-10, k.mass / k.length) for k in lai.links]
        section5 = FlexibleArmModel(all_flexible(lai, beams),
                                    joint_reference=reference)
        uniform = ArmModel(section5.rigid_equivalent())
        np.testing.assert_allclose(section5.mass_matrix(q)[:, :3, :3], uniform.mass_matrix(q),
                                   rtol=1e-13, atol=1e-15)
        # The uniform-link data written out independently (m = rho l, lc = l/2, J = m l^2/12).
        for link, beam_link in zip(uniform.params.links, section5.params.links, strict=True):
            assert beam_link.flexible is not None
            m = beam_link.flexible.linear_density * beam_link.length
            assert (link.mass, link.com) == pytest.approx((m, beam_link.length / 2))
            assert link.inertia == pytest.approx(m * beam_link.length**2 / 12)


@pytest.mark.parametrize("case", ["chen_pinned", "chen_clamped", "all_tip", "all_axis",
                                  "mixed_tip", "sandwich_tip", "sandwich_axis"])
def test_kinetic_energy_equals_brute_force_integral(case: str) -> None:
    reference: JointReference = "axis" if case.endswith("axis") else "tip"
    if case == "chen_pinned":
        params = chen(modes=2, passive=(3,))
    elif case == "chen_clamped":
        params = chen(modes=2, passive=(2,))
    elif case == "all_tip":
        params = all_flexible(chen(), modes=2)
    elif case == "all_axis":
        params = all_flexible(chen(passive=(2,)), modes=2)
    elif case.startswith("sandwich"):
        # Flexible, rigid (non-uniform), flexible; passive middle joint.
        lai = load_preset("lai2011_table1")
        beams = [FlexibleLink(7e10, 2e-10, k.mass / k.length, modes=2) for k in lai.links]
        links = (replace(lai.links[0], flexible=beams[0]), lai.links[1],
                 replace(lai.links[2], flexible=beams[2]))
        params = lai.with_changes(links=links)
    else:
        # Flexible link 2 followed by a rigid link 3: the tip convention tilts link 3.
        lai = load_preset("lai2011_table1")
        beam = FlexibleLink(youngs_modulus=7e10, area_moment=2e-10,
                            linear_density=lai.links[1].mass / lai.links[1].length, modes=2)
        mixed = list(lai.links)
        mixed[1] = replace(mixed[1], flexible=beam)
        params = lai.with_changes(links=tuple(mixed), passive_joints=(3,))
    model = FlexibleArmModel(params, joint_reference=reference)
    for _ in range(4):
        q = np.concatenate([RNG.uniform(-math.pi, math.pi, model.n), np.zeros(model.n_flexible)])
        dq = RNG.normal(size=model.n_coordinates) * np.r_[np.ones(model.n),
                                                          0.05 * np.ones(model.n_flexible)]
        expected = brute_force_kinetic_energy(params, model.boundary, q, dq, reference)
        assert float(model.kinetic_energy(q, dq)) == pytest.approx(expected, rel=1e-9)


def test_joint_reference_changes_only_the_elastic_coupling() -> None:
    params = all_flexible(chen(), modes=1)
    tip = FlexibleArmModel(params, joint_reference="tip")
    axis = FlexibleArmModel(params, joint_reference="axis")
    q = RNG.uniform(-3, 3, (50, 3))
    dt, da = tip.mass_matrix(q), axis.mass_matrix(q)
    np.testing.assert_allclose(dt[:, :3, :3], da[:, :3, :3], rtol=1e-13, atol=1e-15)
    assert np.max(np.abs(dt[:, :3, 3:] - da[:, :3, 3:])) > 1e-3
    # The last link's mode tilts nothing downstream: its coupling to the joints is the same.
    np.testing.assert_allclose(dt[:, :3, -1], da[:, :3, -1], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dt[:, -1, -1], da[:, -1, -1], rtol=1e-12)


def test_point_position_tip_deflection_and_rigid_pose() -> None:
    model = FlexibleArmModel(all_flexible(chen()))
    q = np.array([0.3, -0.7, 1.1, 0.0, 0.0, 0.0])
    # Undeformed: straight links with absolute angles cumsum(q), e = (-sin, cos).
    phi = np.cumsum(q[:3])
    tip = np.sum(0.5 * np.stack([-np.sin(phi), np.cos(phi)], axis=-1), axis=0)
    np.testing.assert_allclose(model.point_position(q, 3, 0.5)[0], tip, atol=1e-15)
    # A 1 cm modal amplitude of the last link moves its tip by 1 cm (tip normalization).
    bent = q.copy()
    bent[5] = 0.01
    shift = model.point_position(bent, 3, 0.5)[0] - tip
    assert np.linalg.norm(shift) == pytest.approx(0.01, rel=1e-12)
    assert abs(np.dot(shift, [-np.sin(phi[2]), np.cos(phi[2])])) < 1e-15   # normal to link 3


def geometric_joint_angles(params: ArmParameters, boundaries: Mapping[int, str], q: Array,
                           reference: str) -> Array:
    """Angle between the tip tangent of link j-1 (or the base's upward vertical) and the root
    tangent of link j, measured on the deflected centre lines (second-order one-sided
    differences over dx = l / 20000, atan2 of the tangent vectors: no small-slope
    approximation)."""
    links = brute_force_points(params, boundaries, q.astype(complex), reference, 20001)
    tangents = []
    for _x, points, _theta in links:
        p = points.real
        root = -3 * p[:, 0] + 4 * p[:, 1] - p[:, 2]
        tip = 3 * p[:, -1] - 4 * p[:, -2] + p[:, -3]
        tangents.append((math.atan2(-root[0], root[1]), math.atan2(-tip[0], tip[1])))
    out, previous = [], 0.0
    for root_angle, tip_angle in tangents:
        out.append(root_angle - previous)
        previous = tip_angle
    return np.array(out)


@pytest.mark.parametrize("reference", ["tip", "axis"])
@pytest.mark.parametrize("passive", [(1,), (2,), (3,)])
def test_torque_map_is_the_virtual_work_of_the_joint_torques(reference: JointReference,
                                                             passive: tuple[int, ...]) -> None:
    params = all_flexible(chen(passive=passive), modes=2)
    model = FlexibleArmModel(params, joint_reference=reference)

    def relative_angles(q: Array) -> Array:
        return geometric_joint_angles(params, model.boundary, q, reference)

    q0 = np.concatenate([RNG.uniform(-2, 2, 3), np.zeros(model.n_flexible)])
    h = 1e-5     # balances the O(h^2) truncation and the roundoff of differencing points
    jac = np.stack([(relative_angles(q0 + h * e) - relative_angles(q0 - h * e)) / (2 * h)
                    for e in np.eye(model.n_coordinates)], axis=-1)
    # Second-order one-sided tangents over dx = l / 20000: slope error O(dx^2 phi''').
    np.testing.assert_allclose(model.torque_map(), jac.T, atol=5e-6)
    active = model.active_index
    if reference == "tip":
        # Chen 2007 eq. (1): tau only on the joint coordinates, F_f = 0.
        np.testing.assert_allclose(model.torque_map()[:, active],
                                   np.eye(model.n_coordinates, model.n)[:, active], atol=0)
    else:
        assert np.max(np.abs(model.torque_map()[model.n:, active])) > 1.0


# -- partition (Chen 2007 eq. (1)) and elimination (eq. (10)) -----------------------------------
def test_partition_blocks_and_pinned_decoupling() -> None:
    model = FlexibleArmModel(chen(modes=2, passive=(3,)))
    q = RNG.uniform(-3, 3, (20, 3))
    part = model.partition(q)
    d = model.mass_matrix(q)
    assert part.aa.shape == (20, 2, 2) and part.pf.shape == (20, 1, 2)
    assert part.fa.shape == (20, 2, 2) and part.ff.shape == (20, 2, 2)
    np.testing.assert_array_equal(part.ap, d[:, :2, 2:3])
    np.testing.assert_array_equal(part.af, d[:, :2, 3:])
    np.testing.assert_array_equal(part.pf, np.swapaxes(part.fp, -1, -2))
    # Pinned-free modes are orthogonal to the rotation about the pin: D_pf = 0.
    np.testing.assert_allclose(part.pf, 0.0, atol=1e-15)
    np.testing.assert_array_equal(model.active_index, [0, 1])
    np.testing.assert_array_equal(model.passive_index, [2])
    np.testing.assert_array_equal(model.flexible_index, [3, 4])
    assert model.coordinate_names == ("q1", "q2", "q3", "delta3_1", "delta3_2")
    clamped = model.with_passive([2])
    assert np.max(np.abs(clamped.partition(q).fa)) > 1e-3


def test_eliminate_passive_is_the_inverse_restricted_to_active_and_flexible() -> None:
    for passive in ((3,), (2,), (1, 2)):
        model = FlexibleArmModel(all_flexible(chen(passive=passive), modes=1))
        q = RNG.uniform(-3, 3, (30, 3))
        reduced = model.partition(q).eliminate_passive()
        keep = np.concatenate([model.active_index, model.flexible_index])
        inverse = np.linalg.inv(model.mass_matrix(q))[:, keep[:, None], keep[None, :]]
        np.testing.assert_allclose(np.linalg.inv(reduced), inverse, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(reduced, np.swapaxes(reduced, -1, -2), atol=1e-14)


def test_section5_all_flexible_arm() -> None:
    params = all_flexible(chen())
    model = FlexibleArmModel(params)
    assert model.n_flexible == 3 and model.n_coordinates == 6
    assert model.boundary == {1: "clamped-free", 2: "clamped-free", 3: "pinned-free"}
    # Link masses kept: rho = m / l with link 3's E I.
    assert [k.mass for k in params.links] == pytest.approx([1.0, 1.0, 0.1])
    ei = YOUNG * AREA
    for link in params.links:
        assert link.flexible is not None
        assert link.flexible.flexural_rigidity == pytest.approx(ei)
    # One passive joint anywhere; section 5's eq. (26) input matrix has N - 1 columns.
    for j in (1, 2, 3):
        other = model.with_passive([j])
        assert len(other.active_joints) == 2
        assert sum(b == "pinned-free" for b in other.boundary.values()) == 1
        assert other.boundary[j] == "pinned-free"
    four = FlexibleArmModel(uniform_flexible_arm(4, length=0.5, linear_density=RHO,
                                                 youngs_modulus=YOUNG, area_moment=AREA,
                                                 passive_joints=[2]))
    np.testing.assert_allclose(four.natural_frequencies()[[0, 2, 3]],
                               CLAMPED_FREE[0] ** 2 * math.sqrt(YOUNG * AREA / (RHO * LENGTH**4)),
                               rtol=1e-12)


# -- dynamics with D(q_r) -----------------------------------------------------------------------
def test_mass_matrix_derivative_matches_finite_differences() -> None:
    model = FlexibleArmModel(all_flexible(chen(), modes=2))
    q = RNG.uniform(-3, 3, (5, 3))
    h = 1e-6
    numeric = np.stack([(model.mass_matrix(q + h * e) - model.mass_matrix(q - h * e)) / (2 * h)
                        for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(model.mass_matrix_derivative(q), numeric, atol=1e-9)


def test_power_balance_and_energy_conservation() -> None:
    from scipy.integrate import solve_ivp

    model = FlexibleArmModel(all_flexible(chen(passive=(2,)), modes=1))
    nq = model.n_coordinates
    q = np.concatenate([RNG.uniform(-2, 2, 3), RNG.normal(scale=0.01, size=model.n_flexible)])
    dq = RNG.normal(size=nq)
    tau = np.array([0.4, 0.0, -0.3])
    # dE/dt = Q . dq, with Q = torque_map @ tau the generalized force of the joint torques.
    ddq = model.forward_dynamics(q, dq, tau)
    h = 1e-6
    de = (model.energy(q + h * dq, dq + h * ddq) - model.energy(q - h * dq, dq - h * ddq)) / (2 * h)
    assert float(de) == pytest.approx(float(dq @ model.torque_map() @ tau), rel=1e-6)

    def rhs(_t: float, x: Array) -> Array:
        return np.concatenate([x[nq:], model.forward_dynamics(x[:nq], x[nq:], np.zeros(3))])

    sol = solve_ivp(rhs, (0.0, 0.5), np.concatenate([q, dq]), method="DOP853",
                    rtol=1e-11, atol=1e-12)
    energy = model.energy(sol.y[:nq].T, sol.y[nq:].T)
    assert np.max(np.abs(energy - energy[0])) < 1e-8 * energy[0]
    # The motion really exercises the modes and the joints.
    assert np.ptp(sol.y[3]) > 0.001 and np.ptp(sol.y[1]) > 0.1


def test_forward_dynamics_validation() -> None:
    model = FlexibleArmModel(chen())
    with pytest.raises(StateError, match="tau must be 0 on passive joint"):
        model.forward_dynamics(np.zeros(4), np.zeros(4), [0.1, 0.0, 0.2])
    with pytest.raises(StateError, match=r"tau must be finite with shape \(\.\.\., 3\)"):
        model.forward_dynamics(np.zeros(4), np.zeros(4), [0.1, 0.0])
    for bad, field in ((-0.1, r"modal_damping\[0\]"), (math.nan, r"modal_damping\[0\]"),
                       ([0.0, math.inf], r"modal_damping\[1\]"), ([0.1], "2 entries"),
                       ("0.1", "a number or a list"), (True, "a number or a list")):
        with pytest.raises(ParameterError, match=field):
            FlexibleArmModel(chen(modes=2), modal_damping=cast(Any, bad))


# -- gravity, damping, linearization -------------------------------------------------------------
def lai_flexible3() -> ArmParameters:
    return load_preset("lai2011_table1_flexible3")


def brute_force_gravity(params: ArmParameters, boundaries: Mapping[int, str], q: Array,
                        reference: str = "tip") -> float:
    """g sum int rho y dx over the sampled deflected centre lines (rigid links: m y_c)."""
    total = 0.0
    for link, (x, points, _theta) in zip(params.links, brute_force_points(
            params, boundaries, q.astype(complex), reference), strict=True):
        y = points.real[1]
        if link.flexible is not None:
            total += link.flexible.linear_density * simpson(y, x=x)
        else:
            total += link.mass * (y[0] + (y[-1] - y[0]) * link.com / link.length)
    return params.gravity * total


def test_gravity_potential_of_the_distributed_masses() -> None:
    params = lai_flexible3()
    model = FlexibleArmModel(params)
    assert model.boundary == {3: "clamped-free"}
    rigid = ArmModel(model.rigid_equivalent())
    for _ in range(4):
        qr = RNG.uniform(-math.pi, math.pi, 3)
        # q_f = 0: the rigid potential of the uniform-beam equivalent (Lai 2011 eq. (3)).
        assert float(model.potential_energy(np.r_[qr, 0.0])) == pytest.approx(
            float(rigid.potential_energy(qr)), rel=1e-12, abs=1e-12)
        # Only the last link is flexible: V_g is linear in q_f and exact for the kinematics.
        state = np.r_[qr, 0.03]
        assert float(model.potential_energy(state)) == pytest.approx(
            brute_force_gravity(params, model.boundary, state), rel=1e-9, abs=1e-9)
    # A flexible link followed by others: the tilt of the downstream links is kept to first
    # order, so the gap to the exact potential of the kinematics is O(q_f^2).
    section5 = all_flexible(chen(), modes=1).with_changes(gravity=9.8)
    arm = FlexibleArmModel(section5)
    qr = np.array([0.4, -0.9, 1.3])
    direction = np.array([1.0, -0.7, 0.5])
    gaps = []
    for scale in (4e-3, 2e-3):
        state = np.r_[qr, scale * direction]
        gaps.append(float(arm.potential_energy(state))
                    - brute_force_gravity(section5, arm.boundary, state))
    assert abs(gaps[0]) > 1e-7
    assert gaps[0] / gaps[1] == pytest.approx(4.0, rel=0.02)


def test_gravity_force_and_hessian_are_derivatives_of_the_potential() -> None:
    arm = FlexibleArmModel(all_flexible(chen(), modes=2).with_changes(gravity=9.8))
    q = np.concatenate([RNG.uniform(-3, 3, 3), RNG.normal(scale=0.01, size=6)])
    h = 1e-6
    eye = np.eye(arm.n_coordinates)
    grad = np.array([(arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e))
                     / (2 * h) for e in eye])
    np.testing.assert_allclose(arm.gravity_force(q), grad, rtol=1e-7, atol=1e-8)
    hess = np.array([(arm.gravity_force(q + h * e) - arm.gravity_force(q - h * e)) / (2 * h)
                     for e in eye])
    np.testing.assert_allclose(arm.gravity_hessian(q), hess, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(arm.gravity_hessian(q)[3:, 3:], 0.0, atol=0)


def test_energy_with_gravity_is_conserved_by_the_free_dynamics() -> None:
    from scipy.integrate import solve_ivp

    for params in (lai_flexible3(), all_flexible(chen(passive=(2,)), modes=1).with_changes(
            gravity=9.8)):
        model = FlexibleArmModel(params)
        nq = model.n_coordinates
        q = np.concatenate([RNG.uniform(-2, 2, 3), RNG.normal(scale=0.01, size=model.n_flexible)])
        dq = RNG.normal(size=nq) * np.r_[np.ones(3), 0.1 * np.ones(model.n_flexible)]

        def rhs(_t: float, x: Array, model: FlexibleArmModel = model, nq: int = nq) -> Array:
            return np.concatenate([x[nq:], model.forward_dynamics(x[:nq], x[nq:],
                                                                  np.zeros(3))])

        sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate([q, dq]), method="DOP853",
                        rtol=1e-11, atol=1e-12)
        energy = model.energy(sol.y[:nq].T, sol.y[nq:].T)
        swing = np.ptp(model.potential_energy(sol.y[:nq].T))
        assert swing > 1.0                 # gravity really exchanges energy with the motion
        assert np.max(np.abs(energy - energy[0])) < 1e-8 * swing


def test_modal_damping_dissipates_at_the_documented_rate() -> None:
    # Link 3 clamped-free (joint 3 active): c = 2 zeta omega m_k with the beam formula and the
    # tip-normalized cantilever modal mass m / 4, written out here.
    zeta = 0.03
    params = chen(passive=(2,)).with_changes(friction=(0.01, 0.0, 0.02))
    model = FlexibleArmModel(params, modal_damping=zeta)
    expected = 2 * zeta * beam_formula(1.875104068711961) * (0.1 / 4)
    np.testing.assert_allclose(model.damping_coefficients, [expected], rtol=1e-9)
    q = np.concatenate([RNG.uniform(-2, 2, 3), [0.004]])
    dq = RNG.normal(size=4)
    tau = np.array([0.3, 0.0, -0.2])
    ddq = model.forward_dynamics(q, dq, tau)
    h = 1e-6
    de = (model.energy(q + h * dq, dq + h * ddq) - model.energy(q - h * dq, dq - h * ddq)) / (2 * h)
    # dE/dt = tau . d(alpha)/dt - friction dq_r^2 - c ddelta^2.
    power = (tau @ model.encoder_angles(dq) - 0.01 * dq[0] ** 2 - 0.02 * dq[2] ** 2
             - expected * dq[3] ** 2)
    assert float(de) == pytest.approx(float(power), rel=1e-6)
    assert model.with_modal_damping(0.0).damping_coefficients[0] == 0.0
    assert model.with_passive([3]).modal_damping == (zeta,)


def test_linearization_matches_the_dynamics() -> None:
    model = FlexibleArmModel(all_flexible(chen(), modes=1).with_changes(gravity=9.8),
                             modal_damping=0.02)
    nq = model.n_coordinates
    q0 = np.concatenate([RNG.uniform(-2, 2, 3), RNG.normal(scale=0.01, size=3)])
    tau = np.array([0.5, -0.2, 0.0])
    a, b = model.linearize(q0, tau)
    h = 1e-6
    columns = []
    for e in np.eye(2 * nq):
        plus = model.forward_dynamics(q0 + h * e[:nq], h * e[nq:], tau)
        minus = model.forward_dynamics(q0 - h * e[:nq], -h * e[nq:], tau)
        columns.append((plus - minus) / (2 * h))
    np.testing.assert_allclose(a[nq:], np.array(columns).T, rtol=1e-6, atol=1e-5)
    np.testing.assert_array_equal(a[:nq, nq:], np.eye(nq))
    du = np.zeros(3)
    du[model.active_index] = 1e-3
    step = (model.forward_dynamics(q0, np.zeros(nq), tau + du)
            - model.forward_dynamics(q0, np.zeros(nq), tau)) / 1e-3
    np.testing.assert_allclose(b[nq:].sum(axis=1), step, rtol=1e-8, atol=1e-8)
    # Horizontal, undamped: the nonzero eigenvalues of A are +-i times the "none" frequencies.
    horizontal = FlexibleArmModel(chen(modes=2))
    qr = np.array([0.0, 0.8, 1.9])
    eig = np.linalg.eigvals(horizontal.linearize(qr)[0])
    omega = np.sort(np.abs(eig.imag[eig.imag > 1.0]))
    np.testing.assert_allclose(omega, horizontal.vibration_frequencies(qr), rtol=1e-9)


# -- validation ----------------------------------------------------------------------------------
def test_validation_errors() -> None:
    with pytest.raises(ParameterError, match="at least one flexible link"):
        FlexibleArmModel(load_preset("lai2011_table1"))
    model = FlexibleArmModel(chen())
    with pytest.raises(StateError, match=r"q must have shape \(\.\.\., 3\)"):
        model.mass_matrix(np.zeros(5))
    with pytest.raises(StateError, match="q must be finite"):
        model.partition([0.0, np.nan, 0.0])
    with pytest.raises(StateError, match=r"dq must have shape \(\.\.\., 4\)"):
        model.kinetic_energy(np.zeros(3), np.zeros(3))
    with pytest.raises(ParameterError, match="locked"):
        model.vibration_frequencies(np.zeros(3), locked=cast(Any, "some"))
    with pytest.raises(ParameterError, match="joint_reference"):
        FlexibleArmModel(chen(), joint_reference=cast(Any, "chord"))
    with pytest.raises(ParameterError, match="normalization"):
        FlexibleArmModel(chen(), normalization=cast(Any, "unit"))
    with pytest.raises(ParameterError, match="link 1 is not a flexible link"):
        FlexibleArmModel(chen(), boundary_conditions={1: "pinned-free"})
    with pytest.raises(ParameterError, match=r"boundary_conditions\[3\]"):
        FlexibleArmModel(chen(), boundary_conditions={3: "free-free"})
    with pytest.raises(ParameterError, match="passive_joints"):
        model.with_passive([4])
    with pytest.raises(ParameterError, match="at least one joint must be active"):
        model.with_passive([1, 2, 3])
    heavy = chen().links[2]
    links = (*chen().links[:2], replace(heavy, mass=0.2))
    with pytest.raises(ParameterError, match=r"links\[2\]\.mass"):
        FlexibleArmModel(chen().with_changes(links=links))
    with pytest.raises(ParameterError, match=r"links\[0\] has no beam data"):
        all_flexible(load_preset("lai2011_table1"))
    with pytest.raises(ParameterError, match="beams must have 3 entries"):
        all_flexible(chen(), [None])
    with pytest.raises(ParameterError, match="modes"):
        all_flexible(chen(), modes=0)
    with pytest.raises(ParameterError, match="n must be an integer >= 2"):
        uniform_flexible_arm(1, length=0.5, linear_density=0.2, youngs_modulus=YOUNG,
                             area_moment=AREA, passive_joints=[1])
    with pytest.raises(ParameterError, match="youngs_modulus"):
        uniform_flexible_arm(3, length=0.5, linear_density=0.2, youngs_modulus=-1.0,
                             area_moment=AREA, passive_joints=[1])
    with pytest.raises(ParameterError, match="link must be an integer"):
        model.point_position(np.zeros(4), 4, 0.1)
    with pytest.raises(StateError, match="x must lie"):
        model.point_position(np.zeros(4), 3, 0.7)
    # A flexible link is fine wherever it sits, rigid ones keep their own data.
    rigid_tail = ArmParameters(
        links=(Link(0.1, 0.5, 0.25, 0.1 * 0.25 / 12, FlexibleLink(YOUNG, AREA, RHO)),
               Link(1.0, 0.5, 0.2, 0.03)), passive_joints=(2,), gravity=0.0)
    assert FlexibleArmModel(rigid_tail).boundary == {1: "clamped-free"}
