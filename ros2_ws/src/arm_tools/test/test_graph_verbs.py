"""armctl's graph verbs against plain-rclpy probe nodes, each in its own process."""

from __future__ import annotations

import json
import os
import stat
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]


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

    listing = run(armctl("topic", "list", "-t"))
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

    services = run(armctl("service", "list", "-t")).stdout.splitlines()
    assert "/sim/trigger [std_srvs/srv/Trigger]" in services
    assert "/sim/set_state [arm_interfaces/srv/SetState]" in services
    assert not [s for s in services if "_armctl" in s]  # the CLI's own node is hidden
    nodes = run(armctl("node", "list")).stdout.splitlines()
    assert nodes == ["/sim/probe"]
    everything = run(armctl("node", "list", "-a")).stdout.splitlines()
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
    every = param("list").stdout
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
    bare = run(armctl("run", "arm_sim"))  # no executable: say which there are
    assert bare.returncode == 2
    assert "armctl: error: armctl run arm_sim needs an executable: sim_node" in bare.stderr


def test_topic_type_info_and_bw(spawn: Any, probe: Any, armctl: Any, run: Any) -> None:
    spawn(probe("talker", "-r", "__ns:=/arm")).read_line()
    typed = run(armctl("topic", "type", "/arm/joint_states"))
    assert typed.returncode == 0 and typed.stdout == "sensor_msgs/msg/JointState\n", typed
    info = run(armctl("topic", "info", "/arm/joint_states")).stdout
    assert info == ("Type: sensor_msgs/msg/JointState\nPublisher count: 1\n"
                    "Subscription count: 0\n"), info
    verbose = run(armctl("topic", "info", "-v", "/arm/joint_states")).stdout
    blocks = verbose.split("\n\n")  # ros2's layout: one block per line or endpoint
    assert blocks[:2] == ["Type: sensor_msgs/msg/JointState", "Publisher count: 1"], verbose
    endpoint = blocks[2].splitlines()
    assert endpoint[:3] == ["Node name: probe", "Node namespace: /arm",
                            "Topic type: sensor_msgs/msg/JointState"], verbose
    assert endpoint[3].startswith("Topic type hash: RIHS01_")
    assert endpoint[4:7] == ["Endpoint type: PUBLISHER", endpoint[5], "QoS profile:"]
    assert endpoint[5].startswith("GID: ") and "  Reliability: RELIABLE" in endpoint
    assert blocks[3] == "Subscription count: 0"
    unknown = run(armctl("topic", "info", "/arm/nothing"))
    assert unknown.returncode == 1 and "Unknown topic '/arm/nothing'" in unknown.stderr

    bw = run(armctl("topic", "bw", "/arm/joint_states", "--duration", "4"))
    assert bw.returncode == 0, bw.stderr
    lines = bw.stdout.splitlines()
    assert lines[0] == "Subscribed to [/arm/joint_states]"
    # the probe's JointState, serialized: its size does not depend on the counter's value
    from arm_tools.interfaces import typestore

    store = typestore()
    types = store.types
    msg = types["sensor_msgs/msg/JointState"](
        header=types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](
            sec=1, nanosec=2), frame_id=""),
        name=["j1", "j2"], position=np.array([1.0, -1.0]), velocity=np.array([]),
        effort=np.array([]))
    size = len(store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    rate, _, count = lines[-2].partition(" KB/s from ")
    assert 0.8 * 100 * size / 1e3 < float(rate) < 1.2 * 100 * size / 1e3, bw.stdout
    assert count.endswith(" messages")
    mean = f"{size / 1e3:.2f} KB"
    assert lines[-1] == f"\tMessage size mean: {mean} min: {mean} max: {mean}", bw.stdout


def test_node_info(spawn: Any, probe: Any, armctl: Any, run: Any) -> None:
    spawn(probe("server", "-r", "__ns:=/sim")).read_json("ready")
    info = run(armctl("node", "info", "/sim/probe"))
    assert info.returncode == 0, info.stderr
    lines = info.stdout.splitlines()
    assert lines[:3] == ["/sim/probe", "  Subscribers:", ""]  # ros2: an empty section, ""
    assert lines[3] == "  Publishers:"
    assert "    /rosout: rcl_interfaces/msg/Log" in lines
    servers = lines[lines.index("  Service Servers:") + 1: lines.index("  Service Clients:")]
    assert "    /sim/trigger: std_srvs/srv/Trigger" in servers
    assert "    /sim/set_state: arm_interfaces/srv/SetState" in servers
    assert "    /sim/probe/get_parameters: rcl_interfaces/srv/GetParameters" in servers
    assert lines[-4:] == ["  Action Servers:", "", "  Action Clients:", ""]
    missing = run(armctl("node", "info", "/sim/nobody"))
    assert missing.returncode == 1 and "Unable to find node '/sim/nobody'" in missing.stderr


def test_param_dump_loads_back_and_empty_arrays(spawn: Any, probe: Any, armctl: Any,
                                               run: Any, tmp_path: Path) -> None:
    first = spawn(probe("server"))
    first.read_json("ready")
    assert run(armctl("param", "set", "/probe", "gain", "2.5")).returncode == 0
    # rclpy types an empty list as a byte array; the node declared no type (dynamic typing)
    empty = run(armctl("param", "get", "/probe", "limits")).stdout
    assert empty == "Array values are: []\n", empty
    dump = run(armctl("param", "dump", "/probe"))
    assert dump.returncode == 0, dump.stderr
    import yaml

    params = yaml.safe_load(dump.stdout)["/probe"]["ros__parameters"]
    assert params["gain"] == 2.5 and params["label"] == "probe"
    assert params["joints"] == ["a", "b"] and params["lai2011"] == {"eta": 0.5}
    first.kill()
    changed = dict(yaml.safe_load(dump.stdout))
    changed["/probe"]["ros__parameters"]["lai2011"]["eta"] = 0.75
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(changed))
    second = spawn(probe("server", "--params-file", str(tmp_path / "params.yaml")))
    second.read_json("ready")
    assert run(armctl("param", "get", "/probe", "gain")).stdout == "Double value is: 2.5\n"
    assert run(armctl("param", "get", "/probe", "lai2011.eta")).stdout == \
        "Double value is: 0.75\n"


