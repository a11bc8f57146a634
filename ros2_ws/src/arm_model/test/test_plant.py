"""The one plant: every option on one state and on a batch (row by row, bit for bit), its
physics (saturation, delay, lag, noise streams, pulses, friction, divergence), its checks."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
import pytest
from arm_model import ArmModel, Link, PlantError, rk4_step
from arm_model.fast3 import Chain3
from arm_model.plant import (
    DIVERGED,
    Plant,
    PlantBatch,
    PlantConfig,
    check_state,
    integration_substeps,
)

X_SWING = (2.0, 0.8, -0.6, 1.0, -2.0, 1.5)
PAPER_X0 = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)     # Lai 2011 section 5


@pytest.fixture(scope="module")
def model() -> ArmModel:
    return ArmModel.from_preset("lai2011_table1")


def feedback(t: float, meas: Sequence[float]) -> list[float]:
    """A command law on plain floats (the same arithmetic for one state and for a row)."""
    return [-20.0 * math.sin(meas[0]) - 3.0 * meas[3] + 5.0 * math.sin(7.0 * t),
            -10.0 * meas[2] - 2.0 * meas[5] + 3.0 * math.cos(5.0 * t)]


def zero_law(t: float, meas: Sequence[float]) -> list[float]:
    return [0.0, 0.0]


def run_one(model: ArmModel, config: PlantConfig, x0: Sequence[float], dt: float,
            substeps: int, periods: int,
            law: Callable[[float, Sequence[float]], list[float]] = feedback
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(states, measurements, full torques) of ``periods`` control periods on one state."""
    plant = Plant(model, config, x0, dt, substeps)
    period = dt * substeps
    states, meas, taus = [plant.state], [], []
    for k in range(periods):
        t = k * period
        measured = plant.measure()
        tau = plant.actuate(law(t, measured), t)
        meas.append(measured)
        taus.append(tau)
        plant.integrate(tau)
        states.append(plant.state)
    return np.array(states), np.array(meas), np.array(taus)


def run_batch(model: ArmModel, configs: list[PlantConfig] | PlantConfig, x0: np.ndarray,
              dt: float, substeps: int, periods: int) -> tuple[np.ndarray, np.ndarray]:
    """(states (K + 1, B, S), measurements (K, B, S)) of the batch, the same law per row."""
    batch = PlantBatch(model, configs, x0, dt, substeps)
    period = dt * substeps
    states, meas = [batch.x.copy()], []
    for k in range(periods):
        t = k * period
        measured = batch.measure(k)
        command = np.array([feedback(t, row) for row in measured.tolist()])
        applied = batch.actuate(k, command)
        batch.accept(batch.integrate(t, applied))
        meas.append(measured.copy())
        states.append(batch.x.copy())
    return np.array(states), np.array(meas)


OPTIONS = {
    "ideal": PlantConfig(),
    "torque_limits": PlantConfig(torque_limits=(5.0, 4.0)),
    "scale": PlantConfig(scale=1.1),
    "settings": PlantConfig(settings=(("links.2.mass", 6.25),)),
    "damping": PlantConfig(damping=(0.2, 0.0, 0.1)),
    "coulomb": PlantConfig(coulomb=(0.3, 0.6, 0.2), coulomb_epsilon=0.05),
    "motor_lag": PlantConfig(motor_lag=0.3),
    "overshooting_lag": PlantConfig(motor_lag=1.7),
    "delay_steps": PlantConfig(delay_steps=3),
    "torque_noise": PlantConfig(torque_noise=0.5, seed=4),
    "measurement_noise": PlantConfig(noise_position=0.01, noise_velocity=0.1, seed=5),
    "perturbations": PlantConfig(perturbations=((1, 0.3, 0.02, 2.0), (2, 0.5, 0.05, -1.0),
                                                (2, 0.52, 0.03, 1.5))),
    "everything": PlantConfig(scale=0.9, settings=(("links.3.inertia", 0.05),),
                              torque_limits=(30.0, 40.0), noise_position=0.002,
                              noise_velocity=0.02, seed=9, delay_steps=2,
                              damping=(0.1, 0.1, 0.1), coulomb=(0.2, 0.0, 0.2),
                              torque_noise=0.2, motor_lag=0.5,
                              perturbations=((2, 0.4, 0.03, 3.0),)),
}


