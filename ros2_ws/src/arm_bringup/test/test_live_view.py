"""``armctl view`` against a running graph, seen by a plain ``websockets`` client.

The client speaks the Foxglove WebSocket protocol itself (subprotocol ``foxglove.sdk.v1``):
it reads the advertised channels, subscribes, and decodes the binary messageData frames
(opcode 0x01, uint32 subscription id, uint64 log time, JSON payload). The transforms it
receives must be arm_model's forward kinematics of the joint angles that an independent rclpy
subscriber saw on ``/joint_states`` with the same stamp; the energy, commands, status and URDF
channels are checked against the model and the package's URDF. ``armctl launch ... --view``
starts the same server with the graph.

The sim runs in real time (not lockstep) so the graph's pace does not depend on the load;
every wait is on an outcome, with generous timeouts for 2 loaded cores.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import re
import signal
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from arm_bringup.graph import urdf_file
from arm_model import ArmModel, FlexibleArmModel, FlexibleLink, load_preset
from arm_tools.launch import node_command

pytestmark = pytest.mark.ros

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]
PRESET = "lai2011_table1"
SUBPROTOCOL = "foxglove.sdk.v1"
TOPICS = ("/tf", "/robot_description", "/joint_states", "/arm/energy",
          "/arm_controller/status", "/arm/commands")
SERVING = re.compile(r"serving on ws://127\.0\.0\.1:(\d+)")


def _start(argv: list[str], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    with open(log, "ab") as out:      # the child keeps its own handle
        return subprocess.Popen(argv, env=env, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)


def _stop(proc: subprocess.Popen[bytes], sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
        raise AssertionError(f"pid {proc.pid} ignored signal {sig} for {timeout} s") from None


def _wait_for_port(log: Path, proc: subprocess.Popen[bytes], timeout: float) -> int:
    deadline = time.monotonic() + timeout
    while True:
        text = log.read_text() if log.exists() else ""
        found = SERVING.search(text)
        if found:
            return int(found.group(1))
        if proc.poll() is not None:
            raise AssertionError(f"the view exited ({proc.returncode}):\n{text}")
        if time.monotonic() > deadline:
            raise AssertionError(f"the view did not serve within {timeout} s:\n{text}")
        time.sleep(0.1)


class JointProbe:
    """An rclpy subscriber of /joint_states in its own context, spun in a thread: stamp ->
    (names, position, velocity), the graph's messages as any other node sees them."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState

        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(f"view_probe_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.states: dict[int, tuple[list[str], list[float], list[float]]] = {}
        self.lock = threading.Lock()

        def on_state(msg: JointState) -> None:
            t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            with self.lock:
                self.states[t] = (list(msg.name), list(msg.position), list(msg.velocity))

        self.node.create_subscription(JointState, "/joint_states", on_state,
                                      QoSProfile(depth=10000))   # slack under load
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def get(self, t_ns: int) -> tuple[list[str], list[float], list[float]] | None:
        with self.lock:
            return self.states.get(t_ns)

    def close(self) -> None:
        self._stop.set()
        self.thread.join(10)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


@dataclass
class Seen:
    """What the client got: advertised channels by topic, messages by topic as
    (log time ns, payload), the wall time span of the /tf messages."""

    channels: dict[str, dict[str, Any]] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    tf_wall: list[float] = field(default_factory=list)
    server_info: dict[str, Any] = field(default_factory=dict)


async def _client(port: int, want_tf: int, timeout: float,
                  enough: Callable[[Seen], bool] = lambda _seen: True) -> Seen:
    """Connect, wait until every channel is advertised, subscribe to all, collect messages
    until ``want_tf`` transforms, at least one of every other channel and ``enough(seen)``."""
    from websockets.asyncio.client import connect
    from websockets.typing import Subprotocol

    seen = Seen()
    deadline = time.monotonic() + timeout
    subscriptions: dict[int, str] = {}

    def left() -> float:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(f"timed out: channels {sorted(seen.channels)}, messages "
                                 f"{ {k: len(v) for k, v in seen.messages.items()} }")
        return remaining

    async with connect(f"ws://127.0.0.1:{port}", subprotocols=[Subprotocol(SUBPROTOCOL)],
                       max_size=None, open_timeout=timeout) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        while not all(t in seen.channels for t in TOPICS):
            frame = await asyncio.wait_for(ws.recv(), left())
            if isinstance(frame, str):
                op = json.loads(frame)
                if op.get("op") == "serverInfo":
                    seen.server_info = op
                elif op.get("op") == "advertise":
                    for ch in op["channels"]:
                        seen.channels[ch["topic"]] = ch
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": k, "channelId": seen.channels[t]["id"]} for k, t in enumerate(TOPICS)]}))
        subscriptions = dict(enumerate(TOPICS))

        def done() -> bool:
            return (len(seen.messages.get("/tf", [])) >= want_tf
                    and all(seen.messages.get(t) for t in TOPICS) and enough(seen))

        while not done():
            frame = await asyncio.wait_for(ws.recv(), left())
            if isinstance(frame, str):
                continue
            assert frame[0] == 0x01, f"unexpected binary opcode {frame[0]}"
            sub_id, log_ns = struct.unpack_from("<IQ", frame, 1)
            topic = subscriptions[sub_id]
            seen.messages.setdefault(topic, []).append((log_ns, json.loads(frame[13:])))
            if topic == "/tf":
                seen.tf_wall.append(time.monotonic())
    return seen


def _kinematics_model() -> FlexibleArmModel:
    """arm_model's planar forward kinematics (FlexibleArmModel.point_position): the last link
    given beam data, at zero deflection, is the rigid arm (as test_tf_frames)."""
    params = load_preset(PRESET)
    last = params.links[-1]
    beam = FlexibleLink(youngs_modulus=1e9, area_moment=1e-9,
                        linear_density=last.mass / last.length)
    return FlexibleArmModel(params.with_changes(links=(*params.links[:-1],
                                                       replace(last, flexible=beam))))


def _matrix(t: dict[str, Any]) -> np.ndarray:
    x, y, z, w = (t["rotation"][k] for k in "xyzw")
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = [t["translation"][k] for k in "xyz"]
    return m


@pytest.fixture
def graph(ros_env: dict[str, str], tmp_path: Path) -> Iterator[dict[str, str]]:
    """sim_node in real time and the swing-up controller (no recorder to wait for)."""
    logs = tmp_path / "logs"
    logs.mkdir()
    procs = [
        _start(node_command("arm_sim", "sim_node", ["--ros-args", "-p", "lockstep:=false"]),
               ros_env, logs / "sim.log"),
        _start(node_command("arm_controller", "swingup",
                            ["--ros-args", "-p", "wait_for_recorder:=false",
                             "-p", "torque_limits:=[30.0, 40.0]"]), ros_env,
               logs / "swingup.log"),
    ]
    try:
        yield ros_env
    finally:
        for proc in procs:
            _stop(proc)


def _check_transforms(seen: Seen, probe: JointProbe) -> int:
    """Every /tf whose stamp the probe saw: frame origins and link tips = arm_model's forward
    kinematics of those joint angles (URDF x-z plane = arm_model's (-x, y)); returns how many
    were matched."""
    model = _kinematics_model()
    lengths = [link.length for link in model.params.links]
    matched = 0
    worst = 0.0
    for log_ns, msg in seen.messages["/tf"]:
        transforms = msg["transforms"]
        assert [(t["parent_frame_id"], t["child_frame_id"]) for t in transforms] == [
            ("world", "base_link"), ("world", "link1"), ("link1", "link2"), ("link2", "link3")]
        for t in transforms:
            assert t["timestamp"]["sec"] * 1_000_000_000 + t["timestamp"]["nsec"] == log_ns
        # The URDF's root link is the world frame (arm.urdf's base_link): an identity.
        assert np.array_equal(_matrix(transforms.pop(0)), np.eye(4))
        state = probe.get(log_ns)
        if state is None:        # the probe may have missed a sample under load
            continue
        names, q, _ = state
        assert names == ["joint1", "joint2", "joint3"]
        world = np.eye(4)
        for i, t in enumerate(transforms):
            world = world @ _matrix(t)
            ends = model.point_position([*q, 0.0], i + 1, [0.0, lengths[i]])   # undeflected
            tip = world @ np.array([0.0, 0.0, lengths[i], 1.0])
            for point, fk in ((world[:3, 3], ends[0]), (tip[:3], ends[1])):
                assert abs(point[1]) < 1e-12
                worst = max(worst, float(np.abs(point[[0, 2]] * [-1, 1] - fk).max()))
        matched += 1
    assert worst < 1e-9, f"transforms differ from arm_model's kinematics by {worst}"
    return matched


def test_view_serves_transforms_matching_the_joint_states(graph: dict[str, str],
                                                          tmp_path: Path) -> None:
    log = tmp_path / "view.log"
    probe = JointProbe()
    view: subprocess.Popen[bytes] | None = None
    try:
        # The probe listens before the view starts: every transform's state can be in it.
        deadline = time.monotonic() + 120
        while len(probe.states) < 50:
            assert time.monotonic() < deadline, "the probe got no joint states in 120 s"
            time.sleep(0.1)
        view = _start([*ARMCTL, "view", "--port", "0", "--rate", "100"], graph, log)
        port = _wait_for_port(log, view, 120)
        # Under load the probe may miss states: collect until 100 transforms can be paired.
        def paired(seen: Seen) -> bool:
            return sum(probe.get(t) is not None for t, _ in seen.messages["/tf"]) >= 100

        seen = asyncio.run(_client(port, want_tf=200, timeout=240, enough=paired))
    finally:
        probe.close()
        code = _stop(view, signal.SIGINT) if view is not None else None
    text = log.read_text()
    assert code == 0, text
    assert "armctl view: stopped after" in text and "Traceback" not in text

    for topic in TOPICS:
        ch = seen.channels[topic]
        assert ch["encoding"] == "json" and ch["schemaEncoding"] == "jsonschema"
        json.loads(ch["schema"])
    assert seen.channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"

    matched = _check_transforms(seen, probe)
    assert matched >= 100, (f"only {matched} transforms had a probe state with their stamp "
                            f"({len(probe.states)} states, e.g. {sorted(probe.states)[:3]}; "
                            f"/tf {[t for t, _ in seen.messages['/tf'][:3]]})")
    stamps = [t for t, _ in seen.messages["/tf"]]
    assert stamps == sorted(stamps)
    steps = np.diff(stamps) * 1e-9
    assert np.median(steps) == pytest.approx(0.01, abs=1.5e-3)   # --rate 100 of sim time

    arm = ArmModel.from_source(PRESET)
    checked = 0
    for log_ns, msg in seen.messages["/arm/energy"]:
        state = probe.get(log_ns)
        if state is None:
            continue
        _, q, dq = state
        expected = float(arm.energy(q, dq))
        assert msg["energy"] == pytest.approx(expected, rel=1e-12, abs=1e-12)
        assert msg["energy_error"] == pytest.approx(expected - arm.upright_energy, abs=1e-9)
        checked += 1
    assert checked >= 1

    for _, msg in seen.messages["/arm/commands"]:
        assert msg["joints"] == ["joint1", "joint3"] and msg["limit"] == [30.0, 40.0]
        assert all(abs(f) <= 1 + 1e-9 for f in msg["fraction"])   # the controller clips
    modes = {msg["mode"] for _, msg in seen.messages["/arm_controller/status"]}
    assert modes <= {"posture", "pumping", "balance"} and modes
    assert seen.messages["/robot_description"][0][1]["data"] == urdf_file().read_text()
    assert seen.messages["/joint_states"][0][1]["name"] == ["joint1", "joint2", "joint3"]

    span = seen.tf_wall[-1] - seen.tf_wall[0]
    print(f"client: {len(seen.messages['/tf'])} /tf in {span:.2f} s wall "
          f"({(len(seen.messages['/tf']) - 1) / max(span, 1e-9):.1f} /s), {matched} matched "
          f"to probe states; sim-time step {np.median(steps) * 1e3:.2f} ms")


def test_launch_with_view_serves_the_graph(ros_env: dict[str, str], tmp_path: Path) -> None:
    """``armctl launch arm_bringup swingup --view --view-port 0``: the view is one more
    process of the graph (its log under logs/), serving the transforms while the graph runs;
    SIGINT ends the launch and the view with it."""
    out = tmp_path / "run"
    log = tmp_path / "launch.log"
    launch = _start([*ARMCTL, "launch", "arm_bringup", "swingup", "--out", str(out),
                     "--no-plots", "--view", "--view-port", "0", "--timeout", "600",
                     "--hold", "0", "--set", "graph_recorder.max_sim_time=0"], ros_env, log)
    view_log = out / "logs" / "view.log"
    try:
        deadline = time.monotonic() + 120
        while not view_log.exists():
            assert launch.poll() is None, log.read_text()
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.1)
        port = _wait_for_port(view_log, launch, 120)
        seen = asyncio.run(_client(port, want_tf=20, timeout=180))
    finally:
        code = _stop(launch, signal.SIGINT, timeout=90)
    assert code in (0, 1), log.read_text()      # 1: interrupted before balance
    assert (out / "bag" / "metadata.yaml").exists() and (out / "summary.json").exists()
    assert len(seen.messages["/tf"]) >= 20
    assert "armctl view: stopped after" in view_log.read_text()
    assert "Traceback" not in view_log.read_text()



