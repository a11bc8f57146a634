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

Discovery (``settled_graph``): a new participant learns of the others one at a time, each
0.1-3.8 s after it started (measured on this machine, Fast DDS with LOCALHOST discovery, 48
runs against 3-4 running nodes; graceful shutdowns vanish at once, a SIGKILLed node after its
20 s lease), with silences of up to 2.8 s between two arrivals. So a list waits until the
graph (its visible part: other armctl runs' hidden nodes come and go) has been quiet for
``DISCOVERY_QUIET_S`` and at least ``DISCOVERY_MIN_S`` have passed since its node was
created, at most ``DISCOVERY_MAX_S``; a lookup (``node info``, ``topic
type``, ...) ends sooner, once what it looks for is there and quiet.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import rclpy
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from arm_tools.errors import UsageError
from arm_tools.node_main import SLICE_S, StopRequest, init, make_executor, stop_on_signals

SubParsers = Any  # argparse._SubParsersAction[argparse.ArgumentParser]

DISCOVERY_MIN_S = 4.0     # the latest arrival measured was 3.8 s after the participant started
DISCOVERY_QUIET_S = 1.0   # ... and the graph must have stopped changing for this long
DISCOVERY_MAX_S = 10.0    # a graph that never stops changing: answer with what is there
_POLL_S = 0.05


@dataclass(frozen=True)
class GraphView:
    """What discovery shows at one moment: nodes, topics and services with their types."""

    nodes: frozenset[tuple[str, str]]                 # (namespace, name)
    topics: dict[str, tuple[str, ...]] = field(hash=False)
    services: dict[str, tuple[str, ...]] = field(hash=False)

    @classmethod
    def of(cls, node: Node) -> GraphView:
        return cls(frozenset((ns, name) for name, ns in node.get_node_names_and_namespaces()),
                   {t: tuple(sorted(types)) for t, types in node.get_topic_names_and_types()},
                   {s: tuple(sorted(types)) for s, types in node.get_service_names_and_types()})

    def node_names(self) -> set[str]:
        """Fully qualified names (``/ns/name``)."""
        return {f"{ns.rstrip('/')}/{name}" for ns, name in self.nodes}

    def visible(self) -> tuple[frozenset[tuple[str, str]], dict[str, tuple[str, ...]],
                               dict[str, tuple[str, ...]]]:
        """Without hidden nodes, topics and services: other armctl runs come and go."""
        return (frozenset((ns, n) for ns, n in self.nodes if not n.startswith("_")),
                {t: v for t, v in self.topics.items() if not topic_or_service_is_hidden(t)},
                {s: v for s, v in self.services.items() if not topic_or_service_is_hidden(s)})


@dataclass
class CliSession:
    """The node, its executor and the stop flag of one armctl verb."""

    node: Node
    executor: Executor
    stop: StopRequest
    started: float = field(default_factory=time.monotonic)  # when the participant was created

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

    def settled_graph(self, spin_time: float | None = None,
                      found: Callable[[GraphView], bool] | None = None) -> GraphView:
        """The graph once discovery has settled (see the module docstring).

        ``spin_time``: spin exactly this long instead (``--spin-time``, as ros2's). ``found``:
        a lookup; return as soon as it holds and the graph has been quiet for
        ``DISCOVERY_QUIET_S`` (or, if it never holds, when a list would return).
        """
        if spin_time is not None:
            self.spin_for(spin_time)
            return GraphView.of(self.node)
        view = GraphView.of(self.node)
        changed = time.monotonic()
        while self.running:
            now = time.monotonic()
            quiet = now - changed >= DISCOVERY_QUIET_S
            age = now - self.started
            if age >= DISCOVERY_MAX_S or (quiet and (
                    age >= DISCOVERY_MIN_S or (found is not None and found(view)))):
                break
            self.executor.spin_once(timeout_sec=_POLL_S)
            latest = GraphView.of(self.node)
            if latest.visible() != view.visible():
                changed = time.monotonic()
            view = latest
        return view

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


def add_spin_time(parser: Any) -> None:
    """``--spin-time S``: ros2's fixed discovery time, instead of waiting until it settles."""
    parser.add_argument(
        "--spin-time", type=float, default=None, metavar="S",
        help=f"spin exactly S seconds for discovery (default: until the graph has been quiet "
        f"{DISCOVERY_QUIET_S:g} s, at least {DISCOVERY_MIN_S:g} s, at most "
        f"{DISCOVERY_MAX_S:g} s)")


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


def other_endpoint_types(cli: CliSession, topic: str) -> set[str]:
    """Types of the topic's publishers and subscriptions, except this CLI node's own."""
    me = (cli.node.get_name(), cli.node.get_namespace())
    infos = [*cli.node.get_publishers_info_by_topic(topic),
             *cli.node.get_subscriptions_info_by_topic(topic)]
    return {i.topic_type for i in infos if (i.node_name, i.node_namespace) != me}


def service_server_types(cli: CliSession, service: str) -> set[str]:
    """Types of the servers of ``service`` (this CLI's own client is left out: the graph's
    service list also names the types of the clients)."""
    me = (cli.node.get_name(), cli.node.get_namespace())
    types: set[str] = set()
    for name, namespace in cli.node.get_node_names_and_namespaces():
        if (name, namespace) == me:
            continue
        try:
            servers = cli.node.get_service_names_and_types_by_node(name, namespace)
        except Exception:
            continue
        types.update(t for s, found in servers if s == service for t in found)
    return types


class TypeGuard:
    """Raises UsageError as soon as discovery shows ``topic`` with other endpoints, none of
    them of ``type_name`` (a subscription or publisher of the wrong type never matches: without
    this it would wait silently). Checks at most every ``period_s`` (call it from a loop)."""

    def __init__(self, cli: CliSession, topic: str, type_name: str,
                 period_s: float = 0.25) -> None:
        self.cli, self.topic, self.type_name, self.period_s = cli, topic, type_name, period_s
        self._next = 0.0

    def check(self) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + self.period_s
        others = other_endpoint_types(self.cli, self.topic)
        if others and self.type_name not in others:
            raise UsageError(f"topic {self.topic} has type {', '.join(sorted(others))}, "
                             f"not {self.type_name}")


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
