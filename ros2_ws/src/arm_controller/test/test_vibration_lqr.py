"""vibration_lqr and vibration_lqr_rigid in closed loop with the flexible arm (Chen 2007
eqs. (10)-(13); issue 19 "Damping"), through an RK4 integration of FlexibleArmModel, no ROS."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_controller.errors import ControllerError
from arm_controller.registry import controller_class, make_controller
from arm_controller.vibration_lqr import VibrationLQR, VibrationLQRRigid, reduced_model
from arm_model import ArmModel
from arm_model.flexible import FlexibleArmModel
from arm_model.flexible_step import FlexibleStepper, step_rule
from numpy.typing import NDArray

Array = NDArray[np.float64]
REGULAR = np.radians([0.0, 60.0, 45.0])       # sigma_min of Gamma 4.7 (Fig. 2 scale 0..7.4)
SINGULAR = np.radians([0.0, 0.0, 90.0])       # a rank-deficient point of Fig. 2


def closed_loop(model: FlexibleArmModel, law: VibrationLQR | VibrationLQRRigid,
                x0: Array, duration: float, dt: float = 1e-3) -> tuple[Array, Array]:
    """Times and elastic energies of the law at 1 kHz (ZOH) on the model, RK4 substeps of
    the step rule; the law sees the encoder angles and the measured modal state."""
    stepper = FlexibleStepper(model)
    substeps = step_rule(model).substeps(dt)
    nq, n = model.n_coordinates, model.n
    x = np.array(x0, dtype=float)
    out = np.empty_like(x)
    tau = np.zeros(n)
    energies = [float(model.elastic_energy(x[:nq]))]
    for k in range(round(duration / dt)):
        law.measure_elastic(x[n:nq], x[nq + n:])
        tau[model.active_index] = law.compute(k * dt, model.encoder_angles(x[:nq]),
                                              model.encoder_angles(x[nq:]))
        stepper.step_unchecked(x, tau, dt / substeps, substeps, out)
        x, out = out, x
        energies.append(float(model.elastic_energy(x[:nq])))
    return np.arange(len(energies), dtype=np.float64) * dt, np.array(energies, dtype=np.float64)


def time_to_fall(times: Array, energies: Array, factor: float) -> float:
    """First time after which the elastic energy stays below energies[0] / factor (its
    envelope: the energy oscillates between elastic and kinetic)."""
    envelope = np.maximum.accumulate(energies[::-1])[::-1]
    below = np.flatnonzero(envelope < energies[0] / factor)
    return float(times[below[0]]) if below.size else math.inf


def start(model: FlexibleArmModel, q: Array, deflection: float = 5e-3) -> Array:
    x = np.zeros(2 * model.n_coordinates)
    x[: model.n] = q
    x[model.n] = deflection                      # tip normalization: the tip deflection in m
    return x


def test_registered_as_vibration_laws_not_swing_up_laws() -> None:
    assert controller_class("vibration_lqr") is VibrationLQR
    assert controller_class("vibration_lqr_rigid") is VibrationLQRRigid
    assert VibrationLQR.uses_elastic_state and not VibrationLQRRigid.uses_elastic_state
    assert not VibrationLQR.swing_up and not VibrationLQRRigid.swing_up
    # Built from the rigid ArmModel the nodes make from the same preset.
    law = make_controller("vibration_lqr", ArmModel.from_preset("chen2007_table1"),
                          {"target": list(REGULAR)})
    assert isinstance(law, VibrationLQR) and law.flexible.boundary == {3: "pinned-free"}


def test_reduced_model_is_the_linearization_with_the_passive_joint_eliminated() -> None:
    # Chen 2007 eqs. (10)-(12) against the full linearization (FlexibleArmModel.linearize,
    # tested against finite differences): the rows [a, f] of its accelerations.
    for passive in ([3], [2]):
        model = FlexibleArmModel.from_preset("chen2007_table1", modal_damping=0.02).with_passive(
            passive)
        a, b = reduced_model(model, REGULAR)
        full_a, full_b = model.linearize(REGULAR)
        nq = model.n_coordinates
        keep = np.concatenate([model.active_index, model.flexible_index])
        size = len(keep)
        np.testing.assert_allclose(b[size:], full_b[nq + keep], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(a[size:, :size][:, -1:], full_a[nq + keep][:, [nq - 1]],
                                   rtol=1e-10)               # the stiffness column of q_f
        np.testing.assert_allclose(a[size:, -1:], full_a[nq + keep][:, [2 * nq - 1]],
                                   rtol=1e-10)               # the damping column of dq_f


def test_damping_at_a_regular_configuration_beats_the_rigid_lqr() -> None:
    """Issue 19 "Damping": from a 5 mm tip deflection at (q2, q3) = (60, 45) deg, joint 3
    passive, vibration_lqr divides the elastic energy by >= 100 within 5 s; the rigid LQR at
    the same configuration with the same weights is measurably worse: its 100x time is at
    least 5 times longer. Measured: 0.46 s against 4.99 s (11x); at 0.46 s the rigid law
    leaves 73x more elastic energy, and after 5 s 9e-4 of it against 5e-22."""
    model = FlexibleArmModel.from_preset("chen2007_table1")
    law = VibrationLQR(model, {"target": list(REGULAR)})
    rigid = VibrationLQRRigid(model, {"target": list(REGULAR)})
    assert law.uncontrollable_modes == 0
    times, energies = closed_loop(model, law, start(model, REGULAR), 5.0)
    fast = time_to_fall(times, energies, 100.0)
    assert fast <= 5.0
    times_r, energies_r = closed_loop(model, rigid, start(model, REGULAR), 5.0)
    slow = time_to_fall(times_r, energies_r, 100.0)
    assert slow >= 5.0 * fast
    # At the moment vibration_lqr reaches 100x, the rigid law has removed far less.
    index = int(np.searchsorted(times, fast))
    assert np.max(energies_r[index:index + 100]) > 10 * np.max(energies[index:index + 100])


def sampled_closed_loop(law: VibrationLQR | VibrationLQRRigid) -> Array:
    """Eigenvalues of the 1 kHz loop with the torque held over each period (ZOH), from the
    law's continuous reduced model: A_d - B_d K."""
    from scipy.linalg import expm

    size, inputs = law.b.shape
    block = np.zeros((size + inputs, size + inputs))
    block[:size, :size] = law.a
    block[:size, size:] = law.b
    sampled = expm(block * law.period)
    return np.asarray(np.linalg.eigvals(sampled[:size, :size] - sampled[:size, size:] @ law.gain))