@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_view_stops_cleanly_on_a_signal(ros_env: dict[str, str], tmp_path: Path,
                                        sig: int) -> None:
    log = tmp_path / "view.log"
    view = _start([*ARMCTL, "view", "--port", "0"], ros_env, log)
    try:
        port = _wait_for_port(log, view, 120)
        seen = asyncio.run(_advertised(port, 60))       # serving, with no graph running
    finally:
        code = _stop(view, sig)
    assert set(TOPICS) <= seen
    assert code == 0, log.read_text()
    assert "stopped after" in log.read_text() and "Traceback" not in log.read_text()


async def _advertised(port: int, timeout: float) -> set[str]:
    from websockets.asyncio.client import connect
    from websockets.typing import Subprotocol

    topics: set[str] = set()
    async with connect(f"ws://127.0.0.1:{port}", subprotocols=[Subprotocol(SUBPROTOCOL)],
                       open_timeout=timeout) as ws:
        while not set(TOPICS) <= topics:
            op = json.loads(await asyncio.wait_for(ws.recv(), timeout))
            if op.get("op") == "advertise":
                topics |= {ch["topic"] for ch in op["channels"]}
    return topics


def test_a_port_in_use_is_a_usage_error(ros_env: dict[str, str]) -> None:
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        done = subprocess.run([*ARMCTL, "view", "--port", str(port)], env=ros_env,
                              capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert f"--port {port}: cannot listen on 127.0.0.1" in done.stderr
