"""``armctl param list|get|set|dump`` over a node's rcl_interfaces parameter services.

::

    armctl param list [NODE] [--spin-time S] [--timeout S]
    armctl param get NODE NAME [--hide-type] [--timeout S]
    armctl param set NODE NAME VALUE [--timeout S]          # VALUE parsed as YAML, as ros2
    armctl param dump NODE [--timeout S] > params.yaml      # loadable with --params-file

Output as ``ros2 param``: ``list`` prints ``  name`` lines (under ``/node:`` headers when no
NODE is given), ``get`` prints ``Double value is: 1.5``, ``set`` prints ``Set parameter
successful`` or ``Setting parameter failed: <the node's reason>`` (exit 1), ``dump`` the YAML
``{/node: {ros__parameters: {...}}}`` with dotted names nested. A node without parameter
services within ``--timeout`` s is ``Node not found`` (exit 1).

An empty array has no element type of its own, and rclpy types a ``[]`` as a byte array: ``get``
asks the node (``describe_parameters``) and prints ``Array values are: []`` for a dynamically
typed parameter (the project's nodes declare theirs so), the declared type's label otherwise.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import yaml
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.parameter import PARAMETER_SEPARATOR_STRING, get_parameter_value
from rclpy.parameter import parameter_value_to_python as _to_python

from arm_tools.errors import GraphLookupError
from arm_tools.verbs.cli_node import CliSession, SubParsers, add_spin_time, cli_session
from arm_tools.verbs.node import node_names

EXIT_FAILED = 1
_LABELS = {
    ParameterType.PARAMETER_BOOL: "Boolean value is",
    ParameterType.PARAMETER_INTEGER: "Integer value is",
    ParameterType.PARAMETER_DOUBLE: "Double value is",
    ParameterType.PARAMETER_STRING: "String value is",
    ParameterType.PARAMETER_BYTE_ARRAY: "Byte values are",
    ParameterType.PARAMETER_BOOL_ARRAY: "Boolean values are",
    ParameterType.PARAMETER_INTEGER_ARRAY: "Integer values are",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "Double values are",
    ParameterType.PARAMETER_STRING_ARRAY: "String values are",
}
_ARRAYS = {ParameterType.PARAMETER_BYTE_ARRAY, ParameterType.PARAMETER_BOOL_ARRAY,
           ParameterType.PARAMETER_INTEGER_ARRAY, ParameterType.PARAMETER_DOUBLE_ARRAY,
           ParameterType.PARAMETER_STRING_ARRAY}


def plain_value(value: ParameterValue) -> Any:
    """A parameter's value as plain Python (lists, not ``array.array``s), for YAML and print."""
    python = _to_python(value)
    if hasattr(python, "tolist"):
        return python.tolist()
    if not isinstance(python, bool | int | float | str | None):
        return list(python)
    return python


def _call(cli: CliSession, target: str, service: str, srv: Any, request: Any,
          timeout_s: float) -> Any | None:
    """The response of ``<target>/<service>``; None after a signal."""
    client = cli.node.create_client(srv, f"{target.rstrip('/')}/{service}")
    try:
        if not cli.spin_until(client.service_is_ready, timeout_s):
            if not cli.running:
                return None
            raise GraphLookupError(f"Node not found: {target} (no {service} service)")
        future = client.call_async(request)
        if not cli.spin_until(future.done, timeout_s):
            if not cli.running:
                return None
            raise GraphLookupError(f"{target}/{service} did not answer within {timeout_s:g} s")
        return future.result()
    finally:
        cli.node.destroy_client(client)


def _list(args: argparse.Namespace) -> int:
    with cli_session("param_list") as cli:
        if args.node:
            targets = [args.node]
        else:
            view = cli.settled_graph(args.spin_time)
            targets = node_names([(name, ns) for ns, name in view.nodes], include_hidden=False)
        code = 0
        for target in targets:
            try:
                response = _call(cli, target, "list_parameters", ListParameters,
                                 ListParameters.Request(), args.timeout)
            except GraphLookupError as exc:
                if args.node:
                    raise
                print(str(exc), file=sys.stderr)
                code = EXIT_FAILED
                continue
            if response is None:
                return 0
            if not args.node:
                print(f"{target}:")
            for name in sorted(response.result.names):
                print(f"  {name}")
    return code