def test_interface_show_and_list(armctl: Any, run: Any) -> None:
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory("arm_interfaces"))
    srv = run(armctl("interface", "show", "arm_interfaces/srv/Controllability"))
    assert srv.returncode == 0, srv.stderr
    assert srv.stdout == (share / "srv" / "Controllability.srv").read_text()  # with comments
    bare = run(armctl("interface", "show", "arm_interfaces/srv/Controllability",
                      "--no-comments")).stdout.splitlines()
    assert "bool gravity" in bare and not [line for line in bare if "#" in line]
    state = run(armctl("interface", "show", "sensor_msgs/msg/JointState",
                       "--no-comments")).stdout.splitlines()
    # nested definitions follow their field, one tab deeper (ros2 interface show)
    assert state[:5] == ["std_msgs/Header header", "\tbuiltin_interfaces/Time stamp",
                         "\t\tint32 sec", "\t\tuint32 nanosec", "\tstring frame_id"]
    assert state[5:] == ["string[] name", "float64[] position", "float64[] velocity",
                         "float64[] effort"]
    unknown = run(armctl("interface", "show", "arm_interfaces/srv/Nope"))
    assert unknown.returncode == 2 and "arm_interfaces has no srv Nope" in unknown.stderr

    listed = run(armctl("interface", "list")).stdout.splitlines()
    assert listed.index("Messages:") < listed.index("    sensor_msgs/msg/JointState") \
        < listed.index("Services:") < listed.index("    arm_interfaces/srv/Controllability") \
        < listed.index("Actions:")
    files = sorted(f"arm_interfaces/{p.parent.name}/{p.stem}"
                   for kind in ("msg", "srv") for p in (share / kind).glob(f"*.{kind}"))
    package = run(armctl("interface", "package", "arm_interfaces")).stdout.splitlines()
    assert package == files
    packages = run(armctl("interface", "packages")).stdout.splitlines()
    assert {"arm_interfaces", "std_srvs", "sensor_msgs"} <= set(packages)
    assert packages == sorted(packages)
