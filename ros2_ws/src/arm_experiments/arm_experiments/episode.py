"""Headless closed-loop episodes: a controller against the plant, recorded to a rosbag2 bag.

Simulation model: the one plant of :mod:`arm_model.plant` (``PlantConfig``: RK4 substeps at
``dt`` with the torque held over each control period, plant/model mismatch, saturation,
viscous and Coulomb friction, motor lag, command delay, torque and measurement noise,
perturbations, divergence), the same plant sim_node steps. The controller is called every
``control_dt`` (an integer multiple of ``dt``) with the measured state (true state plus the
plant's seeded measurement noise); its command reaches the motors ``delay_steps`` control
steps later (zero torque before the first command arrives).

Recording: ``/joint_states`` (the plant's true state, effort = the applied torque) and
``/effort_controller/commands`` (the controller's output when computed) every
``record_every`` control steps including t = 0 and t = duration (so a 100 s episode at 1 kHz
holds 100 001 of each, about 29 MB uncompressed; ``record_every`` thins it), and
``/arm_controller/status`` at ``status_rate_hz`` and
at every mode transition. The summary and the plots are computed from the bag
(:mod:`arm_experiments.bag_report`), so a bag recorded by the ROS graph gives the same report.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from arm_controller.interface import Array, Controller, Transition
from arm_model import ArmModel, PlantError
from arm_model.plant import Plant, PlantConfig, check_state, integration_substeps

from .bag_io import StatusRecord, write_bag
from .errors import EpisodeError


@dataclass(frozen=True)
class EpisodeConfig:
    duration: float = 100.0
    dt: float = 1e-3
    control_dt: float | None = None      # None = dt
    record_every: int = 1                # control steps between recorded samples
    status_rate_hz: float = 50.0

    def control_substeps(self) -> int:
        for name in ("duration", "dt"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise EpisodeError(f"{name} must be finite and > 0 s (got {value})")
        control_dt = self.dt if self.control_dt is None else self.control_dt
        try:
            substeps = integration_substeps(control_dt, self.dt, "control_dt")
        except PlantError as exc:
            raise EpisodeError(str(exc)) from exc
        if self.record_every < 1:
            raise EpisodeError(f"record_every must be >= 1 (got {self.record_every})")
        if not (math.isfinite(self.status_rate_hz) and self.status_rate_hz > 0):
            raise EpisodeError(f"status_rate_hz must be > 0 (got {self.status_rate_hz})")
        return substeps

    def timing(self) -> tuple[int, float, int]:
        """(plant substeps per control step, control period in s, number of control steps)."""
        substeps = self.control_substeps()
        control_dt = self.dt * substeps
        return substeps, control_dt, round(self.duration / control_dt)


@dataclass
class EpisodeResult:
    """In-memory record of an episode (the bag holds the same data)."""

    t: Array                    # (K,) recorded sample times
    q: Array                    # (K, N) true state
    dq: Array
    effort: Array               # (K, N) applied torque (0 on passive joints)
    commands: Array             # (K, m) controller output at the sample times
    statuses: list[StatusRecord]
    transitions: list[Transition]
    compute_time: Array         # (control steps,) controller wall time per call (s)
    wall_time: float            # s spent in the loop
    control_dt: float
    steps: int
    joint_names: list[str] = field(default_factory=list)
    diverged_at: float | None = None    # the state left the bound (plant.DIVERGED) here


def simulate(model: ArmModel, controller: Controller, x0: Sequence[float],
             config: EpisodeConfig, plant: PlantConfig | None = None) -> EpisodeResult:
    """Run one closed-loop episode (see the module docstring for the simulation model)."""
    substeps, control_dt, steps = config.timing()
    arm = Plant(model, plant or PlantConfig(), check_state(x0, model.state_size, "x0"),
                config.dt, substeps)
    n = model.n
    size = arm.size
    measure = arm.measure if arm.config.noisy else None
    actuate, integrate = arm.actuate, arm.integrate
    status_every = max(1, round(1.0 / (config.status_rate_hz * control_dt)))
    record_every = config.record_every
    rows: list[list[float]] = []
    statuses: list[StatusRecord] = []
    compute_times = np.empty(steps + 1)
    controller.reset()
    n_transitions = 0
    diverged_at: float | None = None
    perf = time.perf_counter
    compute = controller.compute_fast
    start = perf()
    for k in range(steps + 1):
        t = k * control_dt
        state = arm.state
        meas = state if measure is None else measure()
        t0 = perf()
        cmd = compute(t, meas[:n], meas[n:])
        elapsed = perf() - t0
        compute_times[k] = elapsed
        tau = actuate(cmd, t)
        if k % record_every == 0 or k == steps:
            rows.append([t, *state, *tau, *cmd])
        if len(controller.transitions) != n_transitions or k % status_every == 0:
            n_transitions = len(controller.transitions)
            s = controller.status()
            statuses.append(StatusRecord(round(t * 1e9), s.controller, s.mode,
                                         s.last_transition, s.energy, s.energy_error, s.v1,
                                         s.v2, tuple(bool(b) for b in s.saturated), elapsed))
        if k == steps:
            break
        if not integrate(tau):
            # Stop here: the record ends with the last finite state (summary: diverged_at).
            diverged_at = t + control_dt
            break
    wall = perf() - start
    data = np.array(rows)
    half = size // 2
    return EpisodeResult(
        t=data[:, 0], q=data[:, 1:1 + half], dq=data[:, 1 + half:1 + size],
        effort=data[:, 1 + size:1 + size + n], commands=data[:, 1 + size + n:],
        statuses=statuses, transitions=list(controller.transitions),
        compute_time=compute_times[:len(rows)], wall_time=wall, control_dt=control_dt,
        steps=steps if diverged_at is None else len(rows),
        joint_names=[f"joint{i + 1}" for i in range(n)], diverged_at=diverged_at)


def record(result: EpisodeResult, bag_dir: Path) -> None:
    """Write the episode's bag (MCAP) to ``bag_dir``."""
    t_ns = np.round(result.t * 1e9).astype(np.int64)
    write_bag(bag_dir, result.joint_names, t_ns, result.q, result.dq, result.effort, t_ns,
              result.commands, result.statuses)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    return value


