"""Which /joint_states stamps arrive here over SECONDS s of wall time: rclpy and sensor_msgs only.

    python stamp_counter.py SECONDS

Subscribes raw (no deserialization) on rclpy's EventsExecutor with a deep reader history (a
``spin_once`` loop costs more per message than 1 ms on a loaded core), reads each header stamp
from the CDR bytes (after the 4-byte encapsulation header: sec int32, nanosec uint32), waits
for the first 100 states (matched and flowing), then counts for SECONDS.
Prints one JSON object: received, first/last stamp, the median gap and ``holes`` = stamps
never received between the first and the last (gaps wider than the median, in periods).
"""

from __future__ import annotations

import itertools
import json
import struct
import sys
import time

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

WAIT_S = 60.0


def main(argv: list[str]) -> int:
    seconds = float(argv[0])
    rclpy.init()
    node = Node("stamp_counter")
    stamps: list[int] = []

    def on_state(data: bytes) -> None:
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        stamps.append(sec * 1_000_000_000 + nanosec)

    node.create_subscription(JointState, "/joint_states", on_state, QoSProfile(depth=10000),
                             raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    print("ready", file=sys.stderr, flush=True)     # subscribed: a test may start the sim now
    try:
        deadline = time.monotonic() + WAIT_S
        while len(stamps) < 100:
            if time.monotonic() > deadline:
                print(json.dumps({"error": f"fewer than 100 /joint_states in {WAIT_S} s"}))
                return 1
            executor.spin_once(timeout_sec=0.1)
        stamps.clear()
        start = time.monotonic()
        never = rclpy.task.Future()
        executor.spin_until_future_complete(never, timeout_sec=seconds)
        wall = time.monotonic() - start
        gaps = [b - a for a, b in itertools.pairwise(stamps)]
        period = sorted(gaps)[len(gaps) // 2] if gaps else 0
        holes = sum(max(0, round(g / period) - 1) for g in gaps) if period else 0
        print(json.dumps({"received": len(stamps), "wall_s": wall,
                          "first_ns": stamps[0] if stamps else 0,
                          "last_ns": stamps[-1] if stamps else 0, "median_gap_ns": period,
                          "max_gap_ns": max(gaps, default=0), "holes": holes,
                          "out_of_order": sum(g <= 0 for g in gaps)}), flush=True)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
