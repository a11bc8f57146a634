"""The plant: the simulated arm between a controller's command and its measurement.

One :class:`PlantConfig` says how the simulated arm differs from the ideal one; the same
physics runs on one state (:class:`Plant`: ``sim_node``, ``episode.simulate``) or on a batch
with one plant per row (:class:`PlantBatch`: sweeps, the benchmark)::

    config = PlantConfig(torque_limits=(30.0, 40.0), coulomb=(0.3, 0.6, 0.2))
    plant = Plant(model, config, x0, dt=1e-3, substeps=1)
    meas = plant.measure()              # true state + measurement noise (one draw per call)
    tau = plant.actuate(command, t)     # delay, motor lag, torque noise, saturation, pulses
    ok = plant.integrate(tau)           # RK4 substeps with tau held; False once diverged
    batch = PlantBatch(model, [config, ...], x0s, dt=1e-3, substeps=1)

One control period of the plant, in this order:

* **delay**: the command reaches the motors ``delay_steps`` control periods late (zero torque
  until the first one arrives);
* **motor lag**: u_k = u_{k-1} + k (u_cmd - u_{k-1}) (``motor_lag`` k; 1 = none, > 1
  overshoots);
* **torque noise**: Gaussian, sigma ``torque_noise``, on the active joints;
* **saturation** at ``torque_limits``, whatever the controller commands;
* **perturbations**: external Gaussian torque pulses amplitude exp(-(t - t_c)^2 / (2 sigma^2))
  on any joint (the passive one too), evaluated at the start of the period;
* **integration**: ``substeps`` classical RK4 steps of ``dt`` of Lai 2011 eq. (1) with that
  torque held (zero-order hold), on the plant model: the nominal parameters with ``scale`` and
  ``settings`` applied (plant/model mismatch) and ``damping`` added to the viscous friction;
  **Coulomb friction** -f_cj tanh(dq_j / coulomb_epsilon) (the regularized -f_c sign(dq); at
  rest under a load |G_j| < f_cj the joint creeps at |dq_j| <= eps atanh(|G_j| / f_cj) instead
  of sticking) is re-evaluated at every RK4 stage. The slope f_c / eps is a stiffness: a
  regularization too narrow for RK4 at dt is refused (``ArmModel.stable_step``);
* **divergence**: a state that is not finite or has a coordinate beyond ``DIVERGED`` is never
  kept: the plant holds the last finite state and reports it.

The measurement is the true state plus Gaussian noise of ``noise_position`` (angles) and
``noise_velocity`` (rates). The noise streams are seeded: measurement noise is
``default_rng(seed)``, torque noise ``default_rng([seed, 1])``, one row per measurement /
control period, so a seeded run is reproducible, and a batch row with its own config draws
exactly what the one-state plant with that config draws.

What the plant needs of the model (:class:`PlantModel`: ``ArmModel`` today, a flexible arm's
model later): the state size, its RK4 step, the stable-step rule and the same model with other
parameters. Three-link rigid chains take the closed-form kernels of :mod:`arm_model.fast3`
(compiled with numba when installed, the same equations in plain Python / numpy otherwise):
on Python floats for one state, ``fast3.rollout`` / ``rollout_rows`` for batches.
"""

from __future__ import annotations

import math
import numbers
import operator
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import fast3
from ._typing import Array
from .errors import PlantError
from .model import ArmModel
from .parameters import ArmParameters

#: |coordinate| beyond this (or NaN / inf): the integration has blown up
DIVERGED = 1e6
#: noise rows drawn at a time (the streams do not depend on it)
_NOISE_BLOCK = 1000
#: a pulse is evaluated within this many sigmas of its centre (exp(-32) ~ 1e-14)
_PULSE_WINDOW = 8.0

Pulse = tuple[int, float, float, float]
State = tuple[float, ...]


