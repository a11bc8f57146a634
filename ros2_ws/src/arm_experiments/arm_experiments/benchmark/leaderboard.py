"""``armctl benchmark leaderboard``: nominal metrics and robustness of every registered controller.

Entries: every swing-up law of ``registry.controller_names()`` (``Controller.swing_up``) with
its default parameters, except that
``lai2011`` appears twice, as printed (``policy: paper``) and latched (``policy: latched``).
For each entry: one nominal episode (``episode.simulate`` from the paper's x0, the preset's
torque limits, ``spec.duration``) scored with :mod:`.metrics` (double_pendulum's metric set
and RealAI score v2, success = the balanced criterion held for the last ``spec.hold``), and
one robustness run (:func:`.robustness.run_robustness`).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from arm_controller.regions import RegionParameters, in_balance_region
from arm_controller.registry import controller_class, controller_names, make_controller
from arm_model import ArmModel
from arm_model.plant import PlantConfig

from ..episode import EpisodeConfig, simulate
from .categories import CATEGORIES, BenchmarkSpec
from .metrics import METRICS, realai_score, run_metrics
from .robustness import X0, RobustnessResult, machine_load, run_robustness, write_outputs


@dataclass(frozen=True)
class Entry:
    label: str
    controller: str
    params: dict[str, Any]


def entries(names: Sequence[str] | None = None) -> list[Entry]:
    out = []
    default = [name for name in controller_names() if controller_class(name).swing_up]
    for name in names if names is not None else default:
        if name == "lai2011":
            out.append(Entry("lai2011 (printed)", name, {"policy": "paper"}))
            out.append(Entry("lai2011 (latched)", name, {"policy": "latched"}))
        else:
            out.append(Entry(name, name, {}))
    return out


def nominal(model: ArmModel, entry: Entry, limits: Sequence[float] | None,
            spec: BenchmarkSpec, dt: float = 1e-3) -> dict[str, Any]:
    """One nominal episode: the metrics, the success and the RealAI score v2."""
    ctrl = make_controller(entry.controller, model, entry.params, limits)
    config = EpisodeConfig(duration=spec.duration, dt=dt)
    plant = PlantConfig(torque_limits=None if limits is None else tuple(limits))
    result = simulate(model, ctrl, X0, config, plant)
    lengths = [link.length for link in model.params.links]
    active = [int(i) for i in model.active_index]
    x = np.concatenate([result.q, result.dq], axis=1)
    metrics = run_metrics(result.t, x, result.commands, lengths, active)
    # the balanced criterion at every sample of the last hold seconds
    window = result.t >= result.t[-1] - spec.hold - 1e-9
    err = np.asarray(model.energy(result.q[window], result.dq[window]) - model.upright_energy)
    in_region = in_balance_region(result.q[window], err, RegionParameters())
    modes = _modes_at(result, result.t[window])
    success = (result.diverged_at is None and bool(np.all(in_region))
               and all(m == "balance" for m in modes))
    return {**metrics, "success": success, "score": realai_score(success, metrics)}


def _modes_at(result: Any, times: np.ndarray) -> list[str]:
    """The controller mode at each time, from the transition log."""
    changes = [(tr.time, tr.to_mode) for tr in result.transitions]
    out = []
    for t in times.tolist():
        mode = ""
        for when, to in changes:
            if when <= t + 1e-12:
                mode = to
            else:
                break
        out.append(mode)
    return out


def run_leaderboard(model: ArmModel, spec: BenchmarkSpec, work_dir: Path,
                    limits: Sequence[float] | None, executor: str = "local",
                    scheduler: str | None = None, workers: int | None = None,
                    progress: bool = True, names: Sequence[str] | None = None,
                    command: str = "") -> tuple[list[dict[str, Any]], float]:
    start = time.perf_counter()
    table = []
    for entry in entries(names):
        t0 = time.perf_counter()
        nom = nominal(model, entry, limits, spec)
        robust: RobustnessResult = run_robustness(
            model, entry.controller, entry.params, limits, spec, executor=executor,
            scheduler=scheduler, workers=workers, progress=progress)
        robust.command = command
        slug = entry.label.replace(" ", "_").replace("(", "").replace(")", "")
        write_outputs(Path(work_dir) / slug, robust, model.params.name)
        table.append({"entry": entry, "nominal": nom, "robustness": robust,
                      "dir": Path(work_dir) / slug, "wall_time": time.perf_counter() - t0})
    return table, time.perf_counter() - start


def markdown(table: Sequence[dict[str, Any]], model: ArmModel, spec: BenchmarkSpec,
             limits: Sequence[float] | None, command: str, wall: float, quick: bool) -> str:
    lines = ["# Leaderboard", "",
             "Generated by" + (" (QUICK run: reduced axes, not the full benchmark)" if quick
                               else "") + ":", "", "```", command, "```", "",
             f"Model `{model.params.name}`, torque limits {list(limits or [])} N m, x0 = "
             f"[pi, 0, pi/8, 0, 0, 0], {spec.duration:g} s runs, success = the balanced "
             f"criterion (mode `balance` and Lai 2011 eq. (8) region) held for the last "
             f"{spec.hold:g} s. Total wall time {wall:.0f} s on {platform.node() or 'this host'} "
             f"({machine_load()} at the end).", "",
             "Nominal metrics (double_pendulum's set and definitions, 3 links: "
             "docs/benchmark.md); RealAI = score v2 with the simulation leaderboard's weights "
             "and norms. Robustness: success fraction per category, score = their mean.", ""]
    head = ["controller", "success", "swing-up time [s]", "energy [J]", "max \\|τ\\| [N m]",
            "∫\\|τ\\| dt [N m s]", "τ cost [N² m² s]", "τ smoothness [N m]",
            "velocity cost [rad² / s]",
            "RealAI v2", *CATEGORIES, "robustness score", "wall time [s]"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in table:
        nom = row["nominal"]
        robust: RobustnessResult = row["robustness"]
        cells = [f"`{row['entry'].label}`", "yes" if nom["success"] else "no"]
        cells += [f"{nom[k]:.3g}" for k in METRICS]
        cells.append(f"{nom['score']:.3f}")
        cells += [f"{robust.fractions[c]:.3f}" for c in CATEGORIES]
        cells += [f"**{robust.score:.3f}**", f"{row['wall_time']:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Robustness wall time per controller: " + ", ".join(
        f"`{row['entry'].label}` {row['robustness'].wall_time:.0f} s "
        f"({row['robustness'].runs} runs)" for row in table)
        + " (budget for a full run: 30 min; double_pendulum: 1-6 h per controller).", "",
        "`success` is the nominal run. A controller that does not balance from x0 within the "
        "run scores 0 in every robustness category by construction.", ""]
    lines += ["Per-controller reports (success against each swept value, per-run CSV; "
              "written by the same command, not committed): "
              + ", ".join(f"`{row['dir']}/robustness.md`" for row in table), "",
              "For scale, double_pendulum's acrobot TVLQR (its own arm, 6 N m, its axes): "
              "robustness 0.607 overall (model 0.48, velocity noise 0.19, torque noise 1.00, "
              "torque response 0.95, delay 0.24, perturbation 0.78). The nominal metrics are "
              "not comparable across the two arms: this one is heavier and its limits are "
              "30 / 40 N m, so energy, torque cost and velocity cost are far above "
              "double_pendulum's norms (their tanh terms saturate near 1). How the categories "
              "differ: docs/benchmark.md.", ""]
    return "\n".join(lines)
