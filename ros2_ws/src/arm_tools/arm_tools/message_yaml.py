"""rclpy messages to and from YAML, as ``ros2 topic pub/echo`` and ``ros2 service call`` do.

rosidl_runtime_py (``message_to_yaml``, ``set_message_fields``) has no wheel, so this walks
the generated classes' ``get_fields_and_field_types()`` and ``SLOT_TYPES`` itself::

    from arm_tools.message_yaml import message_from_yaml, message_to_yaml, set_message_fields

    msg = message_from_yaml("sensor_msgs/msg/JointState", "{name: [j1], position: [1.5]}")
    msg = message_from_yaml(JointState, "{}")                  # a class works too
    set_message_fields(msg, {"header": {"frame_id": "base"}})
    print(message_to_yaml(msg))                                # block YAML, field order
    message_to_ordered_dict(msg, truncate_length=128, no_arr=False, no_str=False)

Values are checked here, not by the message classes (Jazzy's generated setters check nothing
unless ``ROS_PYTHON_CHECK_FIELDS`` is set): a wrong value raises ``FieldTypeError`` or
``FieldValueError`` naming the field path (``layout.dim[0].size``) and what it accepts. As in
ros2cli, an integer is accepted for a float field and a number for a string field.
"""

from __future__ import annotations

import array
import contextlib
import importlib
import math
import sys
from typing import Any

import numpy as np
import yaml
from rosidl_parser import definition as idl

from arm_tools.errors import FieldTypeError, FieldValueError, MessageValuesError
from arm_tools.message_types import get_message, is_message, type_name_of

# IDL names (rosidl) -> the .msg names users write.
_MSG_NAMES = {"boolean": "bool", "octet": "byte", "float": "float32", "double": "float64"}
_INT_RANGES: dict[str, tuple[int, int]] = {
    "char": (0, 255),
    "uint8": (0, 2**8 - 1),
    "int8": (-(2**7), 2**7 - 1),
    "uint16": (0, 2**16 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint32": (0, 2**32 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint64": (0, 2**64 - 1),
    "int64": (-(2**63), 2**63 - 1),
}
_FLOAT_MAX = {"float": 3.4028234663852886e38, "double": sys.float_info.max}


def _type_label(slot: Any) -> str:
    """The .msg spelling of a slot type, for error messages."""
    if isinstance(slot, idl.BasicType):
        return _MSG_NAMES.get(slot.typename, slot.typename)
    if isinstance(slot, idl.AbstractWString):
        return "wstring"
    if isinstance(slot, idl.AbstractString):
        bound = getattr(slot, "maximum_size", None)
        return f"string<={bound}" if bound else "string"
    if isinstance(slot, idl.NamespacedType):
        return "/".join([*slot.namespaces, slot.name])
    if isinstance(slot, idl.Array):
        return f"{_type_label(slot.value_type)}[{slot.size}]"
    if isinstance(slot, idl.BoundedSequence):
        return f"{_type_label(slot.value_type)}[<={slot.maximum_size}]"
    if isinstance(slot, idl.AbstractSequence):
        return f"{_type_label(slot.value_type)}[]"
    return str(slot)


def _class_of(slot: Any) -> Any:
    module = importlib.import_module(".".join(slot.namespaces))
    return getattr(module, slot.name)


def _basic(slot: Any, value: Any, where: str) -> Any:
    kind = slot.typename
    label = _type_label(slot)
    if kind == "boolean":
        if isinstance(value, bool | np.bool_):
            return bool(value)
        raise FieldTypeError(f"field {where!r} is a bool: expected true or false, got {value!r}")
    if kind in _FLOAT_MAX:
        if isinstance(value, str):
            # YAML 1.1 reads "1e3" (no dot) as text; ros2cli's float() cast accepts it.
            with contextlib.suppress(ValueError):
                value = float(value)
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise FieldTypeError(f"field {where!r} is a {label}: expected a number, got {value!r}")
        number = float(value)
        limit = _FLOAT_MAX[kind]
        if math.isfinite(number) and abs(number) > limit:
            raise FieldValueError(
                f"field {where!r} is a {label}: expected a number in [-{limit:g}, {limit:g}], "
                f"got {value!r}"
            )
        return number
    if kind == "octet":
        if isinstance(value, bytes | bytearray) and len(value) == 1:
            return bytes(value)
        if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 255:
            return bytes([value])
        raise FieldValueError(
            f"field {where!r} is a byte: expected an integer in [0, 255], got {value!r}"
        )
    if kind in _INT_RANGES:
        low, high = _INT_RANGES[kind]
        if isinstance(value, float | np.floating) and float(value).is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise FieldTypeError(
                f"field {where!r} is a {label}: expected an integer in [{low}, {high}], "
                f"got {value!r}"
            )
        if not low <= int(value) <= high:
            raise FieldValueError(
                f"field {where!r} is a {label}: expected an integer in [{low}, {high}], "
                f"got {value!r}"
            )
        return int(value)
    raise FieldTypeError(f"field {where!r} has the unsupported type {label}")


def _string(slot: Any, value: Any, where: str) -> str:
    if isinstance(value, bool) or value is None or isinstance(value, dict | list):
        raise FieldTypeError(f"field {where!r} is a string: expected text, got {value!r}")
    text = value if isinstance(value, str) else str(value)  # ros2cli: {data: 42} -> "42"
    bound = getattr(slot, "maximum_size", None)
    if bound and len(text) > bound:
        raise FieldValueError(
            f"field {where!r} is a {_type_label(slot)}: expected at most {bound} characters, "
            f"got {len(text)}"
        )
    return text


def _convert(slot: Any, value: Any, where: str) -> Any:
    """``value`` (plain YAML data) as the field of type ``slot`` holds it in rclpy."""
    if isinstance(slot, idl.BasicType):
        return _basic(slot, value, where)
    if isinstance(slot, idl.AbstractGenericString):
        return _string(slot, value, where)
    if isinstance(slot, idl.NamespacedType):
        cls = _class_of(slot)
        if isinstance(value, cls):
            return value
        if not isinstance(value, dict):
            raise FieldTypeError(
                f"field {where!r} is a {_type_label(slot)}: expected a mapping of its fields, "
                f"got {value!r}"
            )
        msg = cls()
        set_message_fields(msg, value, where + ".")
        return msg
    if isinstance(slot, idl.AbstractNestedType):
        return _sequence(slot, value, where)
    raise FieldTypeError(f"field {where!r} has the unsupported type {slot!r}")


def _sequence(slot: Any, value: Any, where: str) -> Any:
    label = _type_label(slot)
    element = slot.value_type
    is_bytes = isinstance(element, idl.BasicType) and element.typename == "octet"
    if is_bytes and isinstance(value, bytes | bytearray):
        items: list[Any] = [bytes([b]) for b in value]
    elif isinstance(value, list | tuple | array.array | np.ndarray):
        items = [_convert(element, v, f"{where}[{i}]")
                 for i, v in enumerate(value)]
    else:
        raise FieldTypeError(f"field {where!r} is a {label}: expected a list, got {value!r}")
    if isinstance(slot, idl.Array) and len(items) != slot.size:
        raise FieldValueError(
            f"field {where!r} is a {label}: expected exactly {slot.size} elements, "
            f"got {len(items)}"
        )
    if isinstance(slot, idl.BoundedSequence) and len(items) > slot.maximum_size:
        raise FieldValueError(
            f"field {where!r} is a {label}: expected at most {slot.maximum_size} elements, "
            f"got {len(items)}"
        )
    return items


def _fields(msg: Any) -> list[tuple[str, Any]]:
    return list(zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True))


