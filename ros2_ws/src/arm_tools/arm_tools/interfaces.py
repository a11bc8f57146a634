"""Interface definitions read from the same ``.msg``/``.srv`` files real ROS 2 builds from.

The standard Jazzy definitions come from rosbags' Jazzy typestore; the project's own come from
the ``arm_interfaces`` package, found (first match wins) through

1. ``ARM_INTERFACES_PATH`` (a directory holding ``msg/`` and ``srv/``),
2. ``AMENT_PREFIX_PATH`` (``<prefix>/share/arm_interfaces``, where rosidl installs the files),
3. the source workspace this module lives in (``ros2_ws/src/arm_interfaces``).

A service ``pkg/srv/Name`` is registered as the two messages ``pkg/srv/Name_Request`` and
``pkg/srv/Name_Response`` (rosidl's naming; their DDS types are ``pkg::srv::dds_::Name_Request_``).

::

    from arm_tools.interfaces import typestore, ensure_message

    store = typestore()                          # cached; Jazzy + arm_interfaces + extras
    ensure_message(store, "foo_msgs/msg/Bar")    # also any installed package's .msg files
    message_definition("sensor_msgs/msg/JointState")

``ensure_message`` registers a type the store does not know from
``<prefix>/share/<pkg>/msg/<Name>.msg`` on ``AMENT_PREFIX_PATH`` (with the types it uses), so
``armctl bag record`` can store any message an installed package defines.
"""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

from arm_tools.errors import InterfaceNotFoundError, UnknownTypeError

INTERFACE_PACKAGES = ("arm_interfaces",)

# Jazzy definitions that rosbags' typestore does not carry (std_srvs; from ros2/common_interfaces).
EXTRA_DEFINITIONS: dict[str, str] = {
    "std_srvs/srv/Trigger": "---\nbool success\nstring message\n",
    "std_srvs/srv/Empty": "---\n",
    "std_srvs/srv/SetBool": "bool data\n---\nbool success\nstring message\n",
    # Parameter services (ros2/rcl_interfaces), references spelled out for the parser.
    "rcl_interfaces/srv/ListParameters": "uint64 DEPTH_RECURSIVE=0\nstring[] prefixes\n"
    "uint64 depth\n---\nrcl_interfaces/ListParametersResult result\n",
    "rcl_interfaces/srv/GetParameters": "string[] names\n---\n"
    "rcl_interfaces/ParameterValue[] values\n",
    "rcl_interfaces/srv/SetParameters": "rcl_interfaces/Parameter[] parameters\n---\n"
    "rcl_interfaces/SetParametersResult[] results\n",
    "rcl_interfaces/srv/SetParametersAtomically": "rcl_interfaces/Parameter[] parameters\n---\n"
    "rcl_interfaces/SetParametersResult result\n",
    "rcl_interfaces/srv/DescribeParameters": "string[] names\n---\n"
    "rcl_interfaces/ParameterDescriptor[] descriptors\n",
    "rcl_interfaces/srv/GetParameterTypes": "string[] names\n---\nuint8[] types\n",
}


def find_interface_dir(package: str) -> Path:
    """Directory holding ``msg/`` and ``srv/`` of ``package`` (search order in the module doc)."""
    env = os.environ.get("ARM_INTERFACES_PATH")
    if env and package == "arm_interfaces":
        return Path(env)
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidate = Path(prefix) / "share" / package
        if (candidate / "msg").is_dir() or (candidate / "srv").is_dir():
            return candidate
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "ros2_ws" / "src" / package
        if candidate.is_dir():
            return candidate
        if parent.name == "src" and (parent / package).is_dir():
            return parent / package
    raise InterfaceNotFoundError(
        f"interface package {package!r} not found: set ARM_INTERFACES_PATH, source a ROS 2 "
        "workspace that installs it, or run from the source tree"
    )


