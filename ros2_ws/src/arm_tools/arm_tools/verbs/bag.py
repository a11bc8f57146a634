"""``armctl bag record|play|info|recover`` (``ros2 bag``'s arguments) over ``arm_tools.bag``.

::

    armctl bag record [TOPIC ...] [-a [--include-hidden-topics]] [-o DIR] [-s mcap|sqlite3]
                      [--stop-after S] [--type T:TYPE]
    armctl bag play BAG [-r RATE] [-l] [--clock [HZ]] [--topics T ...] [-d DELAY_S]
                        [--wait-for-subscribers N]
    armctl bag info BAG
    armctl bag recover BAG -o DIR          # a bag whose recorder was killed
    armctl bag report BAG ...              # from arm_bringup (entry point armctl.bag_verbs)

BAG is the bag directory, its ``metadata.yaml`` or one of its ``.mcap``/``.db3`` files, as
rosbag2 accepts it (``arm_tools.bag_paths.resolve_bag``, which report and animate use too).

``record`` subscribes with ``raw=True`` and writes the CDR bytes as received, stamped with the
receive time; each topic's QoS is adapted to its publishers as rosbag2 does, and their offered
profiles go into the metadata. Topics named on the command line are subscribed once discovery
shows their type (``--type`` subscribes at once). ``--stop-after S`` (armctl's; ``ros2 bag
record`` has no such option) closes the bag S seconds after its first message was received,
so the bag spans at most S s of receive time however long discovery took; messages received
later are not written. ``-d/--max-bag-duration`` means what it means in ros2 (split the bag
into files of that many seconds), which armctl does not do: it is refused, naming
``--stop-after``. SIGINT/SIGTERM close the bag: it is complete and readable, exit code 0.
``play`` publishes the recorded bytes (``publish(bytes)``) at their recorded spacing divided by
``--rate``, with the recorded QoS, and optionally ``/clock`` in bag time.

Other packages add sub-verbs with an entry point in ``armctl.bag_verbs`` naming a callable that
receives these sub-parsers (``arm_bringup``'s ``report``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from datetime import UTC, datetime
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rosgraph_msgs.msg import Clock

from arm_tools.bag import BagReader, BagWriter, TopicInfo
from arm_tools.bag_paths import STORAGE_SUFFIXES, resolve_bag
from arm_tools.errors import BagError, UnknownTypeError, UsageError
from arm_tools.message_types import get_message, normalize_type_name
from arm_tools.verbs.cli_node import (
    CliSession,
    SubParsers,
    adaptive_qos,
    cli_session,
    publisher_profiles,
    topic_types,
)

BAG_VERBS_GROUP = "armctl.bag_verbs"
DISCOVERY_PERIOD_S = 0.25
RECORD_DEPTH = 1000     # room for bursts while the bag is flushed
# rclcpp::ClockQoS, which rosbag2 plays /clock with.
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def _log(text: str) -> None:
    print(f"[INFO] [armctl bag]: {text}", flush=True)


def _record(args: argparse.Namespace) -> int:
    if args.max_bag_duration is not None:
        raise UsageError("-d/--max-bag-duration splits the bag into files of that many seconds "
                         "in ros2 bag record, which armctl bag record does not do; to stop "
                         f"recording after {args.max_bag_duration:g} s use --stop-after "
                         f"{args.max_bag_duration:g}")
    if args.stop_after is not None and not args.stop_after > 0:
        raise UsageError(f"--stop-after must be > 0 s, got {args.stop_after}")
    if not args.all and not args.topics and not args.type:
        raise UsageError("bag record needs topics, --type TOPIC:TYPE or -a/--all")
    fixed: dict[str, str] = {}
    for item in args.type or []:
        topic, sep, type_name = item.partition(":")
        if not sep or not topic.startswith("/"):
            raise UsageError(f"--type expects '/topic:pkg/msg/Type', got {item!r}")
        fixed[topic] = normalize_type_name(type_name)
        get_message(fixed[topic])
    out = Path(args.output or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    if out.exists():
        raise UsageError(f"output {str(out)!r} already exists (bag record -o needs a new path)")
    with cli_session("bag_record") as cli, BagWriter(out, storage=args.storage) as bag:
        recorded: set[str] = set()
        skipped: set[str] = set()
        stop_ns = math.inf if args.stop_after is None else args.stop_after * 1e9
        first_ns: list[int] = []   # receive time of the bag's first message

        def subscribe(topic: str, type_name: str) -> None:
            profiles = publisher_profiles(cli.node, topic)
            try:
                bag.add_topic(topic, type_name, profiles or None)
            except UnknownTypeError as exc:
                if topic not in skipped:
                    skipped.add(topic)
                    print(f"[WARN] [armctl bag]: not recording {topic}: {exc}", file=sys.stderr)
                return

            def on_data(data: bytes, topic: str = topic) -> None:
                now = time.time_ns()
                if not first_ns:
                    first_ns.append(now)
                if now - first_ns[0] <= stop_ns:
                    bag.write(topic, now, data)

            qos = adaptive_qos(profiles, depth=RECORD_DEPTH)
            cli.node.create_subscription(get_message(type_name), topic, on_data, qos, raw=True)
            recorded.add(topic)
            _log(f"Subscribed to topic '{topic}'")

        def discover() -> None:
            graph = topic_types(cli.node)
            wanted = ([t for t in graph if args.include_hidden_topics
                       or not topic_or_service_is_hidden(t)] if args.all else args.topics)
            for topic in wanted:
                if topic in recorded or topic in skipped or not graph.get(topic):
                    continue
                subscribe(topic, normalize_type_name(sorted(graph[topic])[0]))

        for topic, type_name in fixed.items():
            subscribe(topic, type_name)
        _log("Recording..." if args.stop_after is None else
             f"Recording... (until {args.stop_after:g} s after the first message)")
        next_discovery = 0.0
        while cli.running and not (first_ns and time.time_ns() - first_ns[0] > stop_ns):
            if time.monotonic() >= next_discovery:
                discover()
                next_discovery = time.monotonic() + DISCOVERY_PERIOD_S
            cli.executor.spin_once(timeout_sec=0.05)
            bag.maybe_flush()
    _log(f"Recording stopped; bag closed at {out}")
    return 0


def _play_qos(info: TopicInfo) -> QoSProfile:
    """The recorded offered QoS if the publishers agreed, else rclpy's default (rosbag2)."""
    if not info.qos:
        return QoSProfile(depth=10)
    first = info.qos[0]
    if any(q.reliability != first.reliability or q.durability != first.durability
           for q in info.qos):
        return QoSProfile(depth=10)
    depth = first.depth if first.history == HistoryPolicy.KEEP_LAST and first.depth > 0 else 10
    return QoSProfile(depth=depth, reliability=first.reliability, durability=first.durability)


