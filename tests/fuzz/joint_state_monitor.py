"""Watch /joint_states (and /sim_node/energy) for the whole fuzz run, from its own process.

``python joint_state_monitor.py OUT.json``: every 0.5 s and on SIGINT/SIGTERM, OUT.json holds
{"messages", "nonfinite", "first_bad", "energy_messages", "energy_nonfinite"}.
Only rclpy and the message packages.
"""

import json
import math
import os
import signal
import sys
import time
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


def main() -> int:
    out = sys.argv[1]
    stats: dict[str, Any] = {"messages": 0, "nonfinite": 0, "first_bad": None, "energy_messages": 0,
             "energy_nonfinite": 0}
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(1))
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = Node("fuzz_joint_state_monitor")

    def on_state(msg: JointState) -> None:
        stats["messages"] += 1
        values = list(msg.position) + list(msg.velocity) + list(msg.effort)
        if not all(math.isfinite(v) for v in values):
            stats["nonfinite"] += 1
            if stats["first_bad"] is None:
                stats["first_bad"] = [repr(v) for v in values]

    def on_energy(msg: Float64MultiArray) -> None:
        stats["energy_messages"] += 1
        if not all(math.isfinite(v) for v in msg.data):
            stats["energy_nonfinite"] += 1

    node.create_subscription(JointState, "/joint_states", on_state, QoSProfile(depth=1000))
    node.create_subscription(Float64MultiArray, "/sim_node/energy", on_energy, 100)

    def dump() -> None:
        tmp = out + ".tmp"
        with open(tmp, "w") as stream:
            json.dump(stats, stream)
        os.replace(tmp, out)

    last = 0.0
    while not stop:
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() - last > 0.5:
            last = time.monotonic()
            dump()
    dump()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
