"""What one lockstep round trip costs on real rclpy: plain two-process ping-pong variants.

    python bench/bench_transport.py [--trips 3000] [--repeat 3]

A "sim" process publishes a JointState (3 joints), a "controller" process answers each with a
Float64MultiArray; the sim publishes the next state only when the answer arrived, exactly the
lockstep graph's pattern without the physics and the control law. Variants, interleaved in
one run on this machine:

- ``objects/single``: message objects, ``SingleThreadedExecutor`` (the rclpy default);
- ``bytes/single``: pre-serialized bytes (``publish(bytes)``) and ``raw=True`` subscriptions;
- ``bytes/events``: the same with ``rclpy.experimental.EventsExecutor`` (what the graph uses).

Prints round trips per second (median over repeats) and each variant's ratio to
``objects/single``. Reliable QoS, depth 10, as the graph. Discovery LOCALHOST and a private
ROS_DOMAIN_ID unless the caller set them. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import time

VARIANTS = ("objects/single", "bytes/single", "bytes/events")

PEER = r'''
import sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

role, variant, trips = sys.argv[1], sys.argv[2], int(sys.argv[3])
raw = variant.startswith("bytes")
rclpy.init()
node = Node(f"bench_{role}")
if variant.endswith("events"):
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
else:
    executor = SingleThreadedExecutor()
executor.add_node(node)
qos = QoSProfile(depth=10)
state = JointState(name=["joint1", "joint2", "joint3"], position=[0.1] * 3, velocity=[0.2] * 3,
                   effort=[0.0] * 3)
command = Float64MultiArray(data=[1.0, 2.0])
if role == "controller":
    pub = node.create_publisher(Float64MultiArray, "/bench/command", qos)
    out = serialize_message(command) if raw else command
    node.create_subscription(JointState, "/bench/state", lambda _m: pub.publish(out), qos, raw=raw)
    print("ready", flush=True)
    import select
    while rclpy.ok() and not select.select([sys.stdin], [], [], 0)[0]:  # parent closes stdin
        executor.spin_once(timeout_sec=0.05)
else:
    pub = node.create_publisher(JointState, "/bench/state", qos)
    out = serialize_message(state) if raw else state
    count = [0]
    def on_command(_m):
        count[0] += 1
        if count[0] < trips:
            pub.publish(out)
    node.create_subscription(Float64MultiArray, "/bench/command", on_command, qos, raw=raw)
    while pub.get_subscription_count() < 1 or node.count_publishers("/bench/command") < 1:
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)                                     # both sides matched
    start = time.perf_counter()
    pub.publish(out)
    deadline = start + 120.0
    while count[0] < trips and time.perf_counter() < deadline:
        executor.spin_once(timeout_sec=0.1)
    wall = time.perf_counter() - start
    print(f"{count[0] / wall:.1f}", flush=True)
executor.shutdown()
node.destroy_node()
rclpy.try_shutdown()
'''


def run_variant(variant: str, trips: int, env: dict[str, str]) -> float:
    env = dict(env, ROS_DOMAIN_ID=str(random.randint(100, 230)))
    controller = subprocess.Popen([sys.executable, "-c", PEER, "controller", variant, str(trips)],
                                  env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  text=True)
    try:
        assert controller.stdout is not None
        controller.stdout.readline()                    # "ready"
        sim = subprocess.run([sys.executable, "-c", PEER, "sim", variant, str(trips)], env=env,
                             capture_output=True, text=True, timeout=180)
        if sim.returncode != 0:
            raise RuntimeError(f"{variant}: sim peer failed: {sim.stderr[-2000:]}")
        return float(sim.stdout.strip().splitlines()[-1])
    finally:
        if controller.stdin is not None:
            controller.stdin.close()
        try:
            controller.wait(10)
        except subprocess.TimeoutExpired:
            controller.kill()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trips", type=int, default=3000, help="round trips per run")
    parser.add_argument("--repeat", type=int, default=3, help="interleaved repetitions")
    args = parser.parse_args()
    if args.trips < 10 or args.repeat < 1:
        parser.error("--trips must be >= 10 and --repeat >= 1")
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results: dict[str, list[float]] = {v: [] for v in VARIANTS}
    for _ in range(args.repeat):
        for variant in VARIANTS:
            results[variant].append(run_variant(variant, args.trips, env))
    base = statistics.median(results["objects/single"])
    load = os.getloadavg()[0]
    print(f"rclpy ping-pong, {args.trips} round trips x {args.repeat}, load {load:.1f}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    print(f"{'variant':16s} {'trips/s (median)':>17s} {'all runs':>28s} {'ratio':>6s}")
    for variant, values in results.items():
        med = statistics.median(values)
        runs = " ".join(f"{v:.0f}" for v in values)
        print(f"{variant:16s} {med:17.0f} {runs:>28s} {med / base:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
