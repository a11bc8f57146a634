"""Benchmark of the arm_controller hot paths; every number is a ratio against a baseline
measured in the same run (the machine's load changes absolute numbers).

1. Episode real-time factor at 1 kHz (target >= 40): the closed-form fast path against the
   same loop driven by arm_model's general, validated ``rk4_step``.
2. Controller compute time per step, p50 / p99 (target p99 <= 50 us): ``Lai2011Controller``
   against the same law written with ``ArmModel.control_affine`` / ``energy`` per call.
3. Batch closed-loop throughput (trajectory-steps per second) for B = 10 000 against the
   single-trajectory loop.

Run: ``.venv/bin/python bench/bench_controller.py [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from arm_controller.base import make_batch_law, make_controller
from arm_controller.episode import EpisodeConfig, simulate
from arm_controller.lai2011 import Lai2011Controller
from arm_controller.sweep import simulate_batch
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


if __name__ == "__main__":
    main()
