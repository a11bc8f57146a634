"""The node graph's speed on real rclpy (Fast DDS, LOCALHOST discovery), ratios in one run.

    python bench/bench_graph.py [--realtime-s 10] [--lockstep-sim-s 10] [--profile]

1. Real time at 1 kHz: sim_node (free running) + swingup (lai2011) for ``--realtime-s`` s; a
   plain rclpy subscriber (tests/peers/plain_peer.py, nothing of the project) counts the
   /joint_states it receives and the stamps missing between them. The sim reports skipped
   periods (steps it never ran) and late ones, and its state -> command latency.
2. Lockstep, ``armctl launch arm_bringup swingup`` with ``--set swingup.controller=lai2011``
   (35 us a step, so the figures are the graph's transport) for ``--lockstep-sim-s`` s of sim
   time: separate processes with the EventsExecutor (the default), the same with
   SingleThreadedExecutors (``ARM_EXECUTOR=single``), and composed in one process
   (``--compose``); steps per second from the sim's statistics line.
3. The demo: the graph file as shipped (torque_limited, until balance is held 2 s), wall time
   of the whole launch, separate processes and composed (target <= 20 s).
4. Baseline: the headless episode (arm_experiments.episode.simulate, same law, plant, limits,
   one process, no DDS) over the same sim time.
``--profile`` adds what one lockstep step costs in Python without DDS (plant, codecs, law,
recorder) and a cProfile of the composed lockstep graph: where one round trip's time goes.

Targets (issue 10, item 6): < 1 % missed periods at the peer; lockstep >= 2x real time, goal 3x.
Ratios are printed, never asserted: this machine's load decides them (2 cores, shared).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import pstats
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PEER = ROOT / "tests" / "peers" / "plain_peer.py"
ARMCTL = [sys.executable, "-m", "arm_tools.cli"]
STATS = re.compile(r"(\d+) steps \(([\d.]+) s sim time\) in ([\d.]+) s wall: (\d+) steps/s.*"
                   r"late periods (\d+), skipped periods (\d+).*"
                   r"latency(?: p50 ([\d.]+) us p99 ([\d.]+) us|: no commands)")


def _env(section: int, **extra: str) -> dict[str, str]:
    # A domain per section and per process (100..229), discovery on this machine only.
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(100 + (os.getpid() * 7 + section * 13) % 130),
               ROS_AUTOMATIC_DISCOVERY_RANGE=os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
               or "LOCALHOST", PYTHONUNBUFFERED="1", **extra)
    return env


def _start(argv: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)


def _stop(proc: subprocess.Popen[str]) -> str:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
    return out or ""


def _stats(text: str) -> dict[str, float]:
    match = STATS.search(text)
    if match is None:
        raise RuntimeError(f"no statistics line from sim_node in:\n{text[-2000:]}")
    keys = ("steps", "sim_s", "wall_s", "steps_per_s", "late", "skipped", "p50_us", "p99_us")
    return {k: float("nan" if v is None else v)      # nan: the sim got no commands
            for k, v in zip(keys, match.groups(), strict=True)}


def realtime(seconds: float) -> dict[str, Any]:
    """Free-running sim + controller; what a plain subscriber process receives."""
    from arm_tools.launch import node_command

    env = _env(1)
    sim = _start(node_command("arm_sim", "sim_node", ["--ros-args", "-p",
                                                      "command_timeout:=0.5"]), env)
    ctrl = _start(node_command("arm_controller", "swingup", [
        "--ros-args", "-p", "torque_limits:=[30.0, 40.0]", "-p", "controller:=lai2011"]), env)
    try:
        peer = subprocess.run([sys.executable, str(PEER), "hz", str(seconds)], env=env,
                              capture_output=True, text=True, timeout=seconds + 120)
    finally:
        ctrl_out = _stop(ctrl)
        sim_out = _stop(sim)
    if peer.returncode != 0:
        raise RuntimeError(f"peer failed: {peer.stdout}{peer.stderr}{ctrl_out[-500:]}")
    seen: dict[str, Any] = json.loads(peer.stdout.strip().splitlines()[-1])
    stats = _stats(sim_out)
    return {**stats, **seen,
            "peer_missed_fraction": seen["missed_periods"] / max(seen["expected"], 1),
            "sim_skipped_fraction": stats["skipped"] / max(stats["steps"] + stats["skipped"], 1),
            "sim_late_fraction": stats["late"] / max(stats["steps"], 1.0)}


def launch(section: int, sets: list[str], *, compose: bool = False,
           executor: str | None = None, timeout_s: float = 300.0) -> dict[str, float]:
    """One ``armctl launch arm_bringup swingup``: the sim's statistics and the launch's wall."""
    env = _env(section, **({"ARM_EXECUTOR": executor} if executor else {}))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        argv = [*ARMCTL, "launch", "arm_bringup", "swingup", "--out", str(out), "--no-plots",
                "--timeout", str(timeout_s), *[a for s in sets for a in ("--set", s)]]
        if compose:
            argv.append("--compose")
        start = time.monotonic()
        proc = subprocess.run(argv, env=env, capture_output=True, text=True,
                              timeout=timeout_s + 60)
        wall = time.monotonic() - start
        logs = "".join(p.read_text() for p in (out / "logs").glob("*.log")) if out.exists() \
            else ""
        stats = _stats(logs or proc.stdout)
        summary = json.loads((out / "summary.json").read_text()) \
            if (out / "summary.json").exists() else {}
    return {**stats, "launch_wall_s": wall,
            "balanced": float(bool(summary.get("balanced"))),
            "time_to_balance": float(summary.get("time_to_balance") or math.nan)}


def headless(sim_s: float) -> dict[str, float]:
    from arm_controller.registry import make_controller
    from arm_experiments.episode import EpisodeConfig, simulate
    from arm_model import ArmModel
    from arm_model.plant import PlantConfig

    model = ArmModel.from_source("lai2011_table1")
    ctrl = make_controller("lai2011", model, {"policy": "latched", "eta1": 0.58}, [30.0, 40.0])
    start = time.perf_counter()
    result = simulate(model, ctrl, (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0),
                      EpisodeConfig(duration=sim_s, record_every=10),
                      PlantConfig(torque_limits=(30.0, 40.0)))
    wall = time.perf_counter() - start
    return {"steps": result.steps, "wall_s": wall, "steps_per_s": result.steps / wall}


def parts(repeat: int = 3000) -> dict[str, float]:
    """Microseconds per call of what one lockstep step does in Python, without any DDS."""
    import numpy as np
    from arm_bringup.recorder_core import CLOCK, COMMANDS, JOINT_STATES, Orderer
    from arm_controller.registry import make_controller
    from arm_model import ArmModel
    from arm_sim.parameters import plant_config, read, sim_settings
    from arm_sim.schedule import SimulatedArm
    from arm_tools.bag import BagWriter
    from arm_tools.wire import Float64ArrayCodec, JointStateDecoder, JointStateEncoder

    model = ArmModel.from_source("lai2011_table1")
    values = read({"torque_limits": [30.0, 40.0]})
    sim = SimulatedArm(model, plant_config(values, model), sim_settings(values, model))
    names = ["joint1", "joint2", "joint3"]
    enc, dec, codec = JointStateEncoder(names), JointStateDecoder(names), Float64ArrayCodec()
    ctrl = make_controller("lai2011", model, {"policy": "latched", "eta1": 0.58}, [30.0, 40.0])

    def timed(fn: Any) -> float:
        fn()                  # first call: numba kernels load from their cache (~0.3 s)
        start = time.perf_counter()
        for _ in range(repeat):
            fn()
        return (time.perf_counter() - start) / repeat * 1e6

    out: dict[str, float] = {}
    out["sim: plant.step (RK4, watchdog, saturation)"] = timed(sim.step)
    state = enc.encode(sim.t_ns, *sim.measurement(), sim.plant.applied)
    out["sim: encode JointState"] = timed(
        lambda: enc.encode(sim.t_ns, *sim.measurement(), sim.plant.applied))
    t, q, dq = dec.decode(state) or (0.0, [], [])
    out["swingup: decode JointState"] = timed(lambda: dec.decode(state))
    out["swingup: lai2011 compute"] = timed(lambda: ctrl.compute(t, np.array(q), np.array(dq)))
    command = codec.encode([1.0, 2.0])
    out["swingup: encode command"] = timed(lambda: codec.encode([1.0, 2.0]))
    out["sim: decode command"] = timed(lambda: codec.decode(command))
    with tempfile.TemporaryDirectory() as tmp:
        bag = BagWriter(f"{tmp}/bag", storage="mcap", flush_period_s=math.inf)
        for topic in (CLOCK, JOINT_STATES, COMMANDS):
            bag.add_topic(topic, {CLOCK: "rosgraph_msgs/msg/Clock",
                                  JOINT_STATES: "sensor_msgs/msg/JointState",
                                  COMMANDS: "std_msgs/msg/Float64MultiArray"}[topic])
        orderer = Orderer()
        k = [0]

        def record_step() -> None:      # a state and its command, written in order
            k[0] += 1
            orderer.add(JOINT_STATES, enc.encode(k[0] * 1_000_000, q, dq, [0.0] * 3))
            orderer.add(COMMANDS, command)
            for item in orderer.release(until_ns=orderer.safe_ns() - 1):
                bag.write(item.topic, item.stamp, item.data)

        out["recorder: order + write a state and a command"] = timed(record_step)
        bag.close()
    return out


def profile(sim_s: float) -> str:
    """cProfile of the composed lockstep graph (lai2011) run in this process."""
    import yaml
    from arm_bringup import compose
    from arm_bringup.graph import params_file

    os.environ.update(_env(9))
    with tempfile.TemporaryDirectory() as tmp:
        params = yaml.safe_load(params_file().read_text())
        params["graph_recorder"]["ros__parameters"].update(output=f"{tmp}/bag",
                                                           max_sim_time=sim_s)
        params["swingup"]["ros__parameters"]["controller"] = "lai2011"
        params["controllability_server"]["ros__parameters"]["warm_up"] = False
        path = Path(tmp) / "params.yaml"
        path.write_text(yaml.safe_dump(params))
        prof = cProfile.Profile()
        prof.enable()
        compose.main(["graph_container", "swingup", "--ros-args", "--params-file", str(path)])
        prof.disable()
    text = io.StringIO()
    stats = pstats.Stats(prof, stream=text)
    stats.sort_stats("tottime").print_stats(18)
    steps = round(sim_s * 1000) + 1
    return f"(per lockstep step: divide by ~{steps} steps)\n" + "\n".join(
        line for line in text.getvalue().splitlines() if line.strip())[:6000]


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--realtime-s", type=float, default=10.0)
    parser.add_argument("--lockstep-sim-s", type=float, default=10.0)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--skip-demo", action="store_true", help="leave out section 3")
    args = parser.parse_args()
    print(f"bench_graph: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}, "
          f"discovery {_env(0)['ROS_AUTOMATIC_DISCOVERY_RANGE']}", flush=True)

    rt = realtime(args.realtime_s)
    print(f"real time 1 kHz, {rt['wall_s']:.1f} s at the peer: received {rt['received']} "
          f"({rt['rate_hz']:.0f} Hz) of {rt['expected']} periods: missed "
          f"{rt['missed_periods']} ({rt['peer_missed_fraction']:.2%}; target < 1 %), stamp "
          f"gaps {rt['missing']}, largest gap "
          f"{rt['max_gap_ns'] / 1e6:.1f} ms; sim: skipped periods {int(rt['skipped'])} "
          f"({rt['sim_skipped_fraction']:.2%}), steps >= 1 period late {int(rt['late'])} "
          f"({rt['sim_late_fraction']:.2%}); state -> command latency p50 {rt['p50_us']:.0f} us, "
          f"p99 {rt['p99_us']:.0f} us", flush=True)

    base = headless(args.lockstep_sim_s)
    sets = ["swingup.controller=lai2011", f"graph_recorder.max_sim_time={args.lockstep_sim_s}"]
    variants: tuple[tuple[str, dict[str, Any]], ...] = (
        ("processes, EventsExecutor", {}),
        ("processes, SingleThreadedExecutor", {"executor": "single"}),
        ("composed (one process), EventsExecutor", {"compose": True}))
    for label, kwargs in variants:
        ls = launch(2, sets, **kwargs)
        print(f"lockstep graph, {label}: {ls['steps_per_s']:.0f} steps/s = "
              f"{ls['steps_per_s'] / 1000:.2f}x real time (target >= 2x, goal 3x); "
              f"state -> command p50 {ls['p50_us']:.0f} us, p99 {ls['p99_us']:.0f} us; "
              f"launch wall {ls['launch_wall_s']:.1f} s; / headless "
              f"{ls['steps_per_s'] / base['steps_per_s']:.3f}", flush=True)
    print(f"headless episode (same run): {base['steps_per_s']:.0f} steps/s", flush=True)

    if not args.skip_demo:
        for label, compose in (("processes", False), ("composed", True)):
            demo = launch(3, [], compose=compose)
            print(f"demo graph as shipped (torque_limited), {label}: launch wall "
                  f"{demo['launch_wall_s']:.1f} s (target <= 20 s), balanced "
                  f"{bool(demo['balanced'])} at t = {demo['time_to_balance']:.3f} s, sim "
                  f"{demo['steps_per_s'] / 1000:.2f}x real time", flush=True)
    if args.profile:
        cost = parts()
        print("one lockstep step in Python, no DDS (us): " + "; ".join(
            f"{k} {v:.1f}" for k, v in cost.items()) + f"; sum {sum(cost.values()):.0f}",
            flush=True)
        print(profile(min(args.lockstep_sim_s, 5.0)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
