"""Summary and plots of a bag of the swing-up graph (``armctl bag report DIR``).

The metrics and the energy/torque and angle figures are the controller package's
(:func:`arm_controller.bag_report.summarize_bag`, :func:`~arm_controller.bag_report.plot_bag`),
so a graph run and ``armctl episode`` report the same keys; this module adds the mode timeline
figure and the run's own keys (parameters, wall time, real-time factor, compute time).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from arm_controller.bag_io import read_bag
from arm_controller.bag_report import plot_bag, summarize_bag
from arm_model import ArmModel

HEADLINE = ("balanced", "time_to_balance", "peak_effort", "integral_tau_squared_total",
            "saturated_fraction", "final_energy_error", "message_counts")


def plot_mode_timeline(bag_dir: Path, out_dir: Path) -> Path:
    """Controller mode against time, one row per mode, from the status topic."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_bag(Path(bag_dir))
    modes: list[str] = []
    for s in data.statuses:
        if s.mode not in modes:
            modes.append(s.mode)
    fig, ax = plt.subplots(figsize=(8, 1.2 + 0.4 * max(len(modes), 1)))
    if data.statuses:
        t = np.array([s.t_ns * 1e-9 for s in data.statuses])
        level = np.array([modes.index(s.mode) for s in data.statuses])
        ax.step(t, level, where="post", color="k", lw=1.2)
    ax.set_yticks(range(len(modes)), modes)
    ax.set_ylim(-0.5, max(len(modes), 1) - 0.5)
    ax.set_xlabel("t (s)")
    ax.set_title("controller mode (/arm_controller/status)", fontsize=9)
    fig.tight_layout()
    path = Path(out_dir) / "modes.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def compute_time_stats(bag_dir: Path) -> dict[str, float | None]:
    """p50/p99 of the controller's per-tick compute time as reported in the statuses (us)."""
    values = [s.compute_time for s in read_bag(Path(bag_dir)).statuses if s.compute_time > 0]
    if not values:
        return {"p50": None, "p99": None}
    return {"p50": float(np.percentile(values, 50) * 1e6),
            "p99": float(np.percentile(values, 99) * 1e6)}


def report(bag_dir: Path, out_dir: Path, model: ArmModel,
           torque_limits: Sequence[float] | None = None, plots: bool = True
           ) -> tuple[dict[str, Any], list[Path]]:
    """(summary, PNG paths) of the bag; the summary has ``armctl episode``'s bag keys."""
    summary = summarize_bag(Path(bag_dir), model, torque_limits=torque_limits)
    summary["compute_time_us"] = compute_time_stats(Path(bag_dir))
    paths: list[Path] = []
    if plots:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        paths = [*plot_bag(Path(bag_dir), Path(out_dir), model),
                 plot_mode_timeline(Path(bag_dir), Path(out_dir))]
    return summary, paths
