"""rosbag2 bags (through rosbags), usable headlessly and by ``armctl bag``.

Writing::

    from arm_tools.bag import BagWriter

    with BagWriter("out/episode_bag") as bag:            # MCAP; storage="sqlite3" on request
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")   # default QoS, or qos=...
        bag.write("/joint_states", t_ns, msg)             # an rclpy message, or CDR bytes
        bag.flush()                                       # on disk now (also every second)

``msg`` may be an rclpy message (serialized by rclpy, then brought to its exact length with
zero padding, see ``arm_tools.interfaces.canonical_cdr``), a rosbags message (serialized with
``arm_tools.interfaces.typestore()``), or CDR bytes (stored as given).
``qos`` is an ``rclpy.qos.QoSProfile`` or a list of them (the publishers' offered profiles).
Each topic is stored with its message definition (``ros2msg``), RIHS01 type hash and offered
QoS profile(s) (metadata version 9), so ``ros2 bag info``/``play`` and Foxglove open it.
Chunks are flushed to disk at least every ``flush_period_s`` (1 s) of wall time: if the process
dies, what was written up to the last flush is in complete MCAP chunks, and
``arm_tools.bag_recover.recover`` (``armctl bag recover``) copies it into a complete bag;
``close()`` (or leaving the ``with`` block) writes index, footer and ``metadata.yaml``.

Reading::

    from arm_tools.bag import BagReader

    with BagReader("out/episode_bag") as bag:
        bag.topics()                                      # {name: TopicInfo(type, count, qos)}
        for topic, t_ns, data in bag.raw_messages(["/joint_states"]):
            ...
        for topic, t_ns, msg in bag.messages():           # decoded into rclpy messages
            ...

QoS: ``to_bag_qos(QoSProfile) -> rosbags Qos`` and ``from_bag_qos(Qos) -> QoSProfile``.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from arm_tools import interfaces
from arm_tools.errors import BagError, UnknownTypeError
from arm_tools.interfaces import canonical_cdr
from arm_tools.message_types import get_message, is_message, normalize_type_name

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
DEFAULT_QOS = QoSProfile(depth=10)  # reliable, volatile, keep last 10: rclpy's default
# rmw's "infinite" duration as rosbag2 writes it (sec, nsec of INT64_MAX nanoseconds).
_INFINITE_NS = 2**63 - 1


def _bag_time(d: Duration) -> QosTime:
    ns = d.nanoseconds
    if ns <= 0:
        return QosTime(0, 0)  # rmw default
    sec, nsec = divmod(min(ns, _INFINITE_NS), 1_000_000_000)
    return QosTime(sec, nsec)


def _duration(t: QosTime) -> Duration:
    ns = t.sec * 1_000_000_000 + t.nsec
    return Duration(nanoseconds=min(ns, _INFINITE_NS))


def to_bag_qos(profile: QoSProfile) -> Qos:
    """rosbags' QoS record of an rclpy profile (policy values are rmw's in both)."""
    return Qos(
        QosHistory(int(profile.history)),
        int(profile.depth),
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        _bag_time(profile.deadline),
        _bag_time(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        _bag_time(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def from_bag_qos(qos: Qos) -> QoSProfile:
    """The rclpy QoSProfile a recorded offered profile describes."""
    history = HistoryPolicy(qos.history.value)
    depth = max(1, qos.depth) if history == HistoryPolicy.KEEP_LAST else qos.depth
    liveliness = qos.liveliness.value
    return QoSProfile(
        history=history,
        depth=depth,
        reliability=ReliabilityPolicy(qos.reliability.value),
        durability=DurabilityPolicy(qos.durability.value),
        deadline=_duration(qos.deadline),
        lifespan=_duration(qos.lifespan),
        # rosbags knows MANUAL_BY_NODE (2), which rclpy no longer has.
        liveliness=LivelinessPolicy(liveliness) if liveliness != 2 else LivelinessPolicy.AUTOMATIC,
        liveliness_lease_duration=_duration(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )


def _serialize_any(msg: Any, type_name: str) -> bytes:
    if isinstance(msg, bytes | bytearray | memoryview):
        return bytes(msg)  # stored as given (e.g. received from the wire)
    if is_message(msg):
        from rclpy.serialization import serialize_message

        return canonical_cdr(bytes(serialize_message(msg)), type_name)
    msgtype = getattr(msg, "__msgtype__", None)
    if msgtype:  # a rosbags message
        return bytes(interfaces.typestore().serialize_cdr(msg, msgtype))
    raise TypeError(
        f"cannot write a {type(msg).__name__} to a bag: give an rclpy message, a rosbags "
        "message or CDR bytes"
    )


class BagWriter:
    """A rosbag2 writer (see the module docstring)."""

    def __init__(
        self, path: str | Path, storage: str = "mcap", *, flush_period_s: float = 1.0
    ) -> None:
        if storage not in STORAGES:
            raise BagError(f"storage must be one of {sorted(STORAGES)}, not {storage!r}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        self._writer.open()
        self._connections: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self._flush_period = flush_period_s
        self._last_flush = time.monotonic()
        self._dirty = False
        self._closed = False

    def add_topic(
        self,
        name: str,
        type_name: str,
        qos: QoSProfile | Sequence[QoSProfile] | None = None,
    ) -> None:
        """Declare a topic (once) with its type and the QoS profile(s) it was offered with."""
        type_name = normalize_type_name(type_name)
        if name in self._connections:
            if self._types[name] != type_name:
                raise BagError(f"topic {name} already added with type {self._types[name]}")
            return
        store = interfaces.typestore()
        try:
            interfaces.ensure_message(store, type_name)
        except UnknownTypeError as exc:
            raise UnknownTypeError(f"cannot add {name} to the bag: {exc}") from exc
        profiles = [DEFAULT_QOS] if qos is None else [qos] if isinstance(qos, QoSProfile) else qos
        if not profiles:
            profiles = [DEFAULT_QOS]
        self._connections[name] = self._writer.add_connection(
            name,
            type_name,
            typestore=store,
            offered_qos_profiles=[to_bag_qos(p) for p in profiles],
        )
        self._types[name] = type_name

    def write(self, topic: str, t_ns: int, msg: Any) -> None:
        """Append one message (object or CDR bytes) received at ``t_ns`` (ns since epoch)."""
        connection = self._connections.get(topic)
        if connection is None:
            raise KeyError(f"topic {topic!r} was not added to the bag (add_topic first)")
        self._writer.write(connection, int(t_ns), _serialize_any(msg, self._types[topic]))
        self._dirty = True
        if time.monotonic() - self._last_flush >= self._flush_period:
            self.flush()

    def flush(self) -> None:
        """Put everything written so far on disk (complete chunk / committed transaction)."""
        self._last_flush = time.monotonic()
        storage: Any = self._writer.storage
        if storage is None or not self._dirty:
            return
        if hasattr(storage, "close_chunk"):  # MCAP
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
        elif hasattr(storage, "conn"):  # sqlite3
            storage.conn.commit()
        self._dirty = False

    def maybe_flush(self) -> None:
        """Flush if the flush period has passed (call from an idle loop)."""
        if time.monotonic() - self._last_flush >= self._flush_period:
            self.flush()

    def close(self) -> None:
        """Write index, footer and ``metadata.yaml`` (idempotent)."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    type_name: str
    count: int
    qos: list[QoSProfile]


