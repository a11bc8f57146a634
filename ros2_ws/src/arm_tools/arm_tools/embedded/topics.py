"""Publishers and subscriptions: DDS topic ``rt<name>``, CDR bytes from rosbags' serializer."""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from arm_tools.embedded import names
from arm_tools.embedded.dds import RawReader, RawWriter
from arm_tools.embedded.entity import Entity, typehash_userdata
from arm_tools.embedded.executors import CallbackGroup
from arm_tools.embedded.messages import deserialize, serialize, type_name_of
from arm_tools.embedded.qos import QoSProfile, to_dds_qos
from arm_tools.errors import SerializationError

if TYPE_CHECKING:
    from arm_tools.embedded.node import Node


class Publisher:
    """``rclpy.publisher.Publisher``: ``publish(msg)`` or ``publish(cdr_bytes)``."""

    def __init__(self, node: Node, msg_type: type[Any], topic: str, qos: QoSProfile) -> None:
        self.msg_type = msg_type
        self.type_name = type_name_of(msg_type)
        self.topic_name = node._resolve(topic)
        self.qos_profile = qos
        participant = node.context.participant
        dds_topic = participant.topic(names.topic_to_dds(self.topic_name), self.type_name)
        self._writer = RawWriter(
            participant, dds_topic, to_dds_qos(qos, typehash_userdata(self.type_name))
        )
        self._node = node

    @property
    def topic(self) -> str:
        return self.topic_name

    def publish(self, msg: Any) -> None:
        if isinstance(msg, bytes | bytearray | memoryview):
            data = bytes(msg)
        elif type(msg) is self.msg_type:
            data = serialize(msg)
        else:
            raise TypeError(
                f"publisher on {self.topic_name} expects {self.type_name}, got {type(msg).__name__}"
            )
        self._writer.write(data)

    def get_subscription_count(self) -> int:
        return self._writer.matched_count()

    @property
    def gid(self) -> bytes:
        return self._writer.gid

    def wait_for_subscribers(self, count: int = 1, timeout_sec: float = 5.0) -> bool:
        """Embedded extra: block until ``count`` readers matched (handy in tests and tools)."""
        deadline = time.monotonic() + timeout_sec
        while self.get_subscription_count() < count:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.005)
        return True

    def wait_for_acks(self, timeout_sec: float = 2.0) -> bool:
        """Embedded extra: block until reliable readers acknowledged everything written."""
        return self._writer.wait_for_acks(timeout_sec)

    def destroy(self) -> None:
        self._writer.close()
        self._node._forget(self)


class Subscription(Entity):
    """``rclpy.subscription.Subscription``; ``raw=True`` hands the callback CDR bytes."""

    def __init__(
        self,
        node: Node,
        msg_type: type[Any],
        topic: str,
        callback: Callable[..., Any],
        qos: QoSProfile,
        group: CallbackGroup,
        raw: bool,
    ) -> None:
        self.msg_type = msg_type
        self.type_name = type_name_of(msg_type)
        self.topic_name = node._resolve(topic)
        self.qos_profile = qos
        self.callback = callback
        self.callback_group = group
        self.raw = raw
        self._with_info = _wants_message_info(callback)
        participant = node.context.participant
        dds_topic = participant.topic(names.topic_to_dds(self.topic_name), self.type_name)
        self._reader = RawReader(
            participant, dds_topic, to_dds_qos(qos, typehash_userdata(self.type_name))
        )
        self._cond_ref = self._reader.condition_ref
        self._node = node
        self._warned = False

    @property
    def topic(self) -> str:
        return self.topic_name

    def _take_ready(self) -> Callable[[], None] | None:
        samples = self._reader.take()
        if not samples:
            return None
        return lambda: self._deliver(samples)

    def _deliver(self, samples: list[tuple[bytes, Any]]) -> None:
        callback = self.callback
        with_info = self._with_info
        type_name = self.type_name
        for data, info in samples:
            if self.raw:
                msg: Any = data
            else:
                try:
                    msg = deserialize(data, type_name)
                except SerializationError as exc:
                    if not self._warned:  # one warning per subscription, never a crash
                        self._node.get_logger().warning(
                            f"dropping sample on {self.topic_name}: {exc}"
                        )
                        self._warned = True
                    continue
            if with_info:
                callback(msg, _message_info(info))
            else:
                callback(msg)

    def get_publisher_count(self) -> int:
        return self._reader.matched_count()

    @property
    def gid(self) -> bytes:
        return self._reader.gid

    def destroy(self) -> None:
        self._reader.close()
        self._node._forget(self)


def _wants_message_info(callback: Callable[..., Any]) -> bool:
    """rclpy passes a MessageInfo dict to callbacks that take two positional arguments."""
    try:
        params = inspect.signature(callback).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [
        p
        for p in params
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty
    ]
    return len(positional) >= 2


def _message_info(info: Any) -> dict[str, int]:
    """rclpy's ``MessageInfo`` keys (sequence numbers are not exposed by cyclonedds-python)."""
    return {
        "source_timestamp": int(info.source_timestamp),
        "received_timestamp": time.time_ns(),
        "publication_sequence_number": 0,
        "reception_sequence_number": 0,
    }
