"""``--ros-args`` parsing, remapping rules and parameter files, as rcl does it.

Supported inside ``--ros-args ... [--]`` (several sections allowed):
``-p/--param name:=value``, ``-r/--remap [node:]from:=to`` (including ``__node:=`` and
``__ns:=``), ``--params-file FILE``, ``--log-level [logger:=]level``, ``-e/--enclave``, and the
logging switches ``--enable/--disable-{rosout,stdout,external-lib}-logs`` (accepted, ignored).
Anything else raises ``RosArgsError``; unreadable or malformed files raise ``ParamsFileError``.

Parameter values are YAML scalars or flow sequences, as rcl parses them (``1`` is an int,
``1.0`` a double, ``true`` a bool, ``[1, 2]`` an int array, anything else a string).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from arm_tools.errors import ParamsFileError, RosArgsError

_ROS_ARGS = "--ros-args"
_LOG_SWITCHES = {
    f"--{state}-{what}-logs"
    for state in ("enable", "disable")
    for what in ("rosout", "stdout", "external-lib")
}
LOG_LEVELS = ("debug", "info", "warn", "error", "fatal", "unset")


@dataclass(frozen=True)
class Remap:
    """One ``[node:]from:=to`` rule (``from`` may be ``__node`` or ``__ns``)."""

    source: str
    target: str
    node: str | None = None


@dataclass
class RosArgs:
    """What ``--ros-args`` sections carry, in order of appearance."""

    remaps: list[Remap] = field(default_factory=list)
    # ("file", path) or ("param", (node_or_None, name, value)) in the order given.
    param_sources: list[tuple[str, Any]] = field(default_factory=list)
    log_levels: dict[str, str] = field(default_factory=dict)
    enclave: str | None = None

    def extend(self, other: RosArgs) -> None:
        self.remaps.extend(other.remaps)
        self.param_sources.extend(other.param_sources)
        self.log_levels.update(other.log_levels)
        self.enclave = other.enclave or self.enclave


def parse_value(text: str) -> Any:
    """A parameter value from its command-line text (YAML, like rcl)."""
    try:
        value = yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError:
        return text
    if value is None:
        return text
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list):
        return value
    return text


def _split_assignment(text: str, flag: str) -> tuple[str, str]:
    if ":=" not in text:
        raise RosArgsError(f"{flag} expects 'name:=value', got {text!r}")
    name, value = text.split(":=", 1)
    if not name:
        raise RosArgsError(f"{flag} expects 'name:=value', got {text!r}")
    return name, value


def split_ros_args(argv: list[str]) -> tuple[list[str], list[list[str]]]:
    """Split ``argv`` into the non-ROS arguments and the ``--ros-args`` sections."""
    user: list[str] = []
    sections: list[list[str]] = []
    i = 0
    while i < len(argv):
        if argv[i] == _ROS_ARGS:
            section: list[str] = []
            i += 1
            while i < len(argv) and argv[i] not in ("--", _ROS_ARGS):
                section.append(argv[i])
                i += 1
            if i < len(argv) and argv[i] == "--":
                i += 1
            sections.append(section)
            continue
        user.append(argv[i])
        i += 1
    return user, sections


def remove_ros_args(argv: list[str]) -> list[str]:
    """``rclpy.utilities.remove_ros_args``."""
    return split_ros_args(argv)[0]


def parse_ros_args(argv: list[str]) -> RosArgs:
    """All ``--ros-args`` sections of ``argv``; ``RosArgsError`` on anything malformed."""
    out = RosArgs()
    for section in split_ros_args(argv)[1]:
        out.extend(_parse_section(section))
    return out


def _need(section: list[str], i: int, flag: str) -> str:
    if i + 1 >= len(section):
        raise RosArgsError(f"argument {flag} needs a value")
    return section[i + 1]


def _parse_section(section: list[str]) -> RosArgs:
    out = RosArgs()
    i = 0
    while i < len(section):
        flag = section[i]
        if flag in ("-p", "--param"):
            name, value = _split_assignment(_need(section, i, flag), flag)
            node: str | None = None
            if ":" in name:
                node, name = name.split(":", 1)
            _check_param_name(name, flag)
            out.param_sources.append(("param", (node, name, parse_value(value))))
            i += 2
        elif flag in ("-r", "--remap"):
            source, target = _split_assignment(_need(section, i, flag), flag)
            node = None
            if ":" in source:
                node, source = source.split(":", 1)
            if not target:
                raise RosArgsError(f"{flag} {source}:= has an empty replacement")
            out.remaps.append(Remap(source, target, node))
            i += 2
        elif flag == "--params-file":
            path = Path(_need(section, i, flag))
            load_params_file(path)  # fail early with a clear message
            out.param_sources.append(("file", path))
            i += 2
        elif flag == "--log-level":
            value = _need(section, i, flag)
            logger, level = value.split(":=", 1) if ":=" in value else ("", value)
            if level.lower() not in LOG_LEVELS:
                raise RosArgsError(
                    f"--log-level {value!r}: level must be one of {', '.join(LOG_LEVELS)}"
                )
            out.log_levels[logger] = level.lower()
            i += 2
        elif flag in ("-e", "--enclave"):
            out.enclave = _need(section, i, flag)
            i += 2
        elif flag in _LOG_SWITCHES:
            i += 1
        else:
            raise RosArgsError(f"unknown --ros-args argument {flag!r}")
    return out


def _check_param_name(name: str, flag: str) -> None:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]*", name):
        raise RosArgsError(f"{flag}: invalid parameter name {name!r}")


# --------------------------------------------------------------------------- params files


def load_params_file(path: Path) -> dict[str, dict[str, Any]]:
    """``{node_key: {param: value}}`` from a ROS 2 parameter file (nested names joined by '.').

    Keys are node names as written (``/**``, ``/ns/node``, ``node``, ``/**/node``); nested
    namespace dictionaries (``/ns: {node: {ros__parameters: ...}}``) are joined with '/'.
    """
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ParamsFileError(f"cannot read params file {str(path)!r}: {exc.strerror}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParamsFileError(f"params file {str(path)!r} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ParamsFileError(f"params file {str(path)!r} must map node names to parameters")
    out: dict[str, dict[str, Any]] = {}
    _collect_nodes(data, "", out, str(path))
    if not out:
        raise ParamsFileError(f"params file {str(path)!r} has no 'ros__parameters' section")
    return out


def _collect_nodes(
    data: dict[Any, Any], prefix: str, out: dict[str, dict[str, Any]], src: str
) -> None:
    for key, value in data.items():
        key = str(key)
        if key == "ros__parameters":
            if not isinstance(value, dict):
                raise ParamsFileError(f"{src}: 'ros__parameters' of {prefix!r} must be a mapping")
            params = out.setdefault(prefix or "/**", {})
            params.update(_flatten(value, "", src))
        elif isinstance(value, dict):
            joined = key if not prefix else prefix.rstrip("/") + "/" + key.lstrip("/")
            _collect_nodes(value, joined, out, src)
        else:
            raise ParamsFileError(
                f"{src}: expected 'ros__parameters' under {prefix or '/'}, found {key!r}"
            )


def _flatten(data: dict[Any, Any], prefix: str, src: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + ".", src))
        elif value is None:
            raise ParamsFileError(f"{src}: parameter {name!r} has no value")
        else:
            out[name] = value
    return out


def node_key_matches(key: str, fq_node_name: str) -> bool:
    """Whether a params-file node key applies to ``fq_node_name`` (``/ns/node``)."""
    if not key.startswith("/"):
        key = "/" + key
    pattern = ""
    for part in re.split(r"(\*\*|\*)", key):
        if part == "**":
            pattern += ".*"
        elif part == "*":
            pattern += "[^/]*"
        else:
            pattern += re.escape(part)
    # "/**/node" must also match "/node" (zero namespaces).
    pattern = pattern.replace("/.*/", "(/.*)?/")
    return re.fullmatch(pattern, fq_node_name) is not None


def parameter_overrides(args: RosArgs, fq_node_name: str) -> dict[str, Any]:
    """Parameter values that apply to one node, later sources winning."""
    node_name = fq_node_name.rsplit("/", 1)[-1]
    out: dict[str, Any] = {}
    for kind, payload in args.param_sources:
        if kind == "file":
            for key, params in load_params_file(payload).items():
                if node_key_matches(key, fq_node_name):
                    out.update(params)
        else:
            node, name, value = payload
            if node is None or node in (node_name, fq_node_name):
                out[name] = value
    return out
