"""``armctl topic list|type|info|echo|hz|bw|pub`` with ``ros2 topic``'s arguments and output.

::

    armctl topic list [-t] [--spin-time S] [--include-hidden-topics]
    armctl topic type TOPIC
    armctl topic info TOPIC [-v]                    # -v: each endpoint's node, GID and QoS
    armctl topic bw TOPIC [-w WINDOW] [--duration S]
    armctl topic echo TOPIC [TYPE] [--once] [--times N] [--raw] [--no-arr] [--no-str]
                      [-l N | -f] [--flow-style] [--field F] [--qos-* ...]
    armctl topic hz TOPIC [-w WINDOW] [--duration S]
    armctl topic pub TOPIC TYPE [VALUES] [-r HZ] [-t N | -1] [-p N] [-w N] [--qos-* ...]

``echo`` and ``hz`` subscribe with ``raw=True`` (bytes; ``echo`` decodes them with rclpy), with
the QoS the topic's publishers offer (``adaptive_qos``); ``bw`` best effort, as ros2's. Without
a TYPE they wait up to ``--timeout`` s for discovery to show the topic. A TYPE the topic does
not have (``echo``, ``hz``, ``pub``) is exit 2 as soon as discovery shows the topic's own type.
``list``, ``type`` and ``info`` wait for discovery to settle (``cli_node.settled_graph``); an
unknown topic is exit 1. SIGINT/SIGTERM end every verb with exit 0.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from arm_tools.errors import GraphLookupError, UsageError
from arm_tools.message_types import get_message, normalize_type_name, type_name_of
from arm_tools.message_yaml import message_from_yaml, message_to_yaml
from arm_tools.verbs.cli_node import (
    CliSession,
    GraphView,
    SubParsers,
    TypeGuard,
    adaptive_qos,
    add_spin_time,
    cli_session,
    policy,
    publisher_profiles,
    wait_for_topic_type,
)


def _list(args: argparse.Namespace) -> int:
    with cli_session("topic_list") as cli:
        topics = cli.settled_graph(args.spin_time).topics
        if not cli.running:
            return 0  # a signal
    for name in sorted(topics):
        if topic_or_service_is_hidden(name) and not args.include_hidden_topics:
            continue
        print(f"{name} [{', '.join(topics[name])}]" if args.show_types else name)
    return 0


def _lookup(cli: CliSession, args: argparse.Namespace) -> GraphView:
    return cli.settled_graph(args.spin_time, found=lambda view: args.topic_name in view.topics)


def _type(args: argparse.Namespace) -> int:
    with cli_session("topic_type") as cli:
        types = _lookup(cli, args).topics.get(args.topic_name)
        if not cli.running:
            return 0
    if not types:
        raise GraphLookupError(f"Unknown topic '{args.topic_name}'")
    print("\n".join(types))
    return 0


def _info(args: argparse.Namespace) -> int:
    with cli_session("topic_info") as cli:
        types = _lookup(cli, args).topics.get(args.topic_name)
        if not cli.running:
            return 0
        if not types:
            raise GraphLookupError(f"Unknown topic '{args.topic_name}'")
        publishers = cli.node.get_publishers_info_by_topic(args.topic_name)
        subscriptions = cli.node.get_subscriptions_info_by_topic(args.topic_name)
    end = "\n\n" if args.verbose else "\n"
    # ros2's layout; an endpoint prints as rclpy's TopicEndpointInfo does (node, type, type
    # hash, endpoint kind, GID, QoS profile).
    print(f"Type: {types[0] if len(types) == 1 else list(types)}", end=end)
    print(f"Publisher count: {len(publishers)}", end=end)
    for info in publishers if args.verbose else []:
        print(info, end=end)
    print(f"Subscription count: {len(subscriptions)}", end=end)
    for info in subscriptions if args.verbose else []:
        print(info, end=end)
    return 0


def _bytes(count: float, unit: str) -> str:
    scale = {"B": 1.0, "KB": 1e3, "MB": 1e6}[unit]
    return f"{count / scale:.0f} B" if unit == "B" else f"{count / scale:.2f} {unit}"


def bandwidth_line(stamps: list[float], sizes: list[int], now: float) -> str | None:
    """ros2 topic bw's report of a window: bytes/s since its first message, sizes."""
    if len(stamps) < 2 or now <= stamps[0]:
        return None
    rate = sum(sizes) / (now - stamps[0])
    unit = "B" if rate < 1e3 else "KB" if rate < 1e6 else "MB"
    mean = sum(sizes) / len(sizes)
    return (f"{_bytes(rate, unit)}/s from {len(sizes)} messages\n\tMessage size mean: "
            f"{_bytes(mean, unit)} min: {_bytes(min(sizes), unit)} "
            f"max: {_bytes(max(sizes), unit)}")


