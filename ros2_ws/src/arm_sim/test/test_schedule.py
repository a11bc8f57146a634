"""sim_node without DDS: the simulated arm (commands, watchdog, sim time, set_state, reset,
divergence) driving arm_model's plant, the lockstep gate, the real-time schedule; the
pre-serialized messages against rclpy's serializer; the exit code on a bad parameter."""

from __future__ import annotations

import math

import pytest
from arm_model import ArmModel
from arm_model.fast3 import Chain3
from arm_model.plant import PlantConfig
from arm_sim.errors import CommandError, SimError
from arm_sim.parameters import PAPER_X0, plant_config, read, sim_settings
from arm_sim.schedule import LockstepGate, RealTimeSchedule, SimulatedArm


@pytest.fixture(scope="module")
def model() -> ArmModel:
    return ArmModel.from_source("lai2011_table1")


def simulated(model: ArmModel, **values: object) -> SimulatedArm:
    """The arm sim_node builds from these parameter values (the rest default)."""
    checked = read(values)
    return SimulatedArm(model, plant_config(checked, model), sim_settings(checked, model))


def test_steps_are_the_plants_closed_form_rk4_bit_for_bit(model: ArmModel) -> None:
    arm = simulated(model, command_timeout=0.0)      # no watchdog
    arm.set_command([1.5, -2.0])
    chain = Chain3(model)
    x = PAPER_X0
    for _ in range(200):
        arm.step()
        x = chain.rk4_step(x, (1.5, 0.0, -2.0), 1e-3)
    assert arm.plant.state == x
    assert arm.steps == 200 and arm.t == pytest.approx(0.2, abs=1e-15)
    assert arm.t_ns == 200_000_000
    assert arm.plant.applied == (1.5, 0.0, -2.0)


def test_substeps_divide_the_period(model: ArmModel) -> None:
    fine = simulated(model, rate_hz=500.0, dt=0.0005)
    assert fine.plant.substeps == 4 and fine.plant.dt == pytest.approx(0.0005)
    with pytest.raises(SimError, match="parameter dt: dt must be > 0 and divide the period"):
        simulated(model, rate_hz=1000.0, dt=0.0003)


def test_saturation_at_the_plant_limits(model: ArmModel) -> None:
    arm = simulated(model, torque_limits=[30.0, 40.0])
    arm.set_command([100.0, -100.0])
    arm.step()
    assert arm.plant.applied == (30.0, 0.0, -40.0)
    own = simulated(model)      # [] = the model's own limits (30, 40 in the preset)
    assert own.plant.limits == (30.0, 40.0)


@pytest.mark.parametrize("values, match", [
    ([1.0], "must hold 2 values"),
    ([1.0, 2.0, 3.0], "must hold 2 values"),
    ([math.nan, 0.0], "must be finite"),
    ([0.0, math.inf], "must be finite"),
    ([-math.inf, 0.0], "must be finite"),
])
def test_malformed_commands_never_reach_the_plant(model: ArmModel, values: list[float],
                                                  match: str) -> None:
    arm = simulated(model)
    arm.set_command([2.0, 3.0])
    with pytest.raises(CommandError, match=match):
        arm.set_command(values)
    arm.step()
    assert arm.plant.applied == (2.0, 0.0, 3.0)       # the last valid command is still applied
    assert all(math.isfinite(v) for v in arm.plant.state)


def test_watchdog_zeroes_torque_once_after_the_timeout(model: ArmModel) -> None:
    arm = simulated(model, command_timeout=0.01)
    arm.set_command([1.0, 1.0])
    warnings: list[str] = []
    applied = []
    for _ in range(30):
        warnings += arm.step()
        applied.append(arm.plant.applied)
    # Age 0..10 ms is within the timeout (11 steps), from 11 ms on the torque is zero.
    assert applied[:11] == [(1.0, 0.0, 1.0)] * 11
    assert applied[11:] == [(0.0, 0.0, 0.0)] * 19
    assert len(warnings) == 1 and "watchdog" in warnings[0]
    arm.set_command([0.5, 0.5])                  # a new command recovers at once
    arm.step()
    assert arm.plant.applied == (0.5, 0.0, 0.5) and not arm.watchdog_tripped


