"""``armctl benchmark robustness``: the six categories of :mod:`.categories` for one controller.

Every run starts from the paper's x0 = [pi, 0, pi/8, 0, 0, 0] (Lai 2011 section 5) and lasts
``spec.duration`` (25 s); it succeeds when the project's balanced criterion (mode ``balance``
and the state in the balance region of Lai 2011 eq. (8), default lambdas) holds at every
control sample of the last ``spec.hold`` (2 s). The runs of a category share one
``sweep.simulate_batch`` call per chunk (one plant per row: the vectorized batch law stays the
inner loop); chunks go through :func:`arm_experiments.chunk_runner.run_chunks` (local or Dask), and
the results do not depend on the executor (every row has its own seeded streams).
"""

from __future__ import annotations

import csv
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from arm_controller.registry import make_batch_law
from arm_model import ArmModel

from ..episode import EpisodeConfig, PlantOptions, write_json
from ..sweep import simulate_batch
from .categories import CATEGORIES, BenchmarkSpec, Case, all_cases, category_fraction
from .metrics import METRICS

#: the paper's initial state (Lai 2011 section 5)
X0 = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)
COLUMNS = ("category", "axis", "value", "repetition", "seed", "success", "balanced_final",
           "diverged", "time_to_balance", *METRICS, "final_energy_error")


@dataclass(frozen=True)
class RobustnessChunk:
    """Picklable unit of work: some cases of one controller (one simulate_batch call)."""

    model: ArmModel
    controller: str
    params: Mapping[str, Any]
    limits: tuple[float, ...] | None
    cases: tuple[Case, ...]
    config: EpisodeConfig
    hold: float
    x0: tuple[float, ...] = X0


def run_chunk(chunk: RobustnessChunk) -> list[dict[str, Any]]:
    """Simulate the chunk's cases in one batch; one result row per case (COLUMNS)."""
    batch = len(chunk.cases)
    law = make_batch_law(chunk.controller, chunk.model, batch, chunk.params, chunk.limits)
    x0 = np.tile(np.asarray(chunk.x0, dtype=float), (batch, 1))
    result = simulate_batch(chunk.model, law, x0, chunk.config,
                            [c.plant for c in chunk.cases], hold=chunk.hold, metrics=True)
    rows = []
    for i, case in enumerate(chunk.cases):
        rows.append({
            "category": case.category, "axis": case.axis, "value": case.value,
            "repetition": case.repetition, "seed": case.plant.seed,
            "success": bool(result.held_balanced[i]), "balanced_final": bool(result.balanced[i]),
            "diverged": bool(result.diverged[i]),
            "time_to_balance": float(result.time_to_balance[i]),
            "swingup_time": float(result.swingup_time[i]), "energy": float(result.energy[i]),
            "max_tau": float(np.max(result.peak_effort[i])),
            "integ_tau": float(result.integ_tau[i]), "tau_cost": float(result.tau_cost[i]),
            "tau_smoothness": float(result.tau_smoothness[i]),
            "velocity_cost": float(result.velocity_cost[i]),
            "final_energy_error": float(result.final_energy_error[i])})
    return rows


@dataclass
class RobustnessResult:
    controller: str
    params: dict[str, Any]
    limits: tuple[float, ...] | None
    spec: BenchmarkSpec
    rows: list[dict[str, Any]]
    fractions: dict[str, float]
    score: float
    wall_time: float
    runs: int = 0
    command: str = ""
    load: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def chunk_cases(cases: Sequence[Case], chunk_size: int) -> list[tuple[Case, ...]]:
    """Consecutive cases in chunks of at most ``chunk_size``, spread evenly. Categories may
    share a chunk: every run lasts the same time, and a step of a batch costs mostly the
    per-step Python overhead, so fewer, larger batches are faster (a result does not depend
    on its chunk)."""
    if not cases:
        return []
    count = math.ceil(len(cases) / chunk_size)
    size = math.ceil(len(cases) / count)
    return [tuple(cases[i:i + size]) for i in range(0, len(cases), size)]


def fractions_of(rows: Sequence[Mapping[str, Any]],
                 categories: Sequence[str] = CATEGORIES) -> dict[str, float]:
    out = {}
    for category in categories:
        mine = [r for r in rows if r["category"] == category]
        out[category] = category_fraction(category, [float(r["value"]) for r in mine],
                                          [bool(r["success"]) for r in mine])
    return out


def machine_load() -> str:
    try:
        one, five, fifteen = os.getloadavg()
    except OSError:
        return "unknown"
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"


def run_robustness(model: ArmModel, controller: str, params: Mapping[str, Any],
                   limits: Sequence[float] | None, spec: BenchmarkSpec,
                   dt: float = 1e-3, control_dt: float | None = None,
                   executor: str = "local", scheduler: str | None = None,
                   workers: int | None = None, chunk_size: int = 256, progress: bool = True,
                   categories: tuple[str, ...] = CATEGORIES) -> RobustnessResult:
    """All cases of ``spec`` for one controller (see the module docstring)."""
    from ..chunk_runner import run_chunks, validate

    validate(executor, scheduler, workers)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ValueError(f"chunk_size must be an integer >= 1 (got {chunk_size!r})")
    config = EpisodeConfig(duration=spec.duration, dt=dt, control_dt=control_dt)
    _, control_period, _ = config.timing()
    limit_tuple = None if limits is None else tuple(float(v) for v in limits)
    base = PlantOptions(torque_limits=limit_tuple)
    cases = all_cases(model, base, spec, control_period, categories)
    chunks = [RobustnessChunk(model, controller, dict(params), limit_tuple, group, config,
                              spec.hold) for group in chunk_cases(cases, chunk_size)]
    start = time.perf_counter()
    parts = run_chunks(run_chunk, chunks, executor, scheduler, workers, progress,
                       f"robustness {controller} ({len(cases)} runs)")
    wall = time.perf_counter() - start
    rows = [row for part in parts for row in part]
    fractions = fractions_of(rows, categories)
    score = float(np.mean([fractions[c] for c in categories]))
    return RobustnessResult(controller, dict(params), limit_tuple, spec, rows, fractions, score,
                            wall, runs=len(rows), load=machine_load())


