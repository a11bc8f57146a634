"""The node graph's speed over loopback DDS, against the headless episode, in one run.

    .venv/bin/python bench/bench_graph.py [--realtime-s 10] [--lockstep-sim-s 10]

1. Real time at 1 kHz: sim_node (free running) + swingup for ``--realtime-s`` s of wall time.
   A missed period is one whose step never ran (the sim catches up on late timer ticks, up to
   50 steps at once, and skips beyond that); counted by the sim and, as gaps in the
   /joint_states stamps, by a third process. Steps that ran a period or more after their due
   time are reported too. The sim -> controller -> sim latency is the sim's own measure: from
   publishing a state to the arrival of the next command (p50 / p99).
2. Lockstep: sim_node + swingup alone for ``--lockstep-sim-s`` s of wall time, then the
   whole graph (``armctl launch arm_bringup swingup``, with the recorder) for
   ``--lockstep-sim-s`` s of sim time; steps per second from the sim's statistics line.
3. Baseline: the headless episode (arm_controller.episode.simulate, same controller, plant
   and limits, one process, no DDS) over the same sim time.

Every section runs the lai2011 law (35 us a step), so the numbers are the graph's transport;
the graph file's torque_limited law adds ~0.5 ms of compute per step in lockstep.
Targets (issue 6): missed periods < 1 %, lockstep >= 5x real time (5000 steps/s at 1 kHz).
Ratios are printed, never asserted: this machine's load decides them. Each section uses its
own ROS_DOMAIN_ID and the runtime's shipped loopback Cyclone config.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from arm_tools.embedded.dds import loopback_config_path

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]
STATS = re.compile(r"(\d+) steps \(([\d.]+) s sim time\) in ([\d.]+) s wall: (\d+) steps/s.*"
                   r"late periods (\d+), skipped periods (\d+).*"
                   r"latency p50 ([\d.na]+) us p99 ([\d.na]+) us")


def _env(section: int) -> dict[str, str]:
    # A domain per section and per process, so a concurrent test run does not cross-talk.
    domain = 1 + (os.getpid() * 7 + section * 61) % 232
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), CYCLONEDDS_URI=loopback_config_path().as_uri(),
               ARM_RUNTIME="embedded", PYTHONUNBUFFERED="1")
    return env


def _stop(proc: subprocess.Popen[str]) -> str:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
    return out or ""


def _start(argv: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)


def _stats(text: str) -> dict[str, float]:
    match = STATS.search(text)
    if match is None:
        raise RuntimeError(f"no statistics line from sim_node in:\n{text[-2000:]}")
    keys = ("steps", "sim_s", "wall_s", "steps_per_s", "late", "skipped", "p50_us", "p99_us")
    return {k: float(v) for k, v in zip(keys, match.groups(), strict=True)}


def realtime(seconds: float) -> dict[str, float]:
    """Free-running sim + controller; stamp gaps seen by a separate subscriber process."""
    env = _env(1)
    sim = _start([*ARMCTL, "run", "arm_sim", "sim_node", "--ros-args", "-p",
                  "command_timeout:=0.5"], env)
    ctrl = _start([*ARMCTL, "run", "arm_controller", "swingup", "--ros-args", "-p",
                   "torque_limits:=[30.0, 40.0]"], env)
    probe_code = (
        "import sys, time\n"
        "from arm_tools import rclpy_api as rclpy\n"
        "rclpy.init()\n"
        "node = rclpy.Node('bench_probe')\n"
        "stamps = []\n"
        "JS = rclpy.get_message('sensor_msgs/msg/JointState')\n"
        "def cb(m):\n"
        "    stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)\n"
        "node.create_subscription(JS, '/joint_states', cb, 1000)\n"
        "ex = rclpy.SingleThreadedExecutor(); ex.add_node(node)\n"
        "t0 = None\n"
        f"while t0 is None or time.monotonic() - t0 < {seconds}:\n"
        "    ex.spin_once(timeout_sec=0.05)\n"
        "    if t0 is None and len(stamps) > 100:\n"
        "        t0 = time.monotonic(); stamps.clear()\n"
        "gaps = [b - a for a, b in zip(stamps, stamps[1:])]\n"
        "missed = sum(max(0, round(g / 1e6) - 1) for g in gaps if g > 1.5e6)\n"
        "print('PROBE', len(stamps), missed, flush=True)\n"
    )
    try:
        probe = subprocess.run([sys.executable, "-c", probe_code], env=env, capture_output=True,
                               text=True, timeout=seconds + 120)
    finally:
        ctrl_out = _stop(ctrl)
        sim_out = _stop(sim)
    match = re.search(r"PROBE (\d+) (\d+)", probe.stdout)
    if match is None:
        raise RuntimeError(f"probe failed: {probe.stdout}{probe.stderr}{ctrl_out[-500:]}")
    stats = _stats(sim_out)
    received, missed = (int(v) for v in match.groups())
    return {**stats, "received": received, "probe_missed": missed,
            "sim_late_fraction": stats["late"] / max(stats["steps"], 1.0),
            "sim_skipped_fraction": stats["skipped"] / max(stats["steps"] + stats["skipped"], 1),
            "probe_missed_fraction": missed / max(received + missed, 1)}


def lockstep_pair(wall_s: float) -> dict[str, float]:
    """sim_node in lockstep with swingup only (no recorder, no server) for ``wall_s``."""
    from arm_bringup.graph import params_file

    env = _env(3)
    params = ["--ros-args", "--params-file", str(params_file())]
    ctrl = _start([*ARMCTL, "run", "arm_controller", "swingup", *params, "-p",
                   "controller:=lai2011"], env)
    sim = _start([*ARMCTL, "run", "arm_sim", "sim_node", *params, "-p", "start_subscribers:=1"],
                 env)
    try:
        time.sleep(wall_s + 4.0)        # + start-up (imports, discovery, the 0.5 s settle)
    finally:
        sim_out = _stop(sim)
        _stop(ctrl)
    return _stats(sim_out)


def lockstep(sim_s: float) -> dict[str, float]:
    env = _env(2)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        proc = subprocess.run(
            [*ARMCTL, "launch", "arm_bringup", "swingup", "--out", str(out), "--no-plots",
             "--timeout", str(60 + 20 * sim_s), "--set", f"graph_recorder.max_sim_time={sim_s}",
             "--set", "swingup.controller=lai2011"],
            env=env, capture_output=True, text=True, timeout=120 + 30 * sim_s)
        log = (out / "logs" / "sim_node.log").read_text() if out.exists() else proc.stdout
        return _stats(log)


def headless(sim_s: float) -> dict[str, float]:
    from arm_controller.base import make_controller
    from arm_controller.episode import EpisodeConfig, PlantOptions, simulate
    from arm_model import ArmModel

    model = ArmModel.from_source("lai2011_table1")
    ctrl = make_controller("lai2011", model, {"policy": "latched", "eta1": 0.58}, [30.0, 40.0])
    start = time.perf_counter()
    result = simulate(model, ctrl, (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0),
                      EpisodeConfig(duration=sim_s, record_every=10),
                      PlantOptions(torque_limits=(30.0, 40.0)))
    wall = time.perf_counter() - start
    return {"steps": result.steps, "wall_s": wall, "steps_per_s": result.steps / wall}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--realtime-s", type=float, default=10.0)
    parser.add_argument("--lockstep-sim-s", type=float, default=10.0)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    print(f"bench_graph: {os.cpu_count()} CPUs, load average {load:.1f}", flush=True)

    rt = realtime(args.realtime_s)
    print(f"real time 1 kHz, {rt['wall_s']:.1f} s, {int(rt['steps'])} steps: skipped periods "
          f"{int(rt['skipped'])} ({rt['sim_skipped_fraction']:.2%}; target < 1 %), steps run "
          f">= 1 period late {int(rt['late'])} ({rt['sim_late_fraction']:.2%}); subscriber "
          f"side: {int(rt['probe_missed'])} of {int(rt['received'] + rt['probe_missed'])} states "
          f"missing ({rt['probe_missed_fraction']:.2%}); sim -> controller -> sim latency p50 "
          f"{rt['p50_us']:.0f} us, p99 {rt['p99_us']:.0f} us", flush=True)

    pair = lockstep_pair(args.lockstep_sim_s)
    print(f"lockstep sim + controller only: {pair['steps_per_s']:.0f} steps/s = "
          f"{pair['steps_per_s'] / 1000:.2f}x real time", flush=True)
    ls = lockstep(args.lockstep_sim_s)
    base = headless(args.lockstep_sim_s)
    print(f"lockstep graph: {ls['steps_per_s']:.0f} steps/s = {ls['steps_per_s'] / 1000:.2f}x "
          f"real time at 1 kHz (target >= 5x); round trip p50 {ls['p50_us']:.0f} us, p99 "
          f"{ls['p99_us']:.0f} us", flush=True)
    print(f"headless episode (same run): {base['steps_per_s']:.0f} steps/s; lockstep graph / "
          f"headless = {ls['steps_per_s'] / base['steps_per_s']:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
