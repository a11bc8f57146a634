"""The node graph across real processes on real rclpy (Fast DDS, discovery on this machine).

* the whole graph (``armctl launch arm_bringup swingup``) swings the arm up to balance in
  lockstep, at the same instant as the headless episode; its bag is checked with rosbags
  alone (topics, types, counts, rates); a service call comes from a separate process;
* two lockstep runs write byte-identical bags, and so does the same graph composed in one
  process (``--compose``);
* killing the controller makes the sim's watchdog zero the torque (one warning), and a
  restarted controller takes over again;
* malformed commands (wrong length, NaN, inf) are rejected with a warning and never reach
  the integrator.

Every test has its own ROS_DOMAIN_ID and LOCALHOST discovery (the root conftest); nodes are
started as ``ros2 run`` starts them (tests/conftest.py).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy
from arm_interfaces.srv import SetState
from arm_tools.launch import node_command
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from tests.conftest import Nodes

pytestmark = pytest.mark.ros

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]


class Probe:
    """An in-process rclpy node of the test's domain: joint states in, commands and services
    out (its own context, so nothing leaks into other tests)."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(f"probe_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.states: list[JointState] = []
        self.node.create_subscription(JointState, "/joint_states", self.states.append,
                                      QoSProfile(depth=1000))
        self.commands = self.node.create_publisher(Float64MultiArray,
                                                   "/effort_controller/commands", 10)

    def spin_until(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def fresh_states(self, count: int, timeout: float) -> list[JointState]:
        """``count`` states from a new subscription: only what the sim publishes from now on
        (the main subscription may lag behind under load)."""
        got: list[JointState] = []
        sub = self.node.create_subscription(JointState, "/joint_states", got.append,
                                            QoSProfile(depth=1000))
        try:
            self.spin_until(lambda: len(got) >= count, timeout, f"{count} fresh joint states")
        finally:
            self.node.destroy_subscription(sub)
        return got

    def call(self, name: str, srv_type: Any, **fields: Any) -> Any:
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=30.0), f"no service {name}"
        future = client.call_async(srv_type.Request(**fields))
        self.executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done(), f"no answer from {name}"
        self.node.destroy_client(client)
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def probe(ros_env: dict[str, str]) -> Iterator[Probe]:
    p = Probe()
    try:
        yield p
    finally:
        p.close()


def _launch(env: dict[str, str], out: Path, *sets: str, plots: bool = False,
            timeout: float = 240.0, compose: bool = False) -> subprocess.Popen[str]:
    argv = [*ARMCTL, "launch", "arm_bringup", "swingup", "--out", str(out),
            "--timeout", str(timeout), *[a for s in sets for a in ("--set", s)]]
    if not plots:
        argv.append("--no-plots")
    if compose:
        argv.append("--compose")
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)


def _finish(proc: subprocess.Popen[str], timeout: float) -> str:
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        raise AssertionError(f"armctl launch did not finish in {timeout} s:\n{out}") from None
    return out


