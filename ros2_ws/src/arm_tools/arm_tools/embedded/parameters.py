"""``Parameter`` and its types, as ``rclpy.parameter`` defines them."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

from arm_tools.embedded.messages import get_message


class ParameterType(enum.IntEnum):
    """``rcl_interfaces/msg/ParameterType`` values (``Parameter.Type``)."""

    NOT_SET = 0
    BOOL = 1
    INTEGER = 2
    DOUBLE = 3
    STRING = 4
    BYTE_ARRAY = 5
    BOOL_ARRAY = 6
    INTEGER_ARRAY = 7
    DOUBLE_ARRAY = 8
    STRING_ARRAY = 9

    @classmethod
    def from_parameter_value(cls, value: Any) -> ParameterType:
        """The type of a Python value; ``TypeError`` if no parameter type holds it."""
        if value is None:
            return cls.NOT_SET
        if isinstance(value, bool):
            return cls.BOOL
        if isinstance(value, int):
            return cls.INTEGER
        if isinstance(value, float):
            return cls.DOUBLE
        if isinstance(value, str):
            return cls.STRING
        if isinstance(value, bytes):
            return cls.BYTE_ARRAY
        if isinstance(value, list | tuple):
            items = list(value)
            if all(isinstance(v, bytes) for v in items) and items:
                return cls.BYTE_ARRAY
            if all(isinstance(v, bool) for v in items) and items:
                return cls.BOOL_ARRAY
            if all(isinstance(v, int) and not isinstance(v, bool) for v in items):
                return cls.INTEGER_ARRAY  # [] is an integer array in rclpy too
            if all(isinstance(v, float) for v in items):
                return cls.DOUBLE_ARRAY
            if all(isinstance(v, str) for v in items):
                return cls.STRING_ARRAY
        raise TypeError(f"the value {value!r} is not a valid parameter value")

    def check(self, value: Any) -> bool:
        """Whether ``value`` is of this type."""
        try:
            return ParameterType.from_parameter_value(value) == self or (
                self in _ARRAYS and isinstance(value, list | tuple) and not value
            )
        except TypeError:
            return False


_ARRAYS = {
    ParameterType.BYTE_ARRAY,
    ParameterType.BOOL_ARRAY,
    ParameterType.INTEGER_ARRAY,
    ParameterType.DOUBLE_ARRAY,
    ParameterType.STRING_ARRAY,
}
_VALUE_FIELDS = {
    ParameterType.BOOL: "bool_value",
    ParameterType.INTEGER: "integer_value",
    ParameterType.DOUBLE: "double_value",
    ParameterType.STRING: "string_value",
    ParameterType.BYTE_ARRAY: "byte_array_value",
    ParameterType.BOOL_ARRAY: "bool_array_value",
    ParameterType.INTEGER_ARRAY: "integer_array_value",
    ParameterType.DOUBLE_ARRAY: "double_array_value",
    ParameterType.STRING_ARRAY: "string_array_value",
}


class Parameter:
    """A named, typed value (``rclpy.parameter.Parameter``)."""

    Type = ParameterType

    def __init__(self, name: str, type_: ParameterType | None = None, value: Any = None) -> None:
        if type_ is None:
            type_ = ParameterType.from_parameter_value(value)
        elif not isinstance(type_, ParameterType):
            raise TypeError("type must be an instance of Parameter.Type")
        if type_ != ParameterType.NOT_SET and not type_.check(value):
            raise ValueError(f"Type {type_.name} and value {value!r} do not agree")
        if isinstance(value, tuple):
            value = list(value)
        self._name = name
        self._type = type_
        self._value = value

    @property
    def name(self) -> str:
        return self._name

    @property
    def type_(self) -> ParameterType:
        return self._type

    @property
    def value(self) -> Any:
        return self._value

    def get_parameter_value(self) -> Any:
        """``rcl_interfaces/msg/ParameterValue``."""
        msg = get_message("rcl_interfaces/msg/ParameterValue")(type=int(self._type))
        if self._type != ParameterType.NOT_SET:
            value = self._value
            if self._type == ParameterType.BYTE_ARRAY:
                value = [v[0] if isinstance(v, bytes) else v for v in value]
            setattr(msg, _VALUE_FIELDS[self._type], value)
        return msg

    def to_parameter_msg(self) -> Any:
        """``rcl_interfaces/msg/Parameter``."""
        return get_message("rcl_interfaces/msg/Parameter")(
            name=self._name, value=self.get_parameter_value()
        )

    @classmethod
    def from_parameter_msg(cls, msg: Any) -> Parameter:
        return cls(msg.name, value=parameter_value_to_python(msg.value))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Parameter) and (self._name, self._type, self._value) == (
            other._name,
            other._type,
            other._value,
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Parameter(name={self._name!r}, type={self._type.name}, value={self._value!r})"


def parameter_value_to_python(msg: Any) -> Any:
    """Python value of a ``ParameterValue`` (``rclpy.parameter.parameter_value_to_python``)."""
    kind = ParameterType(msg.type)
    if kind == ParameterType.NOT_SET:
        return None
    value = getattr(msg, _VALUE_FIELDS[kind])
    if hasattr(value, "tolist"):
        value = value.tolist()
    return value


@dataclass
class SetParametersResult:
    """``rcl_interfaces/msg/SetParametersResult`` as rclpy callbacks return it."""

    successful: bool
    reason: str = ""
