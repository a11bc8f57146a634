"""The simulator core, without ROS: fixed-step plant, command checks, watchdog, lockstep gate.

``sim_node`` only translates between messages and this module::

    plant = Plant(model, SimConfig(rate_hz=1000.0, command_timeout=0.1))
    plant.set_command(values)        # CommandError (a ValueError) if malformed: never applied
    warnings = plant.step()          # one period: watchdog, saturation, RK4 substeps
    q, dq = plant.measurement()      # true state + seeded Gaussian noise
    plant.applied                    # full torque vector of the last step (0 on passive joints)

Time is counted in whole steps (``t = steps * period``) so sim time has no round-off drift and
two runs with the same inputs are bit-identical. Command ages are measured in sim time: in
real-time mode sim time follows the wall clock, in lockstep it is the only clock there is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from arm_model import ArmModel, rk4_step
from arm_model.fast3 import Chain3

from arm_sim.errors import CommandError, SimError

_DIVERGED = 1e6  # |angle| or |velocity| beyond this: the integration has blown up


def _finite_floats(values: Sequence[float], name: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise SimError(f"{name} must be a list of numbers (got {values!r})") from exc
    bad = [v for v in out if not math.isfinite(v)]
    if bad:
        raise SimError(f"{name} must be finite (got {list(out)})")
    return out


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings (the sim_node parameters of the same names)."""

    rate_hz: float = 1000.0
    dt: float = 0.0                          # integrator step (s); 0 = 1 / rate_hz
    initial_state: tuple[float, ...] = ()    # [q1..qN, dq1..dqN]; () = the paper's x0 (N = 3)
    command_timeout: float = 0.1             # s of sim time; 0 disables the watchdog
    torque_limits: tuple[float, ...] = ()    # per active joint (N m); () = the model's own
    noise_position: float = 0.0              # rad, Gaussian sigma on the published angles
    noise_velocity: float = 0.0              # rad/s
    seed: int = 0
    lockstep: bool = False
    lockstep_timeout: float = 1.0            # wall s to wait for a command before stepping

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    def substeps(self) -> int:
        """Integrator steps per period (the period must be a whole multiple of dt)."""
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 100_000):
            raise SimError(f"rate_hz must be in (0, 100000] Hz (got {self.rate_hz})")
        if self.dt == 0:
            return 1
        ratio = self.period / self.dt if self.dt > 0 else math.nan
        if not (math.isfinite(ratio) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6):
            raise SimError(f"dt must be > 0 and divide the period 1/rate_hz = {self.period} s "
                           f"into whole steps (got dt = {self.dt})")
        return round(ratio)

    def validate(self, model: ArmModel) -> None:
        self.substeps()
        n = model.n
        if self.initial_state:
            if len(self.initial_state) != 2 * n:
                raise SimError(f"initial_state must hold {2 * n} values [q1..q{n}, dq1..dq{n}] "
                               f"(got {len(self.initial_state)})")
            _finite_floats(self.initial_state, "initial_state")
        elif n != 3:
            raise SimError(f"initial_state is required for a {n}-link model "
                           f"({2 * n} values [q1..q{n}, dq1..dq{n}])")
        for name in ("command_timeout", "noise_position", "noise_velocity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise SimError(f"{name} must be finite and >= 0 (got {value})")
        if not (math.isfinite(self.lockstep_timeout) and self.lockstep_timeout > 0):
            raise SimError(f"lockstep_timeout must be finite and > 0 s "
                           f"(got {self.lockstep_timeout})")
        m = len(model.active_joints)
        if self.torque_limits and (len(self.torque_limits) != m or not all(
                v > 0 and not math.isnan(v) for v in self.torque_limits)):
            raise SimError(f"torque_limits must be {m} positive values, one per active joint "
                           f"{list(model.active_joints)} (got {list(self.torque_limits)})")


PAPER_X0 = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)   # Lai 2011 section 5


def _param_float(values: Mapping[str, Any], name: str) -> float:
    value = values[name]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SimError(f"parameter {name} must be a number (got {value!r})")
    return float(value)


def _param_floats(values: Mapping[str, Any], name: str) -> tuple[float, ...]:
    value = values[name]
    if value is None or (isinstance(value, list | tuple | bytes) and len(value) == 0):
        return ()
    if not isinstance(value, list | tuple) or any(
            isinstance(v, bool) or not isinstance(v, int | float) for v in value):
        raise SimError(f"parameter {name} must be a list of numbers (got {value!r})")
    return tuple(float(v) for v in value)


