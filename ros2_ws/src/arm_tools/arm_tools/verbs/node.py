"""``armctl node list|info``: the nodes of the graph, as ``ros2 node`` prints them.

::

    armctl node list [-a/--all] [-c/--count-nodes] [--spin-time S]
    armctl node info NODE [--include-hidden] [--spin-time S]

Hidden nodes (a name starting with ``_``, such as armctl's own) are shown only with ``--all``;
``info`` leaves out hidden topics and services (a name part starting with ``_``, e.g. an
action's ``/_action/...``) unless ``--include-hidden``. Both wait for discovery to settle
(``cli_node.settled_graph``); an unknown node is exit 1.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from rclpy.action.graph import (
    get_action_client_names_and_types_by_node,
    get_action_server_names_and_types_by_node,
)
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from arm_tools.errors import GraphLookupError
from arm_tools.verbs.cli_node import SubParsers, add_spin_time, cli_session


def fully_qualified(name: str, namespace: str) -> str:
    """``/ns/name`` of a node (``/name`` in the root namespace)."""
    return f"{namespace.rstrip('/')}/{name}"


def node_names(names_and_namespaces: list[tuple[str, str]], include_hidden: bool) -> list[str]:
    """Sorted, de-duplicated fully qualified names, hidden ones only if asked."""
    return sorted({fully_qualified(n, ns) for n, ns in names_and_namespaces
                   if include_hidden or not n.startswith("_")})


def _list(args: argparse.Namespace) -> int:
    with cli_session("node_list") as cli:
        view = cli.settled_graph(args.spin_time)
        if not cli.running:
            return 0  # a signal
    found = node_names([(name, ns) for ns, name in view.nodes], args.all)
    if args.count_nodes:
        print(len(found))
    else:
        for name in found:
            print(name)
    return 0


def split_name(full_name: str) -> tuple[str, str]:
    """``"/ns/name"`` -> ``("/ns", "name")`` (a name without ``/`` is in the root namespace)."""
    full = full_name if full_name.startswith("/") else f"/{full_name}"
    namespace, _, name = full.rpartition("/")
    return namespace or "/", name


def _section(title: str, names_and_types: list[tuple[str, list[str]]],
             include_hidden: bool) -> list[str]:
    rows = [f"    {name}: {', '.join(types)}" for name, types in sorted(names_and_types)
            if include_hidden or not topic_or_service_is_hidden(name)]
    # ros2 node info prints an empty line for an empty section
    return [f"  {title}:", *(rows or [""])]


def _info(args: argparse.Namespace) -> int:
    namespace, name = split_name(args.node_name)
    target = fully_qualified(name, namespace)
    with cli_session("node_info") as cli:
        view = cli.settled_graph(args.spin_time,
                                 found=lambda v: target in v.node_names())
        if not cli.running:
            return 0
        if target not in view.node_names():
            raise GraphLookupError(f"Unable to find node '{target}'")
        same = [n for n, ns in cli.node.get_node_names_and_namespaces()
                if fully_qualified(n, ns) == target]
        if len(same) > 1:
            print(f'There are {len(same)} nodes in the graph with the exact name "{target}". '
                  "You are seeing information about only one of them.", file=sys.stderr)
        node: Any = cli.node
        hidden = args.include_hidden
        lines = [target,
                 *_section("Subscribers",
                           node.get_subscriber_names_and_types_by_node(name, namespace), hidden),
                 *_section("Publishers",
                           node.get_publisher_names_and_types_by_node(name, namespace), hidden),
                 *_section("Service Servers",
                           node.get_service_names_and_types_by_node(name, namespace), hidden),
                 *_section("Service Clients",
                           node.get_client_names_and_types_by_node(name, namespace), hidden),
                 *_section("Action Servers",
                           get_action_server_names_and_types_by_node(node, name, namespace),
                           hidden),
                 *_section("Action Clients",
                           get_action_client_names_and_types_by_node(node, name, namespace),
                           hidden)]
    print("\n".join(lines))
    return 0


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("node", help="list nodes and show what one publishes and serves")
    verbs = parser.add_subparsers(dest="node_verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list nodes")
    p.add_argument("-a", "--all", action="store_true", help="include hidden nodes")
    p.add_argument("-c", "--count-nodes", action="store_true", help="print only the count")
    add_spin_time(p)
    p.set_defaults(func=_list)
    p = verbs.add_parser("info", help="a node's subscribers, publishers, services and actions")
    p.add_argument("node_name", help="e.g. /sim_node")
    p.add_argument("--include-hidden", action="store_true",
                   help="also hidden topics, services and actions")
    add_spin_time(p)
    p.set_defaults(func=_info)
