"""rosbag2 bags (through rosbags), usable headlessly and by ``armctl bag``.

Writing::

    from arm_tools.bag import BagWriter

    with BagWriter("out/episode_bag") as bag:            # MCAP; storage="sqlite3" on request
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")   # default QoS, or qos=...
        bag.write("/joint_states", t_ns, msg)             # a message object, or CDR bytes

``msg`` may be an ``arm_tools`` message (``rclpy_api.get_message``), a real rclpy message
(serialized with ``rclpy.serialization``), or already-serialized CDR bytes. Each topic is stored
with its message definition (``ros2msg``), RIHS01 type hash and offered QoS profile(s)
(metadata version 9), so ``ros2 bag info``/``play`` and Foxglove open it. Chunks are flushed to
disk at least every ``flush_period_s`` (1 s) of wall time: if the process dies, what was written
up to the last flush is in complete MCAP chunks, and ``arm_tools.bag_recover.recover``
(``armctl bag recover``) copies it into a complete bag; ``close()`` (or leaving the ``with``
block) writes index, footer and ``metadata.yaml``.

Reading::

    from arm_tools.bag import BagReader

    with BagReader("out/episode_bag") as bag:
        bag.topics()                                      # {name: TopicInfo(type, count, qos)}
        for topic, t_ns, data in bag.raw_messages(["/joint_states"]):
            ...
        for topic, t_ns, msg in bag.messages():           # decoded arm_tools messages
            ...
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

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
from arm_tools.embedded.messages import deserialize, normalize_type_name, serialize
from arm_tools.embedded.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from arm_tools.errors import UnknownTypeError

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
DEFAULT_QOS = QoSProfile(depth=10)


def to_bag_qos(profile: QoSProfile) -> Qos:
    """rosbags' QoS record of a profile (durations 0 = rmw default)."""

    def t(d: Any) -> QosTime:
        sec, nsec = divmod(max(0, d.nanoseconds), 1_000_000_000)
        return QosTime(sec, nsec)

    return Qos(
        QosHistory(int(profile.history)),
        profile.depth,
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        t(profile.deadline),
        t(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        t(profile.liveliness_lease_duration),
        profile.avoid_ros_namespace_conventions,
    )


def from_bag_qos(qos: Qos) -> QoSProfile:
    """The QoSProfile a recorded offered profile describes."""
    history = HistoryPolicy(qos.history.value)
    return QoSProfile(
        history=history,
        depth=max(1, qos.depth) if history == HistoryPolicy.KEEP_LAST else qos.depth,
        reliability=ReliabilityPolicy(qos.reliability.value),
        durability=DurabilityPolicy(qos.durability.value),
        liveliness=LivelinessPolicy(qos.liveliness.value),
    )


def _serialize_any(msg: Any) -> bytes:
    if isinstance(msg, bytes | bytearray | memoryview):
        return bytes(msg)
    if getattr(msg, "_type_name", None):
        return serialize(msg)
    try:  # a real rclpy message
        from rclpy.serialization import serialize_message

        return bytes(serialize_message(msg))
    except ImportError as exc:
        raise TypeError(f"cannot serialize {type(msg).__name__} for a bag") from exc


class BagWriter:
    """A rosbag2 writer (see the module docstring)."""

    def __init__(
        self, path: str | Path, storage: str = "mcap", *, flush_period_s: float = 1.0
    ) -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {sorted(STORAGES)}, not {storage!r}")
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
        if name in self._connections:
            if self._types[name] != normalize_type_name(type_name):
                raise ValueError(f"topic {name} already added with type {self._types[name]}")
            return
        type_name = normalize_type_name(type_name)
        store = interfaces.typestore()
        if type_name not in store.fielddefs:
            raise UnknownTypeError(f"unknown message type {type_name!r}")
        profiles = [DEFAULT_QOS] if qos is None else [qos] if isinstance(qos, QoSProfile) else qos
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
        self._writer.write(connection, int(t_ns), _serialize_any(msg))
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
        self._reader = Reader(self.path)
        self._reader.open()

    def topics(self) -> dict[str, TopicInfo]:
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
        for conn, t_ns, data in self._reader.messages(connections=conns):
            yield conn.topic, int(t_ns), bytes(data)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """``(topic, t_ns, message)`` decoded into arm_tools message classes."""
        types = {c.topic: c.msgtype for c in self._reader.connections}
        for topic, t_ns, data in self.raw_messages(topics):
            yield topic, t_ns, deserialize(data, types[topic])

    def close(self) -> None:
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