def test_rank_deficient_point_leaves_the_mode_alone_at_first_order() -> None:
    # Joint 3 passive at (0, 90) deg: every torque the active joints can apply moves the pin
    # along link 3, so the mode is unreachable at first order (Gamma loses rank). The design
    # runs on the controllable subspace and the sampled closed loop keeps the undamped mode
    # (a pair on the unit circle at exp(+-i omega period)).
    model = FlexibleArmModel.from_preset("chen2007_table1")
    law = VibrationLQR(model, {"target": list(SINGULAR)})
    assert law.uncontrollable_modes == 1
    eig = sampled_closed_loop(law)
    on_circle = eig[np.abs(np.abs(eig) - 1.0) < 1e-9]
    assert on_circle.size == 2
    omega = float(model.vibration_frequencies(SINGULAR, locked="active")[0])
    np.testing.assert_allclose(np.abs(np.angle(on_circle)), omega * law.period, rtol=1e-6)
    for passive in ([3], [2]):
        arm = model.with_passive(passive)
        for cls in (VibrationLQR, VibrationLQRRigid):
            regular = cls(arm, {"target": list(REGULAR)})
            assert np.max(np.abs(sampled_closed_loop(regular))) < 1.0


def test_rigid_lqr_destabilizes_the_clamped_link_at_1_khz() -> None:
    # Joint 2 passive, link 3 clamped-free: the rigid law's rate gain on joint 3 acts on the
    # light root of the 0.1 kg beam (Table 1 has no hub inertia), a pole far beyond what a
    # 1 kHz loop holding the torque can follow. On the flexible arm's own linearization
    # (FlexibleArmModel.linearize, every coordinate, sampled with ZOH) the rigid law is
    # unstable, vibration_lqr (designed on the sampled flexible model) is not.
    from scipy.linalg import expm

    model = FlexibleArmModel.from_preset("chen2007_table1").with_passive([2])
    a, b = model.linearize(REGULAR)
    nq = model.n_coordinates
    block = np.zeros((2 * nq + 2, 2 * nq + 2))
    block[: 2 * nq, : 2 * nq] = a
    block[: 2 * nq, 2 * nq:] = b
    sampled = expm(block * 1e-3)
    a_d, b_d = sampled[: 2 * nq, : 2 * nq], sampled[: 2 * nq, 2 * nq:]
    active = list(model.active_index)
    radius = {}
    for cls in (VibrationLQR, VibrationLQRRigid):
        law = cls(model, {"target": list(REGULAR)})
        gain = np.zeros((2, 2 * nq))                    # on [q, dq] of the full model
        gain[:, active] = law.gain[:, :2]
        if cls is VibrationLQR:
            gain[:, nq - 1] = law.gain[:, 2]
            gain[:, [nq + j for j in active]] = law.gain[:, 3:5]
            gain[:, 2 * nq - 1] = law.gain[:, 5]
        else:
            gain[:, [nq + j for j in active]] = law.gain[:, 2:]
        radius[cls] = float(np.max(np.abs(np.linalg.eigvals(a_d - b_d @ gain))))
    assert radius[VibrationLQRRigid] > 2.0                # measured 3.32
    # vibration_lqr leaves the passive joint's conserved momentum alone: radius 1, not above.
    assert radius[VibrationLQR] <= 1.0 + 1e-9


