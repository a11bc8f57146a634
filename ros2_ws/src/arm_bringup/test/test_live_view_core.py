"""The view's messages without ROS or a server (arm_bringup.live_view_core), and its usage
errors through armctl (exit 2, the option named)."""

from __future__ import annotations

import json
import math

import pytest
from arm_bringup.graph import urdf_file
from arm_bringup.live_view_core import (
    COMMANDS,
    ENERGY,
    JOINT_STATES,
    TF,
    ViewError,
    ViewFeed,
    encode,
)
from arm_bringup.tf_frames import TfChain
from arm_model import ArmModel

NAMES = ["joint1", "joint2", "joint3"]


def _feed(rate_hz: float = 100.0, limits: tuple[float, ...] = (30.0, 40.0)) -> ViewFeed:
    arm = ArmModel.from_source("lai2011_table1")
    return ViewFeed(urdf_file().read_text(), arm.energy, arm.upright_energy, [0, 2], limits,
                    rate_hz)


def test_states_are_sampled_at_the_rate_of_their_stamps() -> None:
    feed = _feed(100.0)
    due = [t for t in range(0, 50_000_000, 1_000_000)          # 1 kHz for 50 ms
           if feed.joint_state(t, NAMES, [0.1, 0.2, 0.3], [0.0] * 3, [0.0] * 3)]
    assert due == [0, 10_000_000, 20_000_000, 30_000_000, 40_000_000]


def test_one_state_gives_tf_joint_states_and_energy_with_its_stamp() -> None:
    feed = _feed()
    q, dq = [math.pi, 0.1, -0.4], [0.5, -1.0, 2.0]
    out = {m.topic: m for m in feed.joint_state(1_234_567_891, NAMES, q, dq, [1.0, 0.0, -2.0])}
    assert set(out) == {TF, JOINT_STATES, ENERGY}
    assert all(m.t_ns == 1_234_567_891 for m in out.values())
    expected = TfChain.from_urdf(urdf_file().read_text()).transforms(dict(zip(NAMES, q,
                                                                              strict=True)))
    got = json.loads(json.dumps(out[TF].payload))["transforms"]      # through JSON, exactly
    base = got.pop(0)           # the URDF's root link is world itself
    assert (base["parent_frame_id"], base["child_frame_id"]) == ("world", "base_link")
    assert base["translation"] == {"x": 0.0, "y": 0.0, "z": 0.0}
    assert base["rotation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    for (parent, child, xyz, quat), t in zip(expected, got, strict=True):
        assert (t["parent_frame_id"], t["child_frame_id"]) == (parent, child)
        assert tuple(t["translation"][k] for k in "xyz") == xyz
        assert tuple(t["rotation"][k] for k in "xyzw") == quat
        assert t["timestamp"] == {"sec": 1, "nsec": 234_567_891}
    arm = ArmModel.from_source("lai2011_table1")
    energy = out[ENERGY].payload
    assert energy["energy"] == float(arm.energy(q, dq))
    assert energy["energy_error"] == energy["energy"] - arm.upright_energy


def test_commands_against_limits_take_the_latest_state_stamp() -> None:
    feed = _feed()
    assert feed.commands([1.0, 2.0]) == []              # no state yet: no stamp
    feed.joint_state(5_000_000, NAMES, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    (msg,) = feed.commands([-30.0, 20.0])
    assert msg.topic == COMMANDS and msg.t_ns == 5_000_000
    assert msg.payload["joints"] == ["joint1", "joint3"]
    assert msg.payload["limit"] == [30.0, 40.0] and msg.payload["fraction"] == [-1.0, 0.5]
    assert msg.payload["saturated"] == [True, False]
    assert feed.commands([1.0, 1.0]) == []              # same stamp: not due again


def test_unlimited_joints_have_a_null_limit() -> None:
    feed = _feed(limits=(math.inf, 40.0))
    feed.joint_state(0, NAMES, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    (msg,) = feed.commands([5.0, 4.0])
    assert msg.payload["limit"] == [None, 40.0] and msg.payload["fraction"] == [0.0, 0.1]
    json.dumps(msg.payload, allow_nan=False)


def test_non_finite_numbers_become_null_in_strict_json() -> None:
    feed = _feed()
    msgs = feed.joint_state(0, NAMES, [0.1, math.nan, 0.0], [0.0, math.inf, 0.0], [0.0] * 3)
    decoded = {m.topic: json.loads(encode(m.payload)) for m in msgs}   # strict: no NaN
    assert decoded[JOINT_STATES]["position"] == [0.1, None, 0.0]
    assert ENERGY not in decoded          # no energy of a non-finite state
    finite = feed.joint_state(10_000_000, NAMES, [0.1, 0.2, 0.3], [0.0] * 3, [0.0] * 3)
    assert encode(finite[0].payload) == json.dumps(finite[0].payload).encode()


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"rate_hz": 0.0}, "--rate"), ({"rate_hz": math.nan}, "--rate"),
    ({"limits": (30.0,)}, "--torque-limit needs 2"), ({"limits": (30.0, -1.0)}, "> 0"),
])
def test_bad_feed_input_names_the_option(kwargs: dict[str, object], needle: str) -> None:
    with pytest.raises(ViewError, match=needle):
        _feed(**kwargs)   # type: ignore[arg-type]


@pytest.mark.parametrize(("args", "needle"), [
    (["--port", "70000"], "--port must be in 0..65535"),
    (["--rate", "-1"], "--rate"),
    (["--torque-limit", "a,b"], "--torque-limit"),
    (["--model", "no_such_preset"], "--model"),
    (["--urdf", "/nonexistent/arm.urdf"], "--urdf"),
])
def test_armctl_view_usage_errors_exit_2(args: list[str], needle: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    from arm_tools.cli import main

    assert main(["view", *args]) == 2
    assert needle in capsys.readouterr().err
