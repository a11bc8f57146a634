"""What sim_node does besides translating messages, without ROS: the arm it steps (command
checks, watchdog, sim time), the lockstep gate and the real-time schedule.

The physics is arm_model's plant (``arm_model.plant.Plant``); this module decides which
command it gets and when it steps::

    arm = SimulatedArm(model, plant_config, settings)   # arm_sim.parameters
    arm.set_command(values)          # CommandError (a ValueError) if malformed: never applied
    warnings = arm.step()            # one period: watchdog, then the plant (delay, lag, noise,
                                     # saturation, pulses, RK4 substeps, divergence)
    q, dq = arm.measurement()        # true state + the plant's seeded measurement noise
    arm.plant.applied                # full torque vector of the last step (0 on passive joints)

Time is counted in whole steps (``t = steps * period``) so sim time has no round-off drift and
two runs with the same inputs are bit-identical. Command ages are measured in sim time: in
real-time mode sim time follows the wall clock, in lockstep it is the only clock there is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from arm_model import ArmModel
from arm_model.plant import Plant, PlantConfig, check_state

from arm_sim.errors import CommandError, SimError
from arm_sim.parameters import SimSettings


class SimulatedArm:
    """The plant stepped one period at a time with the latest valid command (module docstring)."""

    def __init__(self, model: ArmModel, config: PlantConfig, settings: SimSettings) -> None:
        self.model = model
        self.settings = settings
        self.plant = Plant(model, config, settings.initial_state, settings.dt,
                           settings.substeps)
        self.n = model.n
        self.m = len(model.active_joints)
        self.period = settings.period
        self.timeout = settings.command_timeout
        self.initial = settings.initial_state
        self.energy0 = float(self.plant.model.upright_energy)
        self._zero = (0.0,) * self.m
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
        self.plant.reset(self.initial)
        self.command: tuple[float, ...] | None = None
        self.command_steps = 0          # step count when the command arrived
        self.watchdog_tripped = False

    def set_state(self, position: Sequence[float], velocity: Sequence[float]) -> None:
        n = self.n
        if len(position) != n or len(velocity) != n:
            raise SimError(f"set_state needs position and velocity of {n} values each "
                           f"(got {len(position)} and {len(velocity)})")
        try:
            state = check_state([*position, *velocity], 2 * n, "set_state position and velocity")
        except ValueError as exc:
            raise SimError(str(exc)) from exc
        self.plant.set_state(state)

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
        self.watchdog_tripped = False

    def command_age(self) -> float:
        return (self.steps - self.command_steps) * self.period

    # -- stepping ----------------------------------------------------------------------
    def step(self) -> list[str]:
        """Advance one period; returns warnings to log (watchdog trip, divergence)."""
        warnings: list[str] = []
        command = self.command
        timeout = self.timeout
        if command is not None and timeout > 0 and self.command_age() > timeout:
            if not self.watchdog_tripped:
                warnings.append(f"watchdog: last command is {self.command_age():.3f} s old "
                                f"(command_timeout {timeout} s); applying zero torque")
                self.watchdog_tripped = True
            command = None
        plant = self.plant
        held = plant.diverged
        if not plant.step(self._zero if command is None else command, self.t) and not held:
            warnings.append(f"the state diverged at t = {self.t + self.period:.3f} s; "
                            "holding the last finite state (reset or set_state to go on)")
        self.steps += 1
        return warnings

    def measurement(self) -> tuple[list[float], list[float]]:
        """Published (q, dq): the true state plus the plant's measurement noise."""
        x = self.plant.measure()
        return x[:self.n], x[self.n:]

    def energy(self) -> tuple[float, float]:
        """(E, E - E0) of the true state on the plant model (Lai 2011 eqs. (2), (5))."""
        e = self.plant.energy()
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