def _play(args: argparse.Namespace) -> int:
    if args.rate <= 0:
        raise UsageError(f"--rate must be positive, got {args.rate}")
    if args.clock < 0:
        raise UsageError(f"--clock must be a rate >= 0 Hz, got {args.clock}")
    bag_dir = resolve_bag(args.bag)
    with BagReader(bag_dir) as bag, cli_session("bag_play") as cli:
        topics = bag.topics()
        wanted = set(args.topics) if args.topics else set(topics)
        unknown = sorted(wanted - set(topics))
        if unknown:
            raise BagError(f"topic(s) {', '.join(unknown)} not in the bag "
                           f"(topics: {', '.join(sorted(topics))})")
        if args.clock:
            wanted.discard("/clock")  # we publish our own
        publishers: dict[str, Any] = {}
        for name in sorted(wanted):
            info = topics[name]
            try:
                msg_class = get_message(info.type_name)
            except UnknownTypeError as exc:
                if args.topics:
                    raise
                # rclpy needs the type's package to publish even raw bytes; the graph's /tf
                # (tf2_msgs, no wheel here) is played wherever tf2_msgs is installed.
                print(f"armctl bag play: skipping {name}: {exc} (rclpy publishes a topic only "
                      "with its type's package)", file=sys.stderr, flush=True)
                continue
            try:
                publishers[name] = cli.node.create_publisher(msg_class, name, _play_qos(info))
            except Exception as exc:  # a damaged metadata.yaml: an invalid name or QoS
                raise BagError(f"the bag at {str(bag_dir)!r} has topic {name!r}, which cannot be "
                               f"published ({type(exc).__name__}: {exc})") from exc
        clock_pub = cli.node.create_publisher(Clock, "/clock", CLOCK_QOS) if args.clock else None
        if args.wait_for_subscribers:
            n = args.wait_for_subscribers
            matched = lambda: all(p.get_subscription_count() >= n  # noqa: E731
                                  for p in publishers.values())
            if not cli.spin_until(matched, 2.0) and cli.running:
                print(f"armctl bag play: waiting for {n} subscriber(s) on "
                      f"{', '.join(sorted(publishers))}", file=sys.stderr, flush=True)
                cli.spin_until(matched)  # until matched or a signal, as asked
            if not cli.running:
                return 0
            # The writer sees the match before the reader has matched it back.
            cli.sleep(0.2)
        cli.sleep(args.delay)
        while cli.running:
            _play_once(cli, bag, publishers, clock_pub, args)
            if not args.loop:
                break
        if cli.running:
            for name, pub in publishers.items():
                if _play_qos(topics[name]).reliability == ReliabilityPolicy.RELIABLE:
                    pub.wait_for_all_acked(Duration(seconds=2))
    return 0