def test_measured_elastic_state_and_encoder_angles() -> None:
    model = FlexibleArmModel.from_preset("chen2007_table1")
    law = VibrationLQR(model, {"target": list(REGULAR)})
    x = start(model, REGULAR + np.array([0.0, 0.01, -0.02]), 3e-3)
    x[4:] = [0.1, -0.2, 0.3, 0.05]
    nq = model.n_coordinates
    full = law.compute(0.0, x[:nq], x[nq:])
    law.measure_elastic(x[3:4], x[7:8])
    measured = law.compute(0.0, model.encoder_angles(x[:nq]), model.encoder_angles(x[nq:]))
    np.testing.assert_allclose(measured, full, rtol=1e-13)
    # q3 itself is not what the encoder reads on the pinned link: passing it as the encoder
    # angle would be a different state (the passive joint is not fed back, but q_f is).
    assert law.status().extras["elastic_energy"] == pytest.approx(
        float(model.elastic_energy(x[:nq])), rel=1e-12)
    fresh = VibrationLQR(model, {"target": list(REGULAR)})
    with pytest.raises(ControllerError, match="needs the measured elastic state"):
        fresh.compute(0.0, REGULAR, np.zeros(3))
    with pytest.raises(ControllerError, match=r"q_f must be 1 finite modal values"):
        fresh.measure_elastic([0.0, 0.0], [0.0])
    with pytest.raises(ControllerError, match=r"dq_f must be 1 finite modal values"):
        fresh.measure_elastic([0.0], [math.nan])
    # The rigid law needs no elastic measurement.
    rigid = VibrationLQRRigid(model, {"target": list(REGULAR)})
    assert rigid.compute(0.0, REGULAR, np.zeros(3)) == pytest.approx(np.zeros(2), abs=1e-12)


def test_bad_parameters_name_the_field() -> None:
    model = FlexibleArmModel.from_preset("chen2007_table1")
    with pytest.raises(ControllerError, match="target must be 3 finite joint angles"):
        VibrationLQR(model, {"target": [0.0, 1.0]})
    with pytest.raises(ControllerError, match="target must be 3 finite joint angles"):
        VibrationLQR(model, {"target": [0.0, math.nan, 1.0]})
    with pytest.raises(ControllerError, match="weight_elastic must be a finite number >= 0"):
        VibrationLQR(model, {"weight_elastic": -1.0})
    with pytest.raises(ControllerError, match="weight_torque must be a finite number > 0"):
        VibrationLQRRigid(model, {"weight_torque": 0.0})
    with pytest.raises(ControllerError, match="unknown parameter"):
        VibrationLQR(model, {"gain": 1.0})
    with pytest.raises(ControllerError, match="gravity must be 0"):
        VibrationLQR(ArmModel.from_preset("lai2011_table1_flexible3"))
    with pytest.raises(ControllerError, match="at least one flexible link"):
        VibrationLQR(ArmModel.from_preset("lai2011_table1"))
