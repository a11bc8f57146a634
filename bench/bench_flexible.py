"""Per-period cost of simulating a one-mode flexible 3-link arm at 1 kHz (issue 19).

    .venv/bin/python bench/bench_flexible.py

For each flexible preset: the RK4 substeps the step rule takes per 1 ms period
(``arm_model.flexible_step.step_rule``), then microseconds per period of
``FlexibleStepper.step_unchecked`` (the hot path a plant calls after validating once),
``FlexibleStepper.step`` (validated) and the numpy reference path, each with its ratio to the
rigid compiled step (``fast3.Chain3.rk4_step``, lai2011_table1, one RK4 step of 1 ms) measured
in the same run. Target: <= 50 us per period (the 1 kHz real-time budget of sim_node), i.e.
what the ratio times the rigid step gives on an idle machine. Load (``os.getloadavg``) is
printed: timings taken while others work are noisy, so each figure is the fastest of many
short windows (``per_call_us``), and the ratios are the figures to compare.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable

import numpy as np
from arm_model import ArmModel, fast3
from arm_model.fast3 import Chain3
from arm_model.flexible import FlexibleArmModel
from arm_model.flexible_step import COMPILED, FlexibleStepper, reference_step, step_rule

TARGET_US = 50.0


def per_call_us(fn: Callable[[], object], windows: int = 300, budget_s: float = 2e-3) -> float:
    """The fastest of ``windows`` short timed loops (each about ``budget_s``), in us per
    call: on a shared machine a short window often runs unpreempted, so the minimum is close
    to the idle cost, where a long loop would average in the other processes' time slices."""
    calls = 1
    while True:
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        if time.perf_counter() - start > budget_s:
            break
        calls *= 2
    best = float("inf")
    for _ in range(windows):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


def main() -> None:
    dt = 1e-3
    chain = Chain3(ArmModel.from_preset("lai2011_table1"))
    xt = (2.5, 0.4, -0.6, 0.3, -0.2, 0.1)
    rigid_us = per_call_us(lambda: chain.rk4_step(xt, (1.0, 0.0, -0.5), dt))
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; flexible kernel "
          f"{'compiled (numba)' if COMPILED else 'NOT compiled (numba missing): numpy path'}")
    print(f"rigid compiled RK4 step (fast3.Chain3, {'compiled' if fast3.COMPILED else 'numpy'})"
          f": {rigid_us:.2f} us")
    print(f"{'preset':26s} {'omega_max':>10s} {'substeps':>8s} {'path':>16s} "
          f"{'us/period':>10s} {'ratio':>7s} {'<= 50 us':>8s}")
    for preset in ("lai2011_table1_flexible3", "chen2007_table1"):
        model = FlexibleArmModel.from_preset(preset)
        rule = step_rule(model)
        substeps = rule.substeps(dt)
        stepper = FlexibleStepper(model)
        nq = model.n_coordinates
        x = np.zeros(2 * nq)
        x[:3] = [2.5, 0.4, -0.6]
        x[3] = 2e-3
        x[nq:nq + 3] = [0.3, -0.2, 0.1]
        tau = np.zeros(3)
        tau[model.active_index] = [1.0, -0.5]
        out = np.empty_like(x)
        h = dt / substeps
        paths: list[tuple[str, Callable[[], object]]] = [
            ("hot (unchecked)", functools.partial(stepper.step_unchecked, x, tau, h, substeps,
                                                  out)),
            ("step (checked)", functools.partial(stepper.step, x, tau, dt, substeps)),
            ("numpy reference", functools.partial(reference_step, model, x, tau, dt, substeps))]
        for label, fn in paths:
            fn()
            us = per_call_us(fn, 30 if label == "numpy reference" else 300)
            verdict = "yes" if us <= TARGET_US else "no"
            print(f"{preset:26s} {rule.omega_max:10.1f} {substeps:8d} {label:>16s} "
                  f"{us:10.2f} {us / rigid_us:7.2f} {verdict:>8s}")


if __name__ == "__main__":
    main()