def _bw(args: argparse.Namespace) -> int:
    if args.window < 1:
        raise UsageError(f"--window must be >= 1, got {args.window}")
    with cli_session("topic_bw") as cli:
        type_name = _resolve_type(cli, args.topic, None, args.timeout)
        if type_name is None:
            return 0
        stamps: list[float] = []
        sizes: list[int] = []

        def on_data(data: bytes) -> None:
            stamps.append(time.monotonic())
            sizes.append(len(data))
            if len(stamps) > args.window:
                del stamps[0], sizes[0]

        # ros2 topic bw subscribes best effort, which matches every publisher.
        cli.node.create_subscription(get_message(type_name), args.topic, on_data,
                                     qos_profile_sensor_data, raw=True)
        print(f"Subscribed to [{args.topic}]", flush=True)
        end = math.inf if args.duration is None else time.monotonic() + args.duration
        while cli.running and time.monotonic() < end:
            if not cli.spin_for(min(1.0, end - time.monotonic())):
                break
            line = bandwidth_line(stamps, sizes, time.monotonic())
            if line:
                print(line, flush=True)
    return 0


def _resolve_type(cli: CliSession, topic: str, given: str | None, timeout_s: float) -> str | None:
    if given:
        type_name = normalize_type_name(given)
        get_message(type_name)  # unknown type: exit 2 before waiting
        return type_name
    found = wait_for_topic_type(cli, topic, timeout_s)
    if found is None and cli.running:
        raise GraphLookupError(
            f"could not determine the type of {topic!r} within {timeout_s:g} s: is it "
            "published? (or pass the type)"
        )
    return found


def _subscription_qos(args: argparse.Namespace, cli: CliSession, topic: str) -> QoSProfile:
    qos = adaptive_qos(publisher_profiles(cli.node, topic), depth=args.qos_depth)
    if args.qos_reliability:
        qos.reliability = policy(ReliabilityPolicy, args.qos_reliability)
    if args.qos_durability:
        qos.durability = policy(DurabilityPolicy, args.qos_durability)
    return qos


def _select_field(msg: Any, path: str | None) -> Any:
    if not path:
        return msg
    value = msg
    for part in path.split("."):
        if not hasattr(value, "get_fields_and_field_types") or not hasattr(value, part):
            raise UsageError(f"--field {path!r}: {type_name_of(msg)} has no field {part!r}")
        value = getattr(value, part)
    return value


def _echo(args: argparse.Namespace) -> int:
    if args.field:  # check the path before subscribing (exit 2 on a typo)
        for part in args.field.split("."):
            if not part.isidentifier():
                raise UsageError(f"--field must be a dotted field path, got {args.field!r}")
    with cli_session("topic_echo") as cli:
        type_name = _resolve_type(cli, args.topic, args.type, args.timeout)
        if type_name is None:
            return 0  # a signal while waiting
        cls = get_message(type_name)
        _select_field(cls(), args.field)  # a field the type lacks: exit 2 before subscribing
        limit = 1 if args.once else args.times
        count = 0

        def on_data(data: bytes) -> None:
            nonlocal count
            if limit and count >= limit:
                return
            count += 1
            if args.raw:
                print(data.hex(), flush=True)
                return
            value = _select_field(deserialize_message(data, cls), args.field)
            if hasattr(value, "get_fields_and_field_types"):
                limit_len = None if args.full_length else args.truncate_length or None
                text = message_to_yaml(value, truncate_length=limit_len,
                                       no_arr=args.no_arr, no_str=args.no_str,
                                       flow_style=args.flow_style)
            else:
                text = f"{value}\n"
            print(text + "---", flush=True)

        cli.node.create_subscription(cls, args.topic, on_data,
                                     _subscription_qos(args, cli, args.topic), raw=True)
        guard = TypeGuard(cli, args.topic, type_name) if args.type else None

        def done() -> bool:
            if guard is not None and not count:
                guard.check()  # a TYPE the topic does not have: exit 2 as soon as that shows
            return bool(limit) and count >= limit

        cli.spin_until(done, math.inf if args.duration is None else args.duration)
    return 0


