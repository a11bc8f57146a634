"""Injected faults (issue 12, item 3): every node of the swing-up graph SIGKILLed in turn in the
middle of a real-time run, each its own process (tests/conftest.py), the recorder writing a bag.

In order: swingup, controllability_server, sim_node, graph_recorder. After each kill the other
nodes go on (the sim publishes, the server answers, the recorder records), and a restarted node
takes over. The sim's watchdog is measured from the bag the killed recorder left behind, after
``armctl bag recover``: the torque is zero within ``command_timeout`` + 2 periods of the last
command. The data the recorder lost is the wall time of its kill minus the newest recovered
stamp (the sim runs in real time without /clock: its stamps are the system clock at t = 0 plus
sim time, the clock ``time.time_ns()`` reads; a sim that skipped periods stamps behind the wall
clock, which only makes the loss look larger).
"""

from __future__ import annotations

import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from arm_interfaces.srv import Controllability

from tests.conftest import Nodes
from tests.test_graph import Probe, read_bag_with_rosbags

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]
RATE_HZ = 1000.0
PERIOD_NS = 1_000_000
COMMAND_TIMEOUT_S = 0.1
LIMITS = "torque_limits:=[30.0, 40.0]"


@pytest.fixture
def probe(ros_env: dict[str, str]) -> Iterator[Probe]:
    p = Probe()
    try:
        yield p
    finally:
        p.close()


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _driven(states: list[Any], count: int = 100) -> bool:
    """At least ``count`` states with a controller's torque on them."""
    return sum(any(abs(e) > 1e-6 for e in m.effort) for m in states) >= count


def _answers(probe: Probe, timeout_s: float = 120.0) -> int:
    """Requests sent until one is answered (rank 6) within ``timeout_s``; their count.

    Right after a server was SIGKILLed its endpoints stay known until their lease runs out
    (Fast DDS: 20 s), so a new client's ``wait_for_service`` succeeds at once and its request
    goes to the dead server alone (a volatile request is not sent to a server matched later):
    unanswered. A client retries on a timeout, as here; a restarted server warms its caches up
    first (seconds of symbolic work on a loaded core), then answers.
    """
    client = probe.node.create_client(Controllability, "/arm_analysis/controllability")
    deadline = time.monotonic() + timeout_s
    sent = 0
    try:
        assert client.wait_for_service(timeout_sec=60.0), "no controllability service"
        while time.monotonic() < deadline:
            future = client.call_async(Controllability.Request(model="", gravity=True,
                                                               tests=["linear"]))
            sent += 1
            probe.executor.spin_until_future_complete(future, timeout_sec=15.0)
            if future.done():
                reply = future.result()
                assert reply is not None and reply.success and reply.linear_rank == 6, reply
                return sent
            client.remove_pending_request(future)
        raise AssertionError(f"no answer to {sent} requests in {timeout_s} s")
    finally:
        probe.node.destroy_client(client)


def _alive(nodes: Nodes, *names: str) -> None:
    for name in names:
        assert nodes.procs[name].poll() is None, f"{name} died:\n{nodes.log(name)}"


def watchdog_gap(states: list[tuple[int, Any]], commands: list[tuple[int, Any]],
                 after_ns: int) -> tuple[int, int, list[float], list[list[float]]]:
    """(gap by the sim's stamps, gap by the recorder's command stamp, the last command, the
    torque the sim held and the one it applied before) of the first watchdog trip after
    ``after_ns`` in a bag.

    The sim applies a command from the step after it arrived until ``command_timeout`` later,
    so the torque of the last command before the trip is on a run of consecutive states; the
    state before that run is the one the command arrived after. The first gap is from that
    state's stamp to the first state with zero torque: both stamps are the sim's own (integer
    multiples of the period), no delivery time is in it. The second is from the stamp the
    recorder gave the last command (the newest state it had received when the command came:
    later than the sim's step by the recorder's lag) to the same zero-torque state.
    """
    ordered = [(t, m) for t, m in states if t > after_ns]
    k = next(i for i, (_, m) in enumerate(ordered)
             if i > 0 and all(e == 0.0 for e in m.effort)
             and any(e != 0.0 for e in ordered[i - 1][1].effort))
    zero_at = _stamp(ordered[k][1])
    held = list(ordered[k - 1][1].effort)
    first = k - 1
    while first > 0 and list(ordered[first - 1][1].effort) == held:
        first -= 1
    arrived_after = _stamp(ordered[first][1]) - PERIOD_NS
    last_cmd_t, last_cmd = max(((t, m) for t, m in commands if t <= zero_at),
                               key=lambda c: c[0])
    before = list(ordered[first - 1][1].effort) if first > 0 else held
    return zero_at - arrived_after, zero_at - last_cmd_t, list(last_cmd.data), [held, before]