@pytest.mark.parametrize("substeps", [1, 3])
@pytest.mark.parametrize("name", list(OPTIONS))
def test_one_state_and_batch_rows_agree_bit_for_bit(model: ArmModel, name: str,
                                                    substeps: int) -> None:
    """A row of a batch with per-row configs is the one-state plant with that config, at
    every period; its neighbour (another config) does not change it. 1200 periods: the
    noise streams cross a block of draws."""
    config = OPTIONS[name]
    dt = 1e-3 / substeps
    neighbour = PlantConfig(scale=1.05, coulomb=(0.1, 0.1, 0.1), noise_velocity=0.05, seed=1)
    starts = np.array([(0.3, -0.2, 0.1, 0.0, 1.0, 0.0), X_SWING])
    states, meas = run_batch(model, [neighbour, config], starts, dt, substeps, 1200)
    one, one_meas, _ = run_one(model, config, X_SWING, dt, substeps, 1200)
    np.testing.assert_array_equal(states[:, 1], one)
    np.testing.assert_array_equal(meas[:, 1], one_meas)
    mate, _, _ = run_one(model, neighbour, starts[0], dt, substeps, 1200)
    np.testing.assert_array_equal(states[:, 0], mate)
    # the option changes the motion (the test could not pass with the option ignored)
    if name != "ideal":
        ideal, _, _ = run_one(model, PlantConfig(), X_SWING, dt, substeps, 1200)
        assert np.max(np.abs(one - ideal)) > 1e-6


def test_shared_config_batch_is_the_one_state_plant_without_noise(model: ArmModel) -> None:
    """One config for all rows (the sweeps' path, fast3.rollout) equals the one-state plant."""
    config = OPTIONS["everything"]
    quiet = replace(config, noise_position=0.0, noise_velocity=0.0, torque_noise=0.0)
    starts = np.array([X_SWING, PAPER_X0])
    states, _ = run_batch(model, quiet, starts, 1e-3, 1, 600)
    for row, x0 in enumerate(starts):
        one, _, _ = run_one(model, quiet, x0, 1e-3, 1, 600)
        np.testing.assert_array_equal(states[:, row], one)


def test_fast_path_is_the_closed_form_kernel_and_agrees_with_rk4_step(model: ArmModel) -> None:
    plant = Plant(model, PlantConfig(), PAPER_X0, 1e-3)
    chain = Chain3(model)
    x = PAPER_X0
    for _ in range(200):
        plant.step([1.5, -2.0], 0.0)
        x = chain.rk4_step(x, (1.5, 0.0, -2.0), 1e-3)
    assert plant.state == x
    assert plant.applied == (1.5, 0.0, -2.0)
    xs = np.array(PAPER_X0)
    for _ in range(200):
        xs = rk4_step(model, xs, np.array([1.5, 0.0, -2.0]), 1e-3)
    np.testing.assert_allclose(plant.state, xs, rtol=0, atol=1e-10)


def four_links(model: ArmModel) -> ArmModel:
    params = model.params
    link = Link(mass=1.5, length=0.4, com=0.2, inertia=0.02)
    return ArmModel(params.with_changes(links=(*params.links, link), torque_limits=None,
                                        passive_joints=(2,)))


def test_other_link_counts_take_the_model_rk4_step(model: ArmModel) -> None:
    """A 4-link arm: the model's own (numpy) RK4 step, on one state and on a batch with two
    plant models; a pulse on the passive joint is an external torque (allowed)."""
    arm = four_links(model)
    config = PlantConfig(torque_limits=(5.0, 5.0, 5.0), scale=1.2,
                         perturbations=((2, 0.05, 0.01, 1.0),))
    x0 = (0.5, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0, 0.0)
    plant = Plant(arm, config, x0, 1e-3, 2)
    expected = np.array(x0)
    sim = config.plant_model(arm)
    for k in range(100):
        t = k * 2e-3
        tau = plant.actuate([1.0, -7.0, 2.0], t)
        plant.integrate(tau)
        full = np.array([1.0, 0.0, -5.0, 2.0])
        full[1] += math.exp(-0.5 * ((t - 0.05) / 0.01) ** 2) if abs(t - 0.05) < 0.08 else 0.0
        np.testing.assert_allclose(tau, full, rtol=0, atol=1e-15)
        for _ in range(2):
            expected = sim.rk4_step(expected, tau, 1e-3, external=True)
    np.testing.assert_array_equal(plant.state, expected)
    batch = PlantBatch(arm, [PlantConfig(), config], np.array([x0, x0]), 1e-3, 2)
    for k in range(100):
        applied = batch.actuate(k, np.array([[1.0, -7.0, 2.0]] * 2))
        batch.accept(batch.integrate(k * 2e-3, applied))
    np.testing.assert_allclose(batch.x[1], plant.state, rtol=0, atol=1e-12)
    assert np.max(np.abs(batch.x[0] - batch.x[1])) > 1e-3     # row 0: its own (nominal) arm


