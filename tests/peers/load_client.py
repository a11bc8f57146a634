"""One client of the controllability load test: COUNT mixed requests, one at a time, on
/arm_analysis/controllability. rclpy and message packages only.

    python load_client.py COUNT SEED

Even requests repeat the server's default query (answered from its cache); odd requests ask
for the linear test (no gravity) at a configuration no other request uses (seeded by SEED, so
8 clients never share one): each is new work for the server. Prints one JSON object on stdout:
the count sent, answered (success true), lost (no reply within WAIT_S), each latency in s.

The client's reader history is 1000 deep: Fast DDS delivers every response of the service to
every client's response reader (rmw picks out its own by request id), so with the default
keep-last 10 a client among 8 busy ones lost 8 of 4000 replies (measured here) before it
takes it; that is the client's QoS, which the server cannot change.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import rclpy
from arm_interfaces.srv import Controllability
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

WAIT_S = 60.0        # per request: a reply later than this counts as lost


def request(k: int, seed: int) -> Controllability.Request:
    if k % 2 == 0:
        return Controllability.Request(model="", gravity=True)
    # A distinct configuration per (seed, k); without gravity every configuration is an
    # equilibrium, where the linear test is defined.
    angle = 0.1 * seed + 1e-4 * k
    return Controllability.Request(model="", gravity=False, tests=["linear"],
                                   configuration=[angle, -angle, 0.5 * angle])


def main(argv: list[str]) -> int:
    count, seed = int(argv[0]), int(argv[1])
    rclpy.init()
    node = Node(f"load_client_{seed}")

    out: dict[str, Any] = {"sent": 0, "answered": 0, "failed": 0, "lost": 0, "latency_s": []}
    try:
        client = node.create_client(Controllability, "/arm_analysis/controllability",
                                    qos_profile=QoSProfile(depth=1000))
        if not client.wait_for_service(timeout_sec=WAIT_S):
            print(json.dumps({"error": f"no service within {WAIT_S} s"}), flush=True)
            return 1
        for k in range(count):
            start = time.monotonic()
            future = client.call_async(request(k, seed))
            out["sent"] += 1
            # A fresh executor per request: one kept across requests (the global one too)
            # spins more tasks per request the longer it runs (cProfile: ~900 spin_once calls
            # per request after 600; 60 ms a request after 1000, the server idle).
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            executor.spin_until_future_complete(future, timeout_sec=WAIT_S)
            executor.remove_node(node)
            executor.shutdown()
            if not future.done():
                out["lost"] += 1
                out.setdefault("lost_index", []).append(k)
                client.remove_pending_request(future)
                continue
            out["latency_s"].append(time.monotonic() - start)
            response = future.result()
            if response is not None and response.success and response.state_dimension == 6:
                out["answered"] += 1
            else:
                out["failed"] += 1
                out.setdefault("messages", []).append(getattr(response, "message", None))
        print(json.dumps(out), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