def _play_once(cli: CliSession, bag: BagReader, publishers: dict[str, Any], clock_pub: Any,
               args: argparse.Namespace) -> None:
    start_bag = bag.start_time
    start_wall = time.monotonic()
    clock_period = 1.0 / args.clock if args.clock else math.inf
    next_clock = start_wall if clock_pub is not None else math.inf

    def publish_clock() -> None:
        now = start_bag + int((time.monotonic() - start_wall) * args.rate * 1e9)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(now, 1_000_000_000)
        clock_pub.publish(msg)

    for topic, t_ns, data in bag.raw_messages(publishers):
        due = start_wall + (t_ns - start_bag) / 1e9 / args.rate
        while cli.running:
            now = time.monotonic()
            if now >= next_clock:
                publish_clock()
                next_clock += clock_period
            if now >= due:
                break
            cli.sleep(min(due - now, next_clock - now, 0.05))
        if not cli.running:
            return
        publishers[topic].publish(data)
    if clock_pub is not None:
        publish_clock()


def _recover(args: argparse.Namespace) -> int:
    from arm_tools.bag_recover import recover

    if Path(args.output).exists():
        raise UsageError(f"output {args.output!r} already exists (recover writes a new bag)")
    count = recover(args.bag, args.output, storage=args.storage)
    print(f"recovered {count} messages into {args.output}")
    return 0


def seconds(ns: int) -> str:
    """``ns`` nanoseconds as seconds with all nine digits, exactly (no float rounding)."""
    sign = "-" if ns < 0 else ""
    whole, frac = divmod(abs(ns), 1_000_000_000)
    return f"{sign}{whole}.{frac:09d}"


def _info(args: argparse.Namespace) -> int:
    bag_dir = resolve_bag(args.bag)
    with BagReader(bag_dir) as bag:
        topics = bag.topics()
        files = sorted(p for p in bag_dir.iterdir() if p.suffix in STORAGE_SUFFIXES)
        size = sum(p.stat().st_size for p in files)
        # rosbags' end_time is 1 ns after the last message; ros2 bag info shows the span from
        # the first message to the last (metadata.yaml's duration)
        start, end = (bag.start_time, bag.end_time - 1) if bag.message_count else (0, 0)

        def stamp(ns: int) -> str:
            when = datetime.fromtimestamp(ns // 1_000_000_000, tz=UTC).strftime(
                "%b %d %Y %H:%M:%S")
            return f"{when}.{ns % 1_000_000_000:09d} ({seconds(ns)})"

        lines = [
            f"Files:             {', '.join(p.name for p in files)}",
            f"Bag size:          {size / 1024:.1f} KiB",
            f"Storage id:        {bag.storage}",
            # ros2 bag info's format: seconds with nine digits, the exact nanosecond count
            f"Duration:          {seconds(end - start)}s",
            f"Start:             {stamp(start)}",
            f"End:               {stamp(end)}",
            f"Messages:          {bag.message_count}",
        ]
        for i, info in enumerate(sorted(topics.values(), key=lambda t: t.name)):
            label = "Topic information: " if i == 0 else " " * 19
            lines.append(f"{label}Topic: {info.name} | Type: {info.type_name} | "
                         f"Count: {info.count} | Serialization Format: cdr")
    print("\n".join(lines))
    return 0


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("bag", help="record, play and inspect rosbag2 bags")
    verbs = parser.add_subparsers(dest="bag_verb", metavar="VERB", required=True)

    p = verbs.add_parser("record", help="record topics into a bag")
    p.add_argument("topics", nargs="*")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("--include-hidden-topics", action="store_true", help="with -a: hidden too")
    p.add_argument("-o", "--output", help="bag directory (must not exist)")
    p.add_argument("-s", "--storage", choices=["mcap", "sqlite3"], default="mcap")
    p.add_argument("--stop-after", type=float, default=None, metavar="S",
                   help="close the bag S seconds after its first message (armctl's option)")
    p.add_argument("-d", "--max-bag-duration", type=float, default=None, metavar="S",
                   help="ros2's: split the bag every S seconds (not supported: refused)")
    p.add_argument("--type", action="append", metavar="TOPIC:TYPE",
                   help="subscribe at once, without waiting for a publisher (armctl extra), "
                   "e.g. /joint_states:sensor_msgs/msg/JointState")
    p.set_defaults(func=_record)

    p = verbs.add_parser("play", help="publish the messages of a bag")
    p.add_argument("bag")
    p.add_argument("-r", "--rate", type=float, default=1.0)
    p.add_argument("-l", "--loop", action="store_true")
    p.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0,
                   help="publish /clock at this rate (Hz; 40 if no value)")
    p.add_argument("--topics", nargs="+", default=None)
    p.add_argument("-d", "--delay", type=float, default=0.0, help="seconds before playing")
    p.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                   help="wait (until a signal) until each topic has N subscribers (armctl extra)")
    p.set_defaults(func=_play)

    p = verbs.add_parser("recover", help="rescue the messages of an unclosed (crashed) bag")
    p.add_argument("bag")
    p.add_argument("-o", "--output", required=True, help="new bag directory")
    p.add_argument("-s", "--storage", choices=["mcap", "sqlite3"], default="mcap")
    p.set_defaults(func=_recover)

    p = verbs.add_parser("info", help="print a bag's summary")
    p.add_argument("bag")
    p.set_defaults(func=_info)

    for ep in sorted(entry_points(group=BAG_VERBS_GROUP), key=lambda e: e.name):
        ep.load()(verbs)
