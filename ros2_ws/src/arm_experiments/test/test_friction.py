"""Plant friction options: joint damping and (regularized) Coulomb friction, single and batch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_controller.interface import Array, Controller, ControllerStatus, LoopBatchLaw
from arm_experiments.episode import EpisodeConfig, EpisodeError, PlantOptions, simulate
from arm_experiments.sweep import simulate_batch
from arm_model import ArmModel


class Zero(Controller):
    """No torque: the plant's own motion (friction is then the only non-conservative force)."""

    name = "zero"

    def compute(self, t: float, q: Array, dq: Array) -> Array:
        return np.zeros(2)

    def status(self) -> ControllerStatus:
        return ControllerStatus(controller="zero", mode="posture")


@pytest.fixture(scope="module")
def model() -> ArmModel:
    return ArmModel.from_preset("lai2011_table1")


X_SWING = (2.0, 0.8, -0.6, 1.0, -2.0, 1.5)


def energy_rate(model: ArmModel, plant: PlantOptions, config: EpisodeConfig
                ) -> tuple[Array, Array]:
    """(dE/dt by central differences of the recorded energy, the recorded dq at those times)."""
    result = simulate(model, Zero(model), X_SWING, config, plant)
    energy = model.energy(result.q, result.dq)
    rate = (energy[2:] - energy[:-2]) / (2 * config.dt)
    return rate, result.dq[1:-1]


def test_damping_dissipates_at_b_dq_squared(model: ArmModel) -> None:
    b = np.array([0.3, 0.1, 0.2])
    config = EpisodeConfig(duration=1.0, dt=1e-4)
    rate, dq = energy_rate(model, PlantOptions(damping=tuple(b)), config)
    expected = -(b * dq * dq).sum(axis=1)
    assert np.max(np.abs(expected)) > 0.5          # the check is not trivially zero
    np.testing.assert_allclose(rate, expected, rtol=2e-4, atol=2e-5)
    # without damping the energy is conserved to the integrator's accuracy
    rate0, _ = energy_rate(model, PlantOptions(), config)
    assert np.max(np.abs(rate0)) < 1e-3 * np.max(np.abs(expected))


def test_coulomb_dissipates_at_fc_dq_tanh(model: ArmModel) -> None:
    fc = np.array([0.4, 0.2, 0.3])
    eps = 0.05
    config = EpisodeConfig(duration=1.0, dt=1e-4)
    rate, dq = energy_rate(model, PlantOptions(coulomb=tuple(fc), coulomb_epsilon=eps), config)
    expected = -(fc * dq * np.tanh(dq / eps)).sum(axis=1)
    # looser where a rate crosses zero fast (the tanh's curvature within +-eps)
    np.testing.assert_allclose(rate, expected, rtol=1e-3, atol=1e-4)


def test_coulomb_holds_the_arm_when_gravity_is_below_fc(model: ArmModel) -> None:
    q0 = np.array([math.pi - 0.08, 0.1, -0.1])
    load = np.abs(model.gravity(q0))
    fc = 2.5 * load                     # |G_j| = 0.4 f_cj on every joint
    eps = 0.005                         # narrow regularization, so a small dt (RK4 check)
    config = EpisodeConfig(duration=1.0, dt=2e-5)
    x0 = (*q0, 0.0, 0.0, 0.0)
    held = simulate(model, Zero(model), x0, config,
                    PlantOptions(coulomb=tuple(fc), coulomb_epsilon=eps))
    free = simulate(model, Zero(model), x0, config, PlantOptions())
    # after the start-up transient the regularized law creeps at eps atanh(|G| / f_c)
    creep = eps * np.arctanh(0.4)
    late = held.t >= 0.5
    assert np.max(np.abs(held.dq[late])) < 1.1 * creep
    moved_held = np.max(np.abs(held.q - q0))
    moved_free = np.max(np.abs(free.q - q0))
    assert moved_held < 2 * creep * config.duration
    assert moved_free > 50 * moved_held