def test_saturation_clips_the_active_torques(model: ArmModel) -> None:
    plant = Plant(model, PlantConfig(torque_limits=(30.0, 40.0)), PAPER_X0, 1e-3)
    assert plant.actuate([100.0, -100.0], 0.0) == (30.0, 0.0, -40.0)
    assert plant.actuate([-3.0, 2.0], 0.0) == (-3.0, 0.0, 2.0)
    unlimited = Plant(model, PlantConfig(), PAPER_X0, 1e-3)
    assert unlimited.actuate([1e9, -1e9], 0.0) == (1e9, 0.0, -1e9)


def test_delay_holds_zero_then_shifts_the_commands(model: ArmModel) -> None:
    plant = Plant(model, PlantConfig(delay_steps=2), PAPER_X0, 1e-3)
    applied = [plant.actuate([float(k), -float(k)], 0.0) for k in range(1, 6)]
    assert applied == [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, -1.0), (2.0, 0.0, -2.0),
                       (3.0, 0.0, -3.0)]
    plant.reset(PAPER_X0)           # the delay line starts empty again
    assert plant.actuate([7.0, 7.0], 0.0) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("lag", [0.25, 1.6])
def test_motor_lag_is_the_first_order_filter(model: ArmModel, lag: float) -> None:
    """u_k = u_{k-1} + k (c - u_{k-1}) from 0 under a constant command c:
    u_k = c (1 - (1 - k)^(k + 1)) (k the lag, k the period index)."""
    plant = Plant(model, PlantConfig(motor_lag=lag), PAPER_X0, 1e-3)
    for step in range(20):
        tau = plant.actuate([2.0, -1.0], 0.0)
        factor = 1.0 - (1.0 - lag) ** (step + 1)
        assert tau[0] == pytest.approx(2.0 * factor, rel=1e-12)
        assert tau[2] == pytest.approx(-1.0 * factor, rel=1e-12)


def test_torque_noise_is_the_seeded_stream_before_saturation(model: ArmModel) -> None:
    plant = Plant(model, PlantConfig(torque_noise=0.3, seed=11, torque_limits=(30.0, 0.2)),
                  PAPER_X0, 1e-3)
    draws = np.random.default_rng([11, 1]).normal(size=(2500, 2)) * 0.3
    for k in range(2500):
        tau = plant.actuate([1.0, 0.0], 0.0)
        assert tau[0] == 1.0 + draws[k, 0]
        assert tau[2] == max(-0.2, min(0.2, draws[k, 1]))


def test_measurement_noise_is_the_seeded_stream_and_leaves_the_state(model: ArmModel) -> None:
    plant = Plant(model, PlantConfig(noise_position=0.01, noise_velocity=0.1, seed=7),
                  PAPER_X0, 1e-3)
    draws = np.random.default_rng(7).normal(size=(2500, 6)) * np.repeat([0.01, 0.1], 3)
    for k in range(2500):
        assert plant.measure() == [PAPER_X0[i] + draws[k, i] for i in range(6)]
    assert plant.state == PAPER_X0
    exact = Plant(model, PlantConfig(), PAPER_X0, 1e-3)
    assert exact.measure() == list(PAPER_X0)


