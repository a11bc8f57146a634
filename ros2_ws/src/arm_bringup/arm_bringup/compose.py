"""``graph_container``: every node of a graph in one process, on one executor (composition).

    ros2 run arm_bringup graph_container swingup --ros-args --params-file FILE

The nodes of :data:`arm_bringup.graph.GRAPHS` are built in the graph's order from their
``component`` classes, each under its graph name, and read their sections of the parameters
file (node name -> ``ros__parameters``) as they would in their own processes. Messages between
them stay inside the process (Fast DDS delivers within a participant without the loopback
network), which makes a lockstep round trip several times cheaper; the price is one Python
thread for all of them. The process ends when a node with ``ends_run`` reports ``done`` (the
recorder), on SIGINT/SIGTERM (each node's ``on_exit`` first), with exit code 0; a parameter
error of any node is a usage error (exit code 2).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any

import arm_tools.node_main  # noqa: F401 - first: quiet signals during the imports below
from arm_tools.node_main import run_nodes

from arm_bringup.graph import GRAPHS, NodeSpec


def load_component(spec: NodeSpec) -> type:
    """The node class named by ``spec.component`` (``module:Class``)."""
    module, _, attr = spec.component.partition(":")
    if not module or not attr:
        raise ValueError(f"component of {spec.name!r} must be 'module:Class' "
                         f"(got {spec.component!r})")
    cls: type = getattr(importlib.import_module(module), attr)
    return cls


def _factory(spec: NodeSpec, cls: type) -> Callable[[], Any]:
    def make() -> Any:
        # A node-specific remap so each node keeps its graph name in one shared process.
        return cls(cli_args=["--ros-args", "-r", f"__node:={spec.name}"])
    return make


def _on_exit(node: Any) -> None:
    hook = getattr(node, "on_exit", None)
    if hook is not None:
        hook()


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    ros_at = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    plain = argv[1:ros_at]
    if len(plain) != 1 or plain[0] not in GRAPHS:
        print(f"usage: graph_container GRAPH [--ros-args ...]; GRAPH is one of "
              f"{sorted(GRAPHS)} (got {plain})", file=sys.stderr)
        return 2
    graph = GRAPHS[plain[0]]
    factories = [_factory(spec, load_component(spec)) for spec in graph]
    enders = [i for i, spec in enumerate(graph) if spec.ends_run]

    def done(nodes: list[Any]) -> bool:
        return any(bool(getattr(nodes[i], "done", False)) for i in enders)

    return run_nodes(factories, argv, "graph_container", done=done, on_exit=_on_exit,
                     usage_errors=(ValueError, FileExistsError, FileNotFoundError))


if __name__ == "__main__":
    raise SystemExit(main())
