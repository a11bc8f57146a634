"""The project's nodes serve a peer that knows nothing of the project (tests/peers/plain_peer.py:
rclpy and message packages only), each side its own process, over Fast DDS on this machine.

* sim_node in real time (not lockstep) reaches the peer at >= 950 Hz over 5 s (5 s of the
  sim's stamps, which must arrive within 4.5-5.75 s of wall time);
* /arm_analysis/controllability answers the peer: rank 6 / STLC for the upright default model;
* /sim_node/set_state called by the peer shows up on /joint_states, and the sim goes on from it.
"""

from __future__ import annotations

import ast
import itertools
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import Nodes

pytestmark = pytest.mark.ros

PEER = Path(__file__).parent / "peers" / "plain_peer.py"


def _peer(env: dict[str, str], *args: str, timeout: float = 120) -> dict[str, Any]:
    result = subprocess.run([sys.executable, str(PEER), *args], env=env, capture_output=True,
                            text=True, timeout=timeout)
    assert result.returncode == 0, result.stdout + result.stderr
    out: dict[str, Any] = json.loads(result.stdout.strip().splitlines()[-1])
    assert "error" not in out, out
    return out


def test_the_peer_imports_nothing_of_the_project() -> None:
    tree = ast.parse(PEER.read_text())
    modules = {alias.name.split(".")[0] for node in ast.walk(tree)
               if isinstance(node, ast.Import) for alias in node.names}
    modules |= {node.module.split(".")[0] for node in ast.walk(tree)
                if isinstance(node, ast.ImportFrom) and node.module}
    ros = {m for m in modules if m not in sys.stdlib_module_names}
    # rclpy and message packages (arm_interfaces is one: .msg/.srv built by rosidl).
    assert ros == {"rclpy", "sensor_msgs", "arm_interfaces"}, ros


def test_plain_peer_sees_the_sim_in_real_time_and_uses_its_services(
        nodes: Nodes, ros_env: dict[str, str]) -> None:
    nodes.start("sim", "arm_sim", "sim_node", "command_timeout:=0.0")
    nodes.start("server", "arm_analysis", "controllability_server")

    rate = _peer(ros_env, "hz", "5.0")
    assert rate["rate_hz"] >= 950.0, rate                      # states per second of stamps
    assert 4.5 <= rate["wall_s"] <= 5.75, rate                  # ... arriving in real time
    assert rate["median_gap_ns"] == 1_000_000, rate            # stamps 1 ms apart: 1 kHz
    assert rate["stamp_span_s"] >= 4.9, rate                   # the sim ran in real time
    assert rate["missed_periods"] <= 0.05 * rate["expected"], rate

    answer = _peer(ros_env, "controllability")
    assert answer["success"] is True, answer
    assert answer["state_dimension"] == 6 and answer["linear_rank"] == 6, answer
    assert answer["linearly_controllable"] is True and answer["stlc_verdict"] == "stlc", answer
    assert answer["accessibility_rank"] == 6 and answer["condition_number"] > 1.0, answer

    target = [0.25, -0.5, 0.125]
    seen = _peer(ros_env, "set_state", ",".join(map(str, target)))
    assert seen["success"] is True, seen
    assert seen["seen_exact"] is True and seen["exact_velocity"] == [0.0, 0.0, 0.0], seen
    assert seen["names"] == ["joint1", "joint2", "joint3"]
    following = seen["following"]
    assert len(following) >= 20
    # The sim integrates on from the state it was given: 1 ms steps, small smooth changes.
    steps = [max(abs(a - b) for a, b in zip(p, q, strict=True))
             for p, q in itertools.pairwise(following)]
    assert max(steps) < 0.01 and following[-1] != target, steps

    codes = nodes.stop()
    assert codes == {"sim": 0, "server": 0}, codes
    assert "steps/s" in nodes.log("sim")                       # the statistics line on exit


HAND_RUN_BOUND_S = 40.0   # wall s from the first state; nominal 9.2 s of sim time (see below)


def test_the_two_node_hand_run_balances_in_real_time(nodes: Nodes,
                                                     ros_env: dict[str, str]) -> None:
    """Issue 21 item 4: `ros2 run arm_sim sim_node` and `ros2 run arm_controller swingup`
    with their defaults only, in real time, balance the arm: a plain peer sees the status
    mode `balance` with every joint within 0.05 rad of upright and at rest.

    The bound: torque_limited balances at t = 9.2 s from x0 (its lockstep and headless runs);
    by hand the sim swings freely until swingup is up, and on a loaded machine the controller
    answers only part of the states (keep-last-1: 49 % at load 9, balanced after 21.3 s with
    one aborted swing). Starved further (steal time 50-77 %, under 30 % answered, stalls past
    the 0.1 s watchdog) it stays in posture: headless, torque_limited never leaves posture
    with a 3 or 4 ms control period (`armctl episode --control-dt 0.003`); at 2 ms it
    balances at 9.2 s.
    """
    nodes.start("sim", "arm_sim", "sim_node")
    nodes.start("swingup", "arm_controller", "swingup")
    seen = _peer(ros_env, "balance", str(HAND_RUN_BOUND_S), timeout=HAND_RUN_BOUND_S + 90)
    codes = nodes.stop()
    stats = [line for line in nodes.log("sim").splitlines() if "state->command" in line]
    print(f"hand run: {seen}; sim: {stats}")
    assert seen["balanced"], (seen, nodes.log("swingup")[-2000:])
    assert seen["modes"][-1] == "balance" and "pumping" in seen["modes"], seen
    assert codes == {"sim": 0, "swingup": 0}, codes
    assert "controller 'torque_limited'" in nodes.log("swingup")
    assert "torque limits [30.0, 40.0] N m" in nodes.log("swingup")