class BagReader:
    """A rosbag2 reader (MCAP or sqlite3; see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"no bag at {str(self.path)!r}")
        try:
            self._reader = Reader(self.path)
            self._reader.open()
            # Read what the metadata claims now, so a damaged value fails here, named.
            self._summary = (self.start_time, self.end_time, self.message_count, self.topics())
        # rosbags reports a damaged metadata.yaml or data file as ReaderError, or as whatever
        # its parsers raise on it (KeyError, TypeError, struct.error, ...).
        except Exception as exc:
            hint = "" if (self.path / "metadata.yaml").exists() or not self.path.is_dir() else (
                " (no metadata.yaml: if its recorder crashed, try 'armctl bag recover')")
            raise BagError(f"cannot read the bag at {str(self.path)!r}: {exc}{hint}") from exc

    def topics(self) -> dict[str, TopicInfo]:
        """Every topic with its type, message count and offered QoS profiles."""
        out: dict[str, TopicInfo] = {}
        for conn in self._reader.connections:
            profiles = [from_bag_qos(q) for q in getattr(conn.ext, "offered_qos_profiles", [])]
            prev = out.get(conn.topic)
            count = conn.msgcount + (prev.count if prev else 0)
            out[conn.topic] = TopicInfo(conn.topic, conn.msgtype, count, profiles)
        return out

    @property
    def start_time(self) -> int:
        return int(self._reader.start_time)

    @property
    def end_time(self) -> int:
        return int(self._reader.end_time)

    @property
    def message_count(self) -> int:
        return int(self._reader.message_count)

    @property
    def storage(self) -> str:
        files = [p.suffix for p in self.path.iterdir()] if self.path.is_dir() else []
        return "sqlite3" if ".db3" in files else "mcap"

    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """``(topic, t_ns, cdr_bytes)`` in time order."""
        wanted = set(topics) if topics is not None else None
        conns = [c for c in self._reader.connections if wanted is None or c.topic in wanted]
        messages = self._reader.messages(connections=conns)
        count = 0
        while True:
            try:
                conn, t_ns, data = next(messages)
            except StopIteration:
                return
            except Exception as exc:   # a damaged chunk: rosbags' decoders raise anything
                raise BagError(f"the bag at {str(self.path)!r} is damaged after {count} "
                               f"messages ({type(exc).__name__}: {exc}); 'armctl bag recover' "
                               "copies what is readable") from exc
            count += 1
            yield conn.topic, int(t_ns), bytes(data)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """``(topic, t_ns, message)`` decoded into rclpy messages (their packages installed)."""
        from rclpy.serialization import deserialize_message

        classes = {c.topic: get_message(c.msgtype) for c in self._reader.connections}
        for topic, t_ns, data in self.raw_messages(topics):
            yield topic, t_ns, deserialize_message(data, classes[topic])

    def close(self) -> None:
        # rosbags' close trips over some damaged metadata (AttributeError); what was read
        # stands, and the error that matters was raised while reading.
        with contextlib.suppress(Exception):
            self._reader.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
