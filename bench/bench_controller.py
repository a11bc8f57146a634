"""Benchmark of the arm_controller hot paths; every number is a ratio against a baseline
measured in the same run (the machine's load changes absolute numbers).

1. Episode real-time factor at 1 kHz (target >= 40): the closed-form fast path against the
   same loop driven by arm_model's general, validated ``rk4_step``.
2. Controller compute time per step, p50 / p99 (target p99 <= 50 us): ``Lai2011Controller``
   against the same law written with ``ArmModel.control_affine`` / ``energy`` per call.
3. Batch closed-loop throughput (trajectory-steps per second) for B = 10 000 against the
   single-trajectory loop.
4. Issue 11: the headless episode RTF of every registered controller (target >= 80), the
   per-step cost of ``torque_limited`` (target p50 <= 10 us) against its batch law on one
   trajectory (the per-step path before issue 11), the time a fresh process needs until the
   controller is ready with a shipped and with a cached plan (target <= 2 s each) against
   planning on demand, and the wall time of a 40 s headless Table 1 ``armctl episode``
   (target <= 5 s).

Run: ``.venv/bin/python bench/bench_controller.py [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from arm_controller.lai2011 import Lai2011Controller
from arm_controller.registry import controller_names, make_batch_law, make_controller
from arm_controller.torque_limited import store as plans
from arm_experiments.episode import EpisodeConfig, PlantOptions, simulate
from arm_experiments.sweep import simulate_batch
from arm_model import ArmModel, rk4_step, wrap_angle

X0 = [math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0]


def naive_law(model: ArmModel, gain: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Lai 2011 eqs. (13)/(14)/(24) through the public, validated ArmModel API (baseline)."""
    drift, gin = model.control_affine(q, dq)
    err = float(model.energy(q, dq)) - model.upright_energy
    phi = np.cumsum(q)
    if np.all(np.abs(wrap_angle(phi)) <= math.pi / 6) and abs(err) <= 0.5:
        return np.asarray(-gain @ np.concatenate([wrap_angle(q), dq]))
    x3 = float(wrap_angle(q[2]))
    tau3 = (-x3 - drift[2] - 0.058 * dq[2]) / gin[2, 1]
    return np.array([0.0, tau3])


def bench_episode(model: ArmModel, seconds: float) -> tuple[float, float, float]:
    ctrl = make_controller("lai2011", model)
    cpu = time.process_time()
    fast = simulate(model, ctrl, X0, EpisodeConfig(duration=seconds))
    cpu = time.process_time() - cpu
    rt_fast = seconds / fast.wall_time
    # Baseline: the same loop with arm_model's general integrator.
    ctrl.reset()
    x = np.array(X0)
    steps = round(seconds / 1e-3 / 10)
    start = time.perf_counter()
    for k in range(steps):
        tau = ctrl.compute(k * 1e-3, x[:3], x[3:])
        x = rk4_step(model, x, np.array([tau[0], 0.0, tau[1]]), 1e-3)
    rt_general = steps * 1e-3 / (time.perf_counter() - start)
    return rt_fast, rt_general, seconds / cpu


def bench_compute(model: ArmModel, samples: int) -> tuple[np.ndarray, np.ndarray]:
    ctrl = Lai2011Controller(model)
    result = simulate(model, ctrl, X0, EpisodeConfig(duration=samples * 1e-3))
    states = np.concatenate([result.q, result.dq], axis=1)[:samples]
    ctrl.reset()
    perf = time.perf_counter
    fast = np.empty(len(states))
    for i, x in enumerate(states):
        q, dq = x[:3], x[3:]
        t0 = perf()
        ctrl.compute(i * 1e-3, q, dq)
        fast[i] = perf() - t0
    naive = np.empty(min(len(states), 5000))
    for i in range(naive.size):
        q, dq = states[i, :3], states[i, 3:]
        t0 = perf()
        naive_law(model, ctrl.gain, q, dq)
        naive[i] = perf() - t0
    return fast, naive


def bench_batch(model: ArmModel, batch: int, steps: int) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    x0 = np.zeros((batch, 6))
    x0[:, [0, 2]] = rng.uniform(-math.pi, math.pi, size=(batch, 2))
    law = make_batch_law("lai2011", model, batch)
    config = EpisodeConfig(duration=steps * 1e-3)
    result = simulate_batch(model, law, x0, config)
    batch_rate = batch * steps / result.wall_time
    single_steps = 20 * steps
    ctrl = make_controller("lai2011", model)
    single = simulate(model, ctrl, x0[0], EpisodeConfig(duration=single_steps * 1e-3))
    single_rate = single_steps / single.wall_time
    return batch_rate, single_rate


