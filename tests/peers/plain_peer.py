"""A ROS 2 peer that knows nothing of this project: rclpy and message packages only.

    python plain_peer.py hz SECONDS            /joint_states rate, stamp gaps over SECONDS
    python plain_peer.py controllability       one /arm_analysis/controllability request
    python plain_peer.py set_state Q1,Q2,Q3    /sim_node/set_state, then look for that state
    python plain_peer.py balance SECONDS       wall s from the first /joint_states until the
                                               controller's status says balance and the arm
                                               is upright (at most SECONDS)

Prints one JSON object on stdout. Written as any ROS 2 user would, so the tests that run it
show the project's nodes work with an ordinary client on the same graph.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import time
from typing import Any

import rclpy
from arm_interfaces.msg import ControllerStatus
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


def _wrapped(angle: float) -> float:
    return math.remainder(angle, 2 * math.pi)


UPRIGHT_RAD, UPRIGHT_RAD_S = 0.05, 0.5   # every joint this close to upright (q = 0), at rest


def balance(node: Node, seconds: float) -> dict[str, Any]:
    """Watch /joint_states and /arm_controller/status as any user's node would."""
    latest: list[JointState] = []
    mode = [""]
    first: list[float] = []

    def on_state(msg: JointState) -> None:
        if not first:
            first.append(time.monotonic())
        latest[:] = [msg]

    def on_status(msg: ControllerStatus) -> None:
        mode[0] = msg.mode

    node.create_subscription(JointState, "/joint_states", on_state, QoSProfile(depth=10))
    node.create_subscription(ControllerStatus, "/arm_controller/status", on_status,
                             QoSProfile(depth=10))
    deadline = time.monotonic() + WAIT_S
    while not first:
        if time.monotonic() > deadline:
            return {"error": f"no /joint_states in {WAIT_S} s"}
        rclpy.spin_once(node, timeout_sec=0.1)
    modes: list[str] = []
    while time.monotonic() - first[0] < seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
        if mode[0] and (not modes or modes[-1] != mode[0]):
            modes.append(mode[0])
        state = latest[0]
        upright = (all(abs(_wrapped(q)) < UPRIGHT_RAD for q in state.position)
                   and all(abs(v) < UPRIGHT_RAD_S for v in state.velocity))
        if mode[0] == "balance" and upright:
            return {"balanced": True, "after_s": time.monotonic() - first[0], "modes": modes,
                    "position": list(state.position), "velocity": list(state.velocity),
                    "stamp_s": _stamp_ns(state) * 1e-9}
    return {"balanced": False, "after_s": time.monotonic() - first[0], "modes": modes,
            "position": list(latest[0].position)}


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
        elif argv[0] == "balance":
            out = balance(node, float(argv[1]))
        else:
            raise SystemExit(f"unknown mode {argv[0]!r}: hz, controllability, set_state or "
                             "balance")
        print(json.dumps(out), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
