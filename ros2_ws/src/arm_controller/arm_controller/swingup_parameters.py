"""swingup's parameters: the table the node declares from and ``armctl launch`` checks.

The node's own parameters are :data:`PARAMETERS`; each controller's parameters are
``<controller>.<name>`` with the defaults of its class in the registry (``lai2011.eta1``,
``torque_limited.max_rate``, an installed controller's too): :func:`controller_parameters`.
The node declares those of the controller it runs; :func:`find_parameter` also knows those of
every other registered controller (the graph file sets ``lai2011.*`` while it runs
``torque_limited``), so that only a name no table has is refused. Plain data, no rclpy.
"""

from __future__ import annotations

import contextlib

import numpy as np
from arm_model import ArmModel
from arm_tools.parameter_specs import POSITIVE, ParameterSpec, find_spec, spec_for_value

from .errors import ControllerError
from .registry import controller_class

NODE = "swingup"

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("model", "lai2011_table1", "string", None,
                  "the controller's nominal model: preset name or YAML path"),
    # The defaults are a working hand run (issue 21 item 4): torque_limited at the model's
    # own limits (30 / 40 N m for lai2011_table1, whose swing-up plan ships with the package)
    # balances from Lai's x0 in real time; controller:=lai2011 runs the paper's law with its
    # printed gains (which does not balance within 100 s at 30 / 40 N m).
    ParameterSpec("controller", "torque_limited", "string", None,
                  "controller name: built-in or an installed package's entry point (group "
                  "arm_controller.controllers)"),
    ParameterSpec("torque_limits", [], "double_array", POSITIVE,
                  "controller saturation per active joint (N m); empty = the model's own "
                  "(none where the model has none)"),
    ParameterSpec("status_rate_hz", 50.0, "double", POSITIVE,
                  "status rate in state time (Hz), besides every transition"),
    ParameterSpec("compute_time_in_status", True, "bool", None,
                  "false writes 0: lockstep bags become bit-identical"),
    ParameterSpec("wait_for_recorder", False, "bool", None,
                  "answer the first state only once a recorder listens to the commands and "
                  "the status (lockstep: its bag then starts at t = 0)"),
)

#: Where a user finds the list (named in the error for an unknown parameter).
WHERE = ("table: arm_controller/swingup_parameters.py, controller parameters "
         "<controller>.<name> from the controller's defaults; README, Nodes: swingup")


def model_torque_limits(model: ArmModel) -> list[float] | None:
    """The model's own limits on its active joints (``torque_limits`` empty), None if it
    sets none; a joint without a limit gets inf."""
    limits = model.torque_limits()[list(model.active_index)]
    return [float(v) for v in limits] if np.any(np.isfinite(limits)) else None


def controller_parameters(controller: str) -> tuple[ParameterSpec, ...]:
    """``<controller>.<name>`` for every default of the registered controller (its class's
    ``defaults``: nothing is constructed, so nothing is planned). ControllerError if unknown."""
    defaults = controller_class(controller).defaults
    return tuple(spec_for_value(f"{controller}.{key}", value,
                                f"{controller} parameter {key}")
                 for key, value in defaults.items())


def find_parameter(name: str) -> ParameterSpec | None:
    """The spec of a node parameter or of ``<controller>.<name>`` of any registered
    controller; None for a name no table has."""
    spec = find_spec(PARAMETERS, name)
    if spec is not None or "." not in name:
        return spec
    controller = name.partition(".")[0]
    try:
        return find_spec(controller_parameters(controller), name)
    except ControllerError:
        return None


def parameter_names(controller: str | None = None) -> list[str]:
    """The node's names plus ``controller``'s (for the unknown-name hint)."""
    names = [spec.name for spec in PARAMETERS]
    if controller:
        with contextlib.suppress(ControllerError):
            names += [spec.name for spec in controller_parameters(controller)]
    return names