def _get(args: argparse.Namespace) -> int:
    with cli_session("param_get") as cli:
        response = _call(cli, args.node, "get_parameters", GetParameters,
                         GetParameters.Request(names=[args.name]), args.timeout)
        declared = None
        if response is not None and response.values and response.values[0].type in _ARRAYS \
                and not plain_value(response.values[0]):
            described = _call(cli, args.node, "describe_parameters", DescribeParameters,
                              DescribeParameters.Request(names=[args.name]), args.timeout)
            if described is not None and described.descriptors:
                descriptor = described.descriptors[0]
                # rclpy keeps a dynamically typed parameter's descriptor type at its value's
                declared = None if descriptor.dynamic_typing else descriptor.type
    if response is None:
        return 0
    if not response.values:
        print(f"Parameter not set: {args.name}")  # ros2: the node does not know the name
        return EXIT_FAILED
    value = response.values[0]
    if value.type == ParameterType.PARAMETER_NOT_SET:
        print("Parameter not set.")
        return EXIT_FAILED
    python = plain_value(value)
    label = _LABELS[value.type]
    if value.type in _ARRAYS and not python:
        label = _LABELS.get(declared, "Array values are")
    print(python if args.hide_type else f"{label}: {python}")
    return 0


def _set(args: argparse.Namespace) -> int:
    parameter = Parameter(name=args.name, value=get_parameter_value(string_value=args.value))
    with cli_session("param_set") as cli:
        response = _call(cli, args.node, "set_parameters", SetParameters,
                         SetParameters.Request(parameters=[parameter]), args.timeout)
    if response is None:
        return 0
    result = response.results[0]
    if result.successful:
        print("Set parameter successful")
        return 0
    print(f"Setting parameter failed: {result.reason}")
    return EXIT_FAILED


def nested_parameters(names: list[str], values: list[Any]) -> dict[str, Any]:
    """``{"a.b": 1, "c": 2}`` -> ``{"a": {"b": 1}, "c": 2}`` (the params-file layout)."""
    tree: dict[str, Any] = {}
    for name, value in zip(names, values, strict=True):
        *path, leaf = name.split(PARAMETER_SEPARATOR_STRING)
        branch = tree
        for part in path:
            branch = branch.setdefault(part, {})
        branch[leaf] = value
    return tree


def _dump(args: argparse.Namespace) -> int:
    target = args.node if args.node.startswith("/") else f"/{args.node}"
    with cli_session("param_dump") as cli:
        listed = _call(cli, target, "list_parameters", ListParameters,
                       ListParameters.Request(), args.timeout)
        if listed is None:
            return 0
        names = sorted(listed.result.names)
        got = _call(cli, target, "get_parameters", GetParameters,
                    GetParameters.Request(names=names), args.timeout)
        if got is None:
            return 0
    if len(got.values) != len(names):
        raise GraphLookupError(f"{target}/get_parameters answered {len(got.values)} values "
                               f"for {len(names)} names")
    tree = nested_parameters(names, [plain_value(v) for v in got.values])
    print(yaml.safe_dump({target: {"ros__parameters": tree}}, default_flow_style=False))
    return 0


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("param", help="list, get, set and dump node parameters")
    verbs = parser.add_subparsers(dest="param_verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list parameters of one or all nodes")
    p.add_argument("node", nargs="?", default=None)
    add_spin_time(p)
    p.add_argument("--timeout", type=float, default=5.0)
    p.set_defaults(func=_list)
    p = verbs.add_parser("get", help="print a parameter's value")
    p.add_argument("node")
    p.add_argument("name")
    p.add_argument("--hide-type", action="store_true", help="print only the value")
    p.add_argument("--timeout", type=float, default=5.0)
    p.set_defaults(func=_get)
    p = verbs.add_parser("set", help="set a parameter (value parsed as YAML)")
    p.add_argument("node")
    p.add_argument("name")
    p.add_argument("value")
    p.add_argument("--timeout", type=float, default=5.0)
    p.set_defaults(func=_set)
    p = verbs.add_parser("dump", help="print a node's parameters as a params file (YAML)")
    p.add_argument("node")
    p.add_argument("--timeout", type=float, default=5.0)
    p.set_defaults(func=_dump)
