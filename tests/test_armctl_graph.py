"""armctl's graph verbs against the project's own running nodes, each CLI run a new process.

* ``node list``, ``topic list -t`` and ``service list -t``, 20 times in a row, each list
  everything a long-lived observer (this test's own hidden node) sees;
* a service or topic of another type is named at once, not waited for.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from tests.conftest import Nodes

pytestmark = pytest.mark.ros

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]
RUNS = 20
GRAPH_NODES = {"/sim_node", "/swingup", "/controllability_server", "/graph_recorder"}


class Observer:
    """A hidden in-process node that has watched the graph from before the nodes started:
    what it sees once settled is the truth the CLI's fresh processes must match."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(f"_observer_{os.getpid()}", context=self.context,
                         start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def lists(self) -> tuple[list[str], list[str], list[str]]:
        """``node list``, ``topic list -t`` and ``service list -t`` as armctl prints them."""
        nodes = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in
                       self.node.get_node_names_and_namespaces() if not n.startswith("_"))
        topics = sorted(f"{t} [{', '.join(sorted(types))}]" for t, types in
                        self.node.get_topic_names_and_types() if not topic_or_service_is_hidden(t))
        services = sorted(f"{s} [{', '.join(sorted(types))}]" for s, types in
                          self.node.get_service_names_and_types()
                          if not topic_or_service_is_hidden(s))
        return nodes, topics, services

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def observer() -> Iterator[Observer]:
    obs = Observer()
    try:
        yield obs
    finally:
        obs.close()


def _start_graph(nodes: Nodes, tmp_path: Path) -> None:
    nodes.start("sim", "arm_sim", "sim_node")
    nodes.start("swingup", "arm_controller", "swingup", "torque_limits:=[30.0, 40.0]")
    nodes.start("server", "arm_analysis", "controllability_server")
    nodes.start("recorder", "arm_bringup", "graph_recorder", f"output:={tmp_path}/bag",
                "hold_s:=0.0")


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_lists_are_complete_twenty_times_in_a_row(nodes: Nodes, observer: Observer,
                                                  tmp_path: Path,
                                                  ros_env: dict[str, str]) -> None:
    _start_graph(nodes, tmp_path)
    deadline = time.monotonic() + 120
    while not set(observer.lists()[0]) >= GRAPH_NODES:
        assert time.monotonic() < deadline, f"the graph did not come up: {observer.lists()}"
        observer.spin(0.5)
    observer.spin(5.0)  # endpoints follow their nodes
    truth = observer.lists()
    misses: list[str] = []
    for run in range(RUNS):
        procs = [subprocess.Popen([*ARMCTL, *verb], env=ros_env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
                 for verb in (["node", "list"], ["topic", "list", "-t"],
                              ["service", "list", "-t"])]
        outs = [p.communicate(timeout=60) for p in procs]
        observer.spin(0.1)
        assert observer.lists() == truth, "the graph itself changed during the test"
        for (out, err), proc, want, what in zip(outs, procs, truth,
                                                ("nodes", "topics", "services"), strict=True):
            assert proc.returncode == 0, err
            got = out.splitlines()
            if got != want:
                misses.append(f"run {run + 1} {what}: missing {sorted(set(want) - set(got))}, "
                              f"extra {sorted(set(got) - set(want))}")
    assert not misses, "\n".join(misses)
    assert set(truth[0]) == GRAPH_NODES


@pytest.mark.timeout(300)
def test_a_wrong_type_is_named_at_once(nodes: Nodes, ros_env: dict[str, str]) -> None:
    nodes.start("sim", "arm_sim", "sim_node")
    deadline = time.monotonic() + 120
    listing = ""
    while "/sim_node/pause" not in listing.splitlines():  # up and discoverable
        assert time.monotonic() < deadline, listing
        listing = subprocess.run([*ARMCTL, "service", "list"], env=ros_env, text=True,
                                 capture_output=True, timeout=60).stdout

    def armctl(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*ARMCTL, *args], env=ros_env, text=True, capture_output=True,
                              timeout=60)

    # Waiting for a match that cannot come would end in "not available" (exit 1), publishing
    # into the void or echoing nothing (exit 0): the type that is there is named instead.
    call = armctl("service", "call", "/sim_node/pause", "std_srvs/srv/Trigger", "{}",
                        "--timeout", "30")
    assert call.returncode == 2, call.stderr
    assert ("armctl: error: service /sim_node/pause has type std_srvs/srv/SetBool, not "
            "std_srvs/srv/Trigger") in call.stderr
    pub = armctl("topic", "pub", "-t", "3", "--max-wait-time-secs", "30",
                       "/joint_states", "std_msgs/msg/String", "{data: x}")
    assert pub.returncode == 2, pub.stderr
    assert ("armctl: error: topic /joint_states has type sensor_msgs/msg/JointState, not "
            "std_msgs/msg/String") in pub.stderr
    echo = armctl("topic", "echo", "--once", "/joint_states", "std_msgs/msg/Float64",
                        "--duration", "30")
    assert echo.returncode == 2, echo.stderr
    assert ("armctl: error: topic /joint_states has type sensor_msgs/msg/JointState, not "
            "std_msgs/msg/Float64") in echo.stderr
    right = armctl("service", "call", "/sim_node/pause", "std_srvs/srv/SetBool",
                      "{data: false}", "--timeout", "30")
    assert right.returncode == 0 and "SetBool_Response(success=True" in right.stdout, right


@pytest.mark.timeout(300)
def test_launch_says_which_timeout_ended_it(ros_env: dict[str, str], tmp_path: Path) -> None:
    done = subprocess.run([*ARMCTL, "launch", "arm_bringup", "swingup", "--out",
                           str(tmp_path / "run"), "--timeout", "4"], env=ros_env, text=True,
                          capture_output=True, timeout=240)
    ended = [line for line in done.stdout.splitlines()
             if line.startswith("armctl launch: ") and " in all" in line]
    assert ended, done.stdout + done.stderr
    # the wall time includes starting and stopping: it must not read as the timeout itself
    assert ended[0].startswith("armctl launch: --timeout 4 s reached; "), ended
    assert ended[0].endswith(" s in all, starting and stopping included"), ended
