"""``armctl node list``: the nodes of the graph, as ``ros2 node list`` prints them.

::

    armctl node list [-a/--all] [-c/--count-nodes] [--spin-time S]

Hidden nodes (a name starting with ``_``, such as armctl's own) are shown only with ``--all``.
"""

from __future__ import annotations

import argparse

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


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("node", help="list nodes")
    verbs = parser.add_subparsers(dest="node_verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list nodes")
    p.add_argument("-a", "--all", action="store_true", help="include hidden nodes")
    p.add_argument("-c", "--count-nodes", action="store_true", help="print only the count")
    add_spin_time(p)
    p.set_defaults(func=_list)
