"""The registry of control laws: controllers plug in by name.

Controllers come by name from the entry-point group ``arm_controller.controllers`` (``name =
module:Class``; the built-ins and any installed package, see examples/my_controller) or from
``@register_controller("name")`` on a :class:`~arm_controller.interface.Controller` subclass
in this process (tests). Only the entry point asked for is imported
(:func:`controller_class`); :func:`controller_names` loads them all.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from importlib.metadata import entry_points
from typing import Any, TypeVar

from arm_model import ArmModel

from arm_controller.errors import ControllerError
from arm_controller.interface import BatchLaw, Controller, LoopBatchLaw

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
            _BROKEN[name] = (f"{where} is not a subclass of arm_controller.interface.Controller "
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
