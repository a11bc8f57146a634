"""What every graph verb of armctl shares: one hidden rclpy node, signals, waits, QoS choice.

::

    with cli_session("topic_echo") as cli:        # SIGINT/SIGTERM only set cli.stop
        sub = cli.node.create_subscription(...)
        cli.spin_until(lambda: done, timeout_s=5.0)   # False on a signal or timeout
        cli.sleep(0.5)                                # wakes at once on a signal
        if not cli.running: ...

Signals follow ``arm_tools.node_main``: the handlers only set a flag, the executor spins in
short slices and the loop ends between callbacks; then the node is destroyed and the context
shut down, so no callback runs against a dead context and nothing is logged to one. The
verb returns 0 (``armctl`` exits 0, no traceback).

The node is named ``_armctl_<verb>_<pid>``: a leading underscore hides it (and its services)
from ``armctl node list`` and ``ros2 node list``, as ros2cli's own nodes are hidden.

QoS, as ``ros2 topic echo`` and ``ros2 bag record`` choose it: ``publisher_profiles(node,
topic)`` are the offered profiles of the topic's publishers
(``get_publishers_info_by_topic``), ``adaptive_qos(profiles)`` is reliable (or
transient-local) only if every publisher offers it, else best effort (volatile).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import rclpy
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from arm_tools.node_main import SLICE_S, StopRequest, init, make_executor, stop_on_signals

SubParsers = Any  # argparse._SubParsersAction[argparse.ArgumentParser]


@dataclass
class CliSession:
    """The node, its executor and the stop flag of one armctl verb."""

    node: Node
    executor: Executor
    stop: StopRequest

    @property
    def running(self) -> bool:
        """No signal yet and the context is alive."""
        return not self.stop and self.node.context.ok()

    def spin_until(self, done: Callable[[], bool], timeout_s: float = math.inf) -> bool:
        """Spin until ``done()``; False if a signal or ``timeout_s`` came first."""
        deadline = time.monotonic() + timeout_s
        while self.running:
            if done():
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(left, SLICE_S))
        return False

    def spin_for(self, seconds: float) -> bool:
        """Spin for ``seconds``; False if a signal came first."""
        self.spin_until(lambda: False, seconds)
        return self.running

    def sleep(self, seconds: float) -> bool:
        """Sleep without spinning; wakes at once on a signal (then False)."""
        if seconds > 0:
            self.stop.wait(seconds)
        return self.running


@contextmanager
def cli_session(verb: str) -> Iterator[CliSession]:
    """An rclpy context and one hidden node for ``verb``; everything shut down on exit."""
    with stop_on_signals() as stop:
        init(args=[])
        try:
            node = rclpy.create_node(
                f"_armctl_{verb}_{os.getpid()}", start_parameter_services=False
            )
            executor = make_executor("single")
            executor.add_node(node)
            try:
                yield CliSession(node, executor, stop)
            finally:
                executor.remove_node(node)
                executor.shutdown(timeout_sec=1.0)
                node.destroy_node()
        finally:
            rclpy.try_shutdown()


def topic_types(node: Node) -> dict[str, list[str]]:
    """``{topic: [types]}`` of the graph now."""
    return dict(node.get_topic_names_and_types())


def wait_for_topic_type(cli: CliSession, topic: str, timeout_s: float) -> str | None:
    """The type of ``topic`` once discovery shows it (None after ``timeout_s`` or a signal)."""
    found: list[str] = []

    def seen() -> bool:
        types = topic_types(cli.node).get(topic)
        if types:
            found.append(sorted(types)[0])
        return bool(found)

    cli.spin_until(seen, timeout_s)
    return found[0] if found else None


def publisher_profiles(node: Node, topic: str) -> list[QoSProfile]:
    """The offered QoS profiles of the topic's current publishers."""
    return [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]


def adaptive_qos(profiles: list[QoSProfile], depth: int = 10) -> QoSProfile:
    """ros2 echo/rosbag2's choice: reliable / transient-local only if every publisher is
    (no publishers yet: rclpy's default, reliable and volatile)."""
    reliable = not profiles or all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in profiles
    )
    transient = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def policy(enum: Any, name: str) -> Any:
    """``policy(ReliabilityPolicy, "best_effort")`` -> the enum member (argparse checked it)."""
    return enum[name.upper().replace("-", "_")]