def write_json(path: Path, data: dict[str, Any]) -> None:
    path.write_text(json.dumps(_jsonable(data), indent=2) + "\n")


def run_episode(model: ArmModel, controller: Controller, x0: Sequence[float],
                config: EpisodeConfig, out_dir: Path, plant: PlantConfig | None = None,
                plots: bool = True) -> dict[str, Any]:
    """Simulate, record DIR/bag, summarize the bag into DIR/summary.json, plot DIR/*.png."""
    from .bag_io import read_bag
    from .bag_report import plot_bag, summarize

    plant = plant or PlantConfig()
    out_dir = Path(out_dir)
    bag_dir = out_dir / "bag"
    if bag_dir.exists():
        raise EpisodeError(f"output bag {str(bag_dir)!r} already exists: choose a new --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    result = simulate(model, controller, x0, config, plant)
    record(result, bag_dir)
    data = read_bag(bag_dir)
    summary = summarize(data, model, torque_limits=plant.torque_limits)
    compute = result.compute_time
    summary.update({
        "x0": [float(v) for v in x0],
        "model": model.params.name,
        "plant": plant.summary(),
        "controller": controller.name,
        "parameters": {k: v for k, v in controller.parameters().items()},
        "controller_torque_limits": controller.limits.tolist(),
        "dt": config.dt, "control_dt": result.control_dt,
        "diverged_at": result.diverged_at,
        "wall_time_s": result.wall_time,
        "real_time_factor": (result.steps * result.control_dt) / max(result.wall_time, 1e-12),
        "compute_time_us": {"p50": float(np.percentile(compute, 50) * 1e6),
                            "p99": float(np.percentile(compute, 99) * 1e6)},
    })
    write_json(out_dir / "summary.json", summary)
    if plots:
        plot_bag(bag_dir, out_dir, model, data=data)
    return summary


def x0_from_text(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise EpisodeError(f"--x0 must be comma-separated numbers (got {text!r})") from exc