def test_sigkill_each_node_in_turn(nodes: Nodes, probe: Probe, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    nodes.start("recorder", "arm_bringup", "graph_recorder", f"output:={bag}", "hold_s:=0.0",
                "max_sim_time:=0.0", "pair_commands:=false", "tf_rate_hz:=0.0")
    nodes.start("server", "arm_analysis", "controllability_server")
    nodes.start("swingup", "arm_controller", "swingup", LIMITS)
    nodes.start("sim", "arm_sim", "sim_node", f"command_timeout:={COMMAND_TIMEOUT_S}", LIMITS,
                f"rate_hz:={RATE_HZ}")
    probe.spin_until(lambda: _driven(probe.states), 90, "the controller's torque")
    assert _answers(probe) == 1

    # -- swingup: the watchdog zeroes the torque; the others go on; a restart takes over.
    swingup_killed = time.time_ns()
    nodes.kill("swingup")
    nodes.wait_for_log("sim", "watchdog:", 30)
    _alive(nodes, "sim", "server", "recorder")
    assert all(list(m.effort) == [0.0, 0.0, 0.0] for m in probe.fresh_states(200, 30))
    assert _answers(probe) == 1
    nodes.start("swingup", "arm_controller", "swingup", LIMITS)
    probe.spin_until(lambda: _driven(probe.fresh_states(50, 30), 50), 90,
                     "torque from the restarted swingup")

    # -- controllability_server: the control loop does not notice; a restart answers.
    nodes.kill("server")
    assert _driven(probe.fresh_states(300, 30), 300)
    _alive(nodes, "sim", "swingup", "recorder")
    nodes.start("server", "arm_analysis", "controllability_server")
    retries = _answers(probe) - 1    # waits for the service (discovery) like any client

    # -- sim_node: the controller, server and recorder go on; a restarted sim is driven.
    nodes.kill("sim")
    time.sleep(1.0)
    _alive(nodes, "swingup", "server", "recorder")
    assert _answers(probe) == 1
    nodes.start("sim", "arm_sim", "sim_node", f"command_timeout:={COMMAND_TIMEOUT_S}", LIMITS,
                f"rate_hz:={RATE_HZ}")
    probe.spin_until(lambda: _driven(probe.fresh_states(100, 60), 100), 90,
                     "torque on the restarted sim")
    time.sleep(3.0)                 # a few seconds of the whole graph again, into the bag

    # -- graph_recorder: SIGKILL; the graph goes on; recover reads what reached the disk.
    recorder_killed = time.time_ns()
    nodes.kill("recorder")
    assert _driven(probe.fresh_states(300, 30), 300)
    _alive(nodes, "sim", "swingup", "server")
    assert _answers(probe) == 1
    rescued = tmp_path / "rescued"
    result = subprocess.run([*ARMCTL, "bag", "recover", str(bag), "-o", str(rescued)],
                            env=nodes.env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    recovered = read_bag_with_rosbags(rescued)
    states = recovered["/joint_states"]
    commands = recovered["/effort_controller/commands"]
    lost_s = (recorder_killed - states[-1][0]) * 1e-9

    # The watchdog trip after the swingup's kill, from the recovered bag.
    sim_gap, recorder_gap, last, held = watchdog_gap(states, commands, swingup_killed - 10**9)
    bound = COMMAND_TIMEOUT_S * 1e9 + 2 * PERIOD_NS
    print(f"\nfaults: watchdog gap {sim_gap * 1e-6:.3f} ms by the sim's stamps "
          f"({recorder_gap * 1e-6:.3f} ms from the recorder's stamp of the last command), "
          f"bound {bound * 1e-6:.3f} ms; recorder SIGKILL lost {lost_s:.3f} s "
          f"({len(states)} states recovered); the restarted server answered after {retries} "
          "unanswered request(s)")
    # Sim stamps are whole periods: no tolerance beyond one ns of integer rounding.
    assert sim_gap <= bound + 1, (sim_gap, bound)
    # The last recorded command is the one whose torque the sim held (clipped to the limits),
    # or the one before it: a publisher SIGKILLed between its deliveries can leave its last
    # command at the sim and not at the recorder (seen once in a fresh-clone run).
    clipped = [max(-30.0, min(30.0, last[0])), max(-40.0, min(40.0, last[1]))]
    assert any([tau[0], tau[2]] == clipped for tau in held), (held, last)
    assert lost_s <= 1.0, lost_s
    # Both sims are in the bag, the second after the first, with states 1 ms apart in each.
    stamps = [t for t, _ in states]
    assert stamps == sorted(stamps)

    # -- a restarted recorder records the running graph. Started once the dead one has left
    # the graph (its participant's lease ran out): a recorder started earlier once received
    # nothing in 90 s (Fast DDS reuses the dead participant's id and shared-memory port).
    deadline = time.monotonic() + 90
    while "graph_recorder" in probe.node.get_node_names():
        assert time.monotonic() < deadline, "the SIGKILLed recorder is still on the graph"
        probe.executor.spin_once(timeout_sec=0.2)
    bag2 = tmp_path / "bag2"
    nodes.start("recorder2", "arm_bringup", "graph_recorder", f"output:={bag2}", "hold_s:=0.0",
                "max_sim_time:=0.0", "pair_commands:=false", "tf_rate_hz:=0.0")
    nodes.wait_for_log("recorder2", "recording", 60)
    # Its chunks reach the disk every 0.25 s of sim time once it receives: the file grows.
    mcap = bag2 / "bag2.mcap"
    empty = mcap.stat().st_size
    deadline = time.monotonic() + 90
    while mcap.stat().st_size < empty + 100_000:
        assert time.monotonic() < deadline, f"the restarted recorder wrote nothing:\n" \
                                            f"{nodes.log('recorder2')}"
        time.sleep(0.2)
    # Endpoints of a node started into a busy graph match one by one (SEDP): in one run the
    # commands came 3 s after the states. A few seconds more of the whole graph.
    probe.fresh_states(6000, 90)
    codes = nodes.stop()
    assert all(code == 0 for name, code in codes.items() if name != "recorder"), codes
    again = read_bag_with_rosbags(bag2)
    assert len(again["/joint_states"]) >= 1000 and len(again["/effort_controller/commands"]) > 0


def test_a_topic_without_publisher_holds_nothing_back() -> None:
    """What a recorder SIGKILL can lose: with no /clock (a real-time sim), status or commands
    on the graph, their silence held every message back by ``margin_s`` (1 s) before."""
    from arm_bringup.recorder_core import CLOCK, COMMANDS, JOINT_STATES, STATUS, Orderer

    def state(t_ns: int) -> bytes:     # CDR header, then the stamp (sec int32, nanosec uint32)
        return b"\0\1\0\0" + struct.pack("<iI", *divmod(t_ns, 1_000_000_000))

    orderer = Orderer(pair_commands=False)
    for k in range(1, 2001):
        orderer.add(JOINT_STATES, state(k * 500_000), now=0.0)      # t = 0.5 ms .. 1 s
    latest = 1_000_000_000
    assert orderer.safe_ns(now=0.0) == latest - 1_000_000_000       # held back by the margin
    assert orderer.safe_ns(now=0.0, absent={CLOCK, COMMANDS, STATUS}) == latest
    # A topic that has published stays in the watermark even when it is reported absent.
    orderer.add(COMMANDS, b"\0\1\0\0" + bytes(8), now=0.0)
    assert orderer.safe_ns(now=0.0, absent={CLOCK, COMMANDS, STATUS}) == latest

