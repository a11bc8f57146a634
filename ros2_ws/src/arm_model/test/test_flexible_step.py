"""The flexible arm's simulation step: compiled kernel vs the numpy model, the substep rule,
and the free vibration of Chen 2007's arm (issue 19)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from arm_model import ArmParameters, load_preset
from arm_model._jit import python_function
from arm_model.errors import ParameterError, StateError
from arm_model.flexible import FlexibleArmModel, all_flexible
from arm_model.flexible_step import (
    FlexibleStepper,
    _accelerations,
    _rk4_mode_errors,
    _rk4_steps,
    pack_coefficients,
    reference_step,
    step_rule,
)
from numpy.typing import NDArray

Array = NDArray[np.floating[Any]]
RNG = np.random.default_rng(19)


def chen(modes: int = 1, passive: tuple[int, ...] = (3,), gravity: float = 0.0) -> ArmParameters:
    params = load_preset("chen2007_table1")
    links = list(params.links)
    beam = links[2].flexible
    assert beam is not None
    links[2] = replace(links[2], flexible=replace(beam, modes=modes))
    return params.with_changes(links=tuple(links), passive_joints=passive, gravity=gravity)


def models() -> list[FlexibleArmModel]:
    return [FlexibleArmModel(chen()),
            FlexibleArmModel(chen(modes=2, passive=(2,), gravity=9.8), modal_damping=0.05),
            FlexibleArmModel(load_preset("lai2011_table1_flexible3"), modal_damping=0.01),
            FlexibleArmModel(all_flexible(chen(gravity=9.8), modes=2), joint_reference="axis",
                             modal_damping=[0.01, 0.0, 0.02, 0.0, 0.03, 0.0]),
            FlexibleArmModel(all_flexible(chen(passive=(1,)).with_changes(
                friction=(0.0, 0.1, 0.05)), modes=1))]


def random_state(model: FlexibleArmModel) -> tuple[Array, Array]:
    nq = model.n_coordinates
    x = np.concatenate([RNG.uniform(-3, 3, model.n), RNG.normal(scale=0.01, size=model.n_flexible),
                        RNG.normal(size=model.n), RNG.normal(scale=0.3, size=model.n_flexible)])
    tau = np.zeros(model.n)
    tau[model.active_index] = RNG.normal(size=len(model.active_joints))
    assert x.shape == (2 * nq,)
    return x, tau


@pytest.mark.parametrize("index", range(5))
def test_kernel_matches_forward_dynamics_and_reference_rk4(index: int) -> None:
    model = models()[index]
    stepper = FlexibleStepper(model)
    nq = model.n_coordinates
    for _ in range(5):
        x, tau = random_state(model)
        expected = model.forward_dynamics(x[:nq], x[nq:], tau)
        np.testing.assert_allclose(stepper.accelerations(x, tau), expected, rtol=1e-11,
                                   atol=1e-11 * np.max(np.abs(expected)))
        np.testing.assert_allclose(stepper.step(x, tau, 2e-3, 2),
                                   reference_step(model, x, tau, 2e-3, 2), rtol=1e-12,
                                   atol=1e-13)
        # Over 0.2 s, h = 1 ms: rounding differences grow with the (chaotic) motion, but a
        # different ODE would be off by far more.
        compiled: Array = x
        reference: Array = x
        for _ in range(100):
            compiled = stepper.step(compiled, tau, 2e-3, 2)
            reference = reference_step(model, reference, tau, 2e-3, 2)
        np.testing.assert_allclose(compiled, reference, rtol=1e-9, atol=1e-10)
    # The kernel's Python source (what runs without numba) is the same arithmetic.
    x, tau = random_state(model)
    out = np.empty(2 * nq)
    python_function(_rk4_steps)(model.n, pack_coefficients(model.dynamics_coefficients()), x,
                                tau, 1e-3, 2, out)
    np.testing.assert_allclose(out, reference_step(model, x, tau, 2e-3, 2), rtol=1e-12,
                               atol=1e-13)
    assert python_function(_accelerations) is not None


def test_step_validation_names_the_field() -> None:
    model = FlexibleArmModel(chen())
    stepper = FlexibleStepper(model)
    x = np.zeros(8)
    with pytest.raises(StateError, match="x must be 8 finite numbers"):
        stepper.step(np.zeros(7), np.zeros(3), 1e-3)
    with pytest.raises(StateError, match="x must be 8 finite numbers"):
        stepper.step(np.r_[np.nan, np.zeros(7)], np.zeros(3), 1e-3)
    with pytest.raises(StateError, match="tau must be 3 finite joint torques"):
        stepper.step(x, [0.0, np.inf, 0.0], 1e-3)
    with pytest.raises(StateError, match="tau must be 0 on passive joint"):
        stepper.step(x, [0.0, 0.0, 0.1], 1e-3)
    with pytest.raises(ParameterError, match="dt must be a finite step > 0"):
        stepper.step(x, np.zeros(3), -1e-3)
    with pytest.raises(ParameterError, match="substeps must be an integer >= 1"):
        stepper.step(x, np.zeros(3), 1e-3, 0)
    with pytest.raises(ParameterError, match="energy_drift"):
        step_rule(model, energy_drift=0.0)


def test_rk4_error_per_period_follows_the_series_of_the_docstring() -> None:
    # |R(iy)|^2 = 1 - y^6/72 + y^8/576 and arg R(iy) = y - y^5/120 + O(y^7), written out:
    for y in (0.1, 0.3):
        energy_per_period, frequency_error = _rk4_mode_errors(y)
        steps = 2 * math.pi / y
        assert energy_per_period == pytest.approx(steps * y**6 / 72, rel=0.05)
        assert frequency_error == pytest.approx(y**4 / 120, rel=0.05)

    def gain(y: float) -> float:
        z = 1j * y
        return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)

    assert gain(2.82) < 1.0 < gain(2.84)                 # the imaginary-axis limit 2 sqrt 2


def test_step_rule_bounds_the_highest_frequency_and_refuses_unstable_steps() -> None:
    model = FlexibleArmModel(chen(modes=2))
    rule = step_rule(model)
    assert step_rule(model) is rule                       # cached
    # An independent, finer grid over (q2, q3) never exceeds the rule's omega_max.
    grid = np.linspace(0.0, 2 * math.pi, 181)
    mesh = np.stack(np.meshgrid(grid, grid, indexing="ij"), -1).reshape(-1, 2)
    fine = model.vibration_frequencies(np.c_[np.zeros(len(mesh)), mesh])[:, -1]
    assert fine.max() <= rule.omega_max * (1 + 1e-9)
    assert rule.omega_max <= fine.max() * 1.001
    # Undamped: the stable step is RK4's imaginary-axis limit 2 sqrt 2 / omega_max.
    assert rule.stable_step * rule.omega_max == pytest.approx(2 * math.sqrt(2), rel=1e-6)
    # Accurate: the highest mode loses at most 1e-7 of its energy per second.
    h = 1e-3 / rule.substeps(1e-3)
    assert rule.omega_max**6 * h**5 / 72 <= 1e-7
    h_fewer = 1e-3 / (rule.substeps(1e-3) - 1)
    assert rule.omega_max**6 * h_fewer**5 / 72 > 1e-7
    rule.check(rule.stable_step)
    with pytest.raises(StateError, match=r"dt = 0\.01 s per RK4 step is unstable .* mode 2 "
                                         r"\(largest coordinate delta3_[12]\).*needs a step <="):
        rule.check(0.01)
    # Damping is included: with zeta = 0.9 the limit is where |R(lambda h)| = 1 for the
    # eigenvalues lambda of the damped linearization at the rule's configuration.
    heavy = model.with_modal_damping(0.9)
    damped = step_rule(heavy)
    assert damped.stable_step != pytest.approx(rule.stable_step, rel=1e-3)
    lam = np.linalg.eigvals(heavy.linearize(np.array(damped.configuration))[0])
    lam = lam[np.abs(lam) > 1e-6]

    def gains(h: float) -> Array:
        z = lam * h
        return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)

    assert np.all(gains(damped.stable_step) <= 1 + 1e-9)
    assert np.max(gains(1.001 * damped.stable_step)) > 1


def test_free_vibration_of_chen_arm() -> None:
    """Issue 19 "Free vibration", at the model level: joints free, no torque, no gravity, the
    arm straight with a 1 mm tip deflection. The tip deflection's dominant frequency over 5 s
    (zero crossings) equals vibration_frequencies(q, locked="none") within 0.5 %, and kinetic +
    elastic energy stays constant within 1e-6 relative over 10 s (1 kHz, the rule's substeps)."""
    model = FlexibleArmModel.from_preset("chen2007_table1")
    assert model.params.gravity == 0.0
    stepper = FlexibleStepper(model)
    dt = 1e-3
    rule = step_rule(model)
    substeps = rule.substeps(dt)
    x = np.zeros(8)
    x[3] = 1e-3                               # tip normalization: delta3_1 is the tip deflection
    nq = model.n_coordinates
    energy0 = float(model.energy(x[:nq], x[nq:]))
    tau = np.zeros(3)
    tip = [x[3]]
    energies = [energy0]
    out = np.empty(8)
    for _ in range(10_000):
        stepper.step_unchecked(x, tau, dt / substeps, substeps, out)
        x = out.copy()
        tip.append(x[3])
        energies.append(float(model.energy(x[:nq], x[nq:])))
    signal = np.array(tip[:5001])
    times = np.arange(len(signal)) * dt
    sign = np.signbit(signal)
    k = np.flatnonzero(sign[1:] != sign[:-1])
    crossings = times[k] - signal[k] * dt / (signal[k + 1] - signal[k])   # linear interpolation
    measured = math.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0])
    expected = float(model.vibration_frequencies(np.zeros(3), locked="none")[0])
    assert measured == pytest.approx(expected, rel=0.005)
    assert measured == pytest.approx(expected, rel=1e-4)      # what it really is
    assert np.max(np.abs(np.array(energies) - energy0)) < 1e-6 * energy0
    assert np.ptp(signal) > 1.9e-3                             # it really vibrates