def _hz(args: argparse.Namespace) -> int:
    if args.window < 1:
        raise UsageError(f"--window must be >= 1, got {args.window}")
    with cli_session("topic_hz") as cli:
        type_name = _resolve_type(cli, args.topic, args.type, args.timeout)
        if type_name is None:
            return 0
        stamps: list[float] = []

        def on_data(_data: bytes) -> None:
            stamps.append(time.monotonic())
            del stamps[: max(0, len(stamps) - args.window - 1)]

        cli.node.create_subscription(get_message(type_name), args.topic, on_data,
                                     adaptive_qos(publisher_profiles(cli.node, args.topic)),
                                     raw=True)
        guard = TypeGuard(cli, args.topic, type_name) if args.type else None

        def watch() -> bool:
            if guard is not None and not stamps:
                guard.check()  # a TYPE the topic does not have: exit 2 as soon as that shows
            return False

        end = math.inf if args.duration is None else time.monotonic() + args.duration
        while cli.running and time.monotonic() < end:
            cli.spin_until(watch, min(1.0, end - time.monotonic()))
            if not cli.running:
                break
            if len(stamps) < 2:
                print("no new messages", flush=True)
                continue
            gaps = [b - a for a, b in itertools.pairwise(stamps)]
            mean = sum(gaps) / len(gaps)
            std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
            print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s "
                  f"max: {max(gaps):.3f}s std dev: {std:.5f}s window: {len(gaps) + 1}",
                  flush=True)
    return 0


def _pub(args: argparse.Namespace) -> int:
    msg = message_from_yaml(normalize_type_name(args.type), args.values)  # bad input: exit 2
    if args.rate < 0:
        raise UsageError(f"--rate must be >= 0 (0: as fast as possible), got {args.rate}")
    times = 1 if args.once else args.times
    wait = args.wait_matching_subscriptions
    if wait is None:
        wait = 1 if times else 0  # ros2: a finite publisher waits for one subscriber
    qos = QoSProfile(depth=args.qos_depth,
                     reliability=policy(ReliabilityPolicy, args.qos_reliability),
                     durability=policy(DurabilityPolicy, args.qos_durability))
    with cli_session("topic_pub") as cli:
        publisher = cli.node.create_publisher(type(msg), args.topic, qos)
        guard = TypeGuard(cli, args.topic, type_name_of(msg))

        def matched() -> bool:
            guard.check()  # a topic of another type: exit 2 at once, not after the wait
            return publisher.get_subscription_count() >= wait

        if wait:
            cli.spin_until(matched, args.max_wait_time_secs)
        if not cli.running:
            return 0
        print("publisher: beginning loop", flush=True)
        count = 0
        period = 1.0 / args.rate if args.rate > 0 else 0.0
        next_t = time.monotonic()
        while cli.running:
            count += 1
            if not args.print or count % args.print == 0:
                print(f"publishing #{count}: {msg!r}\n", flush=True)
            publisher.publish(msg)
            if times and count >= times:
                break
            next_t += period
            cli.spin_for(max(0.0, next_t - time.monotonic()))
            guard.check()  # someone else's topic of another type: stop, and say so
        if qos.reliability == ReliabilityPolicy.RELIABLE and cli.running:
            # Reliable readers get the last samples before this writer goes away.
            publisher.wait_for_all_acked(Duration(seconds=2))
    return 0