# -- output ------------------------------------------------------------------------------
def write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for row in rows:
            out: list[Any] = []
            for name in COLUMNS:
                value = row[name]
                if isinstance(value, bool):
                    out.append(int(value))
                elif isinstance(value, float):
                    out.append("" if math.isnan(value) else f"{value:.6g}")
                else:
                    out.append(value)
            writer.writerow(out)


_LABELS = {"model": "link parameter / nominal",
           "velocity_noise": "velocity noise sigma (rad/s)",
           "torque_noise": "torque noise sigma (N m)", "motor_lag": "motor lag k",
           "delay": "delay (s)", "perturbation": "perturbation run"}


def plot_category(path: Path, category: str, rows: Sequence[Mapping[str, Any]],
                  title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mine = [r for r in rows if r["category"] == category]
    axes = list(dict.fromkeys(r["axis"] for r in mine))
    if category == "model":
        # link parameters against their factor, friction against its value (SI units)
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10.0, 4.2), sharey=True)
        for axis in axes:
            pts = [(float(r["value"]), float(r["success"])) for r in mine if r["axis"] == axis]
            xs, ys = zip(*pts, strict=True)
            friction = axis.startswith(("damping", "coulomb"))
            (ax2 if friction else ax).plot(xs, ys, "--" if axis.startswith("coulomb") else "-",
                                           marker=".", label=axis, alpha=0.8)
        ax.legend(fontsize=6, ncol=3, loc="lower left")
        ax2.legend(fontsize=6, ncol=2, loc="lower left")
        ax2.set_xlabel("damping (N m s/rad) / Coulomb friction (N m)")
        ax2.set_ylim(-0.05, 1.05)
        ax2.grid(alpha=0.3)
    else:
        fig, ax = plt.subplots(figsize=(7.0, 4.2))
        values = sorted({float(r["value"]) for r in mine})
        means = [np.mean([float(r["success"]) for r in mine if float(r["value"]) == v])
                 for v in values]
        ax.plot(values, means, marker="o")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(_LABELS[category])
    ax.set_ylabel("success (fraction of repetitions)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def markdown_report(result: RobustnessResult, model_name: str) -> str:
    spec = result.spec
    lines = [f"# Robustness of `{result.controller}` on `{model_name}`", ""]
    if result.command:
        lines += [f"Command: `{result.command}`", ""]
    lines += [
        f"Parameters: `{result.params or {}}`; torque limits {list(result.limits or [])} N m; "
        f"{result.runs} runs of {spec.duration:g} s from x0 = [pi, 0, pi/8, 0, 0, 0]; success "
        f"= balanced for the last {spec.hold:g} s. Wall time {result.wall_time:.1f} s "
        f"({result.load}).", "",
        "| category | success fraction | runs |", "|---|---|---|"]
    for category, fraction in result.fractions.items():
        count = sum(1 for r in result.rows if r["category"] == category)
        lines.append(f"| {category} | {fraction:.3f} | {count} |")
    lines += [f"| **overall score (mean)** | **{result.score:.3f}** | {result.runs} |", "",
              "Figures: " + ", ".join(f"[{c}]({c}.png)" for c in result.fractions) + "; "
              "per-run metrics: [runs.csv](runs.csv).", ""]
    model_rows = [r for r in result.rows if r["category"] == "model"]
    if model_rows:
        lines += ["Model axes (success fraction over the swept values):", "",
                  "| axis | success |", "|---|---|"]
        for axis in dict.fromkeys(r["axis"] for r in model_rows):
            mine = [bool(r["success"]) for r in model_rows if r["axis"] == axis]
            lines.append(f"| {axis} | {np.mean(mine):.3f} |")
        lines.append("")
    lines += ["Spec: `" + ", ".join(f"{k}={v}" for k, v in asdict(spec).items()) + "`", ""]
    return "\n".join(lines)


def write_outputs(out_dir: Path, result: RobustnessResult, model_name: str) -> None:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(out_dir / "runs.csv", result.rows)
    for category in result.fractions:
        plot_category(out_dir / f"{category}.png", category, result.rows,
                      f"{result.controller}: {category} "
                      f"(fraction {result.fractions[category]:.3f})")
    summary = {"controller": result.controller, "parameters": result.params,
               "torque_limits": result.limits, "model": model_name,
               "fractions": result.fractions, "score": result.score, "runs": result.runs,
               "wall_time_s": result.wall_time, "load": result.load,
               "command": result.command, "spec": asdict(result.spec)}
    write_json(out_dir / "robustness.json", summary)
    (out_dir / "robustness.md").write_text(markdown_report(result, model_name))
