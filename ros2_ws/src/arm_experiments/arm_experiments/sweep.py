"""Batch closed-loop simulation of many initial states at once, and ``armctl sweep``.

``simulate_batch`` runs B trajectories in lock step: the plant is the one plant of
:mod:`arm_model.plant` on a batch (``PlantBatch``: one plant per row, the same physics as
the single episode's), the controller is the
controller's :class:`~arm_controller.interface.BatchLaw` (vectorized for ``lai2011``; controllers
without one run through the loop fallback, one instance per trajectory, same results but
slower). Trajectories whose state blows up are frozen and reported as diverged.

Differences from single episodes: measurement noise is drawn per step for the whole batch
from ``seed`` (so a noisy batch trajectory is not the same sample path as the single episode
with that seed; noise-free runs agree to rounding), and nothing is recorded but the metrics.

Success ("balanced") is the episode's criterion: the final mode is ``balance`` and the final
state is in the balance region of Lai 2011 eq. (8) (default lambdas), and it did not diverge.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from arm_controller.interface import Array, BatchLaw, LoopBatchLaw
from arm_controller.regions import RegionParameters, in_balance_region
from arm_controller.registry import make_batch_law
from arm_model import ArmModel, wrap_angle
from arm_model.plant import PlantBatch, PlantConfig
from numpy.typing import NDArray

from .episode import EpisodeConfig, EpisodeError, write_json

AXES = ("q1", "q2", "q3")


@dataclass(frozen=True)
class SweepGrid:
    """Two joint angles over the whole circle [-pi, pi) (zero velocity, other angles zero).

    With an even number of points both axes contain -pi and 0, so the hanging rest
    [pi, 0, 0, 0, 0, 0] (q1 = -pi is the same configuration) is part of a q1 x q3 grid.
    """

    axes: tuple[str, str] = ("q1", "q3")
    points: tuple[int, int] = (20, 20)

    @classmethod
    def from_args(cls, grid: str, n1: int, n2: int, points: int | None) -> SweepGrid:
        axes = tuple(a.strip() for a in grid.split(","))
        if len(axes) != 2 or any(a not in AXES for a in axes) or axes[0] == axes[1]:
            raise EpisodeError(f"--grid must name two different axes of {list(AXES)} "
                               f"(got {grid!r})")
        counts = (points, points) if points is not None else (n1, n2)
        if any(c < 1 or c > 2000 for c in counts):
            raise EpisodeError(f"grid points per axis must be in [1, 2000] (got {counts})")
        return cls((axes[0], axes[1]), (int(counts[0]), int(counts[1])))

    def values(self) -> tuple[Array, Array]:
        return tuple(-np.pi + 2 * np.pi * np.arange(n) / n for n in self.points)  # type: ignore[return-value]

    def states(self) -> Array:
        first, second = self.values()
        g1, g2 = np.meshgrid(first, second, indexing="ij")
        x0 = np.zeros((g1.size, 6))
        x0[:, AXES.index(self.axes[0])] = g1.ravel()
        x0[:, AXES.index(self.axes[1])] = g2.ravel()
        return x0


@dataclass
class BatchResult:
    """Per-trajectory metrics of a batch run (arrays of leading size B).

    The double_pendulum leaderboard metrics (NaN unless ``simulate_batch(metrics=True)``;
    ``arm_experiments.benchmark.metrics`` has the
    definitions on recorded trajectories; these are the same sums accumulated online over the
    K + 1 control samples, with the controller's command u and the true state x):
    ``swingup_time`` the start of the last stretch with the tip above 0.9 of the arm's reach
    (the duration if the last sample is below), ``energy`` sum |dq_j u_j| over the active
    joints, ``integ_tau`` sum |u| dt, ``tau_cost`` sum u^T u dt, ``tau_smoothness`` sum over
    the active joints of std(diff u_j), ``velocity_cost`` sum dq^T dq dt.
    """

    x0: Array
    balanced: NDArray[np.bool_]
    time_to_balance: Array          # NaN unless balanced
    first_balance: Array            # first entry into balance (NaN if never)
    first_pumping: Array
    peak_effort: Array              # (B, m)
    saturated_fraction: Array       # (B, m) fraction of control steps at the plant limit
    integral_tau_squared: Array     # (B, m)
    final_state: Array              # (B, 2N), angles wrapped
    final_energy_error: Array
    final_mode: NDArray[np.str_]
    diverged: NDArray[np.bool_]
    transition_count: NDArray[np.int64]
    vectorized: bool
    wall_time: float
    held_balanced: NDArray[np.bool_]    # balanced at every control sample of the last `hold` s
    swingup_time: Array
    energy: Array
    integ_tau: Array
    tau_cost: Array
    tau_smoothness: Array
    velocity_cost: Array


def simulate_batch(model: ArmModel, law: BatchLaw, x0: Array, config: EpisodeConfig,
                   plant: PlantConfig | Sequence[PlantConfig] | None = None,
                   progress: Any = None, hold: float = 0.0,
                   metrics: bool = False) -> BatchResult:
    """Closed loop for every row of x0 (B, 2N) at once. ``progress(n_steps)`` is called every
    100 control steps when given.

    ``plant`` is one PlantConfig for all rows, or one per row (then every row has its own
    plant parameters, friction, noise streams, motor lag, delay and perturbations, and a
    noisy row draws the same noise as ``episode.simulate`` with its config). ``hold`` (s):
    the result's ``held_balanced`` requires the balanced criterion at every control sample of
    the last ``hold`` seconds (0 = the final sample only, as ``balanced``). ``metrics``:
    accumulate the leaderboard metrics (BatchResult docstring; NaN otherwise: they cost about
    as much per step as a plain sweep's own bookkeeping).
    """
    n = model.n
    active = np.asarray(model.active_index)
    m = active.size
    substeps, control_dt, steps = config.timing()
    if not (math.isfinite(hold) and 0 <= hold <= config.duration):
        raise EpisodeError(f"hold must be in [0, duration={config.duration}] s (got {hold})")
    rows = PlantBatch(model, plant or PlantConfig(), x0, config.dt, substeps)
    batch = rows.x.shape[0]
    limits = rows.limits
    law.reset(batch)
    peak = np.zeros((batch, m))
    saturated = np.zeros((batch, m))
    integral = np.zeros((batch, m))
    # leaderboard metrics, accumulated online (BatchResult docstring)
    lengths = np.array([link.length for link in model.params.links])
    reach = 0.9 * float(lengths.sum())
    up_since = np.full(batch, np.nan)
    energy = np.zeros(batch)
    integ_tau = np.zeros(batch)
    tau_cost = np.zeros(batch)
    velocity_cost = np.zeros(batch)
    diff_count = 0
    diff_mean = np.zeros((batch, m))
    diff_m2 = np.zeros((batch, m))
    last_command = np.zeros((batch, m))
    hold_from = steps - math.floor(hold / control_dt + 1e-9)
    held = np.ones(batch, dtype=bool)
    region = RegionParameters()
    start = time.perf_counter()
    for k in range(steps + 1):
        t = k * control_dt
        meas = cast(Array, rows.measure(k))      # float64 (arm_model's Array is wider)
        command = law.compute(t, meas[:, :n], meas[:, n:])
        x = rows.x
        q, dq = x[:, :n], x[:, n:]
        if metrics:     # on the command and the true state
            tip = np.cos(np.cumsum(q, axis=1)) @ lengths
            up = tip > reach
            up_since = np.where(up, np.where(np.isnan(up_since), t, up_since), np.nan)
            if k > 0:
                d = command - last_command
                diff_count += 1
                delta = d - diff_mean
                diff_mean += delta / diff_count
                diff_m2 += delta * (d - diff_mean)
            last_command = np.array(command, dtype=float)
        if n == 3 and k >= hold_from:
            err = np.asarray(model.energy(q, dq) - model.upright_energy, dtype=np.float64)
            held &= law.mode_of("balance") & in_balance_region(q, err, region)
        applied = rows.actuate(k, command)
        # Same sample set as the episode's bag summary: K + 1 samples, the last has no width.
        np.maximum(peak, np.abs(applied), out=peak)
        saturated += np.abs(applied) >= limits * (1 - 1e-12)
        if k == steps:
            break
        integral += applied * applied * control_dt
        if metrics:
            integ_tau += np.abs(last_command).sum(axis=1) * control_dt
            tau_cost += (last_command * last_command).sum(axis=1) * control_dt
            velocity_cost += (dq * dq).sum(axis=1) * control_dt
        new = rows.integrate(t, applied)
        if metrics:
            energy += np.abs((new[:, active] - x[:, active]) * last_command).sum(axis=1)
        rows.accept(new)
        if progress is not None and k % 100 == 99:
            progress(100)
    wall = time.perf_counter() - start
    x = rows.x
    diverged = rows.diverged
    q, dq = x[:, :n], x[:, n:]
    err = np.asarray(model.energy(q, dq) - model.upright_energy, dtype=np.float64)
    in_region = in_balance_region(q, err, RegionParameters()) if n == 3 else np.zeros(batch, bool)
    in_balance = law.mode_of("balance")
    balanced = in_balance & in_region & ~diverged
    nan = np.full(batch, np.nan)
    last_balance = law.entered_last.get("balance", nan)
    names = np.array([law.mode_names[i] if i >= 0 else "" for i in law.modes.tolist()])
    smooth = (np.sqrt(diff_m2 / diff_count).sum(axis=1) if diff_count
              else np.zeros(batch))
    swingup = np.where(np.isnan(up_since), steps * control_dt, up_since)
    if not metrics:
        swingup = energy = integ_tau = tau_cost = smooth = velocity_cost = nan.copy()
    return BatchResult(
        x0=np.asarray(x0, dtype=float), balanced=balanced,
        time_to_balance=np.where(balanced, last_balance, np.nan),
        first_balance=law.entered_first.get("balance", nan).copy(),
        first_pumping=law.entered_first.get("pumping", nan).copy(),
        peak_effort=peak, saturated_fraction=saturated / (steps + 1),
        integral_tau_squared=integral,
        final_state=np.concatenate([wrap_angle(q), dq], axis=1), final_energy_error=err,
        final_mode=names, diverged=diverged.copy(), transition_count=law.transition_count.copy(),
        vectorized=not isinstance(law, LoopBatchLaw), wall_time=wall,
        held_balanced=held & balanced, swingup_time=swingup, energy=energy,
        integ_tau=integ_tau, tau_cost=tau_cost, tau_smoothness=smooth,
        velocity_cost=velocity_cost)


@dataclass(frozen=True)
class SweepChunk:
    """One unit of sweep work: a slice of the initial states and everything to simulate it
    (picklable, so a Dask worker can run it)."""

    model: ArmModel
    controller: str
    params: Mapping[str, Any]
    limits: tuple[float, ...] | None
    plant: PlantConfig
    x0: Array
    config: EpisodeConfig


def simulate_chunk(chunk: SweepChunk, progress: Any = None) -> BatchResult:
    """One ``simulate_batch`` call on the chunk's rows (the vectorized law stays the inner
    loop). Top level so Dask workers import it by name."""
    law = make_batch_law(chunk.controller, chunk.model, chunk.x0.shape[0], chunk.params,
                         chunk.limits)
    return simulate_batch(chunk.model, law, chunk.x0, chunk.config, chunk.plant, progress)


def run_sweep(model: ArmModel, controller: str, params: Mapping[str, Any],
              limits: Sequence[float] | None, plant: PlantConfig, x0: Array,
              config: EpisodeConfig, chunk: int = 4096,
              progress: bool = True, executor: str = "local", scheduler: str | None = None,
              workers: int | None = None) -> BatchResult:
    """Simulate all rows of x0 in chunks of ``chunk`` trajectories (with a tqdm bar).

    ``executor="local"`` runs the chunks here, one after the other; ``"dask"`` sends them to
    a LocalCluster or to ``scheduler`` (:mod:`arm_experiments.chunk_runner`). The results are
    the same for the same ``chunk``: every chunk is one ``simulate_batch`` call and draws its
    noise from ``plant.seed``, so noisy sweeps depend on the chunk size, not the executor.
    """
    from .chunk_runner import default_workers, run_chunks, validate

    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise EpisodeError(f"chunk must be an integer >= 1 (got {chunk!r})")
    validate(executor, scheduler, workers)
    _, _, steps = config.timing()
    limits_tuple = None if limits is None else tuple(float(v) for v in limits)
    chunks = [SweepChunk(model, controller, dict(params), limits_tuple, plant, x0[s:s + chunk],
                         config) for s in range(0, x0.shape[0], chunk)]
    desc = f"sweep {controller} B={x0.shape[0]}"
    if executor == "local":
        # In process: the bar counts control steps (finer than chunks).
        from arm_controller.progress import progress_bar  # tqdm: imported only here

        with progress_bar(total=steps * len(chunks), unit="step", disable=not progress,
                          desc=desc) as bar:
            parts = [simulate_chunk(c, bar.update) for c in chunks]
    else:
        if scheduler is None and len(chunks) < default_workers(workers):
            print(f"note: {len(chunks)} chunk(s) of <= {chunk} for "
                  f"{default_workers(workers)} workers; a smaller --chunk-size uses them all",
                  file=sys.stderr)
        parts = run_chunks(simulate_chunk, chunks, executor, scheduler, workers, progress,
                           f"{desc} chunks={len(chunks)}")
    return _concatenate(parts)


def _concatenate(parts: list[BatchResult]) -> BatchResult:
    if len(parts) == 1:
        return parts[0]
    fields: dict[str, Any] = {}
    for name in BatchResult.__dataclass_fields__:
        values = [getattr(p, name) for p in parts]
        if name == "vectorized":
            fields[name] = all(values)
        elif name == "wall_time":
            fields[name] = float(sum(values))
        else:
            fields[name] = np.concatenate(values)
    return BatchResult(**fields)


def sweep_summary(result: BatchResult) -> dict[str, Any]:
    ttb = result.time_to_balance[result.balanced]
    return {
        "count": int(result.balanced.size),
        "success_rate": float(result.balanced.mean()),
        "successes": int(result.balanced.sum()),
        "median_time_to_balance": float(np.median(ttb)) if ttb.size else None,
        "max_time_to_balance": float(np.max(ttb)) if ttb.size else None,
        "diverged": int(result.diverged.sum()),
        "peak_effort_max": result.peak_effort.max(axis=0).tolist(),
        "peak_effort_median": np.median(result.peak_effort, axis=0).tolist(),
        "vectorized": result.vectorized,
        "wall_time_s": result.wall_time,
    }


def write_csv(path: Path, grid: SweepGrid, result: BatchResult) -> None:
    m = result.peak_effort.shape[1]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["q1_0", "q2_0", "q3_0", "balanced", "time_to_balance",
                         *[f"peak_tau_{j}" for j in range(m)],
                         *[f"saturated_fraction_{j}" for j in range(m)],
                         "final_energy_error", "final_mode", "diverged"])
        for i in range(result.balanced.size):
            ttb = result.time_to_balance[i]
            writer.writerow([f"{v:.6f}" for v in result.x0[i, :3]] + [
                int(result.balanced[i]), "" if math.isnan(ttb) else f"{ttb:.4f}",
                *[f"{v:.4f}" for v in result.peak_effort[i]],
                *[f"{v:.4f}" for v in result.saturated_fraction[i]],
                f"{result.final_energy_error[i]:.4f}", result.final_mode[i],
                int(result.diverged[i])])


def plot_success_map(path: Path, grid: SweepGrid, result: BatchResult, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ttb = result.time_to_balance.reshape(grid.points)
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    failed = np.where(result.balanced.reshape(grid.points), np.nan, 1.0)
    step1 = 2 * np.pi / grid.points[0]
    step2 = 2 * np.pi / grid.points[1]
    extent = (-np.pi - step1 / 2, np.pi - step1 / 2, -np.pi - step2 / 2, np.pi - step2 / 2)
    ax.imshow(failed.T, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.5,
              aspect="auto")
    image = ax.imshow(ttb.T, origin="lower", extent=extent, cmap="viridis", aspect="auto")
    fig.colorbar(image, ax=ax, label="time to balance (s); grey = failed")
    ax.set_xlabel(f"{grid.axes[0]}(0) (rad)")
    ax.set_ylabel(f"{grid.axes[1]}(0) (rad)")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_sweep_cli(model: ArmModel, controller: str, params: Mapping[str, Any],
                  limits: Sequence[float] | None, plant: PlantConfig, grid: SweepGrid,
                  config: EpisodeConfig, out_dir: Path, chunk: int = 4096,
                  progress: bool = True, executor: str = "local",
                  scheduler: str | None = None, workers: int | None = None) -> dict[str, Any]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    x0 = grid.states()
    start = time.perf_counter()
    result = run_sweep(model, controller, params, limits, plant, x0, config, chunk, progress,
                       executor, scheduler, workers)
    elapsed = time.perf_counter() - start
    summary = sweep_summary(result)
    summary.update({
        # wall_time_s sums the chunks' simulation times; elapsed_s is the whole run (with
        # the cluster's start-up), what a user waits for
        "elapsed_s": elapsed, "executor": executor, "scheduler": scheduler,
        "workers": workers, "chunk_size": chunk,
        "controller": controller, "parameters": dict(params),
        "torque_limits": None if limits is None else list(limits), "model": model.params.name,
        "plant": plant.summary(),
        "grid": {"axes": list(grid.axes), "points": list(grid.points)},
        "duration": config.duration, "dt": config.dt,
        "control_dt": config.timing()[1],
    })
    write_csv(out_dir / "sweep.csv", grid, result)
    plot_success_map(out_dir / "success_map.png", grid, result,
                     f"{controller} on {model.params.name}: success "
                     f"{summary['success_rate']:.1%} of {summary['count']}")
    write_json(out_dir / "sweep_summary.json", summary)
    print(f"success rate {summary['success_rate']:.1%} ({summary['successes']}/"
          f"{summary['count']}), median time to balance {summary['median_time_to_balance']}")
    print(f"wrote {out_dir / 'sweep.csv'}, {out_dir / 'success_map.png'}, "
          f"{out_dir / 'sweep_summary.json'}")
    return summary