def read_bag_with_rosbags(bag: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every message of the bag, decoded by rosbags only (types from the bag's own schemas)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    out: dict[str, list[tuple[int, Any]]] = {}
    with Reader(bag) as reader:
        for conn in reader.connections:
            if conn.msgtype not in store.types:
                store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, t_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append(
                (t_ns, store.deserialize_cdr(raw, conn.msgtype)))
        types = {c.topic: c.msgtype for c in reader.connections}
    out["__types__"] = [(0, types)]
    return out


def _check_foxglove_topics(bag_dir: Path, bag: dict[str, list[tuple[int, Any]]]) -> None:
    """/robot_description (the URDF, latched QoS, at t = 0) and /tf (100 Hz of sim time): every
    transform equals arm_model's forward kinematics of the /joint_states sample of its stamp."""
    import xml.etree.ElementTree as ET
    from dataclasses import replace

    import numpy as np
    from arm_bringup.graph import urdf_file
    from arm_model import FlexibleArmModel, FlexibleLink, load_preset
    from rosbags.interfaces import QosDurability, QosReliability
    from rosbags.rosbag2 import Reader

    with Reader(bag_dir) as reader:
        qos = {c.topic: getattr(c.ext, "offered_qos_profiles", []) for c in reader.connections}
    (latched,) = qos["/robot_description"]
    assert latched.durability == QosDurability.TRANSIENT_LOCAL
    assert latched.reliability == QosReliability.RELIABLE and latched.depth == 1
    assert [q.durability for q in qos["/tf"]] == [QosDurability.VOLATILE]
    assert [q.reliability for q in qos["/tf"]] == [QosReliability.RELIABLE]
    ((t_desc, description),) = bag["/robot_description"]
    assert t_desc == 0 and description.data == urdf_file().read_text()
    # The recorded URDF parses and has the preset's lengths as joint offsets.
    params = load_preset("lai2011_table1")
    lengths = [link.length for link in params.links]
    joints = {j.get("name"): j for j in ET.fromstring(description.data).iter("joint")}
    offsets = [float(str(joints[name].find("origin").get("xyz")).split()[2])  # type: ignore
               for name in ("joint2", "joint3", "tip_joint")]
    assert offsets == lengths

    states = {t: m for t, m in bag["/joint_states"]}
    tfs = bag["/tf"]
    assert [t for t, _ in tfs] == [t for t in sorted(states) if t % 10_000_000 == 0]
    # arm_model's kinematics (FlexibleArmModel.point_position at zero deflection: the last
    # link given beam data), for every /tf stamp at once; its plane (x, y) is the URDF's (-x, z).
    last = params.links[-1]
    beam = FlexibleLink(youngs_modulus=1e9, area_moment=1e-9,
                        linear_density=last.mass / last.length)
    fk = FlexibleArmModel(params.with_changes(links=(*params.links[:-1],
                                                      replace(last, flexible=beam))))
    q = np.array([[*states[t].position, 0.0] for t, _ in tfs])
    ends = [fk.point_position(q, i + 1, [0.0, lengths[i]]) for i in range(3)]  # (n, 2, 2)
    worst = 0.0
    for k, (t_ns, msg) in enumerate(tfs):
        assert [(x.header.frame_id, x.child_frame_id) for x in msg.transforms] == [
            ("world", "link1"), ("link1", "link2"), ("link2", "link3")]
        origin, angle = np.zeros(3), 0.0       # pose of the parent frame in the world
        for i, x in enumerate(msg.transforms):
            assert x.header.stamp.sec * 10**9 + x.header.stamp.nanosec == t_ns
            r, v = x.transform.rotation, x.transform.translation
            assert r.x == 0.0 and r.z == 0.0 and math.isclose(r.y**2 + r.w**2, 1.0)
            c, s = math.cos(angle), math.sin(angle)       # parent frame: about y by angle
            origin = origin + np.array([c * v.x + s * v.z, v.y, -s * v.x + c * v.z])
            angle += 2.0 * math.atan2(r.y, r.w)
            o_fk, tip_fk = ends[i][k]
            d = tip_fk - o_fk
            wrapped = math.remainder(angle - math.atan2(-d[0], d[1]), 2 * math.pi)
            worst = max(worst, float(np.abs(origin[[0, 2]] * [-1, 1] - o_fk).max()),
                        abs(origin[1]), abs(wrapped))
    assert worst < 1e-9, worst


def _headless_balance_time() -> float:
    """The graph's controller and plant in one process (arm_experiments.episode)."""
    from arm_controller.registry import make_controller
    from arm_experiments.episode import EpisodeConfig, simulate
    from arm_model import ArmModel
    from arm_model.plant import PlantConfig

    model = ArmModel.from_source("lai2011_table1")
    ctrl = make_controller("torque_limited", model, None, [30.0, 40.0])
    result = simulate(model, ctrl, (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0),
                      EpisodeConfig(duration=20.0, record_every=1000),
                      PlantConfig(torque_limits=(30.0, 40.0)))
    return next(tr.time for tr in result.transitions if tr.to_mode == "balance")


def _episode_summary(out: Path) -> dict[str, Any]:
    """summary.json of a (short) headless ``armctl episode``, for its keys."""
    from arm_controller.registry import make_controller
    from arm_experiments.episode import EpisodeConfig, run_episode
    from arm_model import ArmModel
    from arm_model.plant import PlantConfig

    model = ArmModel.from_source("lai2011_table1")
    ctrl = make_controller("lai2011", model, None, [30.0, 40.0])
    run_episode(model, ctrl, (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0),
                EpisodeConfig(duration=0.05), out, PlantConfig(torque_limits=(30.0, 40.0)),
                plots=False)
    return dict(json.loads((out / "summary.json").read_text()))


def test_graph_swings_up_to_balance_in_lockstep(ros_env: dict[str, str], tmp_path: Path) -> None:
    env = ros_env
    out = tmp_path / "run"
    launch = _launch(env, out, plots=True)
    # While the graph starts (the controller plans its swing-up first): the same run headless.
    headless = _headless_balance_time()
    # A client in a separate process while the graph runs.
    call = subprocess.run(
        [*ARMCTL, "service", "call", "--timeout", "60", "/arm_analysis/controllability",
         "arm_interfaces/srv/Controllability",
         "{model: lai2011_table1, gravity: true, tests: [linear]}"],
        env=env, capture_output=True, text=True, timeout=120)
    bad = subprocess.run(
        [*ARMCTL, "service", "call", "--timeout", "30", "/arm_analysis/controllability",
         "arm_interfaces/srv/Controllability", "{model: no_such_arm}"],
        env=env, capture_output=True, text=True, timeout=60)
    text = _finish(launch, 240)
    assert launch.returncode == 0, text
    assert call.returncode == 0, call.stderr
    # ros2 service call's output: the response's repr.
    assert "success=True" in call.stdout and "linearly_controllable=True" in call.stdout
    assert "state_dimension=6" in call.stdout and "linear_rank=6" in call.stdout
    assert bad.returncode == 0 and "success=False" in bad.stdout and "no_such_arm" in bad.stdout

    summary = json.loads((out / "summary.json").read_text())
    episode = _episode_summary(tmp_path / "episode")
    assert set(episode) <= set(summary), set(episode) - set(summary)   # armctl episode's keys
    assert set(episode["plant"]) == set(summary["plant"])
    assert summary["balanced"] is True and summary["final_in_balance_region"] is True
    # Lockstep makes the graph the headless episode, to the millisecond.
    assert summary["time_to_balance"] == pytest.approx(headless, abs=1.5e-3)
    assert summary["controller"] == "torque_limited" and summary["time_to_balance"] < 20.0
    assert summary["balance_held_s"] == pytest.approx(2.0, abs=1e-3)
    # Within the plant's limits (30 / 40 N m); the planner keeps a margin below them.
    assert summary["peak_effort"][0] <= 30.0 and summary["peak_effort"][1] <= 40.0
    for png in ("energy_torques.png", "angles.png", "modes.png"):
        assert (out / png).stat().st_size > 10_000

    bag = read_bag_with_rosbags(out / "bag")
    assert bag["__types__"][0][1] == {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/effort_controller/commands": "std_msgs/msg/Float64MultiArray",
        "/arm_controller/status": "arm_interfaces/msg/ControllerStatus",
        "/robot_description": "std_msgs/msg/String",
        "/tf": "tf2_msgs/msg/TFMessage",
    }
    _check_foxglove_topics(out / "bag", bag)
    states = bag["/joint_states"]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in states]
    end = stamps[-1]
    assert stamps == [k * 1_000_000 for k in range(len(stamps))]      # every step, 1 kHz
    assert end == round((summary["time_to_balance"] + 2.0) * 1e9)
    assert [t for t, _ in states] == stamps                            # logged in sim time
    assert list(states[0][1].name) == ["joint1", "joint2", "joint3"]
    assert all(m.effort[1] == 0.0 for _, m in states)                  # passive joint
    assert len(bag["/effort_controller/commands"]) == len(states)      # one answer per state
    assert all(len(m.data) == 2 for _, m in bag["/effort_controller/commands"])
    clock = [m.clock.sec * 10**9 + m.clock.nanosec for _, m in bag["/clock"]]
    assert clock == [k * 10_000_000 for k in range(len(clock))]       # 100 Hz of sim time
    statuses = [m for _, m in bag["/arm_controller/status"]]
    assert 50 * end / 1e9 <= len(statuses) <= 50 * end / 1e9 + 10     # 50 Hz + transitions
    assert statuses[-1].mode == "balance" and statuses[0].controller == "torque_limited"
    assert all(m.compute_time > 0 for m in statuses)

    # armctl bag report reads the same bag to the same metrics.
    report = subprocess.run([*ARMCTL, "bag", "report", str(out / "bag"), "--torque-limit",
                             "30,40", "--out", str(tmp_path / "report")],
                            env=env, capture_output=True, text=True, timeout=120)
    assert report.returncode == 0, report.stderr
    again = json.loads((tmp_path / "report" / "summary.json").read_text())
    for key in ("balanced", "time_to_balance", "peak_effort", "integral_tau_squared_total",
                "saturated_fraction", "message_counts"):
        assert again[key] == summary[key], key
    assert (tmp_path / "report" / "modes.png").exists()


def test_lockstep_runs_write_identical_bags(ros_env: dict[str, str], tmp_path: Path) -> None:
    # lai2011 starts in a second where torque_limited plans first; determinism is the graph's
    # (fixed-step sim, stamped states, sim-time recorder, zeroed CDR padding), whatever the law.
    # The composed graph (one process, in-process delivery) must write the very same bytes.
    sets = ("graph_recorder.max_sim_time=1.5", "swingup.compute_time_in_status=false",
            "swingup.controller=lai2011")
    files = []
    for run, compose in (("a", False), ("b", False), ("composed", True)):
        proc = _launch(ros_env, tmp_path / run, *sets, compose=compose)
        text = _finish(proc, 120)
        assert "recorder finished" in text, text
        files.append({p.name: p.read_bytes() for p in sorted((tmp_path / run / "bag").iterdir())})
    for other in files[1:]:
        assert sorted(files[0]) == sorted(other) and len(other) == 2   # .mcap + metadata
        for name in files[0]:
            assert files[0][name] == other[name], f"{name} differs between the runs"
    counts = json.loads((tmp_path / "a" / "summary.json").read_text())["message_counts"]
    assert counts["/joint_states"] == 1501 and counts["/effort_controller/commands"] == 1501
    assert counts["/arm_controller/status"] >= 76      # 50 Hz from t = 0, + transitions


def test_plant_parameters_make_the_graph_the_headless_episode(ros_env: dict[str, str],
                                                              tmp_path: Path) -> None:
    """sim_node with friction, motor lag, delay, torque and velocity noise, a torque pulse on
    the passive joint and a plant mismatch, all as parameters: in lockstep the graph runs
    episode.simulate with the PlantConfig those parameters give (arm_sim.parameters), to the
    last bit: the same states, the same commands, the same applied torques."""
    import numpy as np
    import yaml
    from arm_bringup.graph import params_file
    from arm_controller.registry import make_controller
    from arm_experiments.episode import EpisodeConfig, simulate
    from arm_model import ArmModel
    from arm_model.plant import PlantConfig
    from arm_sim.parameters import plant_config, read, sim_settings

    plant_sets = {"coulomb": "[0.3, 0.2, 0.1]", "damping": "[0.1, 0.0, 0.1]",
                  "motor_lag": "0.7", "delay_steps": "2", "torque_noise": "0.2",
                  "noise_velocity": "0.01", "seed": "5", "perturbations": "[2.0, 0.5, 0.02, 3.0]",
                  "plant_scale": "1.05", "plant_settings": "['links.2.mass=6.0']"}
    sets = [*(f"sim_node.{k}={v}" for k, v in plant_sets.items()),
            "graph_recorder.max_sim_time=1.5", "swingup.compute_time_in_status=false",
            "swingup.controller=lai2011"]
    text = _finish(_launch(ros_env, tmp_path / "run", *sets), 180)
    assert "recorder finished" in text, text

    graph = yaml.safe_load(params_file("swingup").read_text())
    values = read({**graph["sim_node"]["ros__parameters"],
                   **{k: yaml.safe_load(v) for k, v in plant_sets.items()}})
    model = ArmModel.from_source(values["model"])
    config = plant_config(values, model)
    x0 = sim_settings(values, model).initial_state
    swingup = graph["swingup"]["ros__parameters"]

    def headless(plant: PlantConfig) -> Any:
        ctrl = make_controller("lai2011", model, swingup["lai2011"], swingup["torque_limits"])
        return simulate(model, ctrl, x0, EpisodeConfig(duration=1.5), plant)

    episode = headless(config)
    bag = read_bag_with_rosbags(tmp_path / "run" / "bag")
    states = [m for _, m in bag["/joint_states"]]
    assert len(states) == len(episode.t) == 1501
    np.testing.assert_array_equal([m.position for m in states], episode.q)
    np.testing.assert_array_equal([m.data for _, m in bag["/effort_controller/commands"]],
                                  episode.commands)
    # /joint_states k carries the torque applied over the period before it
    effort = np.array([m.effort for m in states])
    np.testing.assert_array_equal(effort[1:], episode.effort[:-1])
    assert np.all(effort[0] == 0.0) and np.max(np.abs(effort[:, 1])) > 2.0   # the pulse
    # the published rates carry the velocity noise, the angles none (noise_position = 0)
    noise = np.array([m.velocity for m in states]) - episode.dq
    assert 0.009 < float(np.std(noise)) < 0.011
    # and the options mattered: the ideal plant's run is another one
    ideal = headless(PlantConfig(torque_limits=config.torque_limits))
    assert np.max(np.abs(ideal.q - episode.q)) > 1e-3


@pytest.mark.parametrize("lockstep", [False, True], ids=["real_time", "lockstep"])
def test_watchdog_zeroes_torque_when_the_controller_dies(nodes: Nodes, probe: Probe,
                                                         lockstep: bool) -> None:
    # In lockstep the sim waits lockstep_timeout for the dead controller, then steps on in
    # real time, so the watchdog still fires; a restarted controller resumes the lockstep.
    nodes.start("sim", "arm_sim", "sim_node", "command_timeout:=0.1",
               f"lockstep:={str(lockstep).lower()}", "lockstep_timeout:=0.5",
               "start_subscribers:=2")
    nodes.start("swingup", "arm_controller", "swingup", "torque_limits:=[30.0, 40.0]")

    def driven(since: int) -> bool:
        """The controller's torque in at least 100 states from index ``since`` on."""
        return sum(any(abs(e) > 1e-6 for e in m.effort) for m in probe.states[since:]) >= 100

    probe.spin_until(lambda: driven(0), 60, "the controller's torque in /joint_states")
    nodes.kill("swingup")
    nodes.wait_for_log("sim", "watchdog:", 20)
    tail = probe.fresh_states(200, 20)
    assert all(list(m.effort) == [0.0, 0.0, 0.0] for m in tail)
    assert nodes.log("sim").count("watchdog:") == 1
    if lockstep:
        assert nodes.log("sim").count("lockstep: no command within 0.5 s") == 1

    nodes.start("swingup", "arm_controller", "swingup", "torque_limits:=[30.0, 40.0]")
    restarted = len(probe.states)
    probe.spin_until(lambda: driven(restarted), 60, "torque after the restart")
    assert nodes.log("sim").count("watchdog:") == 1
    if lockstep:
        probe.spin_until(lambda: "commands are back" in nodes.log("sim"), 10, "resync")


def test_malformed_commands_are_rejected(nodes: Nodes, probe: Probe) -> None:
    nodes.start("sim", "arm_sim", "sim_node", "command_timeout:=0.0")
    probe.spin_until(lambda: len(probe.states) > 10, 60, "joint states")
    assert probe.call("/sim_node/pause", SetBool, data=True).success
    probe.commands.publish(Float64MultiArray(data=[1.0, 2.0]))
    time.sleep(0.3)
    assert probe.call("/sim_node/step", Trigger).success
    probe.spin_until(lambda: list(probe.states[-1].effort) == [1.0, 0.0, 2.0], 5, "step")
    state = list(probe.states[-1].position) + list(probe.states[-1].velocity)
    for bad in ([1.0], [1.0, 2.0, 3.0], [math.nan, 0.0], [0.0, math.inf], [-math.inf, 1.0]):
        probe.commands.publish(Float64MultiArray(data=bad))
        time.sleep(0.2)
        count = len(probe.states)
        assert probe.call("/sim_node/step", Trigger).success

        def stepped(before: int = count) -> bool:
            return len(probe.states) > before

        probe.spin_until(stepped, 5, "step")
        last = probe.states[-1]
        assert list(last.effort) == [1.0, 0.0, 2.0]         # the last valid command
        now = list(last.position) + list(last.velocity)
        assert all(math.isfinite(v) for v in now) and now != state
        state = now
    assert "rejected command on /effort_controller/commands" in nodes.log("sim")
    assert "must hold 2 values" in nodes.log("sim")
    assert probe.call("/sim_node/set_state", SetState,
                      position=[0.0, 0.0], velocity=[0.0, 0.0, 0.0]).success is False
    reply = probe.call("/sim_node/set_state", SetState,
                       position=[0.0, 0.0, 0.0], velocity=[0.0, 0.0, 0.0])
    assert reply.success, reply.message


@pytest.mark.parametrize("arg, message", [
    ("controller:=no_such_law", "unknown controller 'no_such_law'"),
    ("status_rate_hz:=-1.0", "parameter status_rate_hz must be a number > 0"),
    ("torque_limited.exit_factor:=-3.0", "exit_factor must be in (0, inf]"),   # the default law
    ("torque_limits:=[30.0]", "torque_limits must be 2 positive values"),
])
def test_swingup_exits_2_on_a_bad_parameter(ros_env: dict[str, str], arg: str,
                                            message: str) -> None:
    result = subprocess.run(node_command("arm_controller", "swingup", ["--ros-args", "-p", arg]),
                            env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stdout + result.stderr