def config_from_parameters(values: Mapping[str, Any]) -> SimConfig:
    """SimConfig from the node's parameter values (the SimConfig field names); a wrong type
    raises SimError naming the parameter, ranges are checked by ``SimConfig.validate``."""
    seed = values["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SimError(f"parameter seed must be an integer >= 0 (got {seed!r})")
    lockstep = values["lockstep"]
    if not isinstance(lockstep, bool):
        raise SimError(f"parameter lockstep must be true or false (got {lockstep!r})")
    return SimConfig(
        rate_hz=_param_float(values, "rate_hz"), dt=_param_float(values, "dt"),
        initial_state=_param_floats(values, "initial_state"),
        command_timeout=_param_float(values, "command_timeout"),
        torque_limits=_param_floats(values, "torque_limits"),
        noise_position=_param_float(values, "noise_position"),
        noise_velocity=_param_float(values, "noise_velocity"), seed=seed,
        lockstep=lockstep, lockstep_timeout=_param_float(values, "lockstep_timeout"))


@dataclass
class Plant:
    """The simulated arm stepped one period at a time (see the module docstring)."""

    model: ArmModel
    config: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        self.config.validate(self.model)
        n = self.model.n
        self.n = n
        self.active = [int(i) for i in self.model.active_index]
        self.m = len(self.active)
        self.period = self.config.period
        self.substeps = self.config.substeps()
        self.dt = self.period / self.substeps
        limits = (self.config.torque_limits if self.config.torque_limits
                  else tuple(float(self.model.torque_limits()[i]) for i in self.active))
        self.limits = tuple(float(v) for v in limits)
        self.initial = (tuple(float(v) for v in self.config.initial_state)
                        if self.config.initial_state else PAPER_X0)
        self._chain = Chain3(self.model) if n == 3 else None
        if self._chain is not None:
            # The compiled kernel loads on its first call (~0.3 s): here, not in the first
            # real-time period, where it would skip ~250 of them.
            self._chain.rk4_step(self.initial, (0.0, 0.0, 0.0), self.dt)  # type: ignore[arg-type]
        self.energy0 = float(self.model.upright_energy)
        self._rng = np.random.default_rng(self.config.seed)
        self._noisy = self.config.noise_position > 0 or self.config.noise_velocity > 0
        self._sigma = np.repeat([self.config.noise_position, self.config.noise_velocity], n)
        self.steps = 0
        self.reset()

    # -- state --------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Sim time (s) of the current state."""
        return self.steps * self.period

    @property
    def t_ns(self) -> int:
        return self.steps * round(self.period * 1e9)

    def reset(self) -> None:
        """Back to the initial state with no command (sim time keeps running forward)."""
        self.state: tuple[float, ...] = self.initial
        self.command: tuple[float, ...] | None = None
        self.command_steps = 0          # step count when the command arrived
        self.applied: tuple[float, ...] = (0.0,) * self.n
        self.watchdog_tripped = False
        self.diverged = False

    def set_state(self, position: Sequence[float], velocity: Sequence[float]) -> None:
        n = self.n
        if len(position) != n or len(velocity) != n:
            raise SimError(f"set_state needs position and velocity of {n} values each "
                           f"(got {len(position)} and {len(velocity)})")
        q = _finite_floats(position, "position")
        dq = _finite_floats(velocity, "velocity")
        # Beyond the divergence bound the first step would blow up (and the energy overflow).
        if not all(abs(v) < _DIVERGED for v in q + dq):
            raise SimError(f"set_state position and velocity must be finite with |value| < "
                           f"{_DIVERGED:g} (got {list(q)} and {list(dq)})")
        self.state = q + dq
        self.diverged = False

    def set_command(self, values: Sequence[float]) -> None:
        """Store an active-joint command (length m, finite) received now."""
        if len(values) != self.m:
            raise CommandError(f"command data must hold {self.m} values, one per active joint "
                               f"{list(self.model.active_joints)} (got {len(values)})")
        command = tuple(float(v) for v in values)
        if not all(math.isfinite(v) for v in command):
            raise CommandError(f"command data must be finite (got {list(command)})")
        self.command = command
        self.command_steps = self.steps
        if self.watchdog_tripped:
            self.watchdog_tripped = False

    def command_age(self) -> float:
        return (self.steps - self.command_steps) * self.period

    # -- stepping ----------------------------------------------------------------------
    def _torque(self) -> tuple[list[float], str | None]:
        tau = [0.0] * self.n
        warning = None
        timeout = self.config.command_timeout
        command = self.command
        if command is not None and timeout > 0 and self.command_age() > timeout:
            if not self.watchdog_tripped:
                warning = (f"watchdog: last command is {self.command_age():.3f} s old "
                           f"(command_timeout {timeout} s); applying zero torque")
                self.watchdog_tripped = True
            command = None
        if command is not None:
            for j, v, lim in zip(self.active, command, self.limits, strict=True):
                tau[j] = lim if v > lim else (-lim if v < -lim else v)
        return tau, warning

    def step(self) -> list[str]:
        """Advance one period; returns warnings to log (watchdog trip, divergence)."""
        warnings: list[str] = []
        tau, warning = self._torque()
        if warning:
            warnings.append(warning)
        self.applied = tuple(tau)
        if not self.diverged:
            state = self.state
            if self._chain is not None:
                t3 = (tau[0], tau[1], tau[2])
                for _ in range(self.substeps):
                    state = self._chain.rk4_step(state, t3, self.dt)  # type: ignore[arg-type]
            else:
                xs = np.array(state)
                full = np.array(tau)
                for _ in range(self.substeps):
                    xs = rk4_step(self.model, xs, full, self.dt)
                state = tuple(float(v) for v in xs)
            if all(math.isfinite(v) and abs(v) < _DIVERGED for v in state):
                self.state = state
            else:
                # Keep the last finite state: subscribers never see NaN.
                self.diverged = True
                warnings.append(f"the state diverged at t = {self.t + self.period:.3f} s; "
                                "holding the last finite state (reset or set_state to go on)")
        self.steps += 1
        return warnings

    def measurement(self) -> tuple[list[float], list[float]]:
        """Published (q, dq): the true state plus seeded Gaussian noise."""
        x = list(self.state)
        if self._noisy:
            noise = self._rng.normal(size=2 * self.n) * self._sigma
            x = [a + float(b) for a, b in zip(x, noise, strict=True)]
        return x[:self.n], x[self.n:]

    def energy(self) -> tuple[float, float]:
        """(E, E - E0) of the true state."""
        q = np.array(self.state[:self.n])
        dq = np.array(self.state[self.n:])
        e = float(self.model.energy(q, dq))
        return e, e - self.energy0


class LockstepGate:
    """When the lockstep sim may take its next step.

    After publishing a state the sim waits for the command computed from it, at most
    ``timeout_s`` of wall time. On a timeout it steps anyway (the watchdog decides the torque)
    and keeps stepping at the real-time ``period_s`` until commands arrive again, so a dead
    controller cannot freeze the sim and the watchdog still fires after ``command_timeout``.
    """

    def __init__(self, timeout_s: float, period_s: float) -> None:
        self.timeout = timeout_s
        self.period = period_s
        self.synced = True
        self._got = False
        self._deadline = math.inf

    def published(self, now: float) -> None:
        self._got = False
        self._deadline = now + (self.timeout if self.synced else self.period)

    def command_arrived(self) -> bool:
        """Record a command; True when this resumes lockstep after a timeout."""
        self._got = True
        resumed = not self.synced
        self.synced = True
        return resumed

    def ready(self, now: float) -> bool:
        return self._got or now >= self._deadline

    def stepping(self) -> str | None:
        """Call when taking a step; a message when this step is a lockstep timeout."""
        message = None
        if not self._got and self.synced:
            self.synced = False
            message = (f"lockstep: no command within {self.timeout} s; stepping in real time "
                       "until commands arrive again")
        self._got = False
        self._deadline = math.inf
        return message

    def wait_s(self, now: float) -> float:
        """Wall time until the deadline (for the node's fallback timer)."""
        return max(0.0, self._deadline - now)


class RealTimeSchedule:
    """Which steps are due in real-time mode: step k is due at ``start + k * period``.

    A timer callback that comes late runs every step that became due (so sim time keeps up
    with the wall clock and every state is published), at most ``max_catch_up`` at once; beyond
    that the missed steps are skipped and the schedule moves on (sim time then lags the wall
    clock by the skipped periods). ``late`` counts steps run more than a period after their due
    time, ``skipped`` the steps never run.
    """

    def __init__(self, period_s: float, max_catch_up: int = 50) -> None:
        self.period = period_s
        self.max_catch_up = max_catch_up
        self.start = math.nan
        self.late = 0
        self.skipped = 0

    def restart(self, now: float, steps: int) -> None:
        """Step ``steps`` is due now (at start-up and when leaving pause)."""
        self.start = now - steps * self.period

    def due(self, now: float, steps: int) -> int:
        """How many steps to run now, given ``steps`` already run."""
        if math.isnan(self.start):
            self.restart(now, steps)
        target = math.floor((now - self.start) / self.period + 1e-9)
        run = target - steps
        if run > self.max_catch_up:
            skip = run - self.max_catch_up
            self.skipped += skip
            self.start += skip * self.period
            run = self.max_catch_up
        if run > 1:
            self.late += run - 1
        return max(run, 0)
