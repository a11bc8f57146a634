"""Benchmark of arm_analysis against python-control's ctrb + rank on the same matrices.

Prints, in one run: linear query latency (target < 1 ms), STLC query cold and cached (targets
< 2 s and < 10 ms), and the 361 x 361 vibration map throughput (target < 2 s), each beside a
baseline measured here (python-control ``ctrb`` + ``numpy.linalg.matrix_rank``) and the ratio.

    .venv/bin/python bench/bench_analysis.py
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial

import control
import numpy as np
from arm_analysis import lie
from arm_analysis.answer import answer_query
from arm_analysis.linear import linear_at_equilibrium
from arm_analysis.maps import degree_grid, vibration_map
from arm_analysis.models import build_model
from arm_analysis.stlc import stlc_test
from arm_analysis.vibration import (
    flexible_model,
    reduced_inverse_blocks,
    vibration_state_space,
)


def best_of(fn: Callable[[], object], repeats: int, inner: int = 1) -> float:
    """Best mean time per call (s) over ``repeats`` rounds of ``inner`` calls."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        best = min(best, (time.perf_counter() - start) / inner)
    return best


def ctrb_rank(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.linalg.matrix_rank(control.ctrb(a, b)))


def row(name: str, ours: float, baseline: float, target: str, unit: str = "ms") -> None:
    scale = 1e3 if unit == "ms" else 1.0
    print(f"{name:44s} {ours * scale:10.3f} {unit}   baseline {baseline * scale:10.3f} {unit}"
          f"   ratio {ours / baseline:8.2f}   target {target}")


def main() -> None:
    print("arm_analysis benchmark (ratio = ours / python-control ctrb + matrix_rank, same run)")
    lai = build_model("lai2011_table1", None, True)
    x0 = np.zeros(6)
    A, B = lai.linearize()
    base_lin = best_of(lambda: ctrb_rank(A, B), 5, 200)
    base_lin_model = best_of(lambda: ctrb_rank(*lai.linearize()), 5, 200)
    ours_lin = best_of(lambda: linear_at_equilibrium(lai, x0), 5, 200)
    ours_query = best_of(lambda: answer_query("lai2011_table1", None, True, [], ["linear"]),
                         5, 200)
    row("linear: core (closed-form A,B+Kalman+SVD+PBH)", ours_lin, base_lin_model, "< 1 ms")
    row("linear: answer_query(tests=['linear'])", ours_query, base_lin_model, "< 1 ms")
    row("  (baseline without model.linearize)", base_lin, base_lin, "-")

    x = np.array([0.0, 0.5, 0.7, 0.0, 0.0, 0.0])
    for passive in (3, 2, 1):
        model = build_model("chen2007_table1", [passive], False)
        Ap, Bp = model.linearize(x[:3], x[3:])
        base = best_of(partial(ctrb_rank, Ap, Bp), 3, 200)
        lie.pfl_system.cache_clear()
        lie.lyndon_brackets.cache_clear()
        start = time.perf_counter()
        verdict = stlc_test(model, x).verdict
        cold = time.perf_counter() - start
        cached = best_of(partial(stlc_test, model, x), 5, 20)
        row(f"stlc cold, joint {passive} passive ({verdict})", cold, base, "< 2 s", "s")
        row(f"stlc cached, joint {passive} passive", cached, base, "< 10 ms")

    grid = degree_grid(1.0)
    flex = flexible_model(build_model("chen2007_table1", [3], False).params)
    vibration_map(flex, grid[:10], grid[:10])            # warm-up
    start = time.perf_counter()
    sv_map, _ = vibration_map(flex, grid, grid)
    ours_map = time.perf_counter() - start
    count = sv_map.values.size
    # Baseline: the same (A, B) per configuration through python-control, on a sample.
    q = np.zeros((count, 3))
    q[:, 1] = np.deg2rad(np.repeat(grid, grid.size))
    q[:, 2] = np.deg2rad(np.tile(grid, grid.size))
    sample = q[:: max(1, count // 2000)]
    minv_ff, minv_fa = reduced_inverse_blocks(flex, sample)
    a, b = vibration_state_space(minv_ff, minv_fa, flex.stiffness)
    start = time.perf_counter()
    for k in range(len(sample)):
        np.linalg.svd(control.ctrb(a[k], b[k]), compute_uv=False)
    per_config = (time.perf_counter() - start) / len(sample)
    baseline_map = per_config * count
    row(f"vibration map {grid.size} x {grid.size} (total)", ours_map, baseline_map, "< 2 s",
        "s")
    print(f"{'  throughput':44s} {count / ours_map:10.0f} configurations/s   baseline "
          f"{1.0 / per_config:10.0f} configurations/s (ctrb + SVD, loop, extrapolated from "
          f"{len(sample)})")


if __name__ == "__main__":
    main()
