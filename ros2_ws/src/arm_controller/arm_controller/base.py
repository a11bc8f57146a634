"""The controller interface and registry: controllers plug in by name.

A controller is constructed from a model and a parameter mapping, and is then driven by
``reset()`` and ``compute(t, q, dq)``, which returns the torques of the *active* joints (in
``model.active_joints`` order), already saturated at the limits it was given::

    ctrl = make_controller("lai2011", model, {"eta1": 0.058}, torque_limits=[30, 40])
    ctrl.reset()
    tau_active = ctrl.compute(t, q, dq)
    ctrl.status()          # ControllerStatus: mode, energy, V1, V2, saturation, ...
    ctrl.transitions       # every mode change: time, from, to, condition, E - E0

Register a new controller with ``@register_controller("name")`` on a ``Controller`` subclass.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import NDArray

from arm_model import ArmModel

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

    @abstractmethod
    def status(self) -> ControllerStatus:
        """Diagnostics of the last compute()."""


C = TypeVar("C", bound=type[Controller])
_REGISTRY: dict[str, type[Controller]] = {}


def register_controller(name: str) -> Callable[[C], C]:
    def decorate(cls: C) -> C:
        cls.name = name
        _REGISTRY[name] = cls
        return cls
    return decorate


def controller_names() -> list[str]:
    _load_builtin()
    return sorted(_REGISTRY)


def make_controller(name: str, model: ArmModel, params: Mapping[str, Any] | None = None,
                    torque_limits: Sequence[float] | None = None) -> Controller:
    _load_builtin()
    if name not in _REGISTRY:
        raise ControllerError(f"unknown controller {name!r}; available: {sorted(_REGISTRY)}")
    return _REGISTRY[name](model, params, torque_limits)


def _load_builtin() -> None:
    """Import the modules that register the built-in controllers (kept lazy: no cycles)."""
    import importlib

    for module in ("arm_controller.lai2011", "arm_controller.torque_limited"):
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