def test_zero_options_reproduce_the_old_trajectories_exactly(model: ArmModel) -> None:
    from arm_controller.registry import make_batch_law, make_controller

    config = EpisodeConfig(duration=1.0, dt=1e-3)
    x0 = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)
    old = simulate(model, make_controller("lai2011", model, {"policy": "latched"}), x0, config)
    zero = simulate(model, make_controller("lai2011", model, {"policy": "latched"}), x0, config,
                    PlantOptions(damping=(0.0, 0.0, 0.0), coulomb=(0.0, 0.0, 0.0)))
    np.testing.assert_array_equal(old.q, zero.q)
    np.testing.assert_array_equal(old.dq, zero.dq)
    # batch: rows without friction are bitwise the legacy shared-plant path, also when another
    # row of the same batch has friction (the per-row kernel)
    starts = np.array([x0, X_SWING, X_SWING])
    legacy = simulate_batch(model, make_batch_law("lai2011", model, 3), starts, config)
    plants = [PlantOptions(), PlantOptions(damping=(0.0,) * 3, coulomb=(0.0,) * 3),
              PlantOptions(coulomb=(0.5, 0.5, 0.5))]
    mixed = simulate_batch(model, make_batch_law("lai2011", model, 3), starts, config, plants)
    np.testing.assert_array_equal(mixed.final_state[:2], legacy.final_state[:2])
    assert not np.allclose(mixed.final_state[2], legacy.final_state[2])


def test_single_and_batch_have_the_same_friction_physics(model: ArmModel) -> None:
    config = EpisodeConfig(duration=1.5, dt=1e-3)
    plants = [PlantOptions(damping=(0.2, 0.0, 0.1)),
              PlantOptions(coulomb=(0.3, 0.6, 0.2), coulomb_epsilon=0.05),
              PlantOptions(damping=(0.1, 0.1, 0.1), coulomb=(0.5, 0.0, 0.5))]
    starts = np.array([X_SWING] * 3)
    law = LoopBatchLaw([Zero(model) for _ in plants])
    batch = simulate_batch(model, law, starts, config, plants)
    for i, plant in enumerate(plants):
        single = simulate(model, Zero(model), X_SWING, config, plant)
        final = np.concatenate([single.q[-1], single.dq[-1]])
        np.testing.assert_allclose(batch.final_state[i, 3:], final[3:], rtol=1e-9, atol=1e-9)
        wrapped = np.angle(np.exp(1j * final[:3]))
        np.testing.assert_allclose(batch.final_state[i, :3], wrapped, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("options, field", [
    (PlantOptions(damping=(-0.1, 0.0, 0.0)), "damping"),
    (PlantOptions(damping=(0.1, math.nan, 0.0)), "damping"),
    (PlantOptions(damping=(0.1, 0.0)), "damping"),
    (PlantOptions(coulomb=(0.0, math.inf, 0.0)), "coulomb"),
    (PlantOptions(coulomb=(0.1, 0.1, 0.1), coulomb_epsilon=0.0), "coulomb_epsilon"),
    (PlantOptions(coulomb=(5.0, 5.0, 5.0), coulomb_epsilon=1e-4), "coulomb_epsilon"),
    (PlantOptions(motor_lag=2.5), "motor_lag"),
    (PlantOptions(torque_noise=-1.0), "torque_noise"),
    (PlantOptions(perturbations=((4, 1.0, 0.1, 1.0),)), "perturbations"),
    (PlantOptions(perturbations=((1, 1.0, 0.0, 1.0),)), "perturbations"),
])
def test_bad_plant_options_name_the_field(model: ArmModel, options: PlantOptions,
                                          field: str) -> None:
    with pytest.raises(EpisodeError, match=field):
        simulate(model, Zero(model), X_SWING, EpisodeConfig(duration=0.01), options)