LIMITS = (30.0, 40.0)


def bench_controllers(model: ArmModel, seconds: float) -> list[tuple[str, float, float]]:
    """Headless episode RTF of every registered controller, Table 1 at 30 / 40 N m from the
    paper's x0 (controller built before the loop: planning is not timed): on the wall clock
    and per CPU second of this process (without the other processes' load)."""
    rows = []
    for name in controller_names():
        ctrl = make_controller(name, model, None, LIMITS)
        cpu = time.process_time()
        result = simulate(model, ctrl, X0, EpisodeConfig(duration=seconds),
                          PlantOptions(torque_limits=LIMITS))
        cpu = time.process_time() - cpu
        rows.append((name, seconds / result.wall_time, seconds / cpu))
    return rows


def bench_torque_limited_step(model: ArmModel, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-step compute of torque_limited (compute_fast, as the episode calls it) along a
    Table 1 episode, and the batch law on one trajectory along the same states."""
    ctrl = make_controller("torque_limited", model, None, LIMITS)
    result = simulate(model, ctrl, X0, EpisodeConfig(duration=seconds),
                      PlantOptions(torque_limits=LIMITS))
    law = make_batch_law("torque_limited", model, 1, None, LIMITS)
    perf = time.perf_counter
    states = np.concatenate([result.q, result.dq], axis=1)
    naive = np.empty(len(states))
    for i, x in enumerate(states):
        q, dq = x[None, :3], x[None, 3:]
        t0 = perf()
        law.compute(i * 1e-3, q, dq)
        naive[i] = perf() - t0
    return result.compute_time, naive


_READY = """
import sys, time
t0 = time.perf_counter()
from pathlib import Path
from arm_model import ArmModel
from arm_controller.torque_limited import store as plans
from arm_controller.registry import make_controller
if sys.argv[1] == "cached":
    plans.SHIPPED_DIR = Path(sys.argv[2])      # no shipped plan: the cache must serve it
ctrl = make_controller("torque_limited", ArmModel.from_preset("lai2011_table1"), None,
                       (30.0, 40.0))
ctrl.compute_fast(0.0, (3.14159, 0.0, 0.3927), (0.0, 0.0, 0.0))
print(time.perf_counter() - t0, ctrl.law_plan.plan_file)
"""


def bench_ready(planning: bool) -> tuple[tuple[float, float], tuple[float, float], float, float]:
    """(wall, CPU) seconds of a fresh process until its first command (shipped plan; cached
    plan), the interpreter start-up alone, and (if ``planning``) planning on demand
    in-process."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "XDG_CACHE_HOME": str(Path(tmp) / "cache")}
        empty = Path(tmp) / "none"
        empty.mkdir()

        def run(*argv: str) -> tuple[float, float]:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", _READY, *argv], env=env, check=True,
                           capture_output=True, text=True)
            wall = time.perf_counter() - start
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)

        shipped = run("shipped", str(empty))
        # The cached case: the shipped Table 1 file copied into the (empty) cache.
        cache = Path(tmp) / "cache" / "arm_controller" / "plans"
        cache.mkdir(parents=True)
        for path in plans.SHIPPED_DIR.glob("plan-*.npz"):
            shutil.copy(path, cache / path.name)
        cached = run("cached", str(empty))
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        interpreter = time.perf_counter() - start
        plan_s = math.nan
        if planning:
            from arm_controller.torque_limited import law

            old_shipped, old_cache = plans.SHIPPED_DIR, os.environ.get("XDG_CACHE_HOME")
            plans.SHIPPED_DIR = empty
            os.environ["XDG_CACHE_HOME"] = str(Path(tmp) / "fresh")
            law._LAW_PLANS.clear()
            start = time.perf_counter()
            make_controller("torque_limited", ArmModel.from_preset("lai2011_table1"), None,
                            LIMITS)
            plan_s = time.perf_counter() - start
            plans.SHIPPED_DIR = old_shipped
            if old_cache is None:
                del os.environ["XDG_CACHE_HOME"]
            else:
                os.environ["XDG_CACHE_HOME"] = old_cache
            law._LAW_PLANS.clear()
    return shipped, cached, interpreter, plan_s


