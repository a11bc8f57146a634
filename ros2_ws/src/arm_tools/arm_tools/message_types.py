"""Message and service classes of real rclpy by name (rosidl_runtime_py has no wheel).

::

    from arm_tools.message_types import get_message, get_service, type_name_of

    JointState = get_message("sensor_msgs/msg/JointState")   # also "sensor_msgs/JointState"
    Trigger = get_service("std_srvs/srv/Trigger")
    type_name_of(JointState())                                # "sensor_msgs/msg/JointState"

As ``rosidl_runtime_py.utilities``: ``pkg/msg/Name`` imports ``pkg.msg`` and takes ``Name``.
Unknown names raise ``UnknownTypeError`` (a ``ValueError``: ``armctl`` exits 2).
"""

from __future__ import annotations

import importlib
import os
import re
from typing import Any

from arm_tools.errors import UnknownTypeError

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def normalize_type_name(name: str, kind: str = "msg") -> str:
    """``"pkg/Name"`` or ``"pkg/<kind>/Name"`` -> ``"pkg/<kind>/Name"``; else UnknownTypeError."""
    parts = name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or parts[1] != kind or not all(_NAME.match(p) for p in parts):
        raise UnknownTypeError(
            f"invalid {'service' if kind == 'srv' else 'message'} type name {name!r} "
            f"(expected 'package/{kind}/Name', e.g. "
            f"{'std_srvs/srv/Trigger' if kind == 'srv' else 'std_msgs/msg/String'!r})"
        )
    return "/".join(parts)


def _load(name: str, kind: str) -> Any:
    full = normalize_type_name(name, kind)
    package, _, type_name = full.split("/")
    what = "service" if kind == "srv" else "message"
    try:
        module = importlib.import_module(f"{package}.{kind}")
    except ImportError as exc:
        # Only an empty AMENT_PREFIX_PATH means nothing was sourced; otherwise the package is
        # simply not there (e.g. tf2_msgs, which has no wheel).
        hint = "" if os.environ.get("AMENT_PREFIX_PATH") else (
            " (AMENT_PREFIX_PATH is empty: source the workspace's install/setup.bash)")
        raise UnknownTypeError(
            f"unknown {what} type {full!r}: the interface package {package} is not "
            f"installed{hint}"
        ) from exc
    cls = getattr(module, type_name, None)
    if cls is None or not isinstance(cls, type):
        raise UnknownTypeError(f"unknown {what} type {full!r}: {package} has no {kind} {type_name}")
    return cls


def get_message(name: str) -> Any:
    """The rclpy message class of ``"pkg/msg/Name"``."""
    return _load(name, "msg")


def get_service(name: str) -> Any:
    """The rclpy service class of ``"pkg/srv/Name"`` (``.Request``, ``.Response``)."""
    return _load(name, "srv")


def type_name_of(msg_or_class: Any) -> str:
    """``"pkg/msg/Name"`` of an rclpy message (or class); service halves give
    ``"pkg/srv/Name_Request"``."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    package, kind = cls.__module__.split(".")[:2]
    return f"{package}/{kind}/{cls.__name__}"


def is_message(value: Any) -> bool:
    """True for an rclpy (rosidl-generated) message instance."""
    return hasattr(type(value), "get_fields_and_field_types") and hasattr(
        type(value), "SLOT_TYPES"
    )
