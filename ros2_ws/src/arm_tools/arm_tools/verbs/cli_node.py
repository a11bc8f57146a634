"""Shared helpers of the runtime's verbs: a CLI node on the embedded runtime, QoS choice."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from arm_tools.embedded import api, graph
from arm_tools.embedded.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

SubParsers = Any  # argparse._SubParsersAction[argparse.ArgumentParser]


@contextmanager
def cli_node(name: str) -> Iterator[Any]:
    """An initialized context and one node; shut down on exit (also on Ctrl-C)."""
    context = api.Context()
    api.init(args=[], context=context)
    node = api.Node(
        f"_armctl_{name}_{os.getpid()}", context=context, start_parameter_services=False
    )
    try:
        yield node
    finally:
        node.destroy_node()
        context.try_shutdown()


def wait_for_type(node: Any, topic: str, timeout_s: float) -> str | None:
    """The ROS type of ``topic`` once discovery shows it (None after ``timeout_s``)."""
    deadline = time.monotonic() + timeout_s
    while True:
        types = graph.topic_names_and_types(node.context).get(topic)
        if types:
            return sorted(types)[0]
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.05)


def _is_reliable(qos: Any) -> bool:
    from cyclonedds.qos import Policy

    try:
        return not isinstance(qos[Policy.Reliability], type(Policy.Reliability.BestEffort))
    except (KeyError, TypeError):
        return True


def _is_transient_local(qos: Any) -> bool:
    from cyclonedds.qos import Policy

    try:
        return qos[Policy.Durability] == Policy.Durability.TransientLocal
    except (KeyError, TypeError):
        return False


def _depth(qos: Any) -> int:
    from cyclonedds.qos import Policy

    try:
        depth = int(qos[Policy.History].depth)
    except (KeyError, TypeError, AttributeError):
        return 10  # keep-all or unknown: rosbag2's default depth
    return depth if depth > 0 else 10


def publisher_profiles(node: Any, topic: str) -> list[QoSProfile]:
    """The offered QoS of the topic's current publishers (reliability and durability)."""
    dds_name = "rt" + topic
    out = []
    for e in graph.endpoints(node.context):
        if e.is_writer and e.topic_name == dds_name:
            out.append(
                QoSProfile(
                    depth=_depth(e.qos),
                    reliability=ReliabilityPolicy.RELIABLE
                    if _is_reliable(e.qos)
                    else ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL
                    if _is_transient_local(e.qos)
                    else DurabilityPolicy.VOLATILE,
                )
            )
    return out


def adaptive_qos(profiles: list[QoSProfile], depth: int = 10) -> QoSProfile:
    """ros2 echo/rosbag2's choice: reliable / transient-local only if every publisher is."""
    reliable = bool(profiles) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    transient = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles
    )
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def spin_for(node: Any, seconds: float) -> None:
    executor = api.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + seconds
    while node.context.ok() and time.monotonic() < deadline:
        left = deadline - time.monotonic()
        executor.spin_once(timeout_sec=min(left, 1.0))
