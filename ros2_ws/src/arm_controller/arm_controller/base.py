"""Deprecated: the old home of the controller interface and registry (one release).

``arm_controller.base`` was split into :mod:`arm_controller.interface` (``Controller``,
``BatchLaw``, ``LoopBatchLaw``, ``ControllerStatus``, ``Transition``),
:mod:`arm_controller.registry` (``register_controller``, ``controller_names``,
``controller_class``, ``make_controller``, ``make_batch_law``) and
:mod:`arm_controller.errors` (``ControllerError``). Importing this module still works (the
user controllers of the entry-point group ``arm_controller.controllers`` written against it,
e.g. ``examples/my_controller``) and warns with a DeprecationWarning.
"""

from __future__ import annotations

import warnings

from arm_controller.errors import ControllerError
from arm_controller.interface import (
    Array,
    BatchLaw,
    Controller,
    ControllerStatus,
    LoopBatchLaw,
    Transition,
)
from arm_controller.registry import (
    ENTRY_POINT_GROUP,
    controller_class,
    controller_names,
    make_batch_law,
    make_controller,
    register_controller,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "Array",
    "BatchLaw",
    "Controller",
    "ControllerError",
    "ControllerStatus",
    "LoopBatchLaw",
    "Transition",
    "controller_class",
    "controller_names",
    "make_batch_law",
    "make_controller",
    "register_controller",
]

warnings.warn("arm_controller.base is deprecated: import from arm_controller.interface, "
              "arm_controller.registry and arm_controller.errors", DeprecationWarning,
              stacklevel=2)
