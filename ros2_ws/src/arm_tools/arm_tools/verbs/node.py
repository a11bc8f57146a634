"""``armctl node list``: nodes announced on ros_discovery_info (as ``ros2 node list``)."""

from __future__ import annotations

import argparse

from arm_tools.embedded import graph
from arm_tools.verbs._common import SubParsers, cli_node


def _list(args: argparse.Namespace) -> int:
    with cli_node("node_list") as node:
        own = node.get_fully_qualified_name()
        found = graph.node_names(node.context, wait_s=args.spin_time)
    for namespace, name in found:
        fq = (namespace.rstrip("/") or "") + "/" + name
        if fq != own and not name.startswith("_"):
            print(fq)
    return 0


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("node", help="list nodes")
    verbs = parser.add_subparsers(dest="node_verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list nodes")
    p.add_argument("--spin-time", type=float, default=0.5)
    p.set_defaults(func=_list)
