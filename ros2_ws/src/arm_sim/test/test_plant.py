"""The simulator core without DDS: stepping, saturation, watchdog, command checks, lockstep;
the pre-serialized messages against rclpy's serializer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_model import ArmModel, rk4_step
from arm_model.fast3 import Chain3
from arm_sim.plant import PAPER_X0, CommandError, LockstepGate, Plant, SimConfig, SimError


@pytest.fixture(scope="module")
def model() -> ArmModel:
    return ArmModel.from_source("lai2011_table1")


def test_steps_match_arm_model_rk4_bit_for_bit(model: ArmModel) -> None:
    plant = Plant(model, SimConfig(rate_hz=1000.0, command_timeout=0.0))   # no watchdog
    plant.set_command([1.5, -2.0])
    chain = Chain3(model)
    x = PAPER_X0
    for _ in range(200):
        plant.step()
        x = chain.rk4_step(x, (1.5, 0.0, -2.0), 1e-3)
    assert plant.state == x
    assert plant.steps == 200 and plant.t == pytest.approx(0.2, abs=1e-15)
    assert plant.applied == (1.5, 0.0, -2.0)
    # The general integrator agrees with the fast path to rounding.
    xs = np.array(PAPER_X0)
    for _ in range(200):
        xs = rk4_step(model, xs, np.array([1.5, 0.0, -2.0]), 1e-3)
    np.testing.assert_allclose(plant.state, xs, rtol=0, atol=1e-10)


def test_substeps_divide_the_period(model: ArmModel) -> None:
    fine = Plant(model, SimConfig(rate_hz=500.0, dt=0.0005))
    assert fine.substeps == 4 and fine.dt == pytest.approx(0.0005)
    with pytest.raises(SimError, match="dt must be > 0 and divide"):
        Plant(model, SimConfig(rate_hz=1000.0, dt=0.0003))


def test_saturation_at_the_plant_limits(model: ArmModel) -> None:
    plant = Plant(model, SimConfig(torque_limits=(30.0, 40.0)))
    plant.set_command([100.0, -100.0])
    plant.step()
    assert plant.applied == (30.0, 0.0, -40.0)
    own = Plant(model, SimConfig())      # () = the model's own limits (30, 40 in the preset)
    assert own.limits == (30.0, 40.0)


@pytest.mark.parametrize("values, match", [
    ([1.0], "must hold 2 values"),
    ([1.0, 2.0, 3.0], "must hold 2 values"),
    ([math.nan, 0.0], "must be finite"),
    ([0.0, math.inf], "must be finite"),
    ([-math.inf, 0.0], "must be finite"),
])
def test_malformed_commands_never_reach_the_integrator(model: ArmModel, values: list[float],
                                                       match: str) -> None:
    plant = Plant(model, SimConfig())
    plant.set_command([2.0, 3.0])
    with pytest.raises(CommandError, match=match):
        plant.set_command(values)
    plant.step()
    assert plant.applied == (2.0, 0.0, 3.0)       # the last valid command is still applied
    assert all(math.isfinite(v) for v in plant.state)


def test_watchdog_zeroes_torque_once_after_the_timeout(model: ArmModel) -> None:
    plant = Plant(model, SimConfig(command_timeout=0.01))
    plant.set_command([1.0, 1.0])
    warnings: list[str] = []
    applied = []
    for _ in range(30):
        warnings += plant.step()
        applied.append(plant.applied)
    # Age 0..10 ms is within the timeout (11 steps), from 11 ms on the torque is zero.
    assert applied[:11] == [(1.0, 0.0, 1.0)] * 11
    assert applied[11:] == [(0.0, 0.0, 0.0)] * 19
    assert len(warnings) == 1 and "watchdog" in warnings[0]
    plant.set_command([0.5, 0.5])                  # a new command recovers at once
    plant.step()
    assert plant.applied == (0.5, 0.0, 0.5) and not plant.watchdog_tripped


def test_no_command_means_zero_torque(model: ArmModel) -> None:
    plant = Plant(model, SimConfig())
    assert plant.step() == [] and plant.applied == (0.0, 0.0, 0.0)


def test_noise_is_seeded_and_does_not_touch_the_true_state(model: ArmModel) -> None:
    a = Plant(model, SimConfig(noise_position=0.01, noise_velocity=0.1, seed=7))
    b = Plant(model, SimConfig(noise_position=0.01, noise_velocity=0.1, seed=7))
    qa, dqa = a.measurement()
    qb, dqb = b.measurement()
    assert (qa, dqa) == (qb, dqb)
    assert qa != list(PAPER_X0[:3]) and a.state == PAPER_X0


@pytest.mark.parametrize("config, match", [
    (SimConfig(rate_hz=0.0), "rate_hz"),
    (SimConfig(initial_state=(0.0,) * 5), "initial_state must hold 6"),
    (SimConfig(initial_state=(math.nan,) * 6), "initial_state must be finite"),
    (SimConfig(command_timeout=-1.0), "command_timeout"),
    (SimConfig(noise_velocity=math.inf), "noise_velocity"),
    (SimConfig(torque_limits=(30.0,)), "torque_limits must be 2 positive"),
    (SimConfig(torque_limits=(30.0, -1.0)), "torque_limits must be 2 positive"),
    (SimConfig(lockstep_timeout=0.0), "lockstep_timeout"),
])
def test_bad_settings_name_the_field(model: ArmModel, config: SimConfig, match: str) -> None:
    with pytest.raises(SimError, match=match):
        Plant(model, config)


def test_set_state_and_reset(model: ArmModel) -> None:
    plant = Plant(model, SimConfig())
    plant.set_state([0.1, 0.2, 0.3], [0.0, 0.0, 0.0])
    assert plant.state == (0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    with pytest.raises(SimError, match="3 values each"):
        plant.set_state([0.1], [0.0, 0.0, 0.0])
    with pytest.raises(SimError, match="velocity must be finite"):
        plant.set_state([0.1, 0.2, 0.3], [0.0, math.nan, 0.0])
    plant.set_command([1.0, 1.0])
    plant.step()
    plant.reset()
    assert plant.state == PAPER_X0 and plant.command is None and plant.steps == 1


def test_divergence_holds_the_last_finite_state(model: ArmModel) -> None:
    plant = Plant(model, SimConfig(rate_hz=10.0, torque_limits=(1e12, 1e12)))
    plant.set_command([1e12, -1e12])
    warnings: list[str] = []
    for _ in range(20):
        warnings += plant.step()
    assert plant.diverged and any("diverged" in w for w in warnings)
    assert all(math.isfinite(v) for v in plant.state)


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
    from arm_sim.plant import RealTimeSchedule

    schedule = RealTimeSchedule(period_s=0.001, max_catch_up=5)
    schedule.restart(now=100.0, steps=0)
    assert schedule.due(100.0005, 0) == 0          # step 1 is due at 100.001
    assert schedule.due(100.001, 0) == 1 and schedule.late == 0
    assert schedule.due(100.0043, 1) == 3 and schedule.late == 2   # a late tick catches up
    assert schedule.due(100.0143, 4) == 5 and schedule.skipped == 5  # too late: skip the rest
    assert schedule.due(100.0143, 9) == 0          # and the schedule moved on
    schedule.restart(now=200.0, steps=9)           # leaving pause: no burst
    assert schedule.due(200.0, 9) == 0 and schedule.due(200.001, 9) == 1


def _defaults() -> dict[str, object]:
    from arm_sim.parameters import PARAMETERS

    return {spec.name: spec.default for spec in PARAMETERS}


def test_node_parameters_map_to_the_config() -> None:
    from arm_sim.plant import config_from_parameters

    values = {**_defaults(), "rate_hz": 500, "torque_limits": [30, 40.0], "lockstep": True}
    config = config_from_parameters(values)
    assert config.rate_hz == 500.0 and config.torque_limits == (30.0, 40.0) and config.lockstep
    assert config_from_parameters(_defaults()) == SimConfig()


@pytest.mark.parametrize("name, value", [
    ("rate_hz", "fast"), ("dt", True), ("initial_state", "pi"), ("torque_limits", [30, "x"]),
    ("seed", -1), ("seed", 1.5), ("lockstep", "yes"), ("command_timeout", None),
])
def test_bad_parameter_types_name_the_parameter(name: str, value: object) -> None:
    from arm_sim.plant import config_from_parameters

    with pytest.raises(SimError, match=f"parameter {name} must be"):
        config_from_parameters({**_defaults(), name: value})


def test_sim_node_exits_2_on_a_bad_parameter() -> None:
    import subprocess

    from arm_tools.launch import node_command

    for arg, message in (("rate_hz:=-5.0", "rate_hz must be a number in (0, 100000]"),
                         ("model:=no_such_arm", "no_such_arm")):
        result = subprocess.run(node_command("arm_sim", "sim_node", ["--ros-args", "-p", arg]),
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 2, result.stdout + result.stderr
        assert message in result.stdout + result.stderr
        assert "Traceback" not in result.stderr
