"""Parameter tables: what a node's parameters are, as plain data (no ROS imports).

Each node declares its ROS parameters from one table, a tuple of :class:`ParameterSpec` in a
non-node module of its package (``arm_sim.parameters``, ``arm_controller.swingup_parameters``,
``arm_analysis.server_parameters``, ``arm_bringup.recorder_parameters``). The nodes declare
from it (``arm_tools.node_parameters``); ``armctl launch --set NODE.PARAM=VALUE`` checks names
and types against it before anything starts, without importing a node module or rclpy. The
node stays the authority on values: it checks ranges that depend on other parameters or on the
model (``dt`` must divide the period, one torque limit per active joint) and names them.

Types are ROS 2 parameter types (``ros2 param describe``): ``bool``, ``integer``, ``double``,
``string`` and their ``_array`` forms, or ``any`` (a controller parameter whose default is
``None``). A ``double`` also takes an integer (the nodes declare numbers dynamically typed, so
``rate_hz:=1000`` works as well as ``1000.0``).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

TYPES = ("bool", "integer", "double", "string", "bool_array", "integer_array",
         "double_array", "string_array", "any")


class ParameterSpecError(ValueError):
    """An unknown parameter name, or a value of the wrong type or out of range (the message
    names the parameter, what it takes and, for a name, the nearest declared one)."""


@dataclass(frozen=True)
class Range:
    """A numeric interval; ``low_open``/``high_open`` exclude the bound; ``unit`` for the
    text (printed ``> 0 Hz``, ``in [2, 10]``)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    unit: str = ""

    def contains(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return bool(above and below)

    def __contains__(self, value: float) -> bool:
        return self.contains(value)

    def __str__(self) -> str:
        """``> 0``, ``>= 0`` for half-lines, else ``in [low, high]`` / ``in (low, high)``."""
        if self.high == math.inf and self.low != -math.inf:
            text = f"{'>' if self.low_open else '>='} {self.low:g}"
        elif self.low == -math.inf and self.high != math.inf:
            text = f"{'<' if self.high_open else '<='} {self.high:g}"
        else:
            text = (f"in {'(' if self.low_open or self.low == -math.inf else '['}{self.low:g}, "
                    f"{self.high:g}{')' if self.high_open or self.high == math.inf else ']'}")
        return f"{text} {self.unit}".rstrip()


POSITIVE = Range(0.0, math.inf, low_open=True)
NON_NEGATIVE = Range(0.0, math.inf)


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter of a node: name, default, ROS type, numeric range (each element for
    arrays; None: any value of the type) and a description with its unit."""

    name: str
    default: Any
    type: str
    range: Range | None
    description: str

    def __post_init__(self) -> None:
        if self.type not in TYPES:
            raise ValueError(f"ParameterSpec {self.name!r}: type must be one of {TYPES} "
                             f"(got {self.type!r})")

    def constraints(self) -> str:
        """What the value must be, in words (``a number > 0``, ``a list of numbers, each > 0``)."""
        words = _WORDS[self.type]
        if self.range is None:
            return words
        return f"{words}, each {self.range}" if self.type.endswith("_array") else \
            f"{words} {self.range}"


_WORDS = {"bool": "true or false", "integer": "an integer", "double": "a number",
          "string": "a string", "bool_array": "a list of true/false",
          "integer_array": "a list of integers", "double_array": "a list of numbers",
          "string_array": "a list of strings", "any": "any value"}


def spec_for_value(name: str, default: Any, description: str) -> ParameterSpec:
    """A spec whose type is the default's (controller parameters come as plain defaults)."""
    return ParameterSpec(name, default, _type_of(default), None, description)


def _type_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "double"         # numbers are dynamically typed: 1 and 1.0 both work
    if isinstance(value, str):
        return "string"
    if isinstance(value, list | tuple) and value:
        kinds = {_type_of(v) for v in value}
        if len(kinds) == 1 and (kind := kinds.pop()) in ("bool", "double", "string"):
            return f"{kind}_array"
    return "any"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def check_value(spec: ParameterSpec, value: Any, owner: str = "") -> None:
    """Raise :class:`ParameterSpecError` if ``value`` is not of the spec's type or range."""
    if spec.type == "any":
        return
    element = spec.type.removesuffix("_array")
    values: Sequence[Any]
    if spec.type.endswith("_array"):
        if not isinstance(value, list | tuple):
            _bad(spec, value, owner)
        values = value
    else:
        values = [value]
    for item in values:
        ok = {"bool": lambda v: isinstance(v, bool),
              "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
              "double": _is_number,
              "string": lambda v: isinstance(v, str)}[element](item)
        if not ok or (spec.range is not None and (math.isnan(item) or item not in spec.range)):
            _bad(spec, value, owner)


def _bad(spec: ParameterSpec, value: Any, owner: str) -> None:
    where = f"{owner} " if owner else ""
    raise ParameterSpecError(f"{where}parameter {spec.name} must be {spec.constraints()} "
                             f"(got {value!r}): {spec.description}")


def nearest_name(name: str, names: Iterable[str]) -> str | None:
    """The declared name closest to a misspelled one (difflib), or None if none is close."""
    close = difflib.get_close_matches(name, list(names), n=1, cutoff=0.6)
    return close[0] if close else None


def unknown_parameter_message(owner: str, name: str, names: Iterable[str], where: str) -> str:
    """``unknown parameter 'rate' for sim_node; did you mean 'rate_hz'? ...``: the unknown
    name, the nearest declared one and where the whole list is."""
    known = sorted(names)
    near = nearest_name(name, known)
    hint = f"; did you mean {near!r}?" if near else "."
    return (f"unknown parameter {name!r} for {owner}{hint} Its parameters: "
            f"{', '.join(known)} ({where})")


def find_spec(specs: Iterable[ParameterSpec], name: str) -> ParameterSpec | None:
    return next((spec for spec in specs if spec.name == name), None)
