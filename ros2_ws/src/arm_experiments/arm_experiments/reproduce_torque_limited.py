"""``armctl reproduce torque_limited --out DIR``: the measurements of docs/torque-limited.md.

One run measures, with the project's own harness (:func:`arm_experiments.sweep.simulate_batch`,
the same RK4 / ZOH / saturating plant as ``armctl episode`` and ``armctl sweep``):

1. from the paper's x0 (Table 1, 40 s): the paper's law ``lai2011`` unlimited and saturated at
   30 / 40 N m, and ``torque_limited`` at 30 / 40 N m (time to balance, peaks, integral of
   tau^2, final state);
2. the same three on a grid of initial states q1(0) x q3(0) over the whole circle (zero
   velocity; includes the hanging rest), success rate and median time to balance;
3. ``torque_limited`` robustness on that grid: plant masses and inertias x0.9 and x1.1
   (controller keeps the nominal model), velocity noise 0.01 rad/s with a one-step delay,
   and both together;
4. Table 2: the paper's x0 and the hanging rest at decreasing torque limits.

It writes DIR/torque-limited-measured.md and DIR/figures/torque_limited_*.png.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from arm_controller.errors import ControllerError
from arm_controller.registry import make_batch_law, make_controller
from arm_model import ArmModel
from arm_model.plant import PlantConfig

from .episode import EpisodeConfig, simulate
from .sweep import BatchResult, SweepGrid, simulate_batch

#: Printed by `armctl reproduce` before the run: docs/torque-limited.md's measured runs.
EXPECTED_DURATION = ("about 16 min on a free 2-core machine, 64 min (3857 s) on a loaded one "
                     "at nice 15 (docs/torque-limited.md)")
X0_PAPER = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)
LIMITS_T1 = (30.0, 40.0)
#: Table 2 limits as fractions r of the arm's E0 (tau1 = r E0, tau3 = 4/3 r E0; Table 1's
#: 30 / 40 N m is r = 0.625), tried in this order.
TABLE2_RATIOS = (0.625, 0.5, 0.4, 0.3)


@dataclass(frozen=True)
class Case:
    label: str
    controller: str
    limits: tuple[float, float] | None
    plant: PlantConfig
    params: tuple[tuple[str, object], ...] = ()


def _run(model: ArmModel, case: Case, x0: np.ndarray, duration: float) -> BatchResult:
    law = make_batch_law(case.controller, model, x0.shape[0], dict(case.params), case.limits)
    return simulate_batch(model, law, x0, EpisodeConfig(duration=duration, dt=1e-3),
                          case.plant)


def _fmt(value: float, digits: int = 2) -> str:
    return "-" if not np.isfinite(value) else f"{value:.{digits}f}"


def _x0_row(case: Case, r: BatchResult) -> str:
    return (f"| {case.label} | {bool(r.balanced[0])} | {_fmt(r.time_to_balance[0])} | "
            f"{_fmt(r.first_pumping[0])} | {_fmt(r.peak_effort[0, 0], 1)} | "
            f"{_fmt(r.peak_effort[0, 1], 1)} | {_fmt(r.integral_tau_squared[0].sum(), 0)} | "
            f"{np.max(np.abs(r.final_state[0])):.1e} |")


def _grid_row(case: Case, r: BatchResult) -> str:
    ok = r.balanced
    ttb = r.time_to_balance[ok]
    med = float(np.median(ttb)) if ttb.size else math.nan
    worst = float(np.max(ttb)) if ttb.size else math.nan
    hanging = _hanging_index(r.x0)
    return (f"| {case.label} | {ok.mean():.1%} ({ok.sum()}/{ok.size}) | {_fmt(med)} | "
            f"{_fmt(worst)} | {_fmt(r.peak_effort[:, 0].max(), 1)} | "
            f"{_fmt(r.peak_effort[:, 1].max(), 1)} | "
            f"{_fmt(float(np.median(r.integral_tau_squared.sum(axis=1))), 0)} | "
            f"{bool(r.balanced[hanging])} |")


def _hanging_index(x0: np.ndarray) -> int:
    hang = np.array([math.pi, 0, 0, 0, 0, 0])
    d = np.abs(np.angle(np.exp(1j * (x0[:, :3] - hang[:3])))).sum(axis=1) + \
        np.abs(x0[:, 3:]).sum(axis=1)
    return int(np.argmin(d))


def _plot_episode(model: ArmModel, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ctrl = make_controller("torque_limited", model, None, LIMITS_T1)
    res = simulate(model, ctrl, X0_PAPER, EpisodeConfig(duration=12.0, record_every=5),
                   PlantConfig(torque_limits=LIMITS_T1))
    energy = model.energy(res.q, res.dq) - model.upright_energy
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    phi = np.angle(np.exp(1j * np.cumsum(res.q, axis=1)))
    for j in range(3):
        ax[0].plot(res.t, phi[:, j], label=f"link {j + 1} (absolute, wrapped)")
    ax[0].set_ylabel("angle (rad)")
    ax[0].legend(fontsize=8)
    ax[1].plot(res.t, res.effort[:, 0], label="tau1 (limit 30)")
    ax[1].plot(res.t, res.effort[:, 2], label="tau3 (limit 40)")
    ax[1].set_ylabel("torque (N m)")
    ax[1].legend(fontsize=8)
    ax[2].plot(res.t, energy)
    ax[2].set_ylabel("E - E0 (J)")
    ax[2].set_xlabel("t (s)")
    for tr in res.transitions:
        for a in ax:
            a.axvline(tr.time, color="grey", lw=0.6, ls="--")
    ax[0].set_title("torque_limited, Table 1, x0 = [pi, 0, pi/8, 0, 0, 0], limits 30 / 40 N m")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _plot_map(grid: SweepGrid, results: Sequence[tuple[str, BatchResult]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(3.2 * len(results), 3.4))
    first, second = grid.values()
    for ax, (label, r) in zip(np.atleast_1d(axes), results, strict=True):
        ttb = np.where(r.balanced, r.time_to_balance, np.nan).reshape(grid.points)
        im = ax.pcolormesh(second, first, ttb, vmin=0, vmax=25, shading="nearest")
        bad = np.argwhere(~r.balanced.reshape(grid.points))
        if bad.size:
            ax.plot(second[bad[:, 1]], first[bad[:, 0]], "rx", ms=4)
        ax.set_title(f"{label}\n{r.balanced.mean():.1%}", fontsize=8)
        ax.set_xlabel("q3(0)")
        ax.set_ylabel("q1(0)")
    fig.colorbar(im, ax=axes, label="time to balance (s); x = failed")
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(out_dir: Path, points: int = 20, duration: float = 40.0) -> int:
    """Run every measurement and write the markdown (see the module docstring)."""
    out_dir = Path(out_dir)
    figs = out_dir / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    t1 = ArmModel.from_preset("lai2011_table1")
    sat = PlantConfig(torque_limits=LIMITS_T1)
    cases = [Case("lai2011, unlimited", "lai2011", None, PlantConfig()),
             Case("lai2011, saturated 30/40", "lai2011", LIMITS_T1, sat),
             Case("lai2011 latched, eta1 = 0.58 (not the paper's), unlimited", "lai2011",
                  None, PlantConfig(), (("policy", "latched"), ("eta1", 0.58))),
             Case("torque_limited, 30/40", "torque_limited", LIMITS_T1, sat)]
    lines = ["# torque_limited: measured (generated by `armctl reproduce torque_limited`)", "",
             f"Plant: RK4 at 1 kHz, ZOH, torques clipped at the limits by the plant; "
             f"duration {duration:g} s; success = final mode `balance` and inside the eq. (8) "
             "balance region at the end (the sweep's criterion).", ""]

    lines += ["## Table 1, paper's x0 = [pi, 0, pi/8, 0, 0, 0]", "",
              "| case | balanced | time to balance (s) | pumping entered (s) | peak tau1 | "
              "peak tau3 | int tau^2 dt | final wrapped max abs x |",
              "|---|---|---|---|---|---|---|---|"]
    x0 = np.array([X0_PAPER])
    for case in cases:
        lines.append(_x0_row(case, _run(t1, case, x0, duration)))
        print(f"[x0] {case.label} done", file=sys.stderr)

    grid = SweepGrid(("q1", "q3"), (points, points))
    states = grid.states()
    lines += ["", f"## Grid of {states.shape[0]} initial states (q1(0) x q3(0) over the whole "
              "circle, zero velocity, includes the hanging rest)", "",
              "| case | success | median time to balance (s) | worst (s) | peak tau1 | "
              "peak tau3 | median int tau^2 dt | hanging rest balanced |",
              "|---|---|---|---|---|---|---|---|"]
    maps: list[tuple[str, BatchResult]] = []
    for case in cases:
        r = _run(t1, case, states, duration)
        lines.append(_grid_row(case, r))
        maps.append((case.label, r))
        print(f"[grid] {case.label} done", file=sys.stderr)
    _plot_map(grid, maps, figs / "torque_limited_comparison_map.png")

    robust = [Case("plant x0.9", "torque_limited", LIMITS_T1,
                   PlantConfig(scale=0.9, torque_limits=LIMITS_T1)),
              Case("plant x1.1", "torque_limited", LIMITS_T1,
                   PlantConfig(scale=1.1, torque_limits=LIMITS_T1)),
              Case("noise 0.01 rad/s + 1-step delay", "torque_limited", LIMITS_T1,
                   PlantConfig(torque_limits=LIMITS_T1, noise_velocity=0.01,
                                delay_steps=1, seed=1)),
              Case("x0.9 + noise + delay", "torque_limited", LIMITS_T1,
                   PlantConfig(scale=0.9, torque_limits=LIMITS_T1, noise_velocity=0.01,
                                delay_steps=1, seed=2)),
              Case("x1.1 + noise + delay", "torque_limited", LIMITS_T1,
                   PlantConfig(scale=1.1, torque_limits=LIMITS_T1, noise_velocity=0.01,
                                delay_steps=1, seed=3)),
              Case("links.2.mass = 6.25 (+10 %)", "torque_limited", LIMITS_T1,
                   PlantConfig(settings=(("links.2.mass", 6.25),),
                                torque_limits=LIMITS_T1))]
    lines += ["", "## torque_limited robustness on the same grid (controller: nominal model)",
              "", "| plant | success | median time to balance (s) | worst (s) | peak tau1 | "
              "peak tau3 | median int tau^2 dt | hanging rest balanced |",
              "|---|---|---|---|---|---|---|---|"]
    rmaps: list[tuple[str, BatchResult]] = [("nominal", maps[-1][1])]
    for case in robust:
        r = _run(t1, case, states, duration)
        lines.append(_grid_row(case, r))
        rmaps.append((case.label, r))
        print(f"[robust] {case.label} done", file=sys.stderr)
    _plot_map(grid, rmaps, figs / "torque_limited_robustness_map.png")

    t2 = ArmModel.from_preset("lai2011_table2")
    e0 = t2.upright_energy
    x02 = np.array([X0_PAPER, [math.pi, 0, 0, 0, 0, 0]])
    lines += ["", f"## Table 2 (E0 = {e0:.3f} J): decreasing torque limits", "",
              "Limits tau1 = r E0, tau3 = 4/3 r E0 (Table 1's 30 / 40 N m is r = 0.625); "
              "each row is a fresh plan for those limits.", "",
              "| r | limits (N m) | plan | start | balanced | time to balance (s) | "
              "peak tau1 | peak tau3 | final wrapped max abs x |",
              "|---|---|---|---|---|---|---|---|---|"]
    for ratio in TABLE2_RATIOS:
        lim2 = (round(ratio * e0, 3), round(ratio * e0 * 4 / 3, 3))
        case2 = Case("t2", "torque_limited", lim2, PlantConfig(torque_limits=lim2))
        try:
            r2 = _run(t2, case2, x02, duration)
        except ControllerError as exc:
            lines.append(f"| {ratio} | {lim2[0]} / {lim2[1]} | none: {exc} | | | | | | |")
            print(f"[table2] r = {ratio}: no plan", file=sys.stderr)
            continue
        for i, name in enumerate(("paper's x0", "hanging rest")):
            lines.append(f"| {ratio} | {lim2[0]} / {lim2[1]} | found | {name} | "
                         f"{bool(r2.balanced[i])} | {_fmt(r2.time_to_balance[i])} | "
                         f"{r2.peak_effort[i, 0]:.3f} | {r2.peak_effort[i, 1]:.3f} | "
                         f"{np.max(np.abs(r2.final_state[i])):.1e} |")
        print(f"[table2] r = {ratio} done", file=sys.stderr)

    _plot_episode(t1, figs / "torque_limited_x0.png")
    lines += ["", "![x0 episode](figures/torque_limited_x0.png)", "",
              "![comparison](figures/torque_limited_comparison_map.png)", "",
              "![robustness](figures/torque_limited_robustness_map.png)", "",
              f"Wall time of this run: {time.perf_counter() - started:.0f} s.", ""]
    (out_dir / "torque-limited-measured.md").write_text("\n".join(lines))
    print(f"wrote {out_dir / 'torque-limited-measured.md'} and {figs}")
    return 0
