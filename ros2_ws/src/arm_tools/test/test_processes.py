"""Nodes in separate processes on loopback: topics, services, parameters, time, shutdown."""

from __future__ import annotations

import itertools
import json
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]


def test_pub_sub_two_processes(spawn: Any, probe: Any) -> None:
    listener = spawn(probe("listener"))
    listener.read_json(want="ready")
    spawn(probe("talker"))
    seqs = [listener.read_json(want="seq")["seq"] for _ in range(20)]
    assert seqs == sorted(seqs)
    assert len(set(seqs)) == 20  # reliable, in order, no duplicates
    first = listener.read_json(want="names")
    assert first["names"] == ["j1", "j2"]


def test_service_and_client_two_processes(
    spawn: Any, probe: Any, armctl: Any, dds_env: Any
) -> None:
    server = spawn(probe("server"))
    server.read_json(want="ready")
    out = subprocess.run(
        armctl(
            "service",
            "call",
            "/set_state",
            "arm_interfaces/srv/SetState",
            "{position: [1.0, 2.0], velocity: [0.5, 0.5]}",
        ),
        env=dds_env,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 0, out.stderr
    assert "success=True" in out.stdout
    assert "message='sum=4'" in out.stdout


def test_parameters_from_cli_and_yaml(tmp_path: Path, spawn: Any, probe: Any) -> None:
    params = tmp_path / "params.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    gain: 3.5\n    label: from_wildcard\n"
        "/**/probe:\n  ros__parameters:\n    steps: 7\n    joints: [x, y]\n"
        "    limits:\n      effort: 2.5\n"
        "other_node:\n  ros__parameters:\n    steps: 99\n"
    )
    proc = spawn(
        probe(
            "params",
            "--params-file",
            str(params),
            "-p",
            "label:=from_cli",
            "-r",
            "__ns:=/arm",
            "-r",
            "joint_states:=/sim/joint_states",
        )
    )
    got = proc.read_json(want="gain")
    assert got == {
        "name": "/arm/probe",
        "gain": 3.5,
        "label": "from_cli",  # later source wins, as in rcl
        "steps": 7,
        "joints": ["x", "y"],
        "nested": 2.5,
        "topic": "/sim/joint_states",
    }


def test_node_rename_and_bad_param_type(spawn: Any, probe: Any) -> None:
    proc = spawn(probe("params", "-r", "__node:=renamed", "-p", "gain:=not_a_number"))
    assert proc.wait(timeout=20) != 0
    err = proc.stderr_text()
    assert "gain" in err and "/renamed" in err and "DOUBLE" in err


def test_timer_rate(spawn: Any, probe: Any) -> None:
    got = spawn(probe("timer")).read_json(want="mean", timeout=20)
    # 50 Hz wall timer over 25 periods; loose bounds, the machine may be busy (a late wake-up
    # skips a period as rcl does, which raises the mean).
    assert 0.018 < got["mean"] < 0.03
    assert got["max"] < 0.25


def test_sim_time_from_clock(spawn: Any, probe: Any, armctl: Any) -> None:
    node = spawn(probe("simtime", "-p", "use_sim_time:=true"))
    assert node.read_json(want="ready")["use_sim_time"] is True
    # Before /clock, ROS time is 0 and the 0.5 s timer cannot fire; the first /clock message
    # (sim time 100 s) makes it due, and the tick reads the time from /clock, not the wall.
    spawn(
        armctl(
            "topic",
            "pub",
            "-r",
            "20",
            "-t",
            "60",
            "/clock",
            "rosgraph_msgs/msg/Clock",
            "{clock: {sec: 100}}",
            "--qos-reliability",
            "best_effort",
        )
    )
    assert node.read_json(want="ros_ns", timeout=20)["ros_ns"] == 100_000_000_000


def test_sim_time_timer_advances_with_clock(spawn: Any, probe: Any, dds_env: Any) -> None:
    node = spawn(probe("simtime", "-p", "use_sim_time:=true"))
    node.read_json(want="ready")
    script = (
        "import time\n"
        "from arm_tools import rclpy_api as rclpy\n"
        "rclpy.init(args=[])\n"
        "n = rclpy.Node('clock_src')\n"
        "Clock = rclpy.get_message('rosgraph_msgs/msg/Clock')\n"
        "p = n.create_publisher(Clock, '/clock', 10)\n"
        "p.wait_for_subscribers(1, 10.0)\n"
        "for i in range(1, 41):\n"
        "    m = Clock(); m.clock.sec = i // 10; m.clock.nanosec = (i % 10) * 100_000_000\n"
        "    p.publish(m); time.sleep(0.02)\n"
        "time.sleep(0.5)\n"
    )
    import sys

    clock = subprocess.Popen([sys.executable, "-c", script], env=dds_env)
    try:
        times = [node.read_json(want="ros_ns", timeout=20)["ros_ns"] for _ in range(6)]
    finally:
        clock.kill()
        clock.wait()
    # Sim time goes 0.1 s .. 4.0 s in 0.1 s steps over ~0.8 s of wall time: a 0.5 s timer
    # fires on sim time, so at least 6 ticks whose stamps step by 0.5 s of sim time.
    steps = [b - a for a, b in itertools.pairwise(times)]
    assert all(s == 500_000_000 for s in steps[1:]), times


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_clean_shutdown_on_signal(spawn: Any, probe: Any, signum: int) -> None:
    proc = spawn(probe("spin"))
    proc.read_json(want="ready")
    start = time.monotonic()
    proc.signal(signum)
    assert proc.read_json(want="shutdown", timeout=5) == {"shutdown": True}
    assert proc.wait(timeout=5) == 0
    assert time.monotonic() - start < 3


def test_launcher_stops_all_without_stray_processes(dds_env: Any, probe: Any) -> None:
    from arm_tools.launch import ProcessGroup

    with ProcessGroup(env=dds_env) as group:
        a = group.start("listener", probe("listener"), stdout=subprocess.PIPE)
        b = group.start("talker", probe("talker"))
        assert a.stdout is not None
        assert json.loads(a.stdout.readline()) == {"ready": True}
        pids = [a.pid, b.pid]
        time.sleep(0.5)
        assert group.running() == ["listener", "talker"]
    codes = group.stop_all()
    assert set(codes) == {"listener", "talker"}
    for pid in pids:
        assert not Path(f"/proc/{pid}").exists() or _is_zombie(pid)


def _is_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"
    except OSError:
        return True


@pytest.mark.parametrize(
    ("ros_args", "text"),
    [
        (["--bogus"], "unknown --ros-args argument '--bogus'"),
        (["--params-file", "/nonexistent/params.yaml"], "cannot read params file"),
        (["-p", "gain"], "-p expects 'name:=value', got 'gain'"),
    ],
)
def test_node_with_bad_ros_args_exits_2(
    spawn: Any, probe: Any, ros_args: list[str], text: str
) -> None:
    proc = spawn(probe("spin", *ros_args))
    assert proc.wait(timeout=20) == 2
    err = proc.stderr_text()
    assert f"probe.py: error: {text}" in err and "Traceback" not in err
