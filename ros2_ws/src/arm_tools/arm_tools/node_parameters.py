"""A node's parameters from its table (:mod:`arm_tools.parameter_specs`), and no silent typos.

::

    values = declare_parameters(self, PARAMETERS)        # every spec, checked against its type
    refuse_unknown_overrides(self, "arm_sim/parameters.py")

rclpy gives a node every override meant for it (``--ros-args -p NAME:=VALUE``, the sections of
``--params-file`` for its name or ``/**``, the constructor's ``parameter_overrides``) and
silently ignores those it never declares: ``-p rate:=500.0`` ran sim_node at its default rate.
:func:`refuse_unknown_overrides` raises a :class:`ParameterSpecError` (a ValueError: the node's
``main`` logs it and exits with code 2) naming each unknown override, the nearest declared name
and where the list is.

Where the overrides come from: rclpy 7.1 (Jazzy, as Humble and Rolling) keeps them in
``Node._parameter_overrides``, filled from rcl's parsed arguments when the node is created, and
has no public accessor. The public alternative, ``automatically_declare_parameters_from_overrides``,
declares every override, which is what this check prevents, and parsing ``--ros-args`` here
would be a second, different parser of rcl's rules (node-name and ``/**`` sections, remapped
names). So the attribute is read in one place, :func:`received_overrides`, and
``arm_tools/test/test_node_parameters.py`` pins its meaning against real rclpy.
"""

from __future__ import annotations

import array
import math
from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node

from arm_tools.parameter_specs import (
    ParameterSpec,
    ParameterSpecError,
    check_value,
    unknown_parameter_message,
)

_INT64_MAX = 2**63 - 1


def parameter_descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """The ROS descriptor of a table entry (``ros2 param describe``): its description, what
    the value must be in words (``additional_constraints``: type and exact interval) and, for
    a scalar number, the range (closed, as ROS ranges are). Numbers are dynamically typed, so
    ``rate_hz:=1000`` (an int) is accepted as well as ``1000.0``."""
    out = ParameterDescriptor(description=spec.description, dynamic_typing=True,
                              additional_constraints=spec.constraints())
    rng = spec.range
    if rng is not None and spec.type == "double":
        out.floating_point_range = [FloatingPointRange(from_value=float(rng.low),
                                                       to_value=float(rng.high), step=0.0)]
    elif rng is not None and spec.type == "integer":
        high = _INT64_MAX if math.isinf(rng.high) else int(rng.high)
        out.integer_range = [IntegerRange(from_value=int(rng.low), to_value=high, step=0)]
    return out


def declare_parameters(node: Node, specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Declare every spec with :func:`parameter_descriptor`, check each value against the
    spec's type and range, and return the values by name. A wrong value raises
    :class:`ParameterSpecError` naming the node, the parameter and what it takes."""
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default,
                                           parameter_descriptor(spec)).value
        except InvalidParameterValueException:
            # Outside the descriptor's range: declare it plainly to name the value and range.
            plain = ParameterDescriptor(description=spec.description, dynamic_typing=True)
            value = node.declare_parameter(spec.name, spec.default, plain).value
            value = list(value) if isinstance(value, tuple | array.array) else value
            check_value(spec, value, node.get_name())
            raise
        value = list(value) if isinstance(value, tuple | array.array) else value
        check_value(spec, value, node.get_name())
        values[spec.name] = value
    return values


def received_overrides(node: Node) -> list[str]:
    """The names of the parameter overrides rclpy gave ``node`` (see the module docstring)."""
    overrides = getattr(node, "_parameter_overrides", None)
    if not isinstance(overrides, dict):
        raise RuntimeError("this rclpy keeps no Node._parameter_overrides: arm_tools cannot "
                           "check the node's parameter overrides (rclpy 7.1 does)")
    return sorted(str(name) for name in overrides)


def refuse_unknown_overrides(node: Node, where: str,
                             known_elsewhere: Callable[[str], bool] | None = None) -> None:
    """Raise :class:`ParameterSpecError` for overrides that name no declared parameter.

    ``where`` tells the user where the list is (the table's module, a README section);
    ``known_elsewhere(name)`` accepts names the node knows without declaring them (swingup:
    the parameters of the controllers it does not run).
    """
    unknown = [name for name in received_overrides(node) if not node.has_parameter(name)
               and not (known_elsewhere is not None and known_elsewhere(name))]
    if unknown:
        declared = node.list_parameters([], 0).names
        raise ParameterSpecError("; ".join(
            unknown_parameter_message(node.get_name(), name, declared, where)
            for name in unknown) + " (from --ros-args -p or --params-file)")
