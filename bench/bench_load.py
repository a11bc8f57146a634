"""The graph under load on real rclpy (Fast DDS, LOCALHOST discovery): issue 12, item 4.

    python bench/bench_load.py [--clients 8] [--requests 500] [--window-s 20] [--skip-service]

1. ``controllability_server`` and ``--clients`` client processes (tests/peers/load_client.py)
   sending ``--requests`` requests each, one at a time: even ones the cached default query, odd
   ones a linear test at a configuration nobody asked before. Prints answered / lost and the
   latency p50 / p99 / max over all requests.
2. ``sim_node`` free running at 1 kHz, ``graph_recorder`` and 5 extra /joint_states subscriber
   processes (tests/peers/stamp_counter.py, started first) for ``--window-s`` s. A missed
   period is a 1 ms period whose state a subscriber never got: skipped by the sim's
   RealTimeSchedule (it fell > 50 periods behind the wall clock; its statistics line) or
   published and never received (a hole in the 1 ms stamps of the worst subscriber, the bag
   included). Late periods (run in a catch-up burst, delivered with their stamp) are printed
   apart. Target < 1 %.

Figures are printed, never asserted: this machine's load decides them (2 cores, shared).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PEERS = ROOT / "tests" / "peers"
sys.path.insert(0, str(ROOT))  # run as a script: the tests' definition of a hole
from tests.stamps import joint_state_holes  # noqa: E402

STATS = re.compile(r"(\d+) steps \(([\d.]+) s sim time\) in ([\d.]+) s wall: .*"
                   r"late periods (\d+), skipped periods (\d+)")


def _env(section: int) -> dict[str, str]:
    # A domain per section and per process (100..229), discovery on this machine only.
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(100 + (os.getpid() * 11 + section * 17) % 130),
               ROS_AUTOMATIC_DISCOVERY_RANGE=os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
               or "LOCALHOST", PYTHONUNBUFFERED="1")
    return env


def _node(env: dict[str, str], package: str, executable: str, *params: str,
          log: Path) -> subprocess.Popen[str]:
    from arm_tools.launch import node_command

    args = ["--ros-args", *[a for p in params for a in ("-p", p)]] if params else []
    with open(log, "w") as out:
        return subprocess.Popen(node_command(package, executable, args), env=env, stdout=out,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(5)


def _wait_for(log: Path, text: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while text not in log.read_text():
        if time.monotonic() > deadline:
            raise RuntimeError(f"no {text!r} in {log} after {timeout} s")
        time.sleep(0.1)


def _peer(env: dict[str, str], name: str, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, str(PEERS / name), *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _json(proc: subprocess.Popen[str], timeout: float) -> dict[str, Any]:
    out, err = proc.communicate(timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"peer failed ({proc.returncode}): {out}{err}")
    result: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
    return result


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q / 100 * len(ordered) + 0.5) - 1))]


def service_load(clients: int, requests: int, tmp: Path) -> dict[str, Any]:
    env = _env(1)
    server = _node(env, "arm_analysis", "controllability_server", log=tmp / "server.log")
    try:
        _wait_for(tmp / "server.log", "warm-up done", 180)
        start = time.monotonic()
        procs = [_peer(env, "load_client.py", str(requests), str(seed))
                 for seed in range(clients)]
        results = [_json(p, 3600) for p in procs]
        wall = time.monotonic() - start
    finally:
        _stop(server)
    latencies = [t for r in results for t in r["latency_s"]]
    return {"clients": clients, "requests": requests, "sent": sum(r["sent"] for r in results),
            "answered": sum(r["answered"] for r in results),
            "failed": sum(r["failed"] for r in results),
            "lost": sum(r["lost"] for r in results), "wall_s": wall,
            "p50_ms": percentile(latencies, 50) * 1e3, "p99_ms": percentile(latencies, 99) * 1e3,
            "max_ms": max(latencies) * 1e3}


def sim_load(window_s: float, subscribers: int, tmp: Path) -> dict[str, Any]:
    env = _env(2)
    recorder = _node(env, "arm_bringup", "graph_recorder", f"output:={tmp / 'bag'}",
                     "hold_s:=0.0", "max_sim_time:=0.0", "pair_commands:=false",
                     "tf_rate_hz:=0.0", log=tmp / "recorder.log")
    sim = None
    try:
        counters = [_peer(env, "stamp_counter.py", str(window_s)) for _ in range(subscribers)]
        for counter in counters:
            assert counter.stderr is not None
            if "ready" not in counter.stderr.readline():
                raise RuntimeError("a stamp counter did not start")
        _wait_for(tmp / "recorder.log", "recording", 60)
        sim = _node(env, "arm_sim", "sim_node", "command_timeout:=0.0", log=tmp / "sim.log")
        results = [_json(c, window_s + 120) for c in counters]
    finally:
        if sim is not None:
            _stop(sim)
        _stop(recorder)
    match = STATS.search((tmp / "sim.log").read_text())
    if match is None:
        raise RuntimeError(f"no statistics line in {tmp / 'sim.log'}")
    steps, late, skipped = int(match[1]), int(match[4]), int(match[5])
    bag_holes, bag_states = joint_state_holes(tmp / "bag")
    holes = max([r["holes"] for r in results] + [bag_holes])
    periods = steps + skipped
    return {"periods": periods, "skipped": skipped, "late": late, "holes": holes,
            "holes_per_subscriber": [r["holes"] for r in results], "bag_holes": bag_holes,
            "bag_states": bag_states, "missed": skipped + holes,
            "missed_pct": 100 * (skipped + holes) / max(periods, 1),
            "late_pct": 100 * late / max(steps, 1), "real_time_factor": float(match[2]) /
            float(match[3])}


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--requests", type=int, default=500)
    parser.add_argument("--window-s", type=float, default=20.0)
    parser.add_argument("--subscribers", type=int, default=5)
    parser.add_argument("--skip-service", action="store_true")
    parser.add_argument("--skip-sim", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_load_") as tmp:
        if not args.skip_service:
            s = service_load(args.clients, args.requests, Path(tmp))
            print(f"controllability: {s['clients']} clients x {s['requests']} requests: "
                  f"{s['answered']}/{s['sent']} answered, {s['failed']} failed, {s['lost']} "
                  f"lost in {s['wall_s']:.1f} s; latency p50 {s['p50_ms']:.1f} ms, p99 "
                  f"{s['p99_ms']:.1f} ms, max {s['max_ms']:.1f} ms", flush=True)
        if not args.skip_sim:
            r = sim_load(args.window_s, args.subscribers, Path(tmp))
            print(f"sim 1 kHz + recorder + {args.subscribers} subscribers, {args.window_s:g} s: "
                  f"missed {r['missed']} of {r['periods']} periods ({r['missed_pct']:.3f} %, "
                  f"target < 1 %): skipped by the sim {r['skipped']}, never received "
                  f"{r['holes']} (per subscriber {r['holes_per_subscriber']}, bag "
                  f"{r['bag_holes']} of {r['bag_states']}); late {r['late']} "
                  f"({r['late_pct']:.2f} %), real-time factor {r['real_time_factor']:.3f}",
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
