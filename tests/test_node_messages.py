"""What the nodes say (issue 21 item 11): a sim that got no commands says so instead of
"p50 nan us", and a lockstep sim waiting for its subscribers says what it waits for, at once
and again every few seconds."""

from __future__ import annotations

import time

import pytest

from tests.conftest import Nodes

pytestmark = pytest.mark.ros


def test_a_sim_without_commands_says_so(nodes: Nodes) -> None:
    nodes.start("sim", "arm_sim", "sim_node", "rate_hz:=200.0")
    nodes.wait_for_log("sim", "real time", 60)
    time.sleep(1.0)
    assert nodes.stop() == {"sim": 0}
    stats = [line for line in nodes.log("sim").splitlines() if "state->command" in line]
    assert len(stats) == 1 and stats[0].endswith("state->command latency: no commands"), stats
    assert "nan" not in stats[0]


def test_a_waiting_lockstep_sim_says_what_it_waits_for(nodes: Nodes) -> None:
    nodes.start("sim", "arm_sim", "sim_node", "lockstep:=true", "start_subscribers:=2")
    said = "lockstep: waiting for 2 /joint_states subscriber(s) before t = 0"
    nodes.wait_for_log("sim", said, 60)
    first = time.monotonic()
    deadline = first + 20
    while nodes.log("sim").count(said) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    again = time.monotonic() - first
    assert nodes.log("sim").count(said) >= 2, nodes.log("sim")
    assert 3.0 <= again <= 12.0, again       # every 5 s (plus load), not every period
    assert nodes.stop() == {"sim": 0}
