"""armctl's graph verbs against plain-rclpy probe nodes, each in its own process."""

from __future__ import annotations

import json
import os
import stat
import sys
from pathlib import Path
from typing import Any

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]
SPIN = "3"  # discovery time for the list verbs: the machine is shared and often loaded


def test_topic_pub_reaches_another_process(spawn: Any, probe: Any, armctl: Any,
                                           run: Any) -> None:
    sink = spawn(probe("sink"))
    sink.read_json("ready")
    out = run(armctl("topic", "pub", "-t", "3", "-r", "20", "/chatter", "std_msgs/msg/String",
                     "{data: hello}"))
    assert out.returncode == 0, out.stderr
    assert "publisher: beginning loop" in out.stdout
    assert "publishing #3: std_msgs.msg.String(data='hello')" in out.stdout
    assert [sink.read_json("data")["data"] for _ in range(3)] == ["hello"] * 3


def test_topic_echo_list_and_hz(spawn: Any, probe: Any, armctl: Any, run: Any) -> None:
    spawn(probe("talker", "-r", "__ns:=/arm")).read_line()
    echo = run(armctl("topic", "echo", "--once", "/arm/joint_states", "--timeout", "20"))
    assert echo.returncode == 0, echo.stderr
    text, sep, rest = echo.stdout.partition("---\n")
    assert sep and rest == ""
    import yaml

    msg = yaml.safe_load(text)
    assert msg["name"] == ["j1", "j2"] and msg["position"][1] == -1.0
    assert list(msg) == ["header", "name", "position", "velocity", "effort"]  # field order
    field = run(armctl("topic", "echo", "--times", "2", "--field", "name", "/arm/joint_states",
                       "sensor_msgs/msg/JointState"))
    assert field.stdout == "['j1', 'j2']\n---\n" * 2, field.stderr

    listing = run(armctl("topic", "list", "-t", "--spin-time", SPIN))
    assert "/arm/joint_states [sensor_msgs/msg/JointState]" in listing.stdout.splitlines()

    hz = run(armctl("topic", "hz", "/arm/joint_states", "--duration", "3.5"))
    assert hz.returncode == 0, hz.stderr
    rates = [float(line.split(":")[1]) for line in hz.stdout.splitlines()
             if line.startswith("average rate:")]
    assert rates and 80.0 < rates[-1] < 120.0  # the probe publishes at 100 Hz


def test_service_call_and_lists(spawn: Any, probe: Any, armctl: Any, run: Any) -> None:
    spawn(probe("server", "-r", "__ns:=/sim")).read_json("ready")
    call = run(armctl("service", "call", "/sim/trigger", "std_srvs/srv/Trigger"))
    assert call.returncode == 0, call.stderr
    assert "requester: making request: std_srvs.srv.Trigger_Request()" in call.stdout
    assert "std_srvs.srv.Trigger_Response(success=True, message='triggered 1')" in call.stdout
    call = run(armctl("service", "call", "/sim/set_state", "arm_interfaces/srv/SetState",
                      "{position: [1.0, 2.0], velocity: [0.5, 0.5]}"))
    assert "SetState_Response(success=True, message='sum=4')" in call.stdout, call.stderr

    services = run(armctl("service", "list", "-t", "--spin-time", SPIN)).stdout.splitlines()
    assert "/sim/trigger [std_srvs/srv/Trigger]" in services
    assert "/sim/set_state [arm_interfaces/srv/SetState]" in services
    assert not [s for s in services if "_armctl" in s]  # the CLI's own node is hidden
    nodes = run(armctl("node", "list", "--spin-time", SPIN)).stdout.splitlines()
    assert nodes == ["/sim/probe"]
    everything = run(armctl("node", "list", "-a", "--spin-time", SPIN)).stdout.splitlines()
    assert any(n.startswith("/_armctl_node_list_") for n in everything)

    missing = run(armctl("service", "call", "/nobody", "std_srvs/srv/Trigger", "--timeout", "1"))
    assert missing.returncode == 1
    assert "armctl: service /nobody not available within 1 s" in missing.stderr


def test_param_list_get_set(spawn: Any, probe: Any, armctl: Any, run: Any) -> None:
    spawn(probe("server")).read_json("ready")

    def param(*args: str) -> Any:
        return run(armctl("param", *args))

    names = param("list", "/probe").stdout.splitlines()
    assert {"  gain", "  label", "  joints", "  use_sim_time"} <= set(names)
    assert param("get", "/probe", "gain").stdout == "Double value is: 1.5\n"
    assert param("get", "/probe", "joints").stdout == "String values are: ['a', 'b']\n"
    assert param("set", "/probe", "gain", "2.5").stdout == "Set parameter successful\n"
    assert param("get", "/probe", "gain", "--hide-type").stdout == "2.5\n"
    wrong = param("set", "/probe", "gain", "text")
    assert wrong.returncode == 1 and wrong.stdout.startswith("Setting parameter failed: ")
    assert param("get", "/probe", "gain").stdout == "Double value is: 2.5\n"  # unchanged
    missing = param("get", "/nobody", "x", "--timeout", "0.5")
    assert missing.returncode == 1 and "Node not found: /nobody" in missing.stderr
    every = param("list", "--spin-time", SPIN).stdout
    assert "/probe:\n" in every and "  gain\n" in every


def test_run_resolves_through_the_ament_index(tmp_path: Path, armctl: Any,
                                              ros_env: dict[str, str]) -> None:
    # A package installed the way colcon installs one: index marker + <prefix>/lib/<pkg>/<exe>.
    prefix = tmp_path / "install" / "demo_pkg"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "demo_pkg").touch()
    exe = prefix / "lib" / "demo_pkg" / "hello"
    exe.parent.mkdir(parents=True)
    exe.write_text(f"#!{sys.executable}\nimport json, sys\nprint(json.dumps(sys.argv[1:]))\n"
                   "sys.exit(7)\n")
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    env = dict(ros_env, AMENT_PREFIX_PATH=f"{prefix}{os.pathsep}{ros_env['AMENT_PREFIX_PATH']}")
    import subprocess

    out = subprocess.run(armctl("run", "demo_pkg", "hello", "a", "--ros-args", "-p", "x:=1"),
                         env=env, capture_output=True, text=True, timeout=30)
    assert out.returncode == 7, out.stderr  # exec'd: the executable's own exit code
    assert json.loads(out.stdout) == ["a", "--ros-args", "-p", "x:=1"]
    nope = subprocess.run(armctl("run", "demo_pkg", "nope"), env=env, capture_output=True,
                          text=True, timeout=30)
    assert nope.returncode == 2
    assert "No executable 'nope' found in package 'demo_pkg' (executables: hello)" in nope.stderr
    bad = subprocess.run(armctl("run", "demo_pkg", "hello", "--ros-args", "-p", "gain"),
                         env=env, capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "invalid --ros-args" in bad.stderr and "-p gain" in bad.stderr


def test_run_finds_the_workspace_executables(armctl: Any, run: Any) -> None:
    # colcon's layout of this workspace: ros2_ws/install/arm_sim/lib/arm_sim/sim_node.
    from arm_tools.verbs.run import executables

    found = executables("arm_sim")
    assert "sim_node" in found and found["sim_node"].parts[-3:] == ("lib", "arm_sim", "sim_node")