def set_message_fields(msg: Any, values: dict[str, Any], where: str = "") -> None:
    """Assign ``values`` (nested dicts/lists/scalars) to the rclpy message ``msg``."""
    slots = dict(_fields(msg))
    for name, value in values.items():
        path = f"{where}{name}"
        if name not in slots:
            allowed = ", ".join(slots) or "none"
            raise FieldValueError(
                f"{type_name_of(msg)} has no field {path!r} (its fields: {allowed})"
            )
        converted = _convert(slots[name], value, path)
        try:
            setattr(msg, name, converted)
        except (AssertionError, TypeError, ValueError) as exc:
            raise FieldValueError(f"field {path!r} ({_type_label(slots[name])}): {exc}") from exc


def message_from_yaml(message_type: Any, text: str | None) -> Any:
    """A message of ``message_type`` (class or ``"pkg/msg/Name"``) from a YAML mapping;
    empty text (or ``{}``) gives the defaults."""
    cls = get_message(message_type) if isinstance(message_type, str) else message_type
    msg = cls()
    if text is None or not text.strip():
        return msg
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        reason = str(exc).replace("\n", " ")
        raise MessageValuesError(f"the message values are not valid YAML: {reason}") from exc
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise MessageValuesError(
            f"the message values must be a YAML mapping like \"{{field: value}}\", got {text!r}"
        )
    set_message_fields(msg, values)
    return msg


def _plain(value: Any, slot: Any, truncate_length: int | None, no_arr: bool,
           no_str: bool) -> Any:
    if is_message(value):
        return message_to_ordered_dict(value, truncate_length=truncate_length, no_arr=no_arr,
                                       no_str=no_str)
    if isinstance(value, bytes) and len(value) == 1:
        return value[0]
    if isinstance(value, array.array | np.ndarray | list | tuple | bytes):
        if no_arr:
            return f"<sequence type: {_type_label(slot.value_type)}, length: {len(value)}>"
        element = getattr(slot, "value_type", None)
        items = list(value.tolist() if isinstance(value, np.ndarray) else value)
        cut = truncate_length is not None and len(items) > truncate_length
        out = [_plain(v, element, truncate_length, no_arr, no_str)
               for v in (items[:truncate_length] if cut else items)]
        return [*out, "..."] if cut else out
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, str):
        if no_str:
            return f"<string length: {len(value)}>"
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
    return value


def message_to_ordered_dict(msg: Any, *, truncate_length: int | None = None,
                            no_arr: bool = False, no_str: bool = False) -> dict[str, Any]:
    """Plain data of a message in field order (dicts keep insertion order)."""
    return {name: _plain(getattr(msg, name), slot, truncate_length, no_arr, no_str)
            for name, slot in _fields(msg)}


def message_to_yaml(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """``ros2 topic echo``'s YAML of a message (block style unless ``flow_style``)."""
    data = message_to_ordered_dict(msg, truncate_length=truncate_length, no_arr=no_arr,
                                   no_str=no_str)
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=flow_style,
                          allow_unicode=True, width=sys.maxsize)