def bench_cli_episode() -> tuple[float, float]:
    """Wall time of ``armctl episode`` (40 s, Table 1, torque_limited, 30 / 40 N m; bag,
    summary and plots) in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["episode", "--preset", "lai2011_table1", "--controller", "torque_limited",
                "--torque-limit", "30,40", "--duration", "40", "--out", str(Path(tmp) / "ep")]
        exe = shutil.which("armctl")
        cmd = [exe, *argv] if exe else [sys.executable, "-m", "arm_tools.cli", *argv]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    args = parser.parse_args()
    model = ArmModel.from_preset("lai2011_table1")
    seconds = 5.0 if args.quick else 20.0

    rt_fast, rt_general, rt_cpu = bench_episode(model, seconds)
    print(f"episode 1 kHz real-time factor: fast path {rt_fast:.1f}x real time (wall clock; "
          f"{rt_cpu:.1f}x per CPU second of this process, i.e. without the other processes' "
          f"load), general arm_model path {rt_general:.1f}x; ratio {rt_fast / rt_general:.1f} "
          f"(target >= 40x real time: {'met' if rt_fast >= 40 else 'NOT met'} on the wall "
          "clock)")

    fast, naive = bench_compute(model, 5000 if args.quick else 20000)
    p50, p99 = np.percentile(fast, [50, 99]) * 1e6
    n50, n99 = np.percentile(naive, [50, 99]) * 1e6
    print(f"controller compute per step: p50 {p50:.1f} us, p99 {p99:.1f} us; baseline via "
          f"ArmModel API p50 {n50:.1f} us, p99 {n99:.1f} us; ratio p50 {n50 / p50:.1f}, "
          f"p99 {n99 / p99:.1f} (target p99 <= 50 us: {'met' if p99 <= 50 else 'NOT met'})")

    batch = 10_000
    rate_batch, rate_single = bench_batch(model, batch, 50 if args.quick else 200)
    print(f"closed-loop throughput: batch B={batch} {rate_batch:.3g} trajectory-steps/s, "
          f"single-trajectory loop {rate_single:.3g}; ratio {rate_batch / rate_single:.1f}")

    print("\nissue 11:")
    for name, rtf, rtf_cpu in bench_controllers(model, seconds):
        print(f"episode RTF {name}: {rtf:.1f}x real time ({rtf_cpu:.1f}x per CPU second), "
              f"{rtf / rt_general:.1f}x the general arm_model loop (target >= 80: "
              f"{'met' if rtf >= 80 else 'NOT met'} on the wall clock, "
              f"{'met' if rtf_cpu >= 80 else 'NOT met'} per CPU second)")
    fast_tl, batch_tl = bench_torque_limited_step(model, 5.0 if args.quick else 20.0)
    p50, p99 = np.percentile(fast_tl, [50, 99]) * 1e6
    b50, b99 = np.percentile(batch_tl, [50, 99]) * 1e6
    print(f"torque_limited compute per step: p50 {p50:.1f} us, p99 {p99:.1f} us; its batch "
          f"law on one trajectory (the per-step path before) p50 {b50:.1f} us, p99 "
          f"{b99:.1f} us; ratio p50 {b50 / p50:.1f} (target p50 <= 10 us: "
          f"{'met' if p50 <= 10 else 'NOT met'})")
    shipped, cached, interpreter, plan_s = bench_ready(planning=not args.quick)
    versus = "" if math.isnan(plan_s) else (
        f"; planning on demand {plan_s:.1f} s in-process, ratio {plan_s / shipped[0]:.1f}")
    print(f"fresh process ready to command (torque_limited, Table 1, 30 / 40 N m): shipped "
          f"plan {shipped[0]:.2f} s wall ({shipped[1]:.2f} s CPU), cached plan {cached[0]:.2f} "
          f"s wall ({cached[1]:.2f} s CPU) (python start-up alone {interpreter:.2f} s){versus} "
          f"(target <= 2 s each: {'met' if max(shipped[0], cached[0]) <= 2 else 'NOT met'} "
          f"on the wall clock, {'met' if max(shipped[1], cached[1]) <= 2 else 'NOT met'} "
          "in CPU time)")
    wall, cpu = bench_cli_episode()
    print(f"armctl episode, 40 s Table 1 torque_limited, fresh process, bag + summary + plots: "
          f"{wall:.2f} s wall, {cpu:.2f} s CPU (target <= 5 s: "
          f"{'met' if wall <= 5 else 'NOT met'} on the wall clock, "
          f"{'met' if cpu <= 5 else 'NOT met'} in CPU time)")


if __name__ == "__main__":
    main()
