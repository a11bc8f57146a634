"""torque_limited: closed-loop outcomes within the paper's torque limits (Lai 2011 Table 1).

The scenarios are real closed-loop simulations (RK4 plant at 1 kHz that saturates at the
limits); the assertions are on the outcome (balanced, times, peaks, final state), never on
values taken from the controller.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_controller.errors import ControllerError
from arm_controller.registry import make_batch_law, make_controller
from arm_experiments.episode import EpisodeConfig, PlantOptions
from arm_experiments.sweep import simulate_batch
from arm_model import ArmModel, rk4_step, wrap_angle

LIMITS = (30.0, 40.0)
X0_PAPER = [math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0]
HANGING = [math.pi, 0.0, 0.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def model() -> ArmModel:
    return ArmModel.from_preset("lai2011_table1")


def test_paper_x0_and_hanging_rest_balance_within_limits(model: ArmModel) -> None:
    """Paper's x0 and the exact hanging rest (where eq. (19) alone stalls): balanced within
    25 s, plant torques within 30 / 40 N m, held to the end with wrapped |x| < 1e-3."""
    law = make_batch_law("torque_limited", model, 3, None, LIMITS)
    x0 = np.array([X0_PAPER, HANGING, [2.0, 0.0, -1.0, 0.0, 0.0, 0.0]])
    result = simulate_batch(model, law, x0, EpisodeConfig(duration=20.0, dt=1e-3),
                            PlantOptions(torque_limits=LIMITS))
    assert result.balanced.all(), result.final_mode
    assert np.all(result.time_to_balance <= 25.0)
    assert np.all(result.peak_effort <= np.array(LIMITS) + 1e-9)
    assert np.max(np.abs(result.final_state)) < 1e-3
    # The hanging rest is left at once: the swing-up plan starts there (no stall).
    assert result.first_pumping[1] == 0.0


def test_commands_never_exceed_limits_with_noise_and_delay(model: ArmModel) -> None:
    """The controller's own commands stay within the limits at every step, also with a
    mismatched plant (+10 % mass), velocity noise and a one-step delay."""
    law = make_batch_law("torque_limited", model, 4, None, LIMITS)
    plant = ArmModel(model.params.scaled(1.1))
    rng = np.random.default_rng(3)
    x = np.array([X0_PAPER, HANGING, [0.3, 0.0, 0.2, 0.0, 0.0, 0.0],
                  [-2.5, 0.0, 2.5, 0.0, 0.0, 0.0]])
    law.reset(x.shape[0])
    pending = np.zeros((x.shape[0], 2))
    peak = np.zeros(2)
    tau = np.zeros((x.shape[0], 3))
    for k in range(4000):
        dq = x[:, 3:] + rng.normal(scale=0.01, size=(x.shape[0], 3))
        command = law.compute(k * 1e-3, x[:, :3], dq)
        peak = np.maximum(peak, np.abs(command).max(axis=0))
        command, pending = pending, command
        tau[:, 0], tau[:, 2] = command[:, 0], command[:, 1]
        x = rk4_step(plant, x, tau, 1e-3)
    assert np.all(peak <= np.array(LIMITS))
    assert np.all(np.isfinite(x))


def test_deterministic_for_a_fixed_seed(model: ArmModel) -> None:
    """Same seed, same noisy closed loop: identical metrics and final states."""
    config = EpisodeConfig(duration=3.0, dt=1e-3)
    plant = PlantOptions(torque_limits=LIMITS, noise_velocity=0.01, delay_steps=1, seed=11)
    x0 = np.array([X0_PAPER, [1.0, 0.0, -2.0, 0.0, 0.0, 0.0]])
    runs = [simulate_batch(model, make_batch_law("torque_limited", model, 2, None, LIMITS),
                           x0, config, plant) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].final_state, runs[1].final_state)
    np.testing.assert_array_equal(runs[0].peak_effort, runs[1].peak_effort)
    assert list(runs[0].final_mode) == list(runs[1].final_mode)


def test_single_controller_matches_batch_and_logs_transitions(model: ArmModel) -> None:
    """The per-step controller follows the same law as the batch one and records modes."""
    ctrl = make_controller("torque_limited", model, None, LIMITS)
    law = make_batch_law("torque_limited", model, 1, None, LIMITS)
    x = np.array(X0_PAPER)
    for k in range(500):
        u = ctrl.compute(k * 1e-3, x[:3], x[3:])
        ub = law.compute(k * 1e-3, x[None, :3], x[None, 3:])[0]
        np.testing.assert_allclose(u, ub)
        tau = np.array([u[0], 0.0, u[1]])
        x = rk4_step(model, x, tau, 1e-3)
    assert ctrl.transitions[0].to_mode == "posture"
    assert ctrl.status().controller == "torque_limited"
    assert abs(float(wrap_angle(x[2]))) < math.pi / 8     # the posture law straightens link 3


@pytest.mark.parametrize(("params", "field"), [
    ({"margin": 1.5}, "margin"),
    ({"q_track": [1, 2]}, "q_track"),
    ({"abort_angle": -1.0}, "abort_angle"),
    ({"max_rate": -1.0}, "max_rate"),
    ({"max_rate": "fast"}, "max_rate"),
    ({"nonsense": 1.0}, "nonsense"),
])
def test_bad_parameters_name_the_field(model: ArmModel, params: dict[str, object],
                                       field: str) -> None:
    with pytest.raises(ControllerError, match=field):
        make_controller("torque_limited", model, params, LIMITS)


def test_model_without_passive_joint_2_is_rejected(model: ArmModel) -> None:
    other = ArmModel(model.params.with_changes(passive_joints=(3,)))
    with pytest.raises(ControllerError, match="passive"):
        make_controller("torque_limited", other, None, LIMITS)
