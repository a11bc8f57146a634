"""How long a new participant needs to see the whole graph, and what the list verbs cost.

    ROS_DOMAIN_ID=91 python bench/bench_discovery.py [--trials 20]

Starts sim_node, swingup, controllability_server and the graph recorder (each its own process,
in ``ROS_DOMAIN_ID`` or else one of 100..229, LOCALHOST discovery unless set). A long-lived
observer in this process takes what it sees, once settled, as the graph. Then, ``--trials``
times:

1. a fresh participant (a new rclpy context here) polls every 20 ms: when it first sees each
   node, and when it first sees everything (nodes, topics and services with their types);
2. ``armctl node list`` and ``service list -t`` as shipped (wait until discovery settles) and
   with ``--spin-time 1`` (ros2's fixed wait, the old default): wall time and whether the
   list was complete.

Prints the arrival times (median, max), complete runs and wall times of both ways, and their
ratio. Nothing is asserted: the machine's load decides the figures (``uptime`` is printed).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from arm_tools.launch import node_command
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]
GRAPH = [("arm_sim", "sim_node", []),
         ("arm_controller", "swingup", ["torque_limits:=[30.0, 40.0]"]),
         ("arm_analysis", "controllability_server", []),
         ("arm_bringup", "graph_recorder", ["hold_s:=0.0"])]


class Participant:
    """A node of its own context: a new DDS participant."""

    def __init__(self, name: str) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def seen(self) -> tuple[set[str], set[str], set[str]]:
        """Visible nodes, 'topic [types]', 'service [types]' (as armctl lists them)."""
        node = self.node
        return ({f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()
                 if not n.startswith("_")},
                {f"{t} [{', '.join(sorted(ty))}]" for t, ty in node.get_topic_names_and_types()
                 if not topic_or_service_is_hidden(t)},
                {f"{s} [{', '.join(sorted(ty))}]" for s, ty in
                 node.get_service_names_and_types() if not topic_or_service_is_hidden(s)})

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _arrivals(truth: tuple[set[str], set[str], set[str]], limit_s: float) -> tuple[
        list[float], float]:
    """Seconds until a fresh participant saw each node, and everything (inf: not in time)."""
    start = time.monotonic()
    fresh = Participant(f"_fresh_{os.getpid()}_{time.monotonic_ns()}")
    node_at: dict[str, float] = {}
    try:
        while time.monotonic() - start < limit_s:
            fresh.executor.spin_once(timeout_sec=0.02)
            now = time.monotonic() - start
            nodes, topics, services = fresh.seen()
            for name in nodes & truth[0]:
                node_at.setdefault(name, now)
            if nodes >= truth[0] and topics >= truth[1] and services >= truth[2]:
                return sorted(node_at.values()), now
        return sorted(node_at.values()), float("inf")
    finally:
        fresh.close()


def _list(verb: str, extra: list[str], env: dict[str, str], want: set[str]) -> tuple[float, bool]:
    start = time.monotonic()
    out = subprocess.run([*ARMCTL, verb, "list", *(["-t"] if verb == "service" else []), *extra],
                         env=env, capture_output=True, text=True, timeout=120)
    took = time.monotonic() - start
    return took, set(out.stdout.splitlines()) == want


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    args = parser.parse_args()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # the user's domain, else one of 100..229 as bench_graph picks them (0 is interactive use)
    env.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 130))
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    work = Path(tempfile.mkdtemp(prefix="bench_discovery_"))
    procs = []
    observer = Participant(f"_observer_{os.getpid()}")
    try:
        for package, exe, params in GRAPH:
            extra = [f"output:={work}/bag"] if exe == "graph_recorder" else []
            argv = node_command(package, exe, ["--ros-args", *[a for p in [*params, *extra]
                                                               for a in ("-p", p)]])
            procs.append(subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True))
        deadline = time.monotonic() + 120
        while len(observer.seen()[0]) < len(GRAPH):
            if time.monotonic() > deadline:
                raise SystemExit(f"the graph did not come up: {observer.seen()[0]}")
            observer.spin(0.5)
        observer.spin(5.0)
        truth = observer.seen()
        print(f"graph: {len(truth[0])} nodes, {len(truth[1])} topics, {len(truth[2])} services")
        firsts, lasts, alls = [], [], []
        walls: dict[str, list[float]] = {"settled": [], "--spin-time 1": []}
        complete: dict[str, int] = {"settled": 0, "--spin-time 1": 0}
        for _ in range(args.trials):
            node_times, everything = _arrivals(truth, 15.0)
            firsts.append(node_times[0] if node_times else float("inf"))
            lasts.append(node_times[-1] if len(node_times) == len(truth[0]) else float("inf"))
            alls.append(everything)
            for label, extra in (("settled", []), ("--spin-time 1", ["--spin-time", "1"])):
                ok = True
                for verb, want in (("node", truth[0]), ("service", truth[2])):
                    took, right = _list(verb, extra, env, want)
                    walls[label].append(took)
                    ok = ok and right
                complete[label] += ok
            if observer.seen() != truth:
                print("warning: the graph changed during the trials")
        print(f"fresh participant, s after it started (median / max of {args.trials}): "
              f"first node {statistics.median(firsts):.2f} / {max(firsts):.2f}, "
              f"last node {statistics.median(lasts):.2f} / {max(lasts):.2f}, "
              f"everything {statistics.median(alls):.2f} / {max(alls):.2f}")
        for label in walls:
            print(f"armctl node+service list, {label}: complete {complete[label]}/{args.trials},"
                  f" wall per list median {statistics.median(walls[label]):.2f} s, "
                  f"max {max(walls[label]):.2f} s")
        ratio = statistics.median(walls["settled"]) / statistics.median(walls["--spin-time 1"])
        print(f"ratio settled / --spin-time 1 (median wall): {ratio:.2f}")
        print(f"load: {os.getloadavg()[0]:.1f} {os.getloadavg()[1]:.1f} "
              f"{os.getloadavg()[2]:.1f} on {os.cpu_count()} cores")
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
        observer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