def test_perturbations_act_on_any_joint_at_the_period_start(model: ArmModel) -> None:
    pulse = (2, 0.1, 0.02, -3.0)             # on the passive joint 2
    plant = Plant(model, PlantConfig(perturbations=(pulse,)), PAPER_X0, 1e-3)
    for t in (0.0, 0.05, 0.09, 0.1, 0.13, 0.3):
        tau = plant.actuate([1.0, 2.0], t)
        z = (t - 0.1) / 0.02
        expected = -3.0 * math.exp(-0.5 * z * z) if abs(z) < 8 else 0.0
        assert tau[0] == 1.0 and tau[2] == 2.0
        assert tau[1] == pytest.approx(expected, rel=1e-15, abs=0.0)
    assert plant.actuate([0.0, 0.0], 0.1)[1] == -3.0


def test_divergence_holds_the_last_finite_state(model: ArmModel) -> None:
    plant = Plant(model, PlantConfig(), PAPER_X0, 0.1)
    steps, last = 0, plant.state
    while plant.step([100.0, -100.0], 0.0):     # RK4 at 10 Hz blows up in two steps
        steps, last = steps + 1, plant.state
    assert steps >= 1 and plant.diverged and plant.state == last
    assert all(abs(v) < DIVERGED for v in plant.state)
    assert plant.step([0.0, 0.0], 0.0) is False and plant.state == last
    plant.reset(PAPER_X0)
    assert not plant.diverged and plant.step([0.0, 0.0], 0.0)
    # a batch freezes the diverged row only, and gives it zero torque
    batch = PlantBatch(model, PlantConfig(), np.array([PAPER_X0, PAPER_X0]), 0.1)
    for k in range(20):
        applied = batch.actuate(k, np.array([[1e12, -1e12], [0.0, 0.0]]))
        batch.accept(batch.integrate(0.0, applied))
    assert batch.diverged.tolist() == [True, False]
    assert np.all(np.abs(batch.x) < DIVERGED)
    assert batch.actuate(20, np.array([[5.0, 5.0], [5.0, 5.0]])).tolist() == [[0.0, 0.0],
                                                                            [5.0, 5.0]]


def test_the_bound_is_per_coordinate(model: ArmModel) -> None:
    """A state with one coordinate at the bound counts as diverged, one just below does not."""
    near = (DIVERGED - 0.5, 0.0, 0.0, 1000.0, 0.0, 0.0)
    assert check_state(near, 6) == near
    with pytest.raises(PlantError, match="every \\|value\\| < 1e\\+06"):
        check_state((0.0, 0.0, 0.0, 0.0, 0.0, -DIVERGED), 6)
    plant = Plant(model, PlantConfig(), near, 1e-3)
    assert plant.integrate((0.0, 0.0, 0.0)) is False     # q1 crosses the bound (+1 rad)
    assert plant.diverged and plant.state == near
    back = Plant(model, PlantConfig(), (DIVERGED - 0.5, 0.0, 0.0, -1000.0, 0.0, 0.0), 1e-3)
    assert back.integrate((0.0, 0.0, 0.0)) is True and back.state[0] < DIVERGED - 1.4


