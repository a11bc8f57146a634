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

from arm_model.parameter_specs import POSITIVE, ParameterSpec, find_spec, spec_for_value

from .base import ControllerError, controller_class

NODE = "swingup"

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("model", "lai2011_table1", "string", None,
                  "the controller's nominal model: preset name or YAML path"),
    ParameterSpec("controller", "lai2011", "string", None,
                  "controller name: built-in or an installed package's entry point (group "
                  "arm_controller.controllers)"),
    ParameterSpec("torque_limits", [], "double_array", POSITIVE,
                  "controller saturation per active joint (N m); empty = none"),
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
         "<controller>.<name> from the controller's defaults; README: swingup parameters")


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