class PlantModel(Protocol):
    """What the plant asks of a model (``ArmModel`` answers it for rigid arms).

    The state is the model's: ``state_size`` coordinates, positions first, then their rates
    (rigid: [q, dq], 2N; a flexible arm: [q_r, q_f, dq_r, dq_f]); torques are N joint
    torques. ``rk4_step(x, tau, dt, external=True)`` advances batched states with tau held
    (external torques allowed on passive joints); ``stable_step(damping)`` is the largest
    stable RK4 step for an extra linear joint damping (a flexible arm's rule also bounds it by
    its highest modal frequency); ``with_parameters`` is the same kind of model with other
    parameters (the mismatch). Only the 3-link rigid arm has the compiled float path.
    """

    params: ArmParameters
    n: int                              # joints: the length of a torque vector
    active_index: NDArray[np.int_]      # the actuated joints (0-based)

    @property
    def state_size(self) -> int: ...

    def rk4_step(self, x: ArrayLike, tau: ArrayLike, dt: float, *,
                 external: bool = False) -> Array: ...

    def stable_step(self, damping: ArrayLike) -> float: ...

    def mass_matrix(self, q: ArrayLike) -> Array: ...

    def energy(self, q: ArrayLike, dq: ArrayLike) -> Array: ...

    def with_parameters(self, params: ArmParameters) -> Any: ...


def _finite(value: Any) -> bool:
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(float(value)))


def _integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


