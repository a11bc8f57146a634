"""Messages to and from plain data (YAML), as ``ros2 topic pub/echo`` and ``service call`` use.

``set_message_fields`` converts numbers to the field's type the way ros2cli does (``1`` is
accepted for a ``float64``), so command lines carry over; everything else is checked by the
message classes and raises ``TypeError``/``ValueError`` naming the field.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import yaml
from rosbags.typesys.base import Nodetype

from arm_tools.embedded.messages import Message, fielddefs, get_message


def _coerce(desc: Any, value: Any, where: str) -> Any:
    kind, detail = desc
    if kind == Nodetype.BASE:
        base = detail[0]
        if (
            base in ("float32", "float64")
            and isinstance(value, int)
            and not isinstance(value, bool)
        ):
            return float(value)
        return value
    if kind == Nodetype.NAME:
        msg = get_message(detail)()
        if not isinstance(value, dict):
            raise TypeError(f"field {where!r} ({detail}) expects a mapping, got {value!r}")
        set_message_fields(msg, value, where)
        return msg
    sub, _length = detail
    if not isinstance(value, list | tuple):
        raise TypeError(f"field {where!r} expects a list, got {value!r}")
    return [_coerce(sub, v, f"{where}[{i}]") for i, v in enumerate(value)]


def set_message_fields(msg: Message, values: dict[str, Any], where: str = "") -> None:
    """Assign ``values`` (nested dicts/lists) to ``msg``; unknown fields raise ``ValueError``."""
    _consts, fields = fielddefs()[msg._type_name]
    descs = dict(fields)
    for name, value in values.items():
        if name not in descs:
            raise ValueError(f"{msg._type_name} has no field {where + name!r}")
        setattr(msg, name, _coerce(descs[name], value, where + name))


def message_from_yaml(type_name: str, text: str | None) -> Message:
    """A message of ``type_name`` from a YAML mapping (``''`` or None: all defaults)."""
    cls = get_message(type_name)
    msg = cls()
    if text is None or not text.strip():
        return msg
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"the message values are not valid YAML: {exc}") from exc
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise ValueError(f"the message values must be a YAML mapping, got {values!r}")
    set_message_fields(msg, values)
    return msg


def message_to_dict(msg: Any) -> Any:
    """Plain data (dicts, lists, scalars) of a message, in field order."""
    if isinstance(msg, Message):
        return {name: message_to_dict(getattr(msg, name)) for name in msg._fields}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [message_to_dict(v) for v in msg]
    return msg


def message_to_yaml(msg: Any) -> str:
    """ros2 topic echo's block YAML of a message."""
    return yaml.safe_dump(message_to_dict(msg), sort_keys=False, default_flow_style=False)
