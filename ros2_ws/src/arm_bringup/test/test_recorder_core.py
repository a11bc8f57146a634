"""Deterministic recording without DDS: stamps from the bytes, order, command pairing, stop."""

from __future__ import annotations

import random

import pytest
from arm_bringup.recorder_core import (
    CLOCK,
    COMMANDS,
    JOINT_STATES,
    STATUS,
    Orderer,
    StopRule,
    leading_stamp_ns,
    status_mode,
)
from arm_interfaces.msg import ControllerStatus as Status
from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message as serialize
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray as Array

MS = 1_000_000


def _js(k: int) -> bytes:
    msg = JointState(name=["joint1"], position=[float(k)], velocity=[0.0], effort=[0.0])
    msg.header.stamp = Time(sec=k * MS // 10**9, nanosec=k * MS % 10**9)
    return serialize(msg)


def _status(k: int, mode: str, frame: str = "") -> bytes:
    msg = Status(controller="lai2011", mode=mode, last_transition="x", saturated=[False, True])
    msg.header.stamp = Time(sec=k * MS // 10**9, nanosec=k * MS % 10**9)
    msg.header.frame_id = frame
    return serialize(msg)


def test_stamps_and_modes_are_read_from_the_bytes() -> None:
    assert leading_stamp_ns(_js(1234)) == 1234 * MS
    assert leading_stamp_ns(serialize(Clock(clock=Time(sec=3, nanosec=5)))) == 3 * 10**9 + 5
    for frame in ("", "a", "base_link", "abc"):           # every alignment of the strings
        for mode in ("posture", "balance", "pumping", ""):
            assert status_mode(_status(7, mode, frame)) == mode
    with pytest.raises(ValueError, match="12 bytes"):
        leading_stamp_ns(b"\0\1\0\0")


def _arrivals(steps: int) -> list[tuple[str, bytes]]:
    """What a lockstep run sends: state k, then its command, status every 10th step."""
    out: list[tuple[str, bytes]] = []
    for k in range(steps):
        if k % 10 == 0:
            out.append((CLOCK, serialize(Clock(clock=Time(sec=0, nanosec=k * MS)))))
        out.append((JOINT_STATES, _js(k)))
        out.append((COMMANDS, serialize(Array(data=[float(k), 0.0]))))
        if k % 10 == 0:
            out.append((STATUS, _status(k, "posture")))
    return out


def _shuffled(arrivals: list[tuple[str, bytes]], seed: int) -> list[tuple[str, bytes]]:
    """Interleave the topics differently, keeping each topic's own order (as DDS does)."""
    rng = random.Random(seed)
    queues = {t: [d for topic, d in arrivals if topic == t] for t in (CLOCK, JOINT_STATES,
                                                                     COMMANDS, STATUS)}
    out = []
    while any(queues.values()):
        topic = rng.choice([t for t, q in queues.items() if q])
        out.append((topic, queues[topic].pop(0)))
    return out


def _record(arrivals: list[tuple[str, bytes]]) -> list[tuple[int, str, bytes]]:
    orderer = Orderer(pair_commands=True, margin_s=0.05)
    written = []
    for topic, data in arrivals:
        orderer.add(topic, data)
        written += orderer.release()
    written += orderer.drain()
    return [(i.stamp, i.topic, i.data) for i in written]


def test_any_arrival_interleaving_gives_the_same_recording() -> None:
    arrivals = _arrivals(300)
    reference = _record(arrivals)
    assert len(reference) == len(arrivals)
    assert [s for s, _, _ in reference] == sorted(s for s, _, _ in reference)
    for seed in range(5):
        assert _record(_shuffled(arrivals, seed)) == reference
    # Command k carries state k's stamp, even when it was taken before the state.
    commands = [(s, d) for s, t, d in reference if t == COMMANDS]
    assert [s for s, _ in commands] == [k * MS for k in range(300)]


def test_a_topic_that_lags_far_behind_still_gives_the_same_recording() -> None:
    # Over Fast DDS one topic can arrive seconds late (a repaired sample waits for the next
    # heartbeat): here /clock after t = 0 comes after everything else, 30x the margin late.
    arrivals = _arrivals(300)
    clock = [a for a in arrivals if a[0] == CLOCK]
    late = clock[:1] + [a for a in arrivals if a[0] != CLOCK] + clock[1:]
    assert _record(late) == _record(arrivals)


def test_a_silent_topic_holds_back_only_the_margin() -> None:
    orderer = Orderer(margin_s=0.01, stall_s=5.0)
    for k in range(20):
        orderer.add(JOINT_STATES, _js(k), now=100.0)
        orderer.add(CLOCK, serialize(Clock(clock=Time(sec=0, nanosec=k * MS))), now=100.0)
        orderer.add(COMMANDS, serialize(Array(data=[1.0, 2.0])), now=100.0)
    # No status yet: it may be absent, so only the margin (10 ms) holds messages back.
    assert [i.stamp for i in orderer.release(now=100.0)] == [k * MS for k in range(9)
                                                             for _ in range(3)]
    # Every topic heard from: all up to the oldest newest stamp (19 ms) goes out.
    orderer.add(STATUS, _status(19, "posture"), now=100.0)
    assert [i.stamp for i in orderer.release(now=100.0)] == [k * MS for k in range(9, 19)
                                                             for _ in range(3)]
    # 10 s later only states come (the controller died): the others count as stalled.
    for k in range(20, 31):
        orderer.add(JOINT_STATES, _js(k), now=110.0)
    assert [i.topic for i in orderer.release(now=110.0)] == [CLOCK, JOINT_STATES, COMMANDS,
                                                             STATUS]
    with pytest.raises(ValueError, match="stall_s"):
        Orderer(stall_s=-1.0)


def test_without_pairing_commands_get_the_newest_state_stamp() -> None:
    orderer = Orderer(pair_commands=False, margin_s=0.0)
    orderer.add(JOINT_STATES, _js(5))
    orderer.add(COMMANDS, serialize(Array(data=[1.0, 2.0])))
    items = orderer.drain()
    assert [(i.topic, i.stamp) for i in items] == [(JOINT_STATES, 5 * MS), (COMMANDS, 5 * MS)]


def test_release_holds_back_the_margin() -> None:
    orderer = Orderer(margin_s=0.01)
    for k in range(20):
        orderer.add(JOINT_STATES, _js(k))
    assert [i.stamp for i in orderer.release()] == [k * MS for k in range(9)]
    assert orderer.pending() == 11


def test_stop_rule() -> None:
    rule = StopRule(hold_s=2.0, max_sim_time=60.0)
    assert rule.cutoff_ns() == 60 * 10**9
    rule.status(10 * 10**9, "balance")
    rule.status(11 * 10**9, "balance")
    assert rule.cutoff_ns() == 12 * 10**9
    rule.status(11_500 * MS, "pumping")                  # balance lost: the hold restarts
    assert rule.cutoff_ns() == 60 * 10**9
    rule.status(20 * 10**9, "balance")
    assert rule.cutoff_ns() == 22 * 10**9
    assert StopRule().cutoff_ns() is None
    with pytest.raises(ValueError, match="hold_s"):
        StopRule(hold_s=-1.0)