def _add_qos_args(parser: argparse.ArgumentParser, publishing: bool) -> None:
    parser.add_argument("--qos-depth", type=int, default=10, help="history depth")
    parser.add_argument("--qos-reliability", choices=["reliable", "best_effort"],
                        default="reliable" if publishing else None,
                        help="default: " + ("reliable" if publishing else "what publishers offer"))
    parser.add_argument("--qos-durability", choices=["volatile", "transient_local"],
                        default="volatile" if publishing else None,
                        help="default: " + ("volatile" if publishing else "what publishers offer"))


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("topic", help="list, echo, measure and publish topics")
    verbs = parser.add_subparsers(dest="topic_verb", metavar="VERB", required=True)

    p = verbs.add_parser("list", help="list topics")
    p.add_argument("-t", "--show-types", action="store_true")
    add_spin_time(p)
    p.add_argument("--include-hidden-topics", action="store_true")
    p.set_defaults(func=_list)

    p = verbs.add_parser("type", help="print a topic's type")
    p.add_argument("topic_name")
    add_spin_time(p)
    p.set_defaults(func=_type)

    p = verbs.add_parser("info", help="print a topic's type and endpoint counts")
    p.add_argument("topic_name")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="also each publisher and subscription: node, type hash, GID, QoS")
    add_spin_time(p)
    p.set_defaults(func=_info)

    p = verbs.add_parser("bw", help="print the bandwidth a topic uses")
    p.add_argument("topic")
    p.add_argument("-w", "--window", type=int, default=100, help="messages in the window")
    p.add_argument("--timeout", type=float, default=5.0, help="type discovery timeout (s)")
    p.add_argument("--duration", type=float, default=None, help="stop after (s)")
    p.set_defaults(func=_bw)

    p = verbs.add_parser("echo", help="print messages of a topic")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", default=None, help="message type (default: discovered)")
    p.add_argument("--once", action="store_true", help="print the first message and exit")
    p.add_argument("--times", type=int, default=0, help="exit after this many messages")
    p.add_argument("--raw", action="store_true", help="print the CDR bytes as hex")
    p.add_argument("--field", default=None, help="print only this field, e.g. header.stamp")
    p.add_argument("--no-arr", action="store_true", help="print array sizes, not contents")
    p.add_argument("--no-str", action="store_true", help="print string lengths, not contents")
    p.add_argument("-l", "--truncate-length", type=int, default=128,
                   help="cut arrays and strings longer than this (0: never)")
    p.add_argument("-f", "--full-length", action="store_true", help="never cut (-l 0)")
    p.add_argument("--flow-style", action="store_true", help="YAML flow style")
    p.add_argument("--timeout", type=float, default=5.0, help="type discovery timeout (s)")
    p.add_argument("--duration", type=float, default=None, help="give up after (s)")
    _add_qos_args(p, publishing=False)
    p.set_defaults(func=_echo)

    p = verbs.add_parser("hz", help="print the receive rate of a topic")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", default=None)
    p.add_argument("-w", "--window", type=int, default=10000, help="messages in the window")
    p.add_argument("--timeout", type=float, default=5.0, help="type discovery timeout (s)")
    p.add_argument("--duration", type=float, default=None, help="stop after (s)")
    p.set_defaults(func=_hz)

    p = verbs.add_parser("pub", help="publish a message")
    p.add_argument("topic")
    p.add_argument("type")
    p.add_argument("values", nargs="?", default="", help="YAML mapping of field values")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="Hz (default 1)")
    p.add_argument("-t", "--times", type=int, default=0, help="publish this many, then exit")
    p.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    p.add_argument("-p", "--print", type=int, default=1, help="print every N-th message")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None,
                   help="wait for this many subscribers (default 1 with -t/-1, else 0)")
    p.add_argument("--max-wait-time-secs", type=float, default=5.0)
    _add_qos_args(p, publishing=True)
    p.set_defaults(func=_pub)