def split_service(text: str) -> tuple[str, str]:
    """Request and response halves of a ``.srv`` definition (split at the ``---`` line)."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.strip() == "---":
            return "\n".join(lines[:i]) + "\n", "\n".join(lines[i + 1 :]) + "\n"
    raise ValueError("service definition has no '---' separator line")


def _register_service(store: Typestore, name: str, text: str) -> None:
    request, response = split_service(text)
    types = {}
    for suffix, body in (("_Request", request), ("_Response", response)):
        # rosidl gives an empty structure one uint8 member (rosidl_parser/definition.py).
        if not body.strip():
            body = "uint8 structure_needs_at_least_one_member\n"
        # rosbags' msg parser files every type under "msg/"; services live under "srv/".
        (parsed,) = get_types_from_msg(body, name + suffix).values()
        types[name + suffix] = parsed
    store.register(types)


def package_definitions(package: str) -> dict[str, str]:
    """``{"pkg/msg/Name": text, "pkg/srv/Name": text}`` for every file of an interface package."""
    root = find_interface_dir(package)
    out: dict[str, str] = {}
    for kind in ("msg", "srv"):
        for path in sorted((root / kind).glob(f"*.{kind}")):
            out[f"{package}/{kind}/{path.stem}"] = path.read_text()
    return out


@cache
def typestore() -> Typestore:
    """rosbags Jazzy typestore with the project's and the extra standard definitions registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    definitions = dict(EXTRA_DEFINITIONS)
    for package in INTERFACE_PACKAGES:
        definitions.update(package_definitions(package))
    for name, text in definitions.items():
        if "/srv/" in name:
            _register_service(store, name, text)
        else:
            store.register(get_types_from_msg(text, name))
    return store


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` text of a registered message type (as stored in bags)."""
    store = typestore()
    return store.generate_msgdef(type_name)[0]


def _find_msg_file(type_name: str) -> Path | None:
    package, kind, name = type_name.split("/")
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidate = Path(prefix) / "share" / package / kind / f"{name}.msg"
        if candidate.is_file():
            return candidate
    return None


def ensure_message(store: Typestore, type_name: str) -> None:
    """Register ``type_name`` (and what it uses) from the installed ``.msg`` files if the
    store lacks it; ``UnknownTypeError`` when no definition is installed."""
    pending = [type_name]
    while pending:
        name = pending.pop()
        if name in store.fielddefs:
            continue
        path = _find_msg_file(name) if name.count("/") == 2 else None
        if path is None:
            raise UnknownTypeError(
                f"no message definition for {name!r} (not in the Jazzy store, no .msg file on "
                "AMENT_PREFIX_PATH)"
            )
        types = get_types_from_msg(path.read_text(), name)
        missing = sorted(_used_types(types) - set(store.fielddefs) - set(types))
        if missing:
            pending += [name, *missing]  # come back once the types it uses are in
            continue
        store.register(types)


def _used_types(types: dict[str, Any]) -> set[str]:
    used: set[str] = set()

    def visit(desc: Any) -> None:
        kind, detail = desc
        if kind == Nodetype.NAME:
            used.add(detail)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            visit(detail[0])

    for _consts, fields in types.values():
        for _name, desc in fields:
            visit(desc)
    return used


def canonical_cdr(raw: bytes, type_name: str) -> bytes:
    """``raw`` (CDR of ``type_name``) re-encoded by rosbags: exactly the message's length,
    every padding byte zero. The same message always gives the same bytes.

    Why: on the Jazzy wheels (rmw_fastrtps_cpp) ``rclpy.serialization.serialize_message``
    returns the *estimated* buffer length, e.g. 60 bytes for a JointState that is 52 bytes on
    the wire, with stale memory in the alignment padding and the tail: rosbags (and so every
    reader of the project's bags) rejects such a record ("CDR message size mismatch"), and two
    processes serialize one message to different bytes. Bags and the nodes' byte templates
    (``arm_tools.wire``) both go through here.
    """
    store = typestore()
    msgdef = store.get_msgdef(type_name)
    little = bool(raw[1])
    decode = msgdef.deserialize_cdr_le if little else msgdef.deserialize_cdr_be
    message, _end = decode(raw[4:], 0, msgdef.cls, store)
    return bytes(store.serialize_cdr(message, type_name, little_endian=little))