def test_the_watchdogs_zero_goes_through_the_motors(model: ArmModel) -> None:
    """The watchdog zeroes the command; a lagging motor winds down, it does not jump."""
    arm = simulated(model, command_timeout=0.002, motor_lag=0.5)
    arm.set_command([4.0, 4.0])
    torques = []
    for _ in range(6):
        arm.step()
        torques.append(arm.plant.applied[0])
    assert torques == [2.0, 3.0, 3.5, 1.75, 0.875, 0.4375]


def test_no_command_means_zero_torque(model: ArmModel) -> None:
    arm = simulated(model)
    assert arm.step() == [] and arm.plant.applied == (0.0, 0.0, 0.0)


def test_noise_is_seeded_and_does_not_touch_the_true_state(model: ArmModel) -> None:
    a = simulated(model, noise_position=0.01, noise_velocity=0.1, seed=7)
    b = simulated(model, noise_position=0.01, noise_velocity=0.1, seed=7)
    qa, dqa = a.measurement()
    qb, dqb = b.measurement()
    assert (qa, dqa) == (qb, dqb)
    assert qa != list(PAPER_X0[:3]) and a.plant.state == PAPER_X0


def test_set_state_and_reset(model: ArmModel) -> None:
    arm = simulated(model, delay_steps=1)
    arm.set_state([0.1, 0.2, 0.3], [0.0, 0.0, 0.0])
    assert arm.plant.state == (0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    with pytest.raises(SimError, match="3 values each"):
        arm.set_state([0.1], [0.0, 0.0, 0.0])
    with pytest.raises(SimError, match="position and velocity must be finite"):
        arm.set_state([0.1, 0.2, 0.3], [0.0, math.nan, 0.0])
    with pytest.raises(SimError, match="position and velocity must be finite, every"):
        arm.set_state([0.1, 0.2, 0.3], [0.0, 1e6, 0.0])
    arm.set_command([1.0, 1.0])
    arm.step()
    arm.step()
    assert arm.plant.applied == (1.0, 0.0, 1.0)
    arm.reset()
    assert arm.plant.state == PAPER_X0 and arm.command is None and arm.steps == 2
    arm.set_command([1.0, 1.0])
    arm.step()                                    # the delay line starts empty again
    assert arm.plant.applied == (0.0, 0.0, 0.0)


def test_divergence_holds_the_last_finite_state(model: ArmModel) -> None:
    arm = simulated(model, rate_hz=10.0, torque_limits=[1e12, 1e12])
    arm.set_command([1e12, -1e12])
    warnings: list[str] = []
    for _ in range(20):
        warnings += arm.step()
    assert arm.plant.diverged and sum("diverged" in w for w in warnings) == 1
    assert all(math.isfinite(v) for v in arm.plant.state)
    assert arm.steps == 20                       # sim time runs on
    arm.set_state([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    arm.set_command([0.0, 0.0])
    assert arm.step() == [] and not arm.plant.diverged


def test_the_plant_options_reach_the_arm(model: ArmModel) -> None:
    """Friction, lag, delay, noise and pulses from the node's parameters: the same run as
    arm_model's plant with the same PlantConfig, stepped directly."""
    from arm_model.plant import Plant

    values = {"coulomb": [0.3, 0.2, 0.1], "damping": [0.1, 0.0, 0.1], "motor_lag": 0.7,
              "delay_steps": 2, "torque_noise": 0.2, "noise_velocity": 0.01, "seed": 5,
              "perturbations": [2.0, 0.05, 0.01, 3.0], "plant_scale": 1.05,
              "plant_settings": ["links.2.mass=6.0"], "command_timeout": 0.0}
    arm = simulated(model, **values)
    config = PlantConfig(scale=1.05, settings=(("links.2.mass", 6.0),),
                         torque_limits=(30.0, 40.0), noise_velocity=0.01, seed=5,
                         delay_steps=2, damping=(0.1, 0.0, 0.1), coulomb=(0.3, 0.2, 0.1),
                         torque_noise=0.2, motor_lag=0.7, perturbations=((2, 0.05, 0.01, 3.0),))
    assert arm.plant.config == config
    plant = Plant(model, config, PAPER_X0, 1e-3)
    for k in range(200):
        q, dq = arm.measurement()
        assert q + dq == plant.measure()
        command = [-5.0 * q[0] - dq[0], -3.0 * q[2] - dq[2]]
        arm.set_command(command)
        arm.step()
        plant.step(command, k * 1e-3)
        assert arm.plant.state == plant.state and arm.plant.applied == plant.applied


def test_lockstep_gate() -> None:
    gate = LockstepGate(timeout_s=1.0, period_s=0.001)
    gate.published(now=10.0)
    assert not gate.ready(10.5)
    assert gate.command_arrived() is False       # in sync: nothing to announce
    assert gate.ready(10.5) and gate.stepping() is None
    gate.published(now=11.0)
    assert not gate.ready(11.9) and gate.ready(12.0)
    message = gate.stepping()                    # a timeout: warn once, then real time
    assert message is not None and "lockstep" in message and not gate.synced
    gate.published(now=12.0)
    assert gate.ready(12.001) and gate.stepping() is None
    assert gate.command_arrived() is True        # back in lockstep


def test_wire_bytes_equal_rclpys_serializer() -> None:
    from arm_tools.wire import (
        Float64ArrayCodec,
        JointStateDecoder,
        JointStateEncoder,
        serialize_canonical,
        zero_padding,
    )
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    names = ["joint1", "joint2", "joint3"]
    encoded = JointStateEncoder(names).encode(3_000_000_007, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0],
                                              [7.0, 0.0, 9.0])
    msg = JointState(name=names, position=[1.0, 2.0, 3.0], velocity=[4.0, 5.0, 6.0],
                     effort=[7.0, 0.0, 9.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 7
    # rclpy's bytes with their padding zeroed (the RMW leaves stale memory there) ...
    assert encoded == serialize_canonical(msg)
    raw = serialize_message(msg)
    assert len(raw) == len(encoded) and deserialize_message(raw, JointState) == msg
    # ... and zeroing touches the padding only: the message reads back the same.
    assert deserialize_message(zero_padding(raw, JointState), JointState) == msg
    assert deserialize_message(encoded, JointState) == msg
    decoder = JointStateDecoder(names)
    assert decoder.decode(encoded) == (3.000000007, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    msg.header.frame_id = "base"          # another layout: the caller deserializes instead
    assert decoder.decode(serialize_message(msg)) is None
    codec = Float64ArrayCodec()
    for data in ([], [1.5], [1.5, -2.5], [1.0, 2.0, 3.0]):
        raw = serialize_message(Float64MultiArray(data=data))
        assert codec.encode(data) == zero_padding(raw, Float64MultiArray)
        assert codec.decode(raw) == data and codec.decode(codec.encode(data)) == data
        assert deserialize_message(codec.encode(data), Float64MultiArray).data.tolist() == data
    assert len(codec.encode([])) == 16        # the exact CDR size (the estimate says 20)
    with_layout = Float64MultiArray(data=[1.0, 2.0])
    with_layout.layout.dim = [MultiArrayDimension(label="joints", size=2, stride=2)]
    with_layout.layout.data_offset = 1
    assert codec.decode(serialize_message(with_layout)) == [1.0, 2.0]


def test_real_time_schedule_catches_up_and_skips() -> None:
    schedule = RealTimeSchedule(period_s=0.001, max_catch_up=5)
    schedule.restart(now=100.0, steps=0)
    assert schedule.due(100.0005, 0) == 0          # step 1 is due at 100.001
    assert schedule.due(100.001, 0) == 1 and schedule.late == 0
    assert schedule.due(100.0043, 1) == 3 and schedule.late == 2   # a late tick catches up
    assert schedule.due(100.0143, 4) == 5 and schedule.skipped == 5  # too late: skip the rest
    assert schedule.due(100.0143, 9) == 0          # and the schedule moved on
    schedule.restart(now=200.0, steps=9)           # leaving pause: no burst
    assert schedule.due(200.0, 9) == 0 and schedule.due(200.001, 9) == 1


def test_sim_node_exits_2_on_a_bad_parameter() -> None:
    import subprocess

    from arm_tools.launch import node_command

    for arg, message in (("rate_hz:=-5.0", "parameter rate_hz must be a number in (0, 100000] Hz"),
                         ("rate_hz:=-5", "parameter rate_hz must be a number in (0, 100000] Hz"),
                         ("coulomb:=[0.1, 0.1]", "coulomb must be 3 finite values"),
                         ("perturbations:=[1.0, 0.5, 0.1]", "quadruples"),
                         ("motor_lag:=3.0", "parameter motor_lag must be a number in (0, 2]"),
                         ("model:=no_such_arm", "no_such_arm")):
        result = subprocess.run(node_command("arm_sim", "sim_node", ["--ros-args", "-p", arg]),
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 2, result.stdout + result.stderr
        assert message in result.stdout + result.stderr
        assert "Traceback" not in result.stderr
