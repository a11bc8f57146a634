"""``armctl interface show|list|package|packages``: the installed ``.msg``/``.srv``/``.action``
definitions, as ``ros2 interface`` prints them.

::

    armctl interface show arm_interfaces/srv/Controllability   # the file, comments included
    armctl interface show sensor_msgs/msg/JointState --no-comments
    armctl interface list [-m] [-s] [-a]
    armctl interface package std_srvs
    armctl interface packages

The interfaces are found as rosidl_runtime_py finds them (it has no wheel): the ament index's
``rosidl_interfaces`` resource of each package on ``AMENT_PREFIX_PATH`` lists its files, and
``<prefix>/share/<pkg>/<msg|srv|action>/<Name>.<kind>`` is the definition rosidl built from.
``show`` prints the file's lines; after each field whose type is a message, that message's
definition follows, indented by one tab per level, without comments and blank lines unless
``--all-comments`` (``--no-comments`` drops them at the top level too).
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterator
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError as AmentPackageNotFound
from ament_index_python.packages import get_package_prefix
from ament_index_python.resources import get_resource, get_resources

from arm_tools.errors import UnknownTypeError
from arm_tools.verbs.cli_node import SubParsers

KINDS = ("msg", "srv", "action")
_HEADINGS = {"msg": "Messages:", "srv": "Services:", "action": "Actions:"}
_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
})
_SEPARATOR = "---"
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def interfaces(package: str) -> dict[str, list[str]]:
    """``{"msg": [names], "srv": [...], "action": [...]}`` that ``package`` installs."""
    try:
        content, _prefix = get_resource("rosidl_interfaces", package)
    except LookupError:
        return {kind: [] for kind in KINDS}
    found: dict[str, set[str]] = {kind: set() for kind in KINDS}
    for entry in content.splitlines():
        kind, _, file_name = entry.strip().partition("/")
        stem, _, suffix = file_name.rpartition(".")
        if kind in found and suffix in ("idl", kind) and _NAME.match(stem):
            found[kind].add(stem)
    return {kind: sorted(names) for kind, names in found.items()}


def interface_packages() -> list[str]:
    """Every package on ``AMENT_PREFIX_PATH`` that installs interfaces."""
    return sorted(get_resources("rosidl_interfaces"))


def definition_path(type_name: str) -> Path:
    """The ``.msg``/``.srv``/``.action`` file of ``"pkg/kind/Name"`` (UnknownTypeError if none)."""
    parts = type_name.strip().split("/")
    if len(parts) != 3 or parts[1] not in KINDS or not all(_NAME.match(p) for p in parts):
        raise UnknownTypeError(f"invalid interface name {type_name!r} (expected "
                               "'package/msg|srv|action/Name', e.g. std_msgs/msg/String)")
    package, kind, name = parts
    try:
        prefix = Path(get_package_prefix(package))
    except (AmentPackageNotFound, ValueError) as exc:
        raise UnknownTypeError(f"unknown interface {type_name!r}: no package {package!r} on "
                               "AMENT_PREFIX_PATH") from exc
    path = prefix / "share" / package / kind / f"{name}.{kind}"
    if not path.is_file():
        raise UnknownTypeError(f"unknown interface {type_name!r}: {package} has no {kind} "
                               f"{name} (armctl interface package {package} lists them)")
    return path


def _code(line: str) -> str:
    """A definition line without its comment (a ``#`` inside quotes is text)."""
    quote = ""
    for i, char in enumerate(line):
        if quote:
            if char == quote:
                quote = ""
        elif char in "'\"":
            quote = char
        elif char == "#":
            return line[:i]
    return line


def nested_type(code: str, package: str) -> str | None:
    """``"pkg/msg/Name"`` of a field line's message type; None for primitives, constants,
    separators and blank lines."""
    tokens = code.split()
    if len(tokens) < 2 or "=" in tokens[1]:
        return None  # not a field (a constant is "type NAME=value", always primitive)
    base = re.split(r"\[|<=", tokens[0], maxsplit=1)[0]
    if base in _PRIMITIVES:
        return None
    if base in ("time", "duration"):  # ROS 1 spellings rosidl still accepts
        return f"builtin_interfaces/msg/{base.capitalize()}"
    owner, _, name = base.rpartition("/")
    return f"{owner or package}/msg/{name}"


def show_lines(type_name: str, comments: bool = True, nested_comments: bool = False,
               depth: int = 0) -> Iterator[str]:
    """The lines ``armctl interface show`` prints for ``type_name``."""
    package = type_name.split("/")[0]
    indent = "\t" * depth
    for raw in definition_path(type_name).read_text().splitlines():
        line = raw.rstrip()
        code = _code(line)
        if not comments:
            if not code.strip():
                continue  # a blank or comment-only line
            line = code.strip()
        yield f"{indent}{line}" if line else ""
        child = nested_type(code, package)
        if child is not None:
            yield from show_lines(child, comments=nested_comments,
                                  nested_comments=nested_comments, depth=depth + 1)


def _show(args: argparse.Namespace) -> int:
    lines = list(show_lines(args.type, comments=not args.no_comments,
                            nested_comments=args.all_comments))
    print("\n".join(lines))
    return 0


def _kinds(args: argparse.Namespace) -> list[str]:
    chosen = [kind for kind, flag in zip(KINDS, (args.only_msgs, args.only_srvs,
                                                 args.only_actions), strict=True) if flag]
    return chosen or list(KINDS)


def _list(args: argparse.Namespace) -> int:
    per_package = {package: interfaces(package) for package in interface_packages()}
    for kind in _kinds(args):
        print(_HEADINGS[kind])
        for package, found in per_package.items():
            for name in found[kind]:
                print(f"    {package}/{kind}/{name}")
    return 0


def _package(args: argparse.Namespace) -> int:
    if args.package not in interface_packages():
        try:
            get_package_prefix(args.package)
        except (AmentPackageNotFound, ValueError) as exc:
            raise UnknownTypeError(f"Unknown package {args.package!r} (not on "
                                   "AMENT_PREFIX_PATH)") from exc
    found = interfaces(args.package)
    for kind in _kinds(args):
        for name in found[kind]:
            print(f"{args.package}/{kind}/{name}")
    return 0


def _packages(args: argparse.Namespace) -> int:
    kinds = _kinds(args)
    for package in interface_packages():
        found = interfaces(package)
        if any(found[kind] for kind in kinds):
            print(package)
    return 0


def _add_kind_filters(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-m", "--only-msgs", action="store_true", help="only messages")
    parser.add_argument("-s", "--only-srvs", action="store_true", help="only services")
    parser.add_argument("-a", "--only-actions", action="store_true", help="only actions")


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("interface", help="show and list message, service and action "
                            "definitions")
    verbs = parser.add_subparsers(dest="interface_verb", metavar="VERB", required=True)

    p = verbs.add_parser("show", help="print an interface definition")
    p.add_argument("type", help="e.g. arm_interfaces/srv/Controllability")
    comments = p.add_mutually_exclusive_group()
    comments.add_argument("--all-comments", action="store_true",
                          help="also the comments of nested definitions")
    comments.add_argument("--no-comments", action="store_true",
                          help="no comments and no blank lines")
    p.set_defaults(func=_show)

    p = verbs.add_parser("list", help="list every installed interface")
    _add_kind_filters(p)
    p.set_defaults(func=_list)

    p = verbs.add_parser("package", help="list the interfaces of one package")
    p.add_argument("package")
    _add_kind_filters(p)
    p.set_defaults(func=_package)

    p = verbs.add_parser("packages", help="list the packages that install interfaces")
    _add_kind_filters(p)
    p.set_defaults(func=_packages)
