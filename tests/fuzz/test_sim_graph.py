"""Fuzz the simulator's and the controller's interfaces on a running graph.

One sim_node (real time, 250 Hz), one swingup controller and one /joint_states monitor (its own
process) are started once for the module; every test drives many generated inputs against
them: /effort_controller/commands (any length, NaN/inf, +-1e308, empty, a 10 k burst), SetState,
pause/step/reset/set_state in any order, and SetParameters on both nodes. The last test checks
what held for the whole run: both nodes alive, /joint_states never non-finite, VmRSS bounded.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from arm_interfaces.srv import SetState
from arm_sim.parameters import PARAMETERS as SIM_TABLE
from hypothesis import example, given
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from tests.conftest import Nodes
from tests.fuzz.fuzzlib import (
    HERE,
    MEMORY_BOUND_KIB,
    RosClient,
    check_set_parameters,
    counts,
    fuzz_settings,
    module_domain_id,
    module_env,
    parameter_lists,
    rss_kib,
    wait_until,
)

pytestmark = pytest.mark.ros

CALL_BOUND_S = 15.0     # every service call is answered within this (a loaded machine)
SIM_PARAMETERS = [spec.name for spec in SIM_TABLE]
SWINGUP_PARAMETERS = ["model", "controller", "torque_limits", "status_rate_hz",
                      "compute_time_in_status", "wait_for_recorder",
                      "torque_limited.max_rate", "torque_limited.plan_source"]   # the default law
N_JOINTS, N_ACTIVE = 3, 2


@dataclass
class Graph:
    nodes: Nodes
    ros: RosClient
    monitor: subprocess.Popen[str]
    monitor_out: Path
    rss0: dict[str, int]
    clients: dict[str, Any] = field(default_factory=dict)

    def pid(self, name: str) -> int:
        return self.nodes.procs[name].pid

    def alive(self, *names: str) -> bool:
        return all(self.nodes.procs[n].poll() is None for n in names or ("sim", "swingup"))

    def monitor_stats(self) -> dict[str, Any]:
        stats: dict[str, Any] = json.loads(self.monitor_out.read_text())
        return stats


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Graph]:
    tmp = tmp_path_factory.mktemp("sim_graph")
    domain = module_domain_id()
    env = module_env(domain)
    nodes = Nodes(env, tmp / "logs")
    out = tmp / "monitor.json"
    monitor = subprocess.Popen([sys.executable, str(HERE / "joint_state_monitor.py"), str(out)],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                               text=True, start_new_session=True)
    ros = RosClient(domain, "fuzz_sim_client")
    try:
        nodes.start("sim", "arm_sim", "sim_node", "rate_hz:=250.0")
        nodes.start("swingup", "arm_controller", "swingup")
        nodes.wait_for_log("sim", "real time", 120)
        nodes.wait_for_log("swingup", "controller", 120)
        g = Graph(nodes, ros, monitor, out, {})
        node = ros.node
        g.clients = {
            "set_state": node.create_client(SetState, "/sim_node/set_state"),
            "pause": node.create_client(SetBool, "/sim_node/pause"),
            "step": node.create_client(Trigger, "/sim_node/step"),
            "reset": node.create_client(Trigger, "/sim_node/reset"),
            "sim_params": node.create_client(SetParameters, "/sim_node/set_parameters"),
            "swingup_params": node.create_client(SetParameters, "/swingup/set_parameters"),
        }
        for client in g.clients.values():
            ros.wait_for_service(client, 60)
        g.commands = node.create_publisher(  # type: ignore[attr-defined]
            Float64MultiArray, "/effort_controller/commands", 10)
        wait_until(lambda: out.exists() and g.monitor_stats()["messages"] > 0, 60,
                   "the monitor's first /joint_states")
        g.rss0 = {name: rss_kib(g.pid(name)) for name in ("sim", "swingup")}
        yield g
    finally:
        ros.close()
        if monitor.poll() is None:
            os.killpg(monitor.pid, signal.SIGINT)
            try:
                monitor.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(monitor.pid, signal.SIGKILL)
                monitor.wait(5)
        nodes.stop()


def call(g: Graph, name: str, request: Any, interface: str) -> Any:
    c = counts(interface)
    response = g.ros.call(g.clients[name], request, CALL_BOUND_S)
    if response is None:
        c.hangs += 1
        raise AssertionError(f"{interface}: no answer in {CALL_BOUND_S} s to {request}")
    return response


# -- /effort_controller/commands -------------------------------------------------------------
floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0])
commands = st.one_of(
    st.lists(floats, max_size=6),
    st.lists(floats, min_size=N_ACTIVE, max_size=N_ACTIVE),
    st.integers(0, 100_000).map(lambda n: [1e308] * n))   # any length


def expected_rejected(data: list[float]) -> bool:
    return len(data) != N_ACTIVE or not all(math.isfinite(v) for v in data)


@fuzz_settings(300)
@given(data=commands)
@example(data=[])
@example(data=[math.nan, 0.0])
@example(data=[1e308, -1e308])
def test_commands(graph: Graph, data: list[float]) -> None:
    c = counts("/effort_controller/commands")
    c.tried += 1
    c.errors += expected_rejected(data)
    graph.commands.publish(Float64MultiArray(data=data))  # type: ignore[attr-defined]
    if not graph.alive():
        c.crashes += 1
        raise AssertionError(f"a node died after the command {data[:8]}...")


def test_command_burst(graph: Graph) -> None:
    """10 k messages as fast as the publisher goes, a quarter malformed; the sim still answers
    within the bound and names the reason of a rejection in its log."""
    c = counts("/effort_controller/commands (10 k burst)")
    for i in range(10_000):
        data = [math.nan, 1.0] if i % 4 == 0 else [float(i % 50), -float(i % 40)]
        graph.commands.publish(Float64MultiArray(data=data))  # type: ignore[attr-defined]
        c.tried += 1
        c.errors += i % 4 == 0
    response = call(graph, "pause", SetBool.Request(data=False), "/effort_controller/commands")
    assert response.success
    assert graph.alive(), "a node died of the burst"
    wait_until(lambda: "rejected command on /effort_controller/commands" in graph.nodes.log("sim"),
               30, "the sim's rejection warning")
    log = graph.nodes.log("sim")
    assert "command data must" in log   # names the field (data) and what it must hold


# -- ~/set_state ------------------------------------------------------------------------------
states = st.lists(floats, max_size=5) | st.lists(
    st.floats(-20.0, 20.0) | floats, min_size=N_JOINTS, max_size=N_JOINTS)


@fuzz_settings(300)
@given(position=states, velocity=states)
@example(position=[0.0, 0.0, 0.0], velocity=[1e308, 0.0, 0.0])
@example(position=[1e308, -1e308, 0.0], velocity=[0.0, 0.0, 0.0])
@example(position=[], velocity=[])
def test_set_state(graph: Graph, position: list[float], velocity: list[float]) -> None:
    c = counts("/sim_node/set_state")
    c.tried += 1
    response = call(graph, "set_state", SetState.Request(position=position, velocity=velocity),
                    "/sim_node/set_state")
    if not graph.alive("sim"):
        c.crashes += 1
        raise AssertionError(f"sim died after set_state {position} {velocity}")
    ok = (len(position) == len(velocity) == N_JOINTS
          and all(math.isfinite(v) and abs(v) < 1e6 for v in position + velocity))
    if not response.success:
        c.errors += 1
        assert any(f in response.message for f in ("position", "velocity")), response.message
        assert not ok, f"a valid state was refused: {response.message}"
    else:
        assert ok, f"set_state accepted {position} {velocity}: {response.message}"


# -- pause / step / reset / set_state in any order --------------------------------------------
actions = st.lists(st.sampled_from(["pause", "resume", "step", "reset", "set_state",
                                    "command"]), min_size=1, max_size=12)


@fuzz_settings(100, 10_000 // 6)
@given(sequence=actions)
def test_service_sequences(graph: Graph, sequence: list[str]) -> None:
    c = counts("/sim_node pause/step/reset (sequences)")
    interface = "/sim_node pause/step/reset (sequences)"
    paused = None        # unknown at the start of an example: set by the first pause/resume
    for action in sequence:
        c.tried += 1
        if action in ("pause", "resume"):
            paused = action == "pause"
            response = call(graph, "pause", SetBool.Request(data=paused), interface)
            assert response.success
        elif action == "step":
            response = call(graph, "step", Trigger.Request(), interface)
            if paused is not None:
                assert response.success == paused, response.message
            if not response.success:
                c.errors += 1
                assert "pause" in response.message   # says what to do first
        elif action == "reset":
            assert call(graph, "reset", Trigger.Request(), interface).success
        elif action == "set_state":
            request = SetState.Request(position=[math.pi, 0.0, 0.3], velocity=[0.0] * 3)
            assert call(graph, "set_state", request, interface).success
        else:
            graph.commands.publish(Float64MultiArray(data=[1.0, -1.0]))  # type: ignore[attr-defined]
    call(graph, "pause", SetBool.Request(data=False), interface)
    if not graph.alive():
        c.crashes += 1
        raise AssertionError(f"a node died after {sequence}")


# -- SetParameters on both nodes --------------------------------------------------------------
@fuzz_settings(200)
@given(params=parameter_lists(SIM_PARAMETERS))
@example(params=[Parameter(name="rate_hz", value=ParameterValue(
    type=ParameterType.PARAMETER_STRING, string_value="fast"))])
@example(params=[Parameter(name="rate_hz", value=ParameterValue(
    type=ParameterType.PARAMETER_NOT_SET))])
@example(params=[Parameter(name="rate_hz", value=ParameterValue(
    type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0))])
def test_sim_parameters(graph: Graph, params: list[Parameter]) -> None:
    check_set_parameters(graph.ros, graph.clients["sim_params"], "/sim_node/set_parameters",
                         params, SIM_PARAMETERS, lambda: graph.alive("sim"))


@fuzz_settings(200)
@given(params=parameter_lists(SWINGUP_PARAMETERS))
@example(params=[Parameter(name="status_rate_hz", value=ParameterValue(
    type=ParameterType.PARAMETER_DOUBLE, double_value=math.nan))])
def test_swingup_parameters(graph: Graph, params: list[Parameter]) -> None:
    check_set_parameters(graph.ros, graph.clients["swingup_params"], "/swingup/set_parameters",
                         params, SWINGUP_PARAMETERS, lambda: graph.alive("swingup"))


# -- what held for the whole run --------------------------------------------------------------
def test_graph_survived(graph: Graph) -> None:
    time.sleep(1.0)     # the monitor's next dump
    assert graph.alive(), {n: graph.nodes.log(n)[-3000:] for n in ("sim", "swingup")}
    stats = graph.monitor_stats()
    counts("/joint_states (whole run)").tried = stats["messages"]
    counts("/joint_states (whole run)").nonfinite = stats["nonfinite"]
    counts("/sim_node/energy (whole run)").tried = stats["energy_messages"]
    counts("/sim_node/energy (whole run)").nonfinite = stats["energy_nonfinite"]
    assert stats["messages"] > 100
    assert stats["nonfinite"] == 0, stats["first_bad"]
    assert stats["energy_nonfinite"] == 0
    for name in ("sim", "swingup"):
        growth = rss_kib(graph.pid(name)) - graph.rss0[name]
        print(f"{name}: VmRSS {graph.rss0[name]} KiB -> +{growth} KiB")
        assert growth < MEMORY_BOUND_KIB, f"{name} grew {growth} KiB"
