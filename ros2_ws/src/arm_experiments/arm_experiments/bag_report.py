"""Metrics and plots from a bag of the arm graph, whichever runtime recorded it.

``summarize_bag(bag_dir, model)`` returns the keys of ``summary.json``:

==========================  ==============================================================
``balanced``                last status mode is ``balance`` and the final state is in the
                            balance region of Lai 2011 eq. (8) (``regions`` parameters)
``time_to_balance``         when balance was entered for the last time, if ``balanced``
``mode_entered_at``         first time each of posture / pumping / balance was entered, or
                            None (other controller-specific modes are listed as well)
``transitions``             every mode change seen in the status topic (time, from, to,
                            condition, energy_error)
``peak_effort``             max |applied torque| per active joint (N m), from /joint_states
``peak_command``            max |command| per active joint, from the commands topic
``saturated_fraction``      per active joint: fraction of /joint_states samples at the
                            torque limit when limits are given, else the fraction of status
                            messages flagging saturation
``integral_tau_squared``    sum_k tau_k^2 dt_k per active joint (ZOH) and the total (N^2 m^2 s)
``final_state``             last [q, dq] with angles wrapped to (-pi, pi]
``final_state_max_abs``     max |final_state|
``final_energy_error``      E - E0 of the final state (Lai 2011 eqs. (2), (5))
``balance_held_s``          time from the last balance entry to the end (0 if not balanced)
``message_counts``          per topic
==========================  ==============================================================

``report(bag_dir, out_dir, model)`` (``armctl bag report``, the launcher) adds the controller's
compute time from the status topic (``compute_time_us``) and the mode timeline figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from arm_controller.regions import RegionParameters, in_balance_region
from arm_model import ArmModel, wrap_angle

from .bag_io import COMMANDS, JOINT_STATES, STATUS, BagData, read_bag

SWING_MODES = ("posture", "pumping", "balance")


def _seconds(t_ns: int) -> float:
    """A stamp in seconds, the double nearest to it: 3295000000 ns is 3.295, where
    ``t_ns * 1e-9`` gives 3.2950000000000004."""
    return t_ns / 1e9


def _ns_rounded(seconds: float) -> float:
    """A time difference of stamps, rounded to their resolution (1 ns): 11.199, not
    11.199000000000002."""
    return round(float(seconds), 9)


#: the summary keys ``armctl bag report`` and ``armctl launch`` print
HEADLINE = ("balanced", "time_to_balance", "peak_effort", "integral_tau_squared_total",
            "saturated_fraction", "final_energy_error", "message_counts")


def summarize(data: BagData, model: ArmModel, torque_limits: Sequence[float] | None = None,
              regions: RegionParameters | None = None) -> dict[str, Any]:
    regions = regions or RegionParameters()
    active = np.asarray(model.active_index)
    effort = data.effort[:, active]
    t = data.joint_t
    statuses = data.statuses
    transitions: list[dict[str, Any]] = []
    previous = ""
    for s in statuses:
        if s.mode != previous:
            transitions.append({"time": _seconds(s.t_ns), "from": previous, "to": s.mode,
                                "condition": s.last_transition,
                                "energy_error": s.energy_error})
            previous = s.mode
    entered: dict[str, float | None] = dict.fromkeys(SWING_MODES)
    for tr in transitions:
        if entered.get(tr["to"]) is None:
            entered[tr["to"]] = tr["time"]
    final_q = data.position[-1]
    final_dq = data.velocity[-1]
    final_error = float(model.energy(final_q, final_dq) - model.upright_energy)
    in_region = bool(in_balance_region(final_q, final_error, regions))
    last_mode = statuses[-1].mode if statuses else ""
    balanced = last_mode == "balance" and in_region
    last_balance = next((tr["time"] for tr in reversed(transitions) if tr["to"] == "balance"),
                        None)
    time_to_balance = last_balance if balanced else None
    dt_k = np.diff(t, append=t[-1]) if t.size > 1 else np.zeros(1)
    integral = (effort**2 * dt_k[:, None]).sum(axis=0)
    if torque_limits is not None:
        limits = np.asarray(torque_limits, dtype=float)
        saturated = (np.abs(effort) >= limits * (1 - 1e-12)).mean(axis=0)
        source = "joint_states effort at the torque limits"
    elif statuses and all(len(s.saturated) == active.size for s in statuses):
        saturated = np.mean([s.saturated for s in statuses], axis=0)
        source = "status saturated flags"
    else:
        saturated = np.zeros(active.size)
        source = "none (no limits, no status flags)"
    final_state = np.concatenate([wrap_angle(final_q), final_dq])
    commands = data.commands
    return {
        "balanced": balanced,
        "time_to_balance": time_to_balance,
        "mode_entered_at": entered,
        "final_mode": last_mode,
        "final_in_balance_region": in_region,
        "transitions": transitions,
        "transition_count": len(transitions),
        "peak_effort": np.abs(effort).max(axis=0).tolist(),
        "peak_command": (np.abs(commands).max(axis=0).tolist() if commands.size else []),
        "saturated_fraction": np.asarray(saturated, dtype=float).tolist(),
        "saturated_fraction_source": source,
        "integral_tau_squared": integral.tolist(),
        "integral_tau_squared_total": float(integral.sum()),
        "final_state": final_state.tolist(),
        "final_state_max_abs": float(np.abs(final_state).max()),
        "final_energy_error": final_error,
        "balance_held_s": _ns_rounded(t[-1] - last_balance)
        if balanced and last_balance is not None else 0.0,
        "duration_s": _ns_rounded(t[-1] - t[0]),
        "active_joints": list(model.active_joints),
        "message_counts": {topic: data.counts.get(topic, 0)
                           for topic in (JOINT_STATES, COMMANDS, STATUS)},
    }


def summarize_bag(bag_dir: Path, model: ArmModel, torque_limits: Sequence[float] | None = None,
                  regions: RegionParameters | None = None) -> dict[str, Any]:
    """The summary.json keys (module docstring) computed from the bag at ``bag_dir``."""
    return summarize(read_bag(Path(bag_dir)), model, torque_limits, regions)


_MODE_COLORS = {"posture": "#dde8f6", "pumping": "#fbe3c8", "balance": "#d8f0d2"}


def _shade_modes(ax: Any, data: BagData, t_end: float) -> None:
    spans: list[tuple[float, str]] = []
    for s in data.statuses:
        if not spans or spans[-1][1] != s.mode:
            spans.append((s.t_ns * 1e-9, s.mode))
    for i, (start, mode) in enumerate(spans):
        stop = spans[i + 1][0] if i + 1 < len(spans) else t_end
        ax.axvspan(start, stop, color=_MODE_COLORS.get(mode, "#eeeeee"), lw=0,
                   label=mode if mode not in [m for _, m in spans[:i]] else None)


def plot_bag(bag_dir: Path, out_dir: Path, model: ArmModel | None = None, prefix: str = "",
             title: str = "", data: BagData | None = None) -> list[Path]:
    """Figures like Lai 2011 Figs. 3-6 from the bag: energy E and E0 with the torques, and the
    link angles, each with the controller mode shaded. Returns the PNG paths.

    Without a model, E and E0 come from the status topic (E0 = E - (E - E0)) and the active
    joints are those with a nonzero effort somewhere."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = data or read_bag(Path(bag_dir))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = data.joint_t
    n = data.position.shape[1]
    if model is not None:
        energy_t, energy = t, model.energy(data.position, data.velocity)
        e0 = model.upright_energy
        active = [int(j) for j in model.active_index]
    else:
        energy_t = np.array([s.t_ns * 1e-9 for s in data.statuses])
        energy = np.array([s.energy for s in data.statuses])
        e0 = float(np.median([s.energy - s.energy_error for s in data.statuses])) if \
            data.statuses else float("nan")
        active = [j for j in range(n) if np.any(data.effort[:, j] != 0)] or list(range(n))
    paths = []

    fig, axes = plt.subplots(1 + len(active), 1, figsize=(8, 2.2 * (1 + len(active))),
                             sharex=True)
    _shade_modes(axes[0], data, float(t[-1]))
    axes[0].plot(energy_t, energy, "k", lw=1, label="E")
    axes[0].axhline(e0, color="r", ls="--", lw=1, label="E0")
    axes[0].set_ylabel("energy (J)")
    axes[0].legend(loc="lower right", fontsize=7, ncol=5)
    for ax, j in zip(axes[1:], active, strict=True):
        _shade_modes(ax, data, float(t[-1]))
        ax.plot(t, data.effort[:, j], lw=0.8)
        ax.set_ylabel(f"tau{j + 1} (N m)")
    axes[-1].set_xlabel("t (s)")
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    path = out_dir / f"{prefix}energy_torques.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(path)

    fig, axes_grid = plt.subplots(n, 1, figsize=(8, 2.0 * n), sharex=True, squeeze=False)
    axes = list(axes_grid[:, 0])
    for j, ax in enumerate(axes):
        _shade_modes(ax, data, float(t[-1]))
        ax.plot(t, data.position[:, j], lw=0.8)
        ax.set_ylabel(f"q{j + 1} (rad)")
    axes[0].legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("t (s)")
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    path = out_dir / f"{prefix}angles.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(path)
    return paths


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
