"""A lockstep controller that answers one state late: rclpy and message packages only.

    python late_controller.py LATE_INDEX DELAY_S

Answers every /joint_states with the command [0.5, -0.5] on /effort_controller/commands,
except state number LATE_INDEX (counted from the first received): that one is answered with
[7.0, -7.0] only DELAY_S of wall time later (a timer, so the node keeps receiving), and the
states that arrive meanwhile are not answered. Nor are the states after it until one shows the
late torque: the sim keeps only the newest command (keep last 1, the ros2_control
convention), so an answer to a stale state sent right behind the late command could replace
it. From there it answers every state again, for RESUME_S s. Prints one JSON object: the
late state's stamp, the stamps received while it waited, the first stamp whose effort shows
the late command, and the states after it.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

NORMAL, LATE = [0.5, -0.5], [7.0, -7.0]
RESUME_S = 2.0
WAIT_S = 60.0


def main(argv: list[str]) -> int:
    late_index, delay = int(argv[0]), float(argv[1])
    rclpy.init()
    node = Node("late_controller")
    pub = node.create_publisher(Float64MultiArray, "/effort_controller/commands", 10)
    out: dict[str, Any] = {"late_stamp_ns": None, "during_wait": [], "late_sent_wall": None,
                           "applied_stamp_ns": None, "after": 0, "received": 0}
    state: dict[str, Any] = {"waiting": False, "sent": False, "resumed_at": None}

    def send_late() -> None:
        timer.cancel()
        pub.publish(Float64MultiArray(data=LATE))
        state["waiting"] = False
        state["sent"] = True
        out["late_sent_wall"] = time.monotonic() - waited_from[0]

    timer = node.create_timer(delay, send_late, autostart=False)
    waited_from = [0.0]

    def on_state(msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        index = out["received"]
        out["received"] += 1
        if state["waiting"]:
            out["during_wait"].append(stamp)
            return
        if state["sent"] and out["applied_stamp_ns"] is None:
            if list(msg.effort) != [LATE[0], 0.0, LATE[1]]:
                out["before_applied"] = out.get("before_applied", 0) + 1
                return
            out["applied_stamp_ns"] = stamp
            state["resumed_at"] = time.monotonic()
        if state["resumed_at"] is not None:
            out["after"] += 1
        if index == late_index:
            out["late_stamp_ns"] = stamp
            state["waiting"] = True
            waited_from[0] = time.monotonic()
            timer.reset()
            return
        pub.publish(Float64MultiArray(data=NORMAL))

    node.create_subscription(JointState, "/joint_states", on_state, QoSProfile(depth=1000))
    try:
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            resumed = state["resumed_at"]
            if resumed is not None and time.monotonic() - resumed > RESUME_S:
                break
            rclpy.spin_once(node, timeout_sec=0.05)
        out["timed_out"] = state["resumed_at"] is None
        print(json.dumps(out), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
