"""Batch closed-loop simulation of many initial states at once, and ``armctl sweep``.

``simulate_batch`` runs B trajectories in lock step: the plant is the same RK4 / ZOH /
saturation model as :mod:`arm_controller.episode` (vectorized over B), the controller is the
controller's :class:`~arm_controller.base.BatchLaw` (vectorized for ``lai2011``; controllers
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
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from arm_model import ArmModel, fast3, rk4_step
from numpy.typing import NDArray

from .base import Array, BatchLaw, LoopBatchLaw, make_batch_law
from .episode import EpisodeConfig, EpisodeError, PlantOptions, plant_model, write_json
from .regions import RegionParameters, in_balance_region, wrap

_DIVERGED = 1e6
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
    """Per-trajectory metrics of a batch run (arrays of leading size B)."""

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


def simulate_batch(model: ArmModel, law: BatchLaw, x0: Array, config: EpisodeConfig,
                   plant: PlantOptions | None = None, progress: Any = None) -> BatchResult:
    """Closed loop for every row of x0 (B, 2N) at once. ``progress(n_steps)`` is called every
    100 control steps when given."""
    plant = plant or PlantOptions()
    n = model.n
    active = np.asarray(model.active_index)
    m = active.size
    plant.validate(m)
    substeps, control_dt, steps = config.timing()
    x = np.array(x0, dtype=float, copy=True)
    if x.ndim != 2 or x.shape[1] != 2 * n or not np.all(np.isfinite(x)):
        raise EpisodeError(f"x0 must be a finite (B, {2 * n}) array (got shape {x.shape})")
    batch = x.shape[0]
    sim_model = plant_model(model, plant)
    limits = plant.limit_array(m)
    rng = np.random.default_rng(plant.seed)
    sigma = plant.noise_sigma(n)
    noisy = bool(np.any(sigma > 0))
    delay = plant.delay_steps
    pending = [np.zeros((batch, m)) for _ in range(delay)]
    # 3 links: the compiled batch kernel (numpy binding of the same equations without numba)
    chain3 = fast3.Coefficients3.from_model(sim_model) if n == 3 else None
    law.reset(batch)
    peak = np.zeros((batch, m))
    saturated = np.zeros((batch, m))
    integral = np.zeros((batch, m))
    diverged = np.zeros(batch, dtype=bool)
    tau = np.zeros((batch, n))
    start = time.perf_counter()
    for k in range(steps + 1):
        t = k * control_dt
        meas = x + rng.normal(size=x.shape) * sigma if noisy else x
        command = law.compute(t, meas[:, :n], meas[:, n:])
        if delay:
            pending.append(command)
            command = pending.pop(0)
        applied = np.clip(command, -limits, limits)
        applied[diverged] = 0.0
        # Same sample set as the episode's bag summary: K + 1 samples, the last has no width.
        np.maximum(peak, np.abs(applied), out=peak)
        saturated += np.abs(applied) >= limits * (1 - 1e-12)
        if k == steps:
            break
        integral += applied * applied * control_dt
        tau[:, active] = applied
        previous = x
        if chain3 is not None:
            x = fast3.rollout(chain3, x, tau, config.dt, substeps)
        else:
            for _ in range(substeps):
                x = rk4_step(sim_model, x, tau, config.dt)
        bad = ~np.all(np.isfinite(x) & (np.abs(x) < _DIVERGED), axis=1)
        if np.any(bad | diverged):
            diverged |= bad
            x[diverged] = previous[diverged]      # freeze: no NaN reaches the next step
        if progress is not None and k % 100 == 99:
            progress(100)
    wall = time.perf_counter() - start
    q, dq = x[:, :n], x[:, n:]
    err = np.asarray(model.energy(q, dq) - model.upright_energy, dtype=np.float64)
    in_region = in_balance_region(q, err, RegionParameters()) if n == 3 else np.zeros(batch, bool)
    in_balance = law.mode_of("balance")
    balanced = in_balance & in_region & ~diverged
    nan = np.full(batch, np.nan)
    last_balance = law.entered_last.get("balance", nan)
    names = np.array([law.mode_names[i] if i >= 0 else "" for i in law.modes.tolist()])
    return BatchResult(
        x0=np.asarray(x0, dtype=float), balanced=balanced,
        time_to_balance=np.where(balanced, last_balance, np.nan),
        first_balance=law.entered_first.get("balance", nan).copy(),
        first_pumping=law.entered_first.get("pumping", nan).copy(),
        peak_effort=peak, saturated_fraction=saturated / (steps + 1),
        integral_tau_squared=integral,
        final_state=np.concatenate([wrap(q), dq], axis=1), final_energy_error=err,
        final_mode=names, diverged=diverged, transition_count=law.transition_count.copy(),
        vectorized=not isinstance(law, LoopBatchLaw), wall_time=wall)


def run_sweep(model: ArmModel, controller: str, params: Mapping[str, Any],
              limits: Sequence[float] | None, plant: PlantOptions, x0: Array,
              config: EpisodeConfig, chunk: int = 4096,
              progress: bool = True) -> BatchResult:
    """Simulate all rows of x0 in chunks of ``chunk`` trajectories (with a tqdm bar)."""
    from tqdm import tqdm

    if chunk < 1:
        raise EpisodeError(f"chunk must be >= 1 (got {chunk})")
    _, _, steps = config.timing()
    parts: list[BatchResult] = []
    starts = list(range(0, x0.shape[0], chunk))
    with tqdm(total=steps * len(starts), unit="step", disable=not progress,
              desc=f"sweep {controller} B={x0.shape[0]}") as bar:
        for s in starts:
            rows = x0[s:s + chunk]
            law = make_batch_law(controller, model, rows.shape[0], params, limits)
            parts.append(simulate_batch(model, law, rows, config, plant, bar.update))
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
                  limits: Sequence[float] | None, plant: PlantOptions, grid: SweepGrid,
                  config: EpisodeConfig, out_dir: Path, chunk: int = 4096,
                  progress: bool = True) -> dict[str, Any]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    x0 = grid.states()
    result = run_sweep(model, controller, params, limits, plant, x0, config, chunk, progress)
    summary = sweep_summary(result)
    summary.update({
        "controller": controller, "parameters": dict(params),
        "torque_limits": None if limits is None else list(limits), "model": model.params.name,
        "plant": {**asdict(plant), "settings": dict(plant.settings)},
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
