"""The ROS graph: ``ros_discovery_info`` announcements and queries of DDS discovery data.

Each context publishes ``rmw_dds_common/msg/ParticipantEntitiesInfo`` on the DDS topic
``ros_discovery_info`` (no ``rt`` prefix; reliable, transient-local, keep-last 1), listing its
nodes with their readers' and writers' GUIDs, so ``ros2 node list`` on a real ROS 2 machine sees
the nodes. Topic and service lists come from the DDS built-in publication/subscription topics,
as ros2cli's do, so they include any DDS application on ``rt/``, ``rq/``, ``rr/``.
"""

from __future__ import annotations

import threading
import time
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from arm_tools.embedded import names
from arm_tools.embedded.dds import RawReader, RawWriter
from arm_tools.embedded.messages import get_message, serialize
from arm_tools.embedded.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, to_dds_qos

if TYPE_CHECKING:
    from arm_tools.embedded.context import Context
    from arm_tools.embedded.node import Node

DISCOVERY_TOPIC = "ros_discovery_info"
DISCOVERY_TYPE = "rmw_dds_common/msg/ParticipantEntitiesInfo"
_WRITER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
_READER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
_writers: weakref.WeakKeyDictionary[Context, RawWriter] = weakref.WeakKeyDictionary()
_lock = threading.Lock()


def _gid(raw: bytes) -> Any:
    return get_message("rmw_dds_common/msg/Gid")(data=list(raw[:16].ljust(16, b"\0")))


def _entities(node: Node) -> tuple[list[bytes], list[bytes]]:
    readers = [s.gid for s in node._subscriptions] + [s._reader.gid for s in node._services]
    readers += [c._reader.gid for c in node._clients]
    writers = [p.gid for p in node._publishers] + [s._writer.gid for s in node._services]
    writers += [c._writer.gid for c in node._clients]
    return readers, writers


def announce(node: Node) -> None:
    """Publish the full node list of the node's context (call after any change)."""
    context = node.context
    participant = context._participant
    if participant is None:
        return
    with _lock:
        writer = _writers.get(context)
        if writer is None:
            topic = participant.topic(DISCOVERY_TOPIC, DISCOVERY_TYPE)
            writer = RawWriter(participant, topic, to_dds_qos(_WRITER_QOS))
            _writers[context] = writer
        infos = []
        NodeInfo = get_message("rmw_dds_common/msg/NodeEntitiesInfo")
        for each in list(context._nodes):
            if each._destroyed:
                continue
            readers, writers = _entities(each)
            infos.append(
                NodeInfo(
                    node_namespace=each.get_namespace(),
                    node_name=each.get_name(),
                    reader_gid_seq=[_gid(g) for g in readers],
                    writer_gid_seq=[_gid(g) for g in writers],
                )
            )
        msg = get_message(DISCOVERY_TYPE)(gid=_gid(participant.gid), node_entities_info_seq=infos)
        writer.write(serialize(msg))


def withdraw(node: Node) -> None:
    """Re-announce without ``node`` (it is marked destroyed before this runs)."""
    announce(node)


# --------------------------------------------------------------------------- queries


@dataclass(frozen=True)
class Endpoint:
    """One DDS reader or writer seen through discovery."""

    topic_name: str
    type_name: str
    is_writer: bool
    participant: str
    qos: Any


def _builtin_samples(participant: Any, which: Any) -> list[Any]:
    from cyclonedds.builtin import BuiltinDataReader

    reader = BuiltinDataReader(participant.dp, which)
    try:
        return list(reader.read(N=100000))
    finally:
        from arm_tools.embedded.dds import delete_entity

        delete_entity(reader)


def endpoints(context: Context) -> list[Endpoint]:
    """Every reader and writer currently known to the context's participant."""
    from cyclonedds.builtin import BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription

    out = []
    participant = context.participant
    for which, is_writer in (
        (BuiltinTopicDcpsPublication, True),
        (BuiltinTopicDcpsSubscription, False),
    ):
        for sample in _builtin_samples(participant, which):
            if (
                getattr(sample, "sample_info", None) is not None
                and not sample.sample_info.valid_data
            ):
                continue
            topic = getattr(sample, "topic_name", None)
            if not topic:
                continue
            out.append(
                Endpoint(
                    topic_name=topic,
                    type_name=sample.type_name,
                    is_writer=is_writer,
                    participant=str(sample.participant_key),
                    qos=sample.qos,
                )
            )
    return out


def count_endpoints(context: Context, fq_topic: str, *, publishers: bool) -> int:
    dds_name = names.topic_to_dds(fq_topic)
    return sum(
        1 for e in endpoints(context) if e.topic_name == dds_name and e.is_writer == publishers
    )


def topic_names_and_types(context: Context) -> dict[str, set[str]]:
    """ROS topic -> ROS type names (``rt/`` topics only)."""
    out: dict[str, set[str]] = {}
    for e in endpoints(context):
        topic = names.dds_to_topic(e.topic_name)
        if topic is not None:
            out.setdefault(topic, set()).add(names.dds_to_ros_type(e.type_name))
    return out


def service_names_and_types(context: Context) -> dict[str, set[str]]:
    """ROS service -> ROS service type names (from ``rq/``/``rr/`` topics)."""
    out: dict[str, set[str]] = {}
    for e in endpoints(context):
        service = names.dds_to_service(e.topic_name)
        if service is None:
            continue
        ros_type = names.dds_to_ros_type(e.type_name)
        for suffix in ("_Request", "_Response"):
            if ros_type.endswith(suffix):
                ros_type = ros_type[: -len(suffix)]
        out.setdefault(service, set()).add(ros_type)
    return out


def node_names(context: Context, wait_s: float = 0.0) -> list[tuple[str, str]]:
    """(namespace, name) of every node announced on ``ros_discovery_info``."""
    from cyclonedds.builtin import BuiltinTopicDcpsParticipant

    from arm_tools.embedded.messages import deserialize

    participant = context.participant
    topic = participant.topic(DISCOVERY_TOPIC, DISCOVERY_TYPE)
    reader = RawReader(participant, topic, to_dds_qos(_READER_QOS))
    try:
        latest: dict[bytes, list[tuple[str, str]]] = {}
        deadline = time.monotonic() + wait_s
        while True:
            for data, _info in reader.take(10000):
                try:
                    msg = deserialize(data, DISCOVERY_TYPE)
                except Exception:
                    continue
                key = bytes(msg.gid.data.tobytes())
                latest[key] = [(n.node_namespace, n.node_name) for n in msg.node_entities_info_seq]
            if time.monotonic() >= deadline:
                break
            time.sleep(0.05)
        # Announcements of participants that have left linger in the reader's history.
        alive = {
            bytes(p.key.bytes)
            for p in _builtin_samples(participant, BuiltinTopicDcpsParticipant)
            if getattr(p, "sample_info", None) is None or p.sample_info.instance_state == 16
        }
        return sorted({e for gid, nodes in latest.items() if gid in alive for e in nodes})
    finally:
        reader.close()
