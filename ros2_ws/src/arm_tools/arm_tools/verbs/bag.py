"""``armctl bag record|play|info`` (ros2 bag's arguments) over ``arm_tools.bag``."""

from __future__ import annotations

import argparse
import math
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from arm_tools.bag import BagReader, BagWriter
from arm_tools.embedded import graph
from arm_tools.embedded.messages import get_message, normalize_type_name
from arm_tools.embedded.qos import HistoryPolicy, QoSProfile, qos_profile_clock
from arm_tools.verbs._common import SubParsers, adaptive_qos, cli_node, publisher_profiles

BAG_VERBS_GROUP = "armctl.bag_verbs"
# Graph plumbing a recorder skips with -a (rosbag2 records /rosout etc.; we have none).
_SKIP = {"/ros_discovery_info"}


def _record(args: argparse.Namespace) -> int:
    if not args.all and not args.topics and not args.type:
        raise ValueError("bag record needs topics or -a/--all")
    out = Path(args.output or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    with cli_node("bag_record") as node, BagWriter(out, storage=args.storage) as bag:
        recorded: set[str] = set()
        fixed_types = dict(t.split(":", 1) for t in args.type) if args.type else {}

        def subscribe(topic: str, type_name: str) -> None:
            profiles = publisher_profiles(node, topic)
            bag.add_topic(topic, type_name, profiles or None)

            def on_data(data: bytes, topic: str = topic) -> None:
                bag.write(topic, time.time_ns(), data)

            qos = adaptive_qos(profiles, depth=1000) if profiles else QoSProfile(depth=1000)
            node.create_subscription(get_message(type_name), topic, on_data, qos, raw=True)
            recorded.add(topic)
            print(f"[INFO] [armctl bag record]: Subscribed to topic '{topic}'", flush=True)

        def discover() -> None:
            topics = graph.topic_names_and_types(node.context)
            wanted = topics.keys() if args.all else args.topics
            for topic in wanted:
                if topic in recorded or topic in _SKIP:
                    continue
                type_name = fixed_types.get(topic)
                if type_name is None and topics.get(topic):
                    type_name = sorted(topics[topic])[0]
                if type_name is not None:
                    subscribe(topic, normalize_type_name(type_name))

        for topic, type_name in fixed_types.items():
            subscribe(topic, normalize_type_name(type_name))
        from arm_tools.embedded.api import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        end = math.inf if args.max_duration is None else time.monotonic() + args.max_duration
        next_discovery = 0.0
        try:
            while node.context.ok() and time.monotonic() < end:
                if time.monotonic() >= next_discovery:
                    discover()
                    next_discovery = time.monotonic() + 0.25
                executor.spin_once(timeout_sec=0.1)
                bag.maybe_flush()
        except KeyboardInterrupt:
            pass
        except Exception as exc:
            if type(exc).__name__ != "ExternalShutdownException":
                raise
    return 0


def _play(args: argparse.Namespace) -> int:
    if args.rate <= 0:
        raise ValueError(f"--rate must be positive, got {args.rate}")
    with BagReader(args.bag) as bag, cli_node("bag_play") as node:
        topics = bag.topics()
        wanted = set(args.topics) if args.topics else set(topics)
        if args.clock:
            wanted.discard("/clock")
        publishers: dict[str, Any] = {}
        for name in sorted(wanted):
            if name not in topics:
                raise ValueError(f"topic {name!r} is not in the bag")
            info = topics[name]
            qos = info.qos[0] if info.qos else QoSProfile(depth=10)
            if info.qos and any(q.reliability != qos.reliability for q in info.qos):
                qos = QoSProfile(depth=10)  # publishers disagreed: rosbag2's default
            if qos.history != HistoryPolicy.KEEP_LAST:
                qos = QoSProfile(depth=10, reliability=qos.reliability, durability=qos.durability)
            publishers[name] = node.create_publisher(get_message(info.type_name), name, qos)
        clock_pub = None
        if args.clock:
            clock_pub = node.create_publisher(
                get_message("rosgraph_msgs/msg/Clock"), "/clock", qos_profile_clock
            )
        if args.wait_for_subscribers:
            for pub in publishers.values():
                pub.wait_for_subscribers(args.wait_for_subscribers, timeout_sec=5.0)
            # The writer sees the match before the reader does; give the reader side a moment
            # so the first messages are not delivered late as a burst.
            time.sleep(0.2)
        time.sleep(max(0.0, args.delay))
        Clock = get_message("rosgraph_msgs/msg/Clock")
        Time = get_message("builtin_interfaces/msg/Time")
        try:
            while True:
                _play_once(bag, publishers, clock_pub, Clock, Time, args)
                if not args.loop or not node.context.ok():
                    break
        except KeyboardInterrupt:
            pass
        for pub in publishers.values():
            pub.wait_for_acks(2.0)  # reliable readers get the tail before we leave
    return 0


def _play_once(
    bag: BagReader, publishers: dict[str, Any], clock_pub: Any, Clock: Any, Time: Any, args: Any
) -> None:
    start_bag = bag.start_time
    start_wall = time.monotonic()
    clock_period = 1.0 / args.clock if args.clock else math.inf
    next_clock = start_wall if clock_pub is not None else math.inf

    def bag_now() -> int:
        return start_bag + int((time.monotonic() - start_wall) * args.rate * 1e9)

    def publish_clock() -> None:
        now = bag_now()
        clock_pub.publish(Clock(clock=Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000)))

    for topic, t_ns, data in bag.raw_messages(publishers):
        due = start_wall + (t_ns - start_bag) / 1e9 / args.rate
        while True:
            now = time.monotonic()
            if clock_pub is not None and now >= next_clock:
                publish_clock()
                next_clock += clock_period
            if now >= due:
                break
            time.sleep(max(0.0, min(due - now, next_clock - now, 0.05)))
        publishers[topic].publish(data)
    if clock_pub is not None:
        publish_clock()


