"""The ``main()`` every node executable shares: init, build, spin, clean shutdown.

Written against the rclpy API of :mod:`arm_tools.rclpy_api` only, so it behaves the same on
real rclpy and on the embedded runtime::

    def main(args: list[str] | None = None) -> int:
        return run_node(SimNode, args, "sim_node", on_exit=lambda n: n.get_logger().info(...))

A node whose constructor rejects its parameters (a ``ValueError``/``FileNotFoundError`` naming
the parameter and its range) is a usage error: the message is logged and the exit code is 2,
without a traceback. Ctrl-C and SIGTERM end the spin normally (exit code 0).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from arm_tools import rclpy_api as rclpy

N = TypeVar("N")
EXIT_USAGE = 2


def run_node(make_node: Callable[[], N], args: list[str] | None, name: str, *,
             spin: Callable[[N], None] | None = None,
             on_exit: Callable[[N], None] | None = None,
             usage_errors: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError),
             ) -> int:
    """Run one node until shutdown; returns the process exit code.

    ``spin(node)`` replaces ``rclpy.spin(node)`` (e.g. a loop that stops when the node is done);
    ``on_exit(node)`` runs before the node is destroyed, also after Ctrl-C.
    """
    rclpy.init(args=args)
    try:
        node = make_node()
    except usage_errors as exc:
        rclpy.get_logger(name).error(str(exc))
        rclpy.try_shutdown()
        return EXIT_USAGE
    ros_node: Any = node
    try:
        (spin or rclpy.spin)(node)
    except (KeyboardInterrupt, rclpy.ExternalShutdownException):
        pass
    finally:
        if on_exit is not None:
            on_exit(node)
        ros_node.destroy_node()
        rclpy.try_shutdown()
    return 0
