"""Deterministic ordering of recorded messages (no ROS): what ``graph_recorder`` writes when.

A recorder that stamps messages with their arrival (wall) time writes a different bag every
run. This one stamps each message with the sim time it belongs to and writes in
(stamp, topic rank, arrival order per topic) order, so a lockstep run gives the same bag:

* ``/joint_states`` and ``/arm_controller/status``: their header stamp; ``/clock``: its value
  (all three read straight from the CDR bytes: the stamp is the first field after the 4-byte
  encapsulation header, two little-endian 32-bit ints);
* ``/effort_controller/commands`` (no header): with ``pair_commands`` the k-th command gets the
  k-th state's stamp (lockstep answers every state exactly once; a command taken before its
  state waits for it), else the newest state's.

Each topic arrives in order, but the topics' relative timing depends on delivery: over Fast DDS a
sample that needed a repair reaches the recorder after the next heartbeat, measured here as
/clock lagging the states by more than a second of sim time. So a message is written once every
topic has delivered one with a later stamp (the watermark): nothing older can still come. A
topic that has sent nothing yet, or nothing for ``stall_s`` of wall time (a dead controller),
only holds messages back until the newest state is ``margin_s`` of sim time past them.
``StopRule`` ends a recording deterministically: balance held for ``hold_s``, or
``max_sim_time`` reached.
"""

from __future__ import annotations

import heapq
import math
import struct
import time
from collections import deque
from collections.abc import Collection
from dataclasses import dataclass, field

from arm_tools.topics import CLOCK, COMMANDS, JOINT_STATES, STATUS, TYPES

TOPICS = {  # topic: (type, rank in the write order of equal stamps)
    topic: (TYPES[topic], rank) for rank, topic in enumerate((CLOCK, JOINT_STATES, COMMANDS,
                                                              STATUS))
}
_STAMP = struct.Struct("<iI")


def leading_stamp_ns(data: bytes) -> int:
    """builtin_interfaces/Time at the start of a CDR message (Header or Clock first)."""
    if len(data) < 12:
        raise ValueError(f"a stamped message needs >= 12 bytes of CDR (got {len(data)})")
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def status_mode(data: bytes) -> str:
    """The ``mode`` field of a ControllerStatus in CDR (header, controller, mode)."""
    off = 12
    (frame_len,) = struct.unpack_from("<I", data, off)
    off += 4 + frame_len
    off = (off - 4 + 3) // 4 * 4 + 4          # align 4 from the start of the body
    (ctrl_len,) = struct.unpack_from("<I", data, off)
    off += 4 + ctrl_len
    off = (off - 4 + 3) // 4 * 4 + 4
    (mode_len,) = struct.unpack_from("<I", data, off)
    return data[off + 4:off + 4 + mode_len - 1].decode()


@dataclass
class StopRule:
    """When a recording is complete: balance held ``hold_s`` or sim time ``max_sim_time``."""

    hold_s: float = 0.0          # 0 = never stop on balance
    max_sim_time: float = 0.0    # 0 = no limit
    balance_since: int | None = None
    reason: str = ""

    def __post_init__(self) -> None:
        for name in ("hold_s", "max_sim_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0 s (got {value})")

    def status(self, t_ns: int, mode: str) -> None:
        if mode != "balance":
            self.balance_since = None
        elif self.balance_since is None:
            self.balance_since = t_ns

    def cutoff_ns(self) -> int | None:
        """The sim time at which the recording ends, once known."""
        ends = []
        if self.hold_s > 0 and self.balance_since is not None:
            ends.append(self.balance_since + round(self.hold_s * 1e9))
        if self.max_sim_time > 0:
            ends.append(round(self.max_sim_time * 1e9))
        return min(ends) if ends else None


@dataclass(order=True)
class Item:
    stamp: int
    rank: int
    seq: int
    topic: str = field(compare=False)
    data: bytes = field(compare=False)


class Orderer:
    """Stamps incoming raw messages and releases them in deterministic order."""

    def __init__(self, pair_commands: bool = True, margin_s: float = 1.0,
                 stall_s: float = 5.0) -> None:
        for name, value in (("margin_s", margin_s), ("stall_s", stall_s)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0 s (got {value})")
        self.pair_commands = pair_commands
        self.margin = round(margin_s * 1e9)
        self.stall_s = stall_s
        self._heap: list[Item] = []
        self._seq = dict.fromkeys(TOPICS, 0)
        self._unanswered: deque[int] = deque()
        self._early: deque[bytes] = deque()     # commands taken before their state
        self._newest: dict[str, int] = {}        # per topic: newest stamp given out
        self._arrived: dict[str, float] = {}     # per topic: wall time of the last arrival
        self.latest = 0          # newest state stamp seen
        self.counts = dict.fromkeys(TOPICS, 0)

    def add(self, topic: str, data: bytes, now: float | None = None) -> None:
        self.counts[topic] += 1
        self._arrived[topic] = time.monotonic() if now is None else now
        if topic == COMMANDS:
            if not self.pair_commands:
                self._push(self.latest, topic, data)
            elif self._unanswered:
                self._push(self._unanswered.popleft(), topic, data)
            else:
                self._early.append(data)
            return
        stamp = leading_stamp_ns(data)
        self._push(stamp, topic, data)
        if topic == JOINT_STATES:
            self.latest = max(self.latest, stamp)
            if self.pair_commands:
                if self._early:
                    self._push(stamp, COMMANDS, self._early.popleft())
                else:
                    self._unanswered.append(stamp)

    def _push(self, stamp: int, topic: str, data: bytes) -> None:
        self._seq[topic] += 1
        self._newest[topic] = max(stamp, self._newest.get(topic, stamp))
        heapq.heappush(self._heap, Item(stamp, TOPICS[topic][1], self._seq[topic], topic, data))

    def safe_ns(self, now: float | None = None, absent: Collection[str] = ()) -> int:
        """Messages stamped before this are complete: no topic can still send an older one.

        ``absent``: topics with no publisher on the graph (the caller asks the graph); one of
        them that has sent nothing holds nothing back (a real-time sim without /clock would
        otherwise keep ``margin_s`` of every topic in memory, lost if the recorder dies)."""
        now = time.monotonic() if now is None else now
        limit = self.latest
        for topic in TOPICS:
            newest = self._newest.get(topic)
            if newest is not None and now - self._arrived[topic] < self.stall_s:
                limit = min(limit, newest)
            elif newest is None and topic in absent:
                continue
            else:   # silent so far, or stalled: it may be absent from the graph
                limit = min(limit, self.latest - self.margin)
        return limit

    def release(self, until_ns: int | None = None, now: float | None = None) -> list[Item]:
        """Items safe to write: stamped before :meth:`safe_ns` (or <= ``until_ns``)."""
        limit = self.safe_ns(now) if until_ns is None else until_ns + 1
        out = []
        while self._heap and self._heap[0].stamp < limit:
            out.append(heapq.heappop(self._heap))
        return out

    def drain(self) -> list[Item]:
        while self._early:   # commands whose state never came: the newest stamp
            self._push(self.latest, COMMANDS, self._early.popleft())
        out = []
        while self._heap:
            out.append(heapq.heappop(self._heap))
        return out

    def pending(self) -> int:
        return len(self._heap)
