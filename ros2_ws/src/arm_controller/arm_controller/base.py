"""The controller interface and registry: controllers plug in by name.

A controller is constructed from a model and a parameter mapping, and is then driven by
``reset()`` and ``compute(t, q, dq)``, which returns the torques of the *active* joints (in
``model.active_joints`` order), already saturated at the limits it was given::

    ctrl = make_controller("lai2011", model, {"eta1": 0.058}, torque_limits=[30, 40])
    ctrl.reset()
    tau_active = ctrl.compute(t, q, dq)
    ctrl.status()          # ControllerStatus: mode, energy, V1, V2, saturation, ...
    ctrl.transitions       # every mode change: time, from, to, condition, E - E0

Controllers come by name from the entry-point group ``arm_controller.controllers`` (``name =
module:Class``; the built-ins and any installed package, see examples/my_controller) or from
``@register_controller("name")`` on a ``Controller`` subclass in this process (tests).

Conventions the episode, sweep and bag report rely on: the mode name ``"balance"`` means the
balancing (catch) law is active; a run counts as balanced when the last mode is ``"balance"``
and the final state is in the Lai 2011 balance region (eq. (8)). Sweeps call
``Controller.batch_law()``: a controller that returns a vectorized :class:`BatchLaw` runs all
trajectories at once; otherwise (the default, ``None``) :func:`make_batch_law` falls back to a
:class:`LoopBatchLaw` that drives one controller instance per trajectory.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import numpy as np
from arm_model import ArmModel
from numpy.typing import NDArray

Array = NDArray[np.float64]


class ControllerError(ValueError):
    """Bad controller name, parameter name or value (the message names it and its range)."""


@dataclass(frozen=True)
class Transition:
    """One mode change."""

    time: float
    from_mode: str
    to_mode: str
    condition: str
    energy_error: float


@dataclass
class ControllerStatus:
    """What a controller reports each tick (mirrors arm_interfaces/msg/ControllerStatus)."""

    controller: str
    mode: str
    last_transition: str = ""
    energy: float = float("nan")
    energy_error: float = float("nan")
    v1: float = float("nan")
    v2: float = float("nan")
    saturated: tuple[bool, ...] = ()
    extras: dict[str, float] = field(default_factory=dict)


class Controller(ABC):
    """Base class: parameter handling, saturation bookkeeping and the transition log."""

    name: ClassVar[str] = ""
    #: parameter name -> default value; subclasses extend it.
    defaults: ClassVar[Mapping[str, Any]] = {}
    #: a swing-up law (the benchmark leaderboard scores every one); False for laws of
    #: another task, e.g. vibration damping of a flexible arm (arm_controller.vibration_lqr)
    swing_up: ClassVar[bool] = True
    #: needs the measured modal state of a flexible arm (``measure_elastic(q_f, dq_f)``
    #: before ``compute``; see arm_controller.vibration_lqr)
    uses_elastic_state: ClassVar[bool] = False

    def __init__(self, model: ArmModel, params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        self.model = model
        unknown = sorted(set(params or {}) - set(self.defaults))
        if unknown:
            raise ControllerError(f"unknown parameter(s) {unknown} for controller "
                                  f"{self.name!r}; known: {sorted(self.defaults)}")
        self.params: dict[str, Any] = {**self.defaults, **(params or {})}
        m = len(model.active_joints)
        if torque_limits is None:
            self.limits = np.full(m, np.inf)
        else:
            limits = np.asarray(torque_limits, dtype=float)
            if limits.shape != (m,) or np.any(np.isnan(limits)) or np.any(limits <= 0):
                raise ControllerError(f"torque_limits must be {m} positive values, one per "
                                      f"active joint {list(model.active_joints)} (got "
                                      f"{list(np.atleast_1d(limits))})")
            self.limits = limits
        self.transitions: list[Transition] = []
        self.steps = 0
        self.saturated_steps = np.zeros(m, dtype=int)

    def parameters(self) -> dict[str, Any]:
        return dict(self.params)

    def reset(self) -> None:
        self.transitions.clear()
        self.steps = 0
        self.saturated_steps[:] = 0

    def saturate(self, tau_active: Array) -> Array:
        """Clip at the limits and count saturated steps per joint."""
        clipped = np.clip(tau_active, -self.limits, self.limits)
        self.steps += 1
        self.saturated_steps += clipped != tau_active
        return clipped

    @property
    def saturated_fraction(self) -> Array:
        return self.saturated_steps / max(self.steps, 1)

    @abstractmethod
    def compute(self, t: float, q: Array, dq: Array) -> Array:
        """Active-joint torques for the measured state at time t."""

    def compute_fast(self, t: float, q: Sequence[float], dq: Sequence[float]
                     ) -> Sequence[float]:
        """compute() on plain float sequences (the episode's hot path). Override it to skip
        the array round trip; the default wraps compute()."""
        return self.compute(t, np.asarray(q, dtype=float),
                            np.asarray(dq, dtype=float)).tolist()

    @abstractmethod
    def status(self) -> ControllerStatus:
        """Diagnostics of the last compute()."""

    def batch_law(self) -> BatchLaw | None:
        """A vectorized version of this controller for sweeps, or None (loop fallback)."""
        return None


class BatchLaw(ABC):
    """A controller law over B trajectories at once, with per-trajectory mode bookkeeping.

    ``compute(t, q, dq)`` takes (B, N) arrays and returns (B, m) active torques (saturated);
    after each call ``modes`` (B,) holds indices into ``mode_names`` and ``saturated`` (B, m)
    flags the clipped commands. ``entered_first[name]`` / ``entered_last[name]`` hold, per
    trajectory, the first and the latest time the mode was entered (NaN if never).
    """

    mode_names: tuple[str, ...] = ()

    def reset(self, batch: int) -> None:
        self.batch = batch
        self.modes = np.full(batch, -1, dtype=np.int64)
        self.saturated = np.zeros((batch, 0), dtype=bool)
        self.transition_count = np.zeros(batch, dtype=np.int64)
        self.entered_first: dict[str, Array] = {}
        self.entered_last: dict[str, Array] = {}
        #: (trajectory index, time, from index, to index) for every mode change
        self.events: list[tuple[int, float, int, int]] = []

    def _note_modes(self, t: float, new: NDArray[np.int64]) -> None:
        """Record the mode changes of this step (cheap when nothing changes)."""
        changed = np.flatnonzero(new != self.modes)
        if changed.size:
            for index in np.unique(new[changed]):
                name = self.mode_names[int(index)]
                rows = changed[new[changed] == index]
                first = self.entered_first.setdefault(name, np.full(self.batch, np.nan))
                last = self.entered_last.setdefault(name, np.full(self.batch, np.nan))
                first[rows] = np.where(np.isnan(first[rows]), t, first[rows])
                last[rows] = t
            self.transition_count[changed] += 1
            old = self.modes[changed]
            self.events.extend(zip(changed.tolist(), [t] * changed.size, old.tolist(),
                                   new[changed].tolist(), strict=True))
            self.modes = np.array(new, dtype=np.int64)

    def mode_of(self, name: str) -> NDArray[np.bool_]:
        """Which trajectories are in mode ``name`` now."""
        if name not in self.mode_names:
            return np.zeros(self.batch, dtype=bool)
        return self.modes == self.mode_names.index(name)

    @abstractmethod
    def compute(self, t: float, q: Array, dq: Array) -> Array:
        """(B, m) active torques for (B, N) states."""


class LoopBatchLaw(BatchLaw):
    """Fallback for controllers without a vectorized law: one instance per trajectory."""

    def __init__(self, controllers: Sequence[Controller]) -> None:
        self.controllers = list(controllers)
        self.mode_names = ()
        self.reset(len(self.controllers))

    def reset(self, batch: int) -> None:
        if batch != len(self.controllers):
            raise ControllerError(f"batch must equal the number of controllers "
                                  f"({len(self.controllers)}), got {batch}")
        super().reset(batch)
        for ctrl in self.controllers:
            ctrl.reset()

    def compute(self, t: float, q: Array, dq: Array) -> Array:
        out = np.empty((self.batch, len(self.controllers[0].model.active_joints)))
        new = np.empty(self.batch, dtype=np.int64)
        saturated = np.zeros(out.shape, dtype=bool)
        for i, ctrl in enumerate(self.controllers):
            out[i] = ctrl.compute(t, q[i], dq[i])
            status = ctrl.status()
            if status.mode not in self.mode_names:
                self.mode_names = (*self.mode_names, status.mode)
            new[i] = self.mode_names.index(status.mode)
            saturated[i] = status.saturated or False
        self._note_modes(t, new)
        self.saturated = saturated
        return out


C = TypeVar("C", bound=type[Controller])
#: Controllers by name: in-process registrations and the loaded entry points.
_REGISTRY: dict[str, type[Controller]] = {}
#: The entry-point group through which installed packages add controllers.
ENTRY_POINT_GROUP = "arm_controller.controllers"
#: Entry points that failed to load: name -> why (reported once, then on every use).
_BROKEN: dict[str, str] = {}
_WARNED: set[str] = set()


def register_controller(name: str) -> Callable[[C], C]:
    """Register a controller class in this process (built-ins, tests). Installed packages
    use the entry-point group ``arm_controller.controllers`` instead."""
    def decorate(cls: C) -> C:
        cls.name = name
        _REGISTRY[name] = cls
        return cls
    return decorate


def _entry_points() -> dict[str, Any]:
    """The group's entry points by name (the first distribution wins a duplicate name)."""
    from importlib.metadata import entry_points

    found: dict[str, Any] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in found and found[ep.name].value != ep.value:
            _warn_once(f"dup:{ep.name}", f"controller entry point {ep.name!r} is declared "
                       f"twice ({found[ep.name].value!r} and {ep.value!r}); using the first")
            continue
        found.setdefault(ep.name, ep)
    return found


def _warn_once(key: str, text: str) -> None:
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(text, RuntimeWarning, stacklevel=3)


def _load(name: str, ep: Any) -> None:
    """Import one entry point into the registry; a broken plugin is recorded, not raised."""
    if name in _REGISTRY or name in _BROKEN:
        return
    where = f"controller entry point {name!r} = {ep.value!r} (group {ENTRY_POINT_GROUP})"
    try:
        cls = ep.load()
    except Exception as exc:   # any import-time error of a third-party package
        _BROKEN[name] = f"{where} cannot be loaded: {type(exc).__name__}: {exc}"
    else:
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            _BROKEN[name] = (f"{where} is not a subclass of arm_controller.base.Controller "
                             f"(got {cls!r})")
        elif getattr(cls, "__abstractmethods__", None):
            _BROKEN[name] = (f"{where} does not implement "
                             f"{sorted(cls.__abstractmethods__)}")
        else:
            if not cls.name:
                cls.name = name       # the status messages carry the entry-point name
            _REGISTRY.setdefault(name, cls)
    if name in _BROKEN:
        _warn_once(f"broken:{name}", _BROKEN[name] + "; skipped")


def _load_all() -> None:
    for name, ep in _entry_points().items():
        _load(name, ep)


def controller_names() -> list[str]:
    """Every usable controller: registered here or by an installed entry point (broken
    entry points are left out, with a RuntimeWarning naming them)."""
    _load_all()
    return sorted(_REGISTRY)


def controller_class(name: str) -> type[Controller]:
    """The class of controller ``name`` (only its own entry point is imported)."""
    if name not in _REGISTRY and name not in _BROKEN:
        ep = _entry_points().get(name)
        if ep is not None:
            _load(name, ep)
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name in _BROKEN:
        raise ControllerError(_BROKEN[name])
    raise ControllerError(f"unknown controller {name!r}; available: {controller_names()} "
                          f"(install a package with an entry point in the group "
                          f"{ENTRY_POINT_GROUP} to add one)")


def make_controller(name: str, model: ArmModel, params: Mapping[str, Any] | None = None,
                    torque_limits: Sequence[float] | None = None) -> Controller:
    return controller_class(name)(model, params, torque_limits)


def make_batch_law(name: str, model: ArmModel, batch: int,
                   params: Mapping[str, Any] | None = None,
                   torque_limits: Sequence[float] | None = None) -> BatchLaw:
    """The vectorized law of controller ``name`` for ``batch`` trajectories, or the loop
    fallback (one controller per trajectory) when the controller has none."""
    first = make_controller(name, model, params, torque_limits)
    law = first.batch_law()
    if law is None:
        law = LoopBatchLaw([first] + [make_controller(name, model, params, torque_limits)
                                      for _ in range(batch - 1)])
    law.reset(batch)
    return law