def _recover(args: argparse.Namespace) -> int:
    from arm_tools.bag_recover import recover

    count = recover(args.bag, args.output)
    print(f"recovered {count} messages into {args.output}")
    return 0


def _info(args: argparse.Namespace) -> int:
    with BagReader(args.bag) as bag:
        topics = bag.topics()
        files = sorted(p for p in Path(args.bag).iterdir() if p.suffix in (".mcap", ".db3"))
        size = sum(p.stat().st_size for p in files)
        start, end = bag.start_time, bag.end_time
        if not bag.message_count:
            start = end = 0

        def stamp(ns: int) -> str:
            when = datetime.fromtimestamp(ns / 1e9, tz=UTC).strftime("%b %d %Y %H:%M:%S.%f")
            return f"{when} ({ns / 1e9:.9f})"

        lines = [
            f"Files:             {', '.join(p.name for p in files)}",
            f"Bag size:          {size / 1024:.1f} KiB",
            f"Storage id:        {bag.storage}",
            f"Duration:          {(end - start) / 1e9:.9f}s",
            f"Start:             {stamp(start)}",
            f"End:               {stamp(end)}",
            f"Messages:          {bag.message_count}",
        ]
        for i, info in enumerate(sorted(topics.values(), key=lambda t: t.name)):
            label = "Topic information: " if i == 0 else " " * 19
            lines.append(
                f"{label}Topic: {info.name} | Type: {info.type_name} | Count: {info.count} | "
                "Serialization Format: cdr"
            )
    print("\n".join(lines))
    return 0


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("bag", help="record, play and inspect rosbag2 bags")
    verbs = parser.add_subparsers(dest="bag_verb", metavar="VERB", required=True)

    p = verbs.add_parser("record", help="record topics into a bag")
    p.add_argument("topics", nargs="*")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("-o", "--output", help="bag directory (must not exist)")
    p.add_argument("-s", "--storage", choices=["mcap", "sqlite3"], default="mcap")
    p.add_argument("-d", "--max-duration", type=float, default=None, help="stop after (s)")
    p.add_argument(
        "--type",
        action="append",
        metavar="TOPIC:TYPE",
        help="subscribe without waiting for "
        "discovery (embedded extra), e.g. /joint_states:sensor_msgs/msg/JointState",
    )
    p.set_defaults(func=_record)

    p = verbs.add_parser("play", help="publish the messages of a bag")
    p.add_argument("bag")
    p.add_argument("-r", "--rate", type=float, default=1.0)
    p.add_argument("-l", "--loop", action="store_true")
    p.add_argument(
        "--clock",
        type=float,
        nargs="?",
        const=40.0,
        default=0.0,
        help="publish /clock at this rate (Hz; 40 if no value)",
    )
    p.add_argument("--topics", nargs="+", default=None)
    p.add_argument("-d", "--delay", type=float, default=0.0, help="seconds before playing")
    p.add_argument(
        "--wait-for-subscribers",
        type=int,
        default=0,
        metavar="N",
        help="wait (<= 5 s) until each topic has N subscribers (embedded extra)",
    )
    p.set_defaults(func=_play)

    p = verbs.add_parser("recover", help="rescue the messages of an unclosed (crashed) bag")
    p.add_argument("bag")
    p.add_argument("-o", "--output", required=True, help="new bag directory")
    p.set_defaults(func=_recover)

    p = verbs.add_parser("info", help="print a bag's summary")
    p.add_argument("bag")
    p.set_defaults(func=_info)

    # Other packages add bag sub-verbs (e.g. ``report``) with an entry point in
    # ``armctl.bag_verbs`` naming a callable that receives these sub-parsers.
    from importlib.metadata import entry_points

    for ep in sorted(entry_points(group=BAG_VERBS_GROUP), key=lambda e: e.name):
        ep.load()(verbs)
