"""A ROS 2 peer that sends arbitrary /arm_analysis/controllability requests: rclpy and message
packages only, as an outsider on the network would.

    python controllability_peer.py '[{"model": "/etc/passwd"}, {"model": "", "tests": ["linear"]}]'

Each request is a JSON object of Controllability.Request fields (missing = the field's
default). Prints one JSON list on stdout: every response field and ``seconds`` per request.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import rclpy
from arm_interfaces.srv import Controllability
from rclpy.node import Node

WAIT_S = 60.0
FIELDS = ("success", "message", "state_dimension", "linear_rank", "linearly_controllable",
          "condition_number", "stlc_verdict", "accessibility_rank",
          "vibration_min_singular_value", "modal_reachability", "details_json")


def main(argv: list[str]) -> int:
    requests: list[dict[str, Any]] = json.loads(argv[0])
    rclpy.init()
    node = Node("controllability_peer")
    try:
        client = node.create_client(Controllability, "/arm_analysis/controllability")
        if not client.wait_for_service(timeout_sec=WAIT_S):
            print(json.dumps({"error": f"no service within {WAIT_S} s"}), flush=True)
            return 1
        replies: list[dict[str, Any]] = []
        for fields in requests:
            start = time.monotonic()
            future = client.call_async(Controllability.Request(**fields))
            rclpy.spin_until_future_complete(node, future, timeout_sec=WAIT_S)
            if not future.done():
                replies.append({"error": f"no answer within {WAIT_S} s"})
                continue
            response = future.result()
            reply: dict[str, Any] = {f: getattr(response, f) for f in FIELDS}
            replies.append({**reply,
                            "modal_reachability": list(response.modal_reachability),
                            "seconds": time.monotonic() - start})
        print(json.dumps(replies), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