# -- friction (the physics, on the plant itself) -----------------------------------------
def free_energy_rate(model: ArmModel, config: PlantConfig, dt: float, duration: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(dE/dt by central differences of the passive arm's energy, dq at those times)."""
    states, _, _ = run_one(model, config, X_SWING, dt, 1, round(duration / dt), zero_law)
    energy = model.energy(states[:, :3], states[:, 3:])
    return (energy[2:] - energy[:-2]) / (2 * dt), states[1:-1, 3:]


def test_damping_dissipates_at_b_dq_squared(model: ArmModel) -> None:
    b = np.array([0.3, 0.1, 0.2])
    rate, dq = free_energy_rate(model, PlantConfig(damping=tuple(b)), 1e-4, 1.0)
    expected = -(b * dq * dq).sum(axis=1)
    assert np.max(np.abs(expected)) > 0.5          # the check is not trivially zero
    np.testing.assert_allclose(rate, expected, rtol=2e-4, atol=2e-5)
    # without damping the energy is conserved to the integrator's accuracy
    rate0, _ = free_energy_rate(model, PlantConfig(), 1e-4, 1.0)
    assert np.max(np.abs(rate0)) < 1e-3 * np.max(np.abs(expected))


def test_coulomb_dissipates_at_fc_dq_tanh(model: ArmModel) -> None:
    fc = np.array([0.4, 0.2, 0.3])
    eps = 0.05
    rate, dq = free_energy_rate(model, PlantConfig(coulomb=tuple(fc), coulomb_epsilon=eps),
                                1e-4, 1.0)
    expected = -(fc * dq * np.tanh(dq / eps)).sum(axis=1)
    # looser where a rate crosses zero fast (the tanh's curvature within +-eps)
    np.testing.assert_allclose(rate, expected, rtol=1e-3, atol=1e-4)


def test_coulomb_holds_the_arm_when_gravity_is_below_fc(model: ArmModel) -> None:
    q0 = np.array([math.pi - 0.08, 0.1, -0.1])
    load = np.abs(model.gravity(q0))
    fc = 2.5 * load                     # |G_j| = 0.4 f_cj on every joint
    eps = 0.005                         # narrow regularization, so a small dt (RK4 check)
    dt, periods = 2e-5, 50_000          # 1 s
    x0 = (*q0, 0.0, 0.0, 0.0)
    held, _, _ = run_one(model, PlantConfig(coulomb=tuple(fc), coulomb_epsilon=eps), x0, dt, 1,
                         periods, zero_law)
    free, _, _ = run_one(model, PlantConfig(), x0, dt, 1, periods, zero_law)
    # after the start-up transient the regularized law creeps at eps atanh(|G| / f_c)
    creep = eps * np.arctanh(0.4)
    assert np.max(np.abs(held[periods // 2:, 3:])) < 1.1 * creep
    moved_held = np.max(np.abs(held[:, :3] - q0))
    moved_free = np.max(np.abs(free[:, :3] - q0))
    assert moved_held < 2 * creep * 1.0
    assert moved_free > 50 * moved_held


def test_zero_friction_options_are_the_ideal_plant_bit_for_bit(model: ArmModel) -> None:
    zero = PlantConfig(damping=(0.0, 0.0, 0.0), coulomb=(0.0, 0.0, 0.0))
    np.testing.assert_array_equal(run_one(model, zero, X_SWING, 1e-3, 1, 500)[0],
                                  run_one(model, PlantConfig(), X_SWING, 1e-3, 1, 500)[0])
    # batch: rows without friction are bitwise the shared-plant path, also when another row
    # of the same batch has friction (the per-row kernel)
    starts = np.array([PAPER_X0, X_SWING, X_SWING])
    shared, _ = run_batch(model, PlantConfig(), starts, 1e-3, 1, 500)
    mixed, _ = run_batch(model, [PlantConfig(), zero, PlantConfig(coulomb=(0.5, 0.5, 0.5))],
                         starts, 1e-3, 1, 500)
    np.testing.assert_array_equal(mixed[:, :2], shared[:, :2])
    assert not np.allclose(mixed[-1, 2], shared[-1, 2])


# -- checks ------------------------------------------------------------------------------
@pytest.mark.parametrize("config, field", [
    (PlantConfig(scale=0.0), "scale"),
    (PlantConfig(scale=math.inf), "scale"),
    (PlantConfig(settings=(("links.2.mass",),)), "settings"),     # type: ignore[arg-type]
    (PlantConfig(torque_limits=(30.0,)), "torque_limits must be 2 values"),
    (PlantConfig(torque_limits=(30.0, -1.0)), "torque_limits"),
    (PlantConfig(noise_position=-0.1), "noise_position"),
    (PlantConfig(noise_velocity=math.inf), "noise_velocity"),
    (PlantConfig(seed=-1), "seed"),
    (PlantConfig(seed=1.5), "seed"),                               # type: ignore[arg-type]
    (PlantConfig(delay_steps=-1), "delay_steps"),
    (PlantConfig(delay_steps=True), "delay_steps"),
    (PlantConfig(damping=(-0.1, 0.0, 0.0)), "damping"),
    (PlantConfig(damping=(0.1, math.nan, 0.0)), "damping"),
    (PlantConfig(damping=(0.1, 0.0)), "damping"),
    (PlantConfig(coulomb=(0.0, math.inf, 0.0)), "coulomb"),
    (PlantConfig(coulomb=(0.1, 0.1, 0.1), coulomb_epsilon=0.0), "coulomb_epsilon"),
    (PlantConfig(motor_lag=2.5), "motor_lag"),
    (PlantConfig(motor_lag=0.0), "motor_lag"),
    (PlantConfig(torque_noise=-1.0), "torque_noise"),
    (PlantConfig(perturbations=((4, 1.0, 0.1, 1.0),)), "perturbations: joint"),
    (PlantConfig(perturbations=((1, 1.0, 0.0, 1.0),)), "perturbations"),
    (PlantConfig(perturbations=((1, 1.0, 0.1),)), "perturbations"),  # type: ignore[arg-type]
])
def test_bad_configs_name_the_field_and_its_range(model: ArmModel, config: PlantConfig,
                                                  field: str) -> None:
    with pytest.raises(PlantError, match=field):
        config.validate(model)
    with pytest.raises(PlantError, match=field):
        Plant(model, config, X_SWING, 1e-3)
    with pytest.raises(PlantError, match=field):
        PlantBatch(model, [PlantConfig(), config], np.array([X_SWING] * 2), 1e-3)


def test_unknown_settings_are_refused_by_name(model: ArmModel) -> None:
    with pytest.raises(ValueError, match=r"links\.9\.mass"):
        Plant(model, PlantConfig(settings=(("links.9.mass", 1.0),)), X_SWING, 1e-3)


def test_a_too_narrow_coulomb_regularization_is_refused(model: ArmModel) -> None:
    stiff = PlantConfig(coulomb=(5.0, 5.0, 5.0), coulomb_epsilon=1e-4)
    with pytest.raises(PlantError, match=r"coulomb_epsilon 0\.0001 rad/s is too small for RK4 "
                       r"at dt=0\.001.*use coulomb_epsilon >= "):
        Plant(model, stiff, X_SWING, 1e-3)
    # the largest stable step the model gives is what the check uses: just inside is fine
    largest = model.stable_step(np.array([5.0, 5.0, 5.0]) / 1e-4)
    Plant(model, stiff, X_SWING, 0.99 * largest)
    with pytest.raises(PlantError, match="coulomb_epsilon"):
        PlantBatch(model, [PlantConfig(), stiff], np.array([X_SWING] * 2), 1e-3)


def test_integration_substeps_and_states() -> None:
    assert integration_substeps(1e-3, 1e-3) == 1
    assert integration_substeps(2e-3, 5e-4) == 4
    for dt in (3e-4, 0.0, -1e-3, math.nan, 2e-3):
        with pytest.raises(PlantError, match="dt must be > 0 and divide control_dt"):
            integration_substeps(1e-3, dt, "control_dt")
    with pytest.raises(PlantError, match="x0 must hold 6 values"):
        check_state([0.0] * 5, 6, "x0")
    with pytest.raises(PlantError, match="x0 must be finite"):
        check_state([0.0] * 5 + [math.nan], 6, "x0")
    with pytest.raises(PlantError, match="x0 must be a list of 6 numbers"):
        check_state("pi", 6, "x0")     # type: ignore[arg-type]


def test_summary_is_json_ready() -> None:
    import json

    config = PlantConfig(settings=(("links.2.mass", 6.25),), perturbations=((1, 1.0, 0.1, 2.0),))
    data = json.loads(json.dumps(config.summary()))
    assert data["settings"] == {"links.2.mass": 6.25}
    assert data["perturbations"] == [[1, 1.0, 0.1, 2.0]]
    assert set(data) == set(PlantConfig.__dataclass_fields__)


def test_the_model_supplies_the_stable_step_rule(model: ArmModel) -> None:
    """The plant asks the model for its largest stable step (a flexible arm's modal rule
    lives there): a model with a stiff mode of its own refuses a too long dt."""

    class Stiff(ArmModel):
        def stable_step(self, damping: object) -> float:
            return 2e-4

        def with_parameters(self, params: object) -> Stiff:
            return Stiff(params)  # type: ignore[arg-type]

    stiff = Stiff(model.params)
    with pytest.raises(PlantError, match=r"largest stable RK4 step of this plant, 0\.0002 s"):
        Plant(stiff, PlantConfig(), X_SWING, 1e-3)
    with pytest.raises(PlantError, match="largest stable RK4 step"):
        PlantBatch(stiff, PlantConfig(), np.array([X_SWING]), 1e-3)
    assert Plant(stiff, PlantConfig(), X_SWING, 1e-4, 10).substeps == 10
