"""A ROS 2 peer that knows nothing of this project: rclpy and message packages only.

    python plain_peer.py hz SECONDS            /joint_states rate, stamp gaps over SECONDS
    python plain_peer.py controllability       one /arm_analysis/controllability request
    python plain_peer.py set_state Q1,Q2,Q3    /sim_node/set_state, then look for that state

Prints one JSON object on stdout. Written as any ROS 2 user would, so the tests that run it
show the project's nodes work with an ordinary client on the same graph.
"""

from __future__ import annotations

import itertools
import json
import sys
import time
from typing import Any

import rclpy
from arm_interfaces.srv import Controllability, SetState
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

WAIT_S = 60.0


def _stamp_ns(msg: JointState) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def hz(node: Node, seconds: float) -> dict[str, Any]:
    stamps: list[int] = []
    node.create_subscription(JointState, "/joint_states",
                             lambda m: stamps.append(_stamp_ns(m)), QoSProfile(depth=1000))
    deadline = time.monotonic() + WAIT_S
    while len(stamps) < 100:             # matched and flowing: start the window
        if time.monotonic() > deadline:
            return {"error": f"fewer than 100 /joint_states in {WAIT_S} s"}
        rclpy.spin_once(node, timeout_sec=0.1)
    stamps.clear()
    # The window is SECONDS of the sim's stamps (1 ms apart in real time), so a peer that is
    # descheduled for a moment still counts what the sim delivered; the wall time it took to
    # arrive shows whether the sim kept real time.
    window_ns = int(seconds * 1e9)
    start = time.monotonic()
    while not stamps or stamps[-1] - stamps[0] < window_ns:
        if time.monotonic() - start > seconds + WAIT_S:
            break
        rclpy.spin_once(node, timeout_sec=0.05)
    wall = time.monotonic() - start
    stamps = [t for t in stamps if stamps and t - stamps[0] < window_ns]
    gaps = [b - a for a, b in itertools.pairwise(stamps)]
    period = sorted(gaps)[len(gaps) // 2] if gaps else 0
    missing = sum(max(0, round(g / period) - 1) for g in gaps) if period else 0
    # Periods of the window that no received state stands for: a sim that falls behind real
    # time sends gap-free stamps, but fewer of them than the wall clock asks for.
    expected = round(seconds * 1e9 / period) if period else 0
    return {"received": len(stamps), "wall_s": wall, "rate_hz": len(stamps) / seconds,
            "median_gap_ns": period, "max_gap_ns": max(gaps, default=0),
            "missing": missing, "expected": expected,
            "missed_periods": max(0, expected - len(stamps)),
            "stamp_span_s": (stamps[-1] - stamps[0]) * 1e-9 if stamps else 0}


def _call(node: Node, srv_type: Any, name: str, request: Any) -> Any:
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=WAIT_S):
        raise RuntimeError(f"no service {name} within {WAIT_S} s")
    start = time.monotonic()
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=WAIT_S)
    if not future.done():
        raise RuntimeError(f"no answer from {name} within {WAIT_S} s")
    return future.result(), time.monotonic() - start


def controllability(node: Node) -> dict[str, Any]:
    request = Controllability.Request(model="", gravity=True, tests=["linear", "stlc"])
    response, elapsed = _call(node, Controllability, "/arm_analysis/controllability", request)
    fields = ("success", "message", "state_dimension", "linear_rank", "linearly_controllable",
              "condition_number", "stlc_verdict", "accessibility_rank")
    return {**{f: getattr(response, f) for f in fields}, "seconds": elapsed}


def set_state(node: Node, position: list[float]) -> dict[str, Any]:
    seen: list[JointState] = []
    node.create_subscription(JointState, "/joint_states", seen.append, QoSProfile(depth=1000))
    request = SetState.Request(position=position, velocity=[0.0] * len(position))
    response, _ = _call(node, SetState, "/sim_node/set_state", request)
    deadline = time.monotonic() + 10.0
    at: int | None = None             # index of the state that was set
    while time.monotonic() < deadline and (at is None or len(seen) < at + 50):
        rclpy.spin_once(node, timeout_sec=0.05)
        if at is None:
            at = next((i for i, m in enumerate(seen) if list(m.position) == position), None)
    exact = seen[at] if at is not None else None
    after = [list(m.position) for m in seen[at:]] if at is not None else []
    return {"success": response.success, "message": response.message,
            "seen_exact": exact is not None,
            "exact_velocity": list(exact.velocity) if exact is not None else None,
            "names": list(exact.name) if exact is not None else None,
            "following": after[:50]}


def main(argv: list[str]) -> int:
    rclpy.init()
    node = Node("plain_peer")
    try:
        if argv[0] == "hz":
            out = hz(node, float(argv[1]))
        elif argv[0] == "controllability":
            out = controllability(node)
        elif argv[0] == "set_state":
            out = set_state(node, [float(v) for v in argv[1].split(",")])
        else:
            raise SystemExit(f"unknown mode {argv[0]!r}: hz, controllability or set_state")
        print(json.dumps(out), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
