"""``armctl topic list|echo|hz|pub`` (ros2 topic's arguments)."""

from __future__ import annotations

import argparse
import contextlib
import itertools
import math
import sys
import time
from typing import Any

from arm_tools.embedded import graph
from arm_tools.embedded.messages import deserialize, get_message, normalize_type_name
from arm_tools.embedded.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from arm_tools.embedded.yamlmsg import message_from_yaml, message_to_yaml
from arm_tools.verbs._common import (
    SubParsers,
    adaptive_qos,
    cli_node,
    publisher_profiles,
    spin_for,
    wait_for_type,
)

EXIT_NOT_FOUND = 1


def _list(args: argparse.Namespace) -> int:
    with cli_node("topic_list") as node:
        time.sleep(args.spin_time)
        topics = graph.topic_names_and_types(node.context)
    for name in sorted(topics):
        if args.show_types:
            print(f"{name} [{', '.join(sorted(topics[name]))}]")
        else:
            print(name)
    return 0


def _resolve_type(node: Any, topic: str, given: str | None, timeout: float) -> str:
    if given:
        type_name = normalize_type_name(given)
        get_message(type_name)  # UnknownTypeError -> exit 2
        return type_name
    found = wait_for_type(node, topic, timeout)
    if found is None:
        raise LookupError(f"could not determine the type of {topic!r}: is it published?")
    return found


def _qos_from_args(args: argparse.Namespace, node: Any, topic: str) -> QoSProfile:
    qos = adaptive_qos(publisher_profiles(node, topic), depth=args.qos_depth)
    if args.qos_reliability:
        qos.reliability = ReliabilityPolicy[args.qos_reliability.upper().replace("-", "_")]
    if args.qos_durability:
        qos.durability = DurabilityPolicy[args.qos_durability.upper().replace("-", "_")]
    return qos


def _echo(args: argparse.Namespace) -> int:
    with cli_node("topic_echo") as node:
        try:
            type_name = _resolve_type(node, args.topic, args.type, args.timeout)
        except LookupError as exc:
            print(f"armctl: {exc}", file=sys.stderr)
            return EXIT_NOT_FOUND
        qos = _qos_from_args(args, node, args.topic)
        count = {"n": 0}

        def on_data(data: bytes) -> None:
            if args.raw:
                print(data.hex())
            else:
                print(message_to_yaml(deserialize(data, type_name)) + "---", flush=True)
            count["n"] += 1
            if args.once or (args.times and count["n"] >= args.times):
                node.context.request_shutdown()

        node.create_subscription(get_message(type_name), args.topic, on_data, qos, raw=True)
        with contextlib.suppress(KeyboardInterrupt):
            spin_for(node, math.inf if args.duration is None else args.duration)
    return 0 if count["n"] or not args.once else EXIT_NOT_FOUND


def _hz(args: argparse.Namespace) -> int:
    with cli_node("topic_hz") as node:
        try:
            type_name = _resolve_type(node, args.topic, args.type, args.timeout)
        except LookupError as exc:
            print(f"armctl: {exc}", file=sys.stderr)
            return EXIT_NOT_FOUND
        stamps: list[float] = []
        qos = adaptive_qos(publisher_profiles(node, args.topic))

        def on_data(_data: bytes) -> None:
            stamps.append(time.monotonic())
            del stamps[: max(0, len(stamps) - args.window - 1)]

        node.create_subscription(get_message(type_name), args.topic, on_data, qos, raw=True)
        end = math.inf if args.duration is None else time.monotonic() + args.duration
        try:
            while node.context.ok() and time.monotonic() < end:
                spin_for(node, min(1.0, end - time.monotonic()))
                if len(stamps) < 2:
                    print("no new messages")
                    continue
                gaps = [b - a for a, b in itertools.pairwise(stamps)]
                mean = sum(gaps) / len(gaps)
                std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
                print(
                    f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s "
                    f"max: {max(gaps):.3f}s std dev: {std:.5f}s window: {len(gaps) + 1}",
                    flush=True,
                )
        except KeyboardInterrupt:
            pass
    return 0


def _pub(args: argparse.Namespace) -> int:
    type_name = normalize_type_name(args.type)
    msg = message_from_yaml(type_name, args.values)  # bad type or values -> exit 2
    times = 1 if args.once else args.times
    wait = args.wait_matching_subscriptions
    if wait is None:
        wait = 1 if times else 0
    qos = QoSProfile(
        depth=args.qos_depth,
        reliability=ReliabilityPolicy[args.qos_reliability.upper().replace("-", "_")],
        durability=DurabilityPolicy[args.qos_durability.upper().replace("-", "_")],
    )
    with cli_node("topic_pub") as node:
        publisher = node.create_publisher(get_message(type_name), args.topic, qos)
        if wait:
            publisher.wait_for_subscribers(wait, timeout_sec=args.max_wait_time_secs)
        print("publisher: beginning loop")
        count = 0
        period = 1.0 / args.rate if args.rate > 0 else 0.0
        next_t = time.monotonic()
        try:
            while node.context.ok():
                count += 1
                if not args.print or count % args.print == 0:
                    print(f"publishing #{count}: {msg!r}\n", flush=True)
                publisher.publish(msg)
                if times and count >= times:
                    break
                next_t += period
                spin_for(node, max(0.0, next_t - time.monotonic()))
        except KeyboardInterrupt:
            pass
        # Let reliable readers acknowledge before the writer goes away.
        publisher.wait_for_acks(2.0)
    return 0


def _add_qos_args(parser: argparse.ArgumentParser, default_reliability: str | None) -> None:
    parser.add_argument("--qos-depth", type=int, default=10)
    parser.add_argument(
        "--qos-reliability", choices=["reliable", "best_effort"], default=default_reliability
    )
    parser.add_argument(
        "--qos-durability",
        choices=["volatile", "transient_local"],
        default="volatile" if default_reliability else None,
    )


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("topic", help="list, echo, measure and publish topics")
    verbs = parser.add_subparsers(dest="topic_verb", metavar="VERB", required=True)

    p = verbs.add_parser("list", help="list topics")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--spin-time", type=float, default=0.5, help="discovery time (s)")
    p.set_defaults(func=_list)

    p = verbs.add_parser("echo", help="print messages of a topic")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", default=None)
    p.add_argument("--once", action="store_true", help="print the first message and exit")
    p.add_argument("--times", type=int, default=0, help="exit after this many messages")
    p.add_argument("--raw", action="store_true", help="print the CDR bytes as hex")
    p.add_argument("--timeout", type=float, default=5.0, help="type discovery timeout (s)")
    p.add_argument("--duration", type=float, default=None, help="give up after (s)")
    _add_qos_args(p, None)
    p.set_defaults(func=_echo)

    p = verbs.add_parser("hz", help="print the publishing rate of a topic")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", default=None)
    p.add_argument("-w", "--window", type=int, default=10000)
    p.add_argument("--timeout", type=float, default=5.0)
    p.add_argument("--duration", type=float, default=None)
    p.set_defaults(func=_hz)

    p = verbs.add_parser("pub", help="publish a message")
    p.add_argument("topic")
    p.add_argument("type")
    p.add_argument("values", nargs="?", default="", help="YAML mapping of field values")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="Hz (default 1)")
    p.add_argument("-t", "--times", type=int, default=0, help="publish this many then exit")
    p.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    p.add_argument("-p", "--print", type=int, default=1, help="print every N-th message")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None)
    p.add_argument("--max-wait-time-secs", type=float, default=5.0)
    _add_qos_args(p, "reliable")
    p.set_defaults(func=_pub)
