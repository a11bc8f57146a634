"""Bad input: ``armctl: error: ...`` naming the field/argument and its range, exit 2."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from arm_tools.cli import main

pytestmark = [pytest.mark.timeout(120)]


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["topic", "pub", "/x", "std_msgs/msg/Float64MultiArray", "{data: [a]}"],
         "field 'data[0]' is a float64: expected a number, got 'a'"),
        (["topic", "pub", "/x", "builtin_interfaces/msg/Time", "{sec: 1, nanosec: -5}"],
         "field 'nanosec' is a uint32: expected an integer in [0, 4294967295], got -5"),
        (["topic", "pub", "/x", "std_msgs/msg/String", "{nope: 1}"],
         "std_msgs/msg/String has no field 'nope' (its fields: data)"),
        (["topic", "pub", "/x", "foo_msgs/msg/Nope", "{}"], "unknown message type"),
        (["topic", "pub", "/x", "std_msgs/msg/String", "{data: [}"], "not valid YAML"),
        (["topic", "pub", "--rate=-1", "/x", "std_msgs/msg/String"], "--rate must be >= 0"),
        (["topic", "echo", "/x", "bad/type/name/x"], "invalid message type name"),
        (["topic", "echo", "/x", "--field", "a..b"], "--field must be a dotted field path"),
        (["topic", "hz", "/x", "-w", "0"], "--window must be >= 1, got 0"),
        (["service", "call", "/x", "std_srvs/srv/Nope", "{}"], "unknown service type"),
        (["service", "call", "/x", "std_srvs/srv/SetBool", "{data: 2}"],
         "field 'data' is a bool: expected true or false, got 2"),
        (["run", "no_such_pkg", "x"], "Package 'no_such_pkg' not found"),
        (["run", "arm_sim", "nope"], "No executable 'nope' found in package 'arm_sim'"),
        (["bag", "info", "/nonexistent/bag"], "no bag at '/nonexistent/bag'"),
        (["bag", "record"], "bag record needs topics, --type TOPIC:TYPE or -a/--all"),
        (["bag", "record", "--type", "chatter"], "--type expects '/topic:pkg/msg/Type'"),
        (["bag", "play", "/nonexistent/bag", "-r", "0"], "--rate must be positive, got 0.0"),
    ],
)
def test_bad_input_exits_2(args: list[str], text: str,
                           capsys: pytest.CaptureFixture[str]) -> None:
    # In-process: each error comes before rclpy is initialized.
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("armctl: error: ") and text in err


def test_play_unknown_topic(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from arm_tools.bag import BagWriter

    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
    assert main(["bag", "play", str(tmp_path / "bag"), "--topics", "/nope"]) == 2
    assert "topic(s) /nope not in the bag (topics: /chatter)" in capsys.readouterr().err


@pytest.mark.ros
@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["topic", "pub", "/x", "std_msgs/msg/Float64MultiArray", "{data: [a]}"],
         "armctl: error: field 'data[0]' is a float64: expected a number, got 'a'"),
        (["topic", "pub", "-1", "bad name", "std_msgs/msg/String"],
         "armctl: error: Invalid topic name"),
        (["topic", "echo", "/x", "std_msgs/msg/String", "--field", "nope"],
         "armctl: error: --field 'nope': std_msgs/msg/String has no field 'nope'"),
        (["run", "arm_sim", "sim_node", "--ros-args", "--bogus"],
         "armctl: error: unknown --ros-args argument(s): ['--bogus']"),
    ],
)
def test_bad_input_in_a_process(args: list[str], text: str, armctl: Any, run: Any) -> None:
    out = run(armctl(*args))
    assert out.returncode == 2, out.stderr
    assert text in out.stderr and "Traceback" not in out.stderr
