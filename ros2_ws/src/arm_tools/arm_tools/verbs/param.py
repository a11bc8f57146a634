"""``armctl param list|get|set`` over the nodes' parameter services (ros2 param's output)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from arm_tools.embedded import graph
from arm_tools.embedded.arguments import parse_value
from arm_tools.embedded.messages import get_service
from arm_tools.embedded.parameters import Parameter, ParameterType, parameter_value_to_python
from arm_tools.verbs._common import SubParsers, cli_node

EXIT_FAILED = 1
_LABELS = {
    ParameterType.BOOL: "Boolean value is",
    ParameterType.INTEGER: "Integer value is",
    ParameterType.DOUBLE: "Double value is",
    ParameterType.STRING: "String value is",
    ParameterType.BYTE_ARRAY: "Byte values are",
    ParameterType.BOOL_ARRAY: "Boolean values are",
    ParameterType.INTEGER_ARRAY: "Integer values are",
    ParameterType.DOUBLE_ARRAY: "Double values are",
    ParameterType.STRING_ARRAY: "String values are",
}


def _call(node: Any, target: str, service: str, srv_type: str, request: Any, timeout: float) -> Any:
    srv = get_service(f"rcl_interfaces/srv/{srv_type}")
    client = node.create_client(srv, f"{target.rstrip('/')}/{service}")
    if not client.wait_for_service(timeout_sec=timeout):
        raise LookupError(f"Node not found: {target} (no {service} service)")
    return client.call(request, timeout_sec=timeout)


def _list(args: argparse.Namespace) -> int:
    srv = get_service("rcl_interfaces/srv/ListParameters")
    with cli_node("param_list") as node:
        if args.node:
            targets = [args.node]
        else:
            found = graph.node_names(node.context, wait_s=args.spin_time)
            targets = [(ns.rstrip("/") or "") + "/" + n for ns, n in found if not n.startswith("_")]
        code = 0
        for target in targets:
            try:
                response = _call(
                    node, target, "list_parameters", "ListParameters", srv.Request(), args.timeout
                )
            except (LookupError, TimeoutError) as exc:
                print(str(exc), file=sys.stderr)
                code = EXIT_FAILED
                continue
            if not args.node:
                print(f"{target}:")
            for name in sorted(response.result.names):
                print(f"  {name}")
    return code


def _get(args: argparse.Namespace) -> int:
    srv = get_service("rcl_interfaces/srv/GetParameters")
    with cli_node("param_get") as node:
        try:
            response = _call(
                node,
                args.node,
                "get_parameters",
                "GetParameters",
                srv.Request(names=[args.name]),
                args.timeout,
            )
        except (LookupError, TimeoutError) as exc:
            print(str(exc), file=sys.stderr)
            return EXIT_FAILED
    (value,) = response.values
    kind = ParameterType(value.type)
    if kind == ParameterType.NOT_SET:
        print("Parameter not set.")
        return EXIT_FAILED
    print(f"{_LABELS[kind]}: {parameter_value_to_python(value)}")
    return 0


def _set(args: argparse.Namespace) -> int:
    srv = get_service("rcl_interfaces/srv/SetParameters")
    param = Parameter(args.name, value=parse_value(args.value))
    with cli_node("param_set") as node:
        try:
            response = _call(
                node,
                args.node,
                "set_parameters",
                "SetParameters",
                srv.Request(parameters=[param.to_parameter_msg()]),
                args.timeout,
            )
        except (LookupError, TimeoutError) as exc:
            print(str(exc), file=sys.stderr)
            return EXIT_FAILED
    (result,) = response.results
    if result.successful:
        print("Set parameter successful")
        return 0
    print(f"Setting parameter failed: {result.reason}")
    return EXIT_FAILED


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("param", help="list, get and set node parameters")
    verbs = parser.add_subparsers(dest="param_verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list parameters of one or all nodes")
    p.add_argument("node", nargs="?", default=None)
    p.add_argument("--spin-time", type=float, default=0.5)
    p.add_argument("--timeout", type=float, default=5.0)
    p.set_defaults(func=_list)
    p = verbs.add_parser("get", help="print a parameter's value")
    p.add_argument("node")
    p.add_argument("name")
    p.add_argument("--timeout", type=float, default=5.0)
    p.set_defaults(func=_get)
    p = verbs.add_parser("set", help="set a parameter (value parsed as YAML)")
    p.add_argument("node")
    p.add_argument("name")
    p.add_argument("value")
    p.add_argument("--timeout", type=float, default=5.0)
    p.set_defaults(func=_set)
