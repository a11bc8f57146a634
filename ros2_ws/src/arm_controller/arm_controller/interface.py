"""The interface every control law implements: ``Controller`` (one trajectory, per step) and
``BatchLaw`` (B trajectories at once), with the status and transition records they report.

A controller is constructed from a model and a parameter mapping, and is then driven by
``reset()`` and ``compute(t, q, dq)``, which returns the torques of the *active* joints (in
``model.active_joints`` order), already saturated at the limits it was given::

    ctrl = make_controller("lai2011", model, {"eta1": 0.058}, torque_limits=[30, 40])
    ctrl.reset()
    tau_active = ctrl.compute(t, q, dq)
    ctrl.status()          # ControllerStatus: mode, energy, V1, V2, saturation, ...
    ctrl.transitions       # every mode change: time, from, to, condition, E - E0

Controllers are found by name in :mod:`arm_controller.registry`.

Conventions the episode, sweep and bag report rely on: the mode name ``"balance"`` means the
balancing (catch) law is active; a run counts as balanced when the last mode is ``"balance"``
and the final state is in the Lai 2011 balance region (eq. (8)). Sweeps call
``Controller.batch_law()``: a controller that returns a vectorized :class:`BatchLaw` runs all
trajectories at once; otherwise (the default, ``None``) ``registry.make_batch_law`` falls back
to a :class:`LoopBatchLaw` that drives one controller instance per trajectory.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from arm_model import ArmModel
from numpy.typing import NDArray

from arm_controller.errors import ControllerError

Array = NDArray[np.float64]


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


def checked_limits(model: ArmModel, torque_limits: Sequence[float] | None) -> Array:
    """The saturation per active joint (inf for none); ControllerError unless one positive
    value per active joint."""
    m = len(model.active_joints)
    if torque_limits is None:
        return np.full(m, np.inf)
    limits = np.asarray(torque_limits, dtype=float)
    if limits.shape != (m,) or np.any(np.isnan(limits)) or np.any(limits <= 0):
        raise ControllerError(f"torque_limits must be {m} positive values, one per "
                              f"active joint {list(model.active_joints)} (got "
                              f"{list(np.atleast_1d(limits))})")
    return limits


class Controller(ABC):
    """Base class: parameter handling, saturation bookkeeping and the transition log."""

    name: ClassVar[str] = ""
    #: parameter name -> default value; subclasses extend it.
    defaults: ClassVar[Mapping[str, Any]] = {}

    def __init__(self, model: ArmModel, params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        self.model = model
        self.params: dict[str, Any] = self.checked_parameters(params)
        self.limits = checked_limits(model, torque_limits)
        m = len(model.active_joints)
        self.transitions: list[Transition] = []
        self.steps = 0
        self.saturated_steps = np.zeros(m, dtype=int)

    @classmethod
    def checked_parameters(cls, params: Mapping[str, Any] | None) -> dict[str, Any]:
        """``params`` over the defaults; ControllerError naming any unknown parameter."""
        unknown = sorted(set(params or {}) - set(cls.defaults))
        if unknown:
            raise ControllerError(f"unknown parameter(s) {unknown} for controller "
                                  f"{cls.name!r}; known: {sorted(cls.defaults)}")
        return {**cls.defaults, **(params or {})}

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

    def note_modes(self, t: float, new: NDArray[np.int64]) -> None:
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
        self.note_modes(t, new)
        self.saturated = saturated
        return out
