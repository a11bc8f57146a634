"""Headless closed-loop episodes: a controller against the RK4 plant, recorded to a rosbag2 bag.

Simulation model (the same as the sim node's):

* plant: classical RK4 at ``dt`` with the torque held over each step (zero-order hold),
  optionally with different parameters from the controller's model (``PlantOptions.scale``
  multiplies every mass and inertia, ``settings`` sets single fields such as
  ``links.2.mass``), and saturating the applied torques at ``PlantOptions.torque_limits``
  whatever the controller commands;
* joint friction (plant options, per joint): ``damping`` b adds b_j dq_j to the model's viscous
  friction, ``coulomb`` f_c adds the generalized torque -f_cj tanh(dq_j / coulomb_epsilon), the
  regularized -f_c sign(dq) (re-evaluated at every RK4 stage; at rest under a load |G_j| < f_cj
  the joint creeps at |dq_j| <= eps atanh(|G_j| / f_cj) instead of sticking exactly). The
  slope f_c / eps is a stiffness: ``check_friction_step`` rejects an eps for which RK4 at dt
  would be unstable (dt f_c / eps lambda_max(M^-1) > 2.5; the real-axis limit is 2.79);
* actuator (plant options): the command is delayed (below), filtered by the motor lag
  u_k = u_{k-1} + k (u_cmd - u_{k-1}) (``motor_lag`` k; 1 = none, > 1 overshoots), disturbed by
  Gaussian ``torque_noise`` on the active joints, then saturated at the limits; finally the
  external ``perturbations`` (Gaussian pulses amplitude * exp(-(t - t_c)^2 / (2 sigma^2)) on
  any joint, passive ones too) are added, evaluated at the start of each control step (ZOH);
* controller: called every ``control_dt`` (an integer multiple of ``dt``) with the measured
  state (true state plus Gaussian noise of ``noise_position`` / ``noise_velocity``, drawn from
  ``seed``); its command reaches the plant ``delay_steps`` control steps later (zero torque
  before the first command arrives).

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
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from arm_controller.errors import ControllerError
from arm_controller.interface import Array, Controller, Transition
from arm_model import ArmModel, fast3, rk4_step

from .bag_io import StatusRecord, write_bag

_DIVERGED = 1e6     # |angle| or |velocity| beyond this: the integration has blown up


class EpisodeError(ControllerError):
    """Bad episode or plant option (the message names it and its range)."""


@dataclass(frozen=True)
class PlantOptions:
    """How the simulated plant and its sensors differ from the controller's nominal model."""

    scale: float = 1.0
    settings: tuple[tuple[str, float], ...] = ()
    torque_limits: tuple[float, ...] | None = None     # per active joint (N m); None = none
    noise_position: float = 0.0                        # rad, Gaussian sigma
    noise_velocity: float = 0.0                        # rad/s, Gaussian sigma
    seed: int = 0
    delay_steps: int = 0                               # control steps
    damping: tuple[float, ...] | None = None           # per joint, N m s/rad, >= 0
    coulomb: tuple[float, ...] | None = None           # per joint, N m, >= 0
    coulomb_epsilon: float = 0.05                      # rad/s, tanh regularization width
    torque_noise: float = 0.0                          # N m, Gaussian sigma (active joints)
    motor_lag: float = 1.0                             # k of u += k (u_cmd - u); 1 = none
    #: external torque pulses (joint 1-based, centre t_c s, sigma s, amplitude N m)
    perturbations: tuple[tuple[int, float, float, float], ...] = ()

    def validate(self, m: int, n: int | None = None) -> None:
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise EpisodeError(f"plant scale must be finite and > 0 (got {self.scale})")
        for name in ("damping", "coulomb"):
            values = getattr(self, name)
            if values is None:
                continue
            if (n is not None and len(values) != n) or not all(
                    isinstance(v, int | float) and math.isfinite(v) and v >= 0
                    for v in values):
                count = f"{n} " if n is not None else ""
                raise EpisodeError(f"{name} must be {count}finite values >= 0, one per joint "
                                   f"(got {list(values)})")
        if not (math.isfinite(self.coulomb_epsilon) and self.coulomb_epsilon > 0):
            raise EpisodeError(f"coulomb_epsilon must be finite and > 0 rad/s "
                               f"(got {self.coulomb_epsilon})")
        if not (math.isfinite(self.torque_noise) and self.torque_noise >= 0):
            raise EpisodeError(f"torque_noise must be a finite sigma >= 0 N m "
                               f"(got {self.torque_noise})")
        if not (math.isfinite(self.motor_lag) and 0 < self.motor_lag <= 2):
            raise EpisodeError(f"motor_lag must be in (0, 2] (got {self.motor_lag})")
        for pulse in self.perturbations:
            if len(pulse) != 4:
                raise EpisodeError(f"perturbations: each pulse is (joint, t_c, sigma, "
                                   f"amplitude) (got {pulse!r})")
            joint, centre, sigma, amplitude = pulse
            if (isinstance(joint, bool) or not isinstance(joint, int)
                    or not 1 <= joint <= (n if n is not None else joint)):
                raise EpisodeError(f"perturbations: joint must be a 1-based joint number "
                                   f"in [1, {n}] (got {joint!r})")
            if not (math.isfinite(centre) and math.isfinite(amplitude)
                    and math.isfinite(sigma) and sigma > 0):
                raise EpisodeError(f"perturbations: t_c and amplitude must be finite and "
                                   f"sigma > 0 s (got {pulse!r})")
        for name in ("noise_position", "noise_velocity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise EpisodeError(f"{name} must be a finite sigma >= 0 (got {value})")
        if self.delay_steps < 0:
            raise EpisodeError(f"delay_steps must be >= 0 (got {self.delay_steps})")
        if self.torque_limits is not None and (
                len(self.torque_limits) != m
                or not all(v > 0 and not math.isnan(v) for v in self.torque_limits)):
            raise EpisodeError(f"torque limits must be {m} positive values, one per active "
                               f"joint (got {list(self.torque_limits)})")

    def limit_array(self, m: int) -> Array:
        """Plant saturation per active joint (inf where there is none)."""
        if self.torque_limits is None:
            return np.full(m, np.inf)
        return np.asarray(self.torque_limits, dtype=float)

    def noise_sigma(self, n: int) -> Array:
        """Measurement noise sigma per state coordinate [q1..qN, dq1..dqN]."""
        return np.repeat([self.noise_position, self.noise_velocity], n)

    def coulomb_row(self, n: int) -> Array:
        """(f_c1, .., f_cN, 1 / eps): the friction row of ``fast3.rollout_rows``."""
        values = np.zeros(n) if self.coulomb is None else np.asarray(self.coulomb, float)
        return np.append(values, 1.0 / self.coulomb_epsilon)

    @property
    def has_coulomb(self) -> bool:
        return self.coulomb is not None and any(v != 0 for v in self.coulomb)

    def torque_noise_rng(self) -> np.random.Generator:
        """The torque-noise stream (independent of the measurement noise of ``seed``)."""
        return np.random.default_rng([self.seed, 1])

    def perturbation_torque(self, t: float, n: int) -> list[float]:
        """The external pulse torques at time t (full N-vector)."""
        out = [0.0] * n
        for joint, centre, sigma, amplitude in self.perturbations:
            z = (t - centre) / sigma
            if -8.0 < z < 8.0:
                out[joint - 1] += amplitude * math.exp(-0.5 * z * z)
        return out


def check_friction_step(model: ArmModel, options: PlantOptions, dt: float) -> None:
    """Reject a Coulomb regularization too stiff for RK4 at dt (see the module docstring):
    the linearized friction decay rate f_c / eps times the largest eigenvalue of M(q)^-1
    (sampled over q2, q3; M does not depend on q1)."""
    if not options.has_coulomb:
        return
    grid = np.linspace(-np.pi, np.pi, 25)
    q = np.zeros((grid.size ** 2, model.n))
    if model.n >= 2:
        q[:, 1] = np.repeat(grid, grid.size)
    if model.n >= 3:
        q[:, 2] = np.tile(grid, grid.size)
    inverse = np.linalg.inv(model.mass_matrix(q))
    stiffness = np.asarray(options.coulomb, float) / options.coulomb_epsilon
    rate = float(np.max(np.linalg.eigvals(inverse * stiffness[None, None, :]).real))
    if dt * rate > 2.5:
        needed = options.coulomb_epsilon * dt * rate / 2.5
        raise EpisodeError(f"coulomb_epsilon {options.coulomb_epsilon} rad/s is too small "
                           f"for RK4 at dt={dt} with coulomb={list(options.coulomb or ())}: "
                           f"use coulomb_epsilon >= {needed:.3g} or a smaller dt")


def plant_model(model: ArmModel, options: PlantOptions) -> ArmModel:
    """The simulated plant: the nominal parameters scaled and with single settings applied."""
    params = model.params
    if options.scale != 1.0:
        params = params.scaled(options.scale)
    for key, value in options.settings:
        params = params.with_setting(key, value)
    if options.damping is not None and any(v != 0 for v in options.damping):
        base = np.zeros(model.n) if params.friction is None else np.asarray(params.friction)
        params = params.with_changes(friction=tuple(
            float(v) for v in base + np.asarray(options.damping, dtype=float)))
    return ArmModel(params)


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
        ratio = control_dt / self.dt
        if not (math.isfinite(ratio) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6):
            raise EpisodeError(f"control_dt must be a positive integer multiple of dt={self.dt} "
                               f"(got {control_dt})")
        if self.record_every < 1:
            raise EpisodeError(f"record_every must be >= 1 (got {self.record_every})")
        if not (math.isfinite(self.status_rate_hz) and self.status_rate_hz > 0):
            raise EpisodeError(f"status_rate_hz must be > 0 (got {self.status_rate_hz})")
        return round(ratio)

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
    diverged_at: float | None = None    # the state left the finite range (|x| > 1e6) here


def check_state(x0: Sequence[float], n: int) -> Array:
    x = np.asarray(x0, dtype=float)
    if x.shape != (2 * n,):
        raise EpisodeError(f"x0 must hold {2 * n} values [q1..q{n}, dq1..dq{n}] "
                           f"(got {x.size})")
    if not np.all(np.isfinite(x)):
        raise EpisodeError(f"x0 must be finite (got {x.tolist()})")
    return x


def simulate(model: ArmModel, controller: Controller, x0: Sequence[float],
             config: EpisodeConfig, plant: PlantOptions | None = None) -> EpisodeResult:
    """Run one closed-loop episode (see the module docstring for the simulation model)."""
    plant = plant or PlantOptions()
    n = model.n
    active = [int(i) for i in model.active_index]
    m = len(active)
    plant.validate(m, n)
    substeps, control_dt, steps = config.timing()
    x = check_state(x0, n)
    sim_model = plant_model(model, plant)
    check_friction_step(sim_model, plant, config.dt)
    limits = plant.limit_array(m)
    rng = np.random.default_rng(plant.seed)
    noisy = plant.noise_position > 0 or plant.noise_velocity > 0
    noise = ((rng.normal(size=(steps + 1, 2 * n)) * plant.noise_sigma(n)).tolist() if noisy
             else None)
    status_every = max(1, round(1.0 / (config.status_rate_hz * control_dt)))
    record_every = config.record_every
    delay = plant.delay_steps
    pending: list[Sequence[float]] = [[0.0] * m for _ in range(delay)]
    zero_full = [0.0] * n
    limit_list = limits.tolist()
    lai_layout = active == [0, 2] and n == 3
    lim1, lim3 = (limit_list[0], limit_list[-1])

    if plant.has_coulomb and n != 3:
        raise EpisodeError(f"coulomb friction needs the 3-link plant (model has {n} links)")
    lag = plant.motor_lag
    lagged = lag != 1.0
    u_prev = [0.0] * m
    torque_noise = (plant.torque_noise_rng().normal(size=(steps + 1, m)) * plant.torque_noise
                    ).tolist() if plant.torque_noise > 0 else None
    actuator = lagged or torque_noise is not None
    pulses = bool(plant.perturbations)
    fast = n == 3
    co3 = fast3.Coefficients3.from_model(sim_model) if fast else None
    step3 = None if co3 is None else (
        fast3.make_rk4_coulomb(co3, tuple(plant.coulomb or (0.0,) * 3), plant.coulomb_epsilon)
        if plant.has_coulomb else fast3.make_rk4(co3))
    if step3 is not None:   # load the compiled kernel (numba cache) before the timed loop
        step3(*x.tolist(), 0.0, 0.0, 0.0, config.dt)
    dt = config.dt
    state: Sequence[float] = tuple(x.tolist())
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
        if noise is None:
            meas = state
        else:
            nk = noise[k]
            meas = [state[i] + nk[i] for i in range(2 * n)]
        t0 = perf()
        cmd = compute(t, meas[:n], meas[n:])
        elapsed = perf() - t0
        compute_times[k] = elapsed
        if delay:
            pending.append(cmd)
            applied = pending.pop(0)
        else:
            applied = cmd
        if actuator:                    # motor lag, then torque noise (before saturation)
            if lagged:
                u_prev = [u_prev[j] + lag * (applied[j] - u_prev[j]) for j in range(m)]
                applied = u_prev
            if torque_noise is not None:
                tn = torque_noise[k]
                applied = [applied[j] + tn[j] for j in range(m)]
        tau: tuple[float, ...]
        if lai_layout:                  # joints 1, 3 active: skip the generic scatter
            v, w = applied
            tau = (lim1 if v > lim1 else (-lim1 if v < -lim1 else v), 0.0,
                   lim3 if w > lim3 else (-lim3 if w < -lim3 else w))
        else:
            full_tau = list(zero_full)
            for j in range(m):
                v = applied[j]
                lim = limit_list[j]
                full_tau[active[j]] = lim if v > lim else (-lim if v < -lim else v)
            tau = tuple(full_tau)
        if pulses:                      # external disturbance, not limited by the motors
            extra = plant.perturbation_torque(t, n)
            tau = tuple(tau[i] + extra[i] for i in range(n))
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
        if step3 is not None:
            t1, t2, t3 = tau
            for _ in range(substeps):
                state = step3(*state, t1, t2, t3, dt)
        else:
            xs = np.array(state)
            full = np.array(tau)
            for _ in range(substeps):
                xs = rk4_step(sim_model, xs, full, dt)
            state = tuple(xs.tolist())
        total = sum(state)
        if not -_DIVERGED < total < _DIVERGED:     # also catches NaN and inf
            # Stop here: the record ends with the last finite state (summary: diverged_at).
            diverged_at = t + control_dt
            break
    wall = perf() - start
    data = np.array(rows)
    return EpisodeResult(
        t=data[:, 0], q=data[:, 1:1 + n], dq=data[:, 1 + n:1 + 2 * n],
        effort=data[:, 1 + 2 * n:1 + 3 * n], commands=data[:, 1 + 3 * n:],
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
                config: EpisodeConfig, out_dir: Path, plant: PlantOptions | None = None,
                plots: bool = True) -> dict[str, Any]:
    """Simulate, record DIR/bag, summarize the bag into DIR/summary.json, plot DIR/*.png."""
    from .bag_io import read_bag
    from .bag_report import plot_bag, summarize

    plant = plant or PlantOptions()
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
        "plant": {**asdict(plant), "settings": dict(plant.settings)},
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