@dataclass(frozen=True)
class PlantConfig:
    """How the simulated arm, its motors and sensors differ from the nominal model.

    Every field's unit and allowed range; the defaults are the ideal plant (``validate``
    raises :class:`~arm_model.PlantError` naming the field and its range).
    """

    #: every mass and inertia of the plant times this factor; (0, inf)
    scale: float = 1.0
    #: single parameter settings applied after ``scale``, e.g. (("links.2.mass", 6.25),)
    #: (keys of ``ArmParameters.with_setting``, SI units)
    settings: tuple[tuple[str, float], ...] = ()
    #: saturation per active joint, N m, each in (0, inf]; None = none
    torque_limits: tuple[float, ...] | None = None
    #: Gaussian measurement noise sigma on the angles, rad, [0, inf)
    noise_position: float = 0.0
    #: Gaussian measurement noise sigma on the joint rates, rad/s, [0, inf)
    noise_velocity: float = 0.0
    #: seed of the noise streams, integer [0, inf)
    seed: int = 0
    #: command delay, whole control periods, integer [0, inf)
    delay_steps: int = 0
    #: viscous damping added to the model's own, N m s/rad per joint, each [0, inf); None = 0
    damping: tuple[float, ...] | None = None
    #: Coulomb friction level f_c per joint, N m, each [0, inf); None = none
    coulomb: tuple[float, ...] | None = None
    #: tanh regularization width of the Coulomb friction, rad/s, (0, inf)
    coulomb_epsilon: float = 0.05
    #: Gaussian torque noise sigma on the active joints (before saturation), N m, [0, inf)
    torque_noise: float = 0.0
    #: motor lag k of u_k = u_{k-1} + k (u_cmd - u_{k-1}), (0, 2]; 1 = none
    motor_lag: float = 1.0
    #: external torque pulses (joint 1..N, centre t_c s, sigma s > 0, amplitude N m)
    perturbations: tuple[Pulse, ...] = ()

    # -- checks -------------------------------------------------------------------------
    def validate(self, model: PlantModel) -> None:
        """PlantError naming the first field out of its range for this model."""
        n = model.n
        m = len(model.active_index)
        if not (_finite(self.scale) and self.scale > 0):
            raise PlantError(f"scale must be finite and in (0, inf) (got {self.scale!r})")
        if not isinstance(self.settings, tuple) or not all(
                isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str)
                and _finite(item[1]) for item in self.settings):
            raise PlantError(f"settings must be (name, finite number) pairs such as "
                             f"('links.2.mass', 6.25) (got {self.settings!r})")
        if self.torque_limits is not None and (
                len(self.torque_limits) != m or not all(
                    isinstance(v, numbers.Real) and not isinstance(v, bool) and v > 0
                    and not math.isnan(v) for v in self.torque_limits)):
            raise PlantError(f"torque_limits must be {m} values in (0, inf] N m, one per "
                             f"active joint {[int(j) + 1 for j in model.active_index]} "
                             f"(got {list(self.torque_limits)})")
        for name in ("noise_position", "noise_velocity", "torque_noise"):
            value = getattr(self, name)
            unit = {"noise_position": "rad", "noise_velocity": "rad/s"}.get(name, "N m")
            if not (_finite(value) and value >= 0):
                raise PlantError(f"{name} must be a finite sigma in [0, inf) {unit} "
                                 f"(got {value!r})")
        if not (_integer(self.seed) and self.seed >= 0):
            raise PlantError(f"seed must be an integer in [0, inf) (got {self.seed!r})")
        if not (_integer(self.delay_steps) and self.delay_steps >= 0):
            raise PlantError(f"delay_steps must be an integer in [0, inf) control periods "
                             f"(got {self.delay_steps!r})")
        for name, unit in (("damping", "N m s/rad"), ("coulomb", "N m")):
            values = getattr(self, name)
            if values is not None and (len(values) != n or not all(
                    _finite(v) and v >= 0 for v in values)):
                raise PlantError(f"{name} must be {n} finite values in [0, inf) {unit}, one "
                                 f"per joint (got {list(values)})")
        if not (_finite(self.coulomb_epsilon) and self.coulomb_epsilon > 0):
            raise PlantError(f"coulomb_epsilon must be finite and in (0, inf) rad/s "
                             f"(got {self.coulomb_epsilon!r})")
        if self.has_coulomb and not (isinstance(model, ArmModel) and n == 3):
            raise PlantError(f"coulomb friction needs the 3-link rigid plant (model has {n} "
                             "links)")
        if not (_finite(self.motor_lag) and 0 < self.motor_lag <= 2):
            raise PlantError(f"motor_lag must be in (0, 2] (got {self.motor_lag!r})")
        for pulse in self.perturbations:
            if not isinstance(pulse, tuple | list) or len(pulse) != 4:
                raise PlantError(f"perturbations: each pulse is (joint, t_c, sigma, "
                                 f"amplitude) (got {pulse!r})")
            joint, centre, sigma, amplitude = pulse
            if not (_integer(joint) and 1 <= joint <= n):
                raise PlantError(f"perturbations: joint must be a 1-based joint number in "
                                 f"[1, {n}] (got {joint!r})")
            if not (_finite(centre) and _finite(amplitude) and _finite(sigma) and sigma > 0):
                raise PlantError(f"perturbations: t_c (s) and amplitude (N m) must be finite "
                                 f"and sigma in (0, inf) s (got {pulse!r})")

    def check_step(self, model: PlantModel, dt: float) -> None:
        """Refuse an RK4 step dt the model (with this plant's friction) cannot take stably:
        the model's own rule (``stable_step``), with the Coulomb regularization's slope
        f_c / eps as a joint damping (too narrow an eps is too stiff for RK4 at dt)."""
        slopes = (np.asarray(self.coulomb, dtype=float) / self.coulomb_epsilon
                  if self.has_coulomb else np.zeros(model.n))
        largest = model.stable_step(slopes)
        if dt <= largest:
            return
        if self.has_coulomb and dt <= model.stable_step(np.zeros(model.n)):
            needed = self.coulomb_epsilon * dt / largest
            raise PlantError(f"coulomb_epsilon {self.coulomb_epsilon} rad/s is too small for "
                             f"RK4 at dt={dt} with coulomb={list(self.coulomb or ())}: use "
                             f"coulomb_epsilon >= {needed:.3g} or a smaller dt")
        raise PlantError(f"dt = {dt} s is beyond the largest stable RK4 step of this plant, "
                         f"{largest:.3g} s: use a smaller dt")

    # -- derived ------------------------------------------------------------------------
    def plant_model(self, model: PlantModel) -> Any:
        """The simulated arm: the nominal parameters scaled, with the single settings applied
        and ``damping`` added to the viscous friction."""
        params = model.params
        if self.scale != 1.0:
            params = params.scaled(self.scale)
        for key, value in self.settings:
            params = params.with_setting(key, value)
        if self.damping is not None and any(v != 0 for v in self.damping):
            base = np.zeros(model.n) if params.friction is None else np.asarray(params.friction)
            params = params.with_changes(friction=tuple(
                float(v) for v in base + np.asarray(self.damping, dtype=float)))
        return model.with_parameters(params)

    def limit_array(self, m: int) -> Array:
        """Saturation per active joint (inf where there is none)."""
        if self.torque_limits is None:
            return np.full(m, np.inf)
        return np.asarray(self.torque_limits, dtype=float)

    def noise_sigma(self, size: int) -> Array:
        """Measurement noise sigma per state coordinate (positions first, then rates)."""
        return np.repeat([self.noise_position, self.noise_velocity], size // 2)

    def coulomb_row(self, n: int) -> Array:
        """(f_c1, .., f_cN, 1 / eps): the friction row of ``fast3.rollout_rows``."""
        values = np.zeros(n) if self.coulomb is None else np.asarray(self.coulomb, float)
        return np.append(values, 1.0 / self.coulomb_epsilon)

    @property
    def has_coulomb(self) -> bool:
        return self.coulomb is not None and any(v != 0 for v in self.coulomb)

    @property
    def noisy(self) -> bool:
        return self.noise_position > 0 or self.noise_velocity > 0

    def measurement_rng(self) -> np.random.Generator:
        """The measurement-noise stream."""
        return np.random.default_rng(self.seed)

    def torque_noise_rng(self) -> np.random.Generator:
        """The torque-noise stream (independent of the measurement noise of ``seed``)."""
        return np.random.default_rng([self.seed, 1])

    def summary(self) -> dict[str, Any]:
        """The fields as JSON-ready values (the summaries' ``plant`` key)."""
        return {**asdict(self), "settings": dict(self.settings)}


# -- shared checks --------------------------------------------------------------------------
def integration_substeps(period: float, dt: float, period_name: str = "the control period"
                         ) -> int:
    """RK4 steps of dt per control period; PlantError unless dt > 0 divides the period into
    whole steps (``period_name`` names the period in the message)."""
    ratio = period / dt if _finite(dt) and dt > 0 and _finite(period) else math.nan
    if not (math.isfinite(ratio) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6):
        raise PlantError(f"dt must be > 0 and divide {period_name} = {period} s into whole "
                         f"RK4 steps (got dt = {dt})")
    return round(ratio)


def check_state(values: Sequence[float] | Array, size: int, name: str = "state") -> State:
    """A state as a tuple of floats: ``size`` values, each finite with |value| < DIVERGED
    (beyond the divergence bound the first step would blow up); PlantError naming ``name``."""
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise PlantError(f"{name} must be a list of {size} numbers (got {values!r})") from exc
    half = size // 2
    if len(out) != size:
        raise PlantError(f"{name} must hold {size} values [q1..q{half}, dq1..dq{half}] "
                         f"(got {len(out)})")
    if not all(math.isfinite(v) and abs(v) < DIVERGED for v in out):
        raise PlantError(f"{name} must be finite, every |value| < {DIVERGED:g} "
                         f"(got {list(out)})")
    return out


def _gaussian_rows(rng: np.random.Generator, sigma: Array | float, width: int
                   ) -> Callable[[], list[float]]:
    """A seeded N(0, sigma^2) stream, one row of ``width`` per call, drawn in blocks (the
    values do not depend on the block size: numpy's generators fill arrays in order)."""
    def rows() -> Iterator[list[float]]:
        while True:
            yield from (rng.normal(size=(_NOISE_BLOCK, width)) * sigma).tolist()

    return rows().__next__


def _pulse_torques(pulses: Sequence[Pulse], t: float, tau: Sequence[float]) -> State:
    """tau plus the pulses live at t, added in order (np.exp: the batch's arithmetic)."""
    out = list(tau)
    for joint, centre, sigma, amplitude in pulses:
        z = (t - centre) / sigma
        if -_PULSE_WINDOW < z < _PULSE_WINDOW:
            out[joint - 1] += amplitude * float(np.exp(-0.5 * (z * z)))
    return tuple(out)


# -- one state ------------------------------------------------------------------------------
class Plant:
    """One simulated arm stepped one control period at a time (module docstring).

    ``state`` (tuple of floats) is the true state, ``applied`` the full torque of the last
    :meth:`step`, ``diverged`` whether the state left the bound (it is then held; ``reset``
    or ``set_state`` to go on). ``measure()``, ``actuate(command, t)`` and ``integrate(tau)``
    are plain functions bound at construction to the options in use, so a period costs what
    those options cost:

    * ``measure()``: the measured state, a list: the true state plus this call's row of
      measurement noise;
    * ``actuate(command, t)``: the full torque the motors apply in the period starting at t
      for the active-joint command (delay, lag, torque noise, saturation, pulses);
    * ``integrate(tau)``: the period's RK4 substeps with tau held; False (the state held)
      once the state diverged.
    """

    measure: Callable[[], list[float]]
    actuate: Callable[[Sequence[float], float], State]
    integrate: Callable[[Sequence[float]], bool]

    def __init__(self, model: PlantModel, config: PlantConfig, state: Sequence[float],
                 dt: float, substeps: int = 1) -> None:
        config.validate(model)
        if not (_finite(dt) and dt > 0):
            raise PlantError(f"dt must be finite and in (0, inf) s (got {dt!r})")
        if not (_integer(substeps) and substeps >= 1):
            raise PlantError(f"substeps must be an integer in [1, inf) (got {substeps!r})")
        self.config = config
        self.model = config.plant_model(model)
        config.check_step(self.model, dt)
        self.dt, self.substeps = float(dt), int(substeps)
        self.n = model.n
        self.size = self.model.state_size
        self.active = [int(i) for i in model.active_index]
        self.m = len(self.active)
        self.limits: State = tuple(config.limit_array(self.m).tolist())
        self._torque_noise = (
            _gaussian_rows(config.torque_noise_rng(), config.torque_noise, self.m)
            if config.torque_noise > 0 else None)
        self._pending: deque[Sequence[float]] = deque()
        self._lagged = [[0.0] * self.m]         # the motor's last output (a cell)
        self.measure = self._sensor()
        self.actuate = self._actuator()
        self.integrate = self._integrator()
        self.reset(state)

    # -- state --------------------------------------------------------------------------
    def reset(self, state: Sequence[float]) -> None:
        """Start again from ``state``: no torque applied, the delay line and the motor lag
        empty (the noise streams run on)."""
        self.state: State = check_state(state, self.size)
        self.applied: State = (0.0,) * self.n
        self.diverged = False
        self._pending.clear()
        self._pending.extend([(0.0,) * self.m] * self.config.delay_steps)
        self._lagged[0] = [0.0] * self.m

    def set_state(self, state: Sequence[float]) -> None:
        """Move the arm to ``state`` (the actuators keep their memory)."""
        self.state = check_state(state, self.size)
        self.diverged = False

    def step(self, command: Sequence[float], t: float) -> bool:
        """One control period from the active-joint ``command`` at time t: ``actuate`` (kept
        in ``applied``), then ``integrate``; False when the state diverged (it is held)."""
        tau = self.actuate(command, t)
        self.applied = tau
        return self.integrate(tau)

    def energy(self) -> float:
        """E of the true state on the plant model (Lai 2011 eq. (2))."""
        half = self.size // 2
        return float(self.model.energy(np.array(self.state[:half]),
                                       np.array(self.state[half:])))

    # -- the period, bound to the options --------------------------------------------------
    def _sensor(self) -> Callable[[], list[float]]:
        if not self.config.noisy:
            return lambda: list(self.state)
        noise = _gaussian_rows(self.config.measurement_rng(),
                               self.config.noise_sigma(self.size), self.size)
        add = operator.add
        return lambda: list(map(add, self.state, noise()))

    def _actuator(self) -> Callable[[Sequence[float], float], State]:
        n, m, active = self.n, self.m, self.active
        limits = self.limits
        delay = self.config.delay_steps
        pending = self._pending
        lag = self.config.motor_lag
        lagged = self._lagged if lag != 1.0 else None
        noise = self._torque_noise
        add = operator.add
        pulses = self.config.perturbations
        if active == [0, 2] and n == 3:     # the Lai arm (joint 2 passive): no generic scatter
            lim1, lim3 = limits

            def saturate(u: Sequence[float], t: float = 0.0) -> State:
                v, w = u
                return (lim1 if v > lim1 else (-lim1 if v < -lim1 else v), 0.0,
                        lim3 if w > lim3 else (-lim3 if w < -lim3 else w))
        else:
            def saturate(u: Sequence[float], t: float = 0.0) -> State:
                full = [0.0] * n
                for j in range(m):
                    v, lim = u[j], limits[j]
                    full[active[j]] = lim if v > lim else (-lim if v < -lim else v)
                return tuple(full)

        if not (delay or lagged is not None or noise is not None or pulses):
            return saturate

        def actuate(command: Sequence[float], t: float) -> State:
            if delay:
                pending.append(command)
                command = pending.popleft()
            if lagged is not None:      # motor lag, then torque noise (before saturation)
                u = lagged[0]
                command = lagged[0] = [u[j] + lag * (command[j] - u[j]) for j in range(m)]
            if noise is not None:
                command = list(map(add, command, noise()))
            tau = saturate(command, t)
            return _pulse_torques(pulses, t, tau) if pulses else tau

        return actuate

    def _integrator(self) -> Callable[[Sequence[float]], bool]:
        model, dt, substeps = self.model, self.dt, self.substeps
        if isinstance(model, ArmModel) and model.n == 3:
            config = self.config
            period = fast3.make_period_step(fast3.Coefficients3.from_model(model),
                                            config.coulomb if config.has_coulomb else None,
                                            config.coulomb_epsilon)
            # Load the compiled kernel (numba cache, ~0.3 s) now, not in the first period.
            period(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, dt, substeps, DIVERGED)

            def integrate(tau: Sequence[float]) -> bool:
                if self.diverged:
                    return False
                t1, t2, t3 = tau
                # NaN throughout when the state left the bound (the kernel's test)
                state = period(*self.state, t1, t2, t3, dt, substeps, DIVERGED)
                if state[0] == state[0]:
                    self.state = state
                    return True
                self.diverged = True        # keep the last finite state: nobody sees NaN
                return False
        else:
            isfinite = math.isfinite

            def integrate(tau: Sequence[float]) -> bool:
                if self.diverged:
                    return False
                xs = np.array(self.state)
                full = np.array(tau)
                for _ in range(substeps):
                    xs = model.rk4_step(xs, full, dt, external=True)
                state = tuple(xs.tolist())
                # Finite (the sum catches NaN and inf), every |coordinate| < DIVERGED.
                if isfinite(sum(state)) and max(state) < DIVERGED and min(state) > -DIVERGED:
                    self.state = state
                    return True
                self.diverged = True
                return False

        return integrate


# -- a batch, one plant per row -------------------------------------------------------------
class PlantBatch:
    """B simulated arms in lock step, each row with its own :class:`PlantConfig` (or one
    shared by all rows). Per control period::

        meas = batch.measure(k)                 # (B, S): x + measurement noise
        applied = batch.actuate(k, command)     # (B, m): delay, lag, noise, saturation
        x_new = batch.integrate(t, applied)     # (B, S): pulses, RK4 substeps (unchecked)
        batch.accept(x_new)                     # divergence: such rows are frozen

    Rows that diverged get zero torque and keep their last finite state. With one shared
    config the measurement and torque noise come from one stream for the whole batch
    (``default_rng(seed)``, drawn per period); with per-row configs every row draws from its
    own streams, the same as the one-state :class:`Plant` with that config.
    """

    def __init__(self, model: PlantModel, config: PlantConfig | Sequence[PlantConfig],
                 x0: Array, dt: float, substeps: int = 1) -> None:
        n = model.n
        m = len(model.active_index)
        size = model.state_size
        x = np.array(x0, dtype=float, copy=True)
        if x.ndim != 2 or x.shape[1] != size or not np.all(np.isfinite(x)):
            raise PlantError(f"x0 must be a finite (B, {size}) array (got shape {x.shape})")
        batch = x.shape[0]
        self.shared = isinstance(config, PlantConfig)
        configs = [config] * batch if isinstance(config, PlantConfig) else list(config)
        if len(configs) != batch:
            raise PlantError(f"plant: one PlantConfig per row ({batch}) or one for all (got "
                             f"{len(configs)})")
        if not (_finite(dt) and dt > 0):
            raise PlantError(f"dt must be finite and in (0, inf) s (got {dt!r})")
        if not (_integer(substeps) and substeps >= 1):
            raise PlantError(f"substeps must be an integer in [1, inf) (got {substeps!r})")
        for c in dict.fromkeys(configs[:1] if self.shared else configs):
            c.validate(model)
        self.configs = configs
        self.n, self.m, self.size = n, m, size
        self.active = np.asarray(model.active_index)
        self.dt, self.substeps = float(dt), int(substeps)
        # One plant model per distinct (scale, settings, damping); rows point at them.
        keys = [(c.scale, c.settings, c.damping) for c in configs]
        index_of = {key: i for i, key in enumerate(dict.fromkeys(keys))}
        first_row = {key: row for row, key in reversed(list(enumerate(keys)))}
        self.models = [configs[first_row[key]].plant_model(model) for key in index_of]
        self.model_of_row = np.array([index_of[key] for key in keys], dtype=np.int64)
        checked: set[tuple[Any, ...]] = set()
        for c, index in zip(configs, self.model_of_row.tolist(), strict=True):
            friction = (c.coulomb, c.coulomb_epsilon) if c.has_coulomb else None
            if (friction, index) not in checked:
                c.check_step(self.models[index], dt)
                checked.add((friction, index))
        self.limits = np.array([c.limit_array(m) for c in configs]).reshape(batch, m)
        any_coulomb = any(c.has_coulomb for c in configs)
        rigid3 = n == 3 and all(isinstance(mm, ArmModel) for mm in self.models)
        # The shared single-model kernel is the one sweeps have always used (bitwise).
        self.rows_kernel = rigid3 and (len(self.models) > 1 or any_coulomb)
        self.chain3 = (fast3.Coefficients3.from_model(self.models[0])
                       if rigid3 and not self.rows_kernel else None)
        if self.rows_kernel:
            table = np.array([tuple(fast3.Coefficients3.from_model(mm)) for mm in self.models])
            self.coefficients = table[self.model_of_row]
            self.coulomb = np.array([c.coulomb_row(n) for c in configs])
        self.sigma = np.array([c.noise_sigma(size) for c in configs]).reshape(batch, size)
        self.torque_sigma = np.array([c.torque_noise for c in configs], dtype=float)
        self.lag = np.array([c.motor_lag for c in configs], dtype=float)
        self.delay = np.array([c.delay_steps for c in configs], dtype=np.int64)
        pulses = [(row, *pulse) for row, c in enumerate(configs) for pulse in c.perturbations]
        self.pulses = np.array(pulses, dtype=float).reshape(-1, 5)
        self._rng = configs[0].measurement_rng() if configs else np.random.default_rng(0)
        self._row_streams: dict[tuple[str, int], np.random.Generator] = {}
        self._blocks: dict[str, tuple[int, Array]] = {}
        self._meas_rows = np.flatnonzero(np.any(self.sigma > 0, axis=1))
        self._torque_rows = np.flatnonzero(self.torque_sigma > 0)
        # actuator memory: a ring of the last max_delay + 1 commands, the lagged commands
        self._max_delay = int(self.delay.max()) if batch else 0
        self._ring = np.zeros((self._max_delay + 1, batch, m))
        self._row_index = np.arange(batch)
        self._lag_rows = (self.lag != 1.0)[:, None]
        self._lagged_any = bool(np.any(self._lag_rows))
        self._u = np.zeros((batch, m))
        self._tau = np.zeros((batch, n))
        self.x: Array = x
        self.diverged = np.zeros(batch, dtype=bool)

    # -- noise ----------------------------------------------------------------------------
    def _stream(self, kind: str, row: int) -> np.random.Generator:
        key = (kind, row)
        if key not in self._row_streams:
            c = self.configs[row]
            self._row_streams[key] = (c.measurement_rng() if kind == "meas"
                                      else c.torque_noise_rng())
        return self._row_streams[key]

    def _draw(self, kind: str, k: int, rows: NDArray[np.int64], width: int) -> Array:
        """Per-row streams drawn in blocks of control periods, so that row i sees the same
        draws as the one-state plant with its config."""
        start, block = self._blocks.get(kind, (-1, np.empty(0)))
        if start < 0 or k >= start + _NOISE_BLOCK:
            start = k - k % _NOISE_BLOCK
            block = np.stack([self._stream(kind, i).normal(size=(_NOISE_BLOCK, width))
                              for i in rows.tolist()])
            self._blocks[kind] = (start, block)
        return block[:, k - start]

    def measure(self, k: int) -> Array:
        """The measured states of control period k: x + measurement noise."""
        rows = self._meas_rows
        if rows.size == 0:
            return self.x
        if self.shared:       # one stream for the whole batch (the sweep's behaviour)
            return self.x + self._rng.normal(size=self.x.shape) * self.sigma
        noise = np.zeros(self.x.shape)
        noise[rows] = self._draw("meas", k, rows, self.size) * self.sigma[rows]
        return self.x + noise

    def _torque_noise(self, k: int) -> Array | None:
        rows = self._torque_rows
        if rows.size == 0:
            return None
        shape = (self.x.shape[0], self.m)
        if self.shared:
            return self._rng.normal(size=shape) * self.torque_sigma[:, None]
        out = np.zeros(shape)
        out[rows] = self._draw("torque", k, rows, self.m) * self.torque_sigma[rows, None]
        return out

    # -- the period ---------------------------------------------------------------------
    def actuate(self, k: int, command: Array) -> Array:
        """(B, m) torques the motors apply in control period k for the (B, m) commands:
        delay, motor lag, torque noise, saturation; zero on diverged rows."""
        if self._max_delay:
            ring = self._ring
            ring[k % (self._max_delay + 1)] = command
            command = ring[(k - self.delay) % (self._max_delay + 1), self._row_index]
            command = np.where((self.delay <= k)[:, None], command, 0.0)
        if self._lagged_any:      # rows with k = 1 keep the command exactly
            self._u = np.where(self._lag_rows,
                               self._u + self.lag[:, None] * (command - self._u), command)
            command = self._u
        noise = self._torque_noise(k)
        if noise is not None:
            command = command + noise
        applied = np.clip(command, -self.limits, self.limits)
        applied[self.diverged] = 0.0
        return applied

    def _add_pulses(self, t: float, tau: Array) -> None:
        z = (t - self.pulses[:, 2]) / self.pulses[:, 3]
        live = np.abs(z) < _PULSE_WINDOW
        if np.any(live):
            rows = self.pulses[live, 0].astype(np.int64)
            joints = self.pulses[live, 1].astype(np.int64) - 1
            np.add.at(tau, (rows, joints), self.pulses[live, 4] * np.exp(-0.5 * z[live] ** 2))

    def integrate(self, t: float, applied: Array) -> Array:
        """The states after the period starting at t with the active torques ``applied``
        held (plus the pulses live at t): RK4 substeps of every row on its plant model.
        Not yet checked for divergence (:meth:`accept`)."""
        tau = self._tau
        tau[:, self.active] = applied
        if self.pulses.size:
            self._add_pulses(t, tau)
        x, dt, substeps = self.x, self.dt, self.substeps
        if self.rows_kernel:
            out = fast3.rollout_rows(self.coefficients, self.coulomb, x, tau, dt, substeps)
        elif self.chain3 is not None:
            out = fast3.rollout(self.chain3, x, tau, dt, substeps)
        elif len(self.models) == 1:
            out = x
            for _ in range(substeps):
                out = self.models[0].rk4_step(out, tau, dt, external=True)
        else:
            out = np.empty_like(x)
            for index, mm in enumerate(self.models):
                rows = self.model_of_row == index
                part, torque = x[rows], tau[rows]
                for _ in range(substeps):
                    part = mm.rk4_step(part, torque, dt, external=True)
                out[rows] = part
        if self.pulses.size:
            tau[:] = 0.0        # the pulses were added on top of the scattered torques
        return np.asarray(out)

    def accept(self, x_new: Array) -> None:
        """Take the new states; rows that left the bound (not finite, or a coordinate
        beyond DIVERGED) are marked diverged and keep their last finite state."""
        bad = ~np.all(np.isfinite(x_new) & (np.abs(x_new) < DIVERGED), axis=1)
        if np.any(bad | self.diverged):
            self.diverged |= bad
            x_new[self.diverged] = self.x[self.diverged]     # no NaN reaches the next step
        self.x = x_new
