"""Services and clients with rmw_cyclonedds_cpp's framing.

Request topic ``rq<name>Request``, reply topic ``rr<name>Reply``; both samples start with the
16-byte header ``uint64 guid; int64 seq`` right after the encapsulation (the client writer's
instance handle and a process-wide counter, echoed unchanged by the server). Client endpoints
carry ``clientid=..;`` USER_DATA, service endpoints ``serviceid=..;``; before replying the server
waits up to 100 ms for the client's reply reader to match, as rmw_cyclonedds does.
"""

from __future__ import annotations

import itertools
import struct
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from arm_tools.embedded import names
from arm_tools.embedded.dds import RawReader, RawWriter
from arm_tools.embedded.entity import Entity, typehash_userdata
from arm_tools.embedded.executors import CallbackGroup, Future, in_executor_thread
from arm_tools.embedded.messages import deserialize, serialize, type_name_of
from arm_tools.embedded.qos import QoSProfile, to_dds_qos
from arm_tools.errors import SerializationError

if TYPE_CHECKING:
    from arm_tools.embedded.node import Node

_HEADER = struct.Struct("<Qq")
_HEADER_BE = struct.Struct(">Qq")
_CLIENT_MATCH_WAIT_S = 0.1  # rmw_cyclonedds waits this long for a client's reply reader
_request_ids = itertools.count(1)  # process-wide, like rmw_cyclonedds's next_request_id


def _csid(gid: bytes) -> str:
    """16 bytes as rmw_cyclonedds prints client/service ids (hex with '.' separators)."""
    return ".".join(f"{b:02x}" for b in gid[:16])


def _userdata_value(endpoint: Any, key: str) -> str | None:
    from cyclonedds.qos import Policy

    try:
        data = endpoint.qos[Policy.Userdata].data
    except (KeyError, AttributeError, TypeError):
        return None
    for item in bytes(data).decode(errors="replace").split(";"):
        if item.startswith(key + "="):
            return item[len(key) + 1 :]
    return None


def _split_request(data: bytes) -> tuple[int, int, bytes]:
    """guid, seq and the body (with its encapsulation) of a service sample."""
    if len(data) < 20 or data[0] != 0 or data[1] not in (0, 1):
        raise SerializationError(f"service sample of {len(data)} bytes has no request header")
    guid, seq = (_HEADER if data[1] else _HEADER_BE).unpack_from(data, 4)
    return guid, seq, data[:4] + data[20:]


def _join_request(guid: int, seq: int, body: bytes) -> bytes:
    return body[:4] + _HEADER.pack(guid, seq) + body[4:]


class Service(Entity):
    """``rclpy.service.Service``: ``callback(request, response) -> response``."""

    def __init__(
        self,
        node: Node,
        srv_type: type[Any],
        name: str,
        callback: Callable[[Any, Any], Any],
        qos: QoSProfile,
        group: CallbackGroup,
    ) -> None:
        self.srv_type = srv_type
        self.srv_name = node._resolve(name)
        self.callback = callback
        self.callback_group = group
        self._request_type = type_name_of(srv_type.Request)
        participant = node.context.participant
        request_topic, reply_topic = names.service_to_dds(self.srv_name)
        self._reader = RawReader(
            participant,
            participant.topic(request_topic, self._request_type, True),
            to_dds_qos(qos),
        )
        serviceid = f"serviceid={_csid(self._reader.gid)};".encode()
        self._writer = RawWriter(
            participant,
            participant.topic(reply_topic, type_name_of(srv_type.Response), True),
            to_dds_qos(qos, serviceid + typehash_userdata(type_name_of(srv_type.Response))),
        )
        self._cond_ref = self._reader.condition_ref
        self._ready_clients: set[int] = set()
        self._node = node
        self._warned = False

    def _take_ready(self) -> Callable[[], None] | None:
        samples = self._reader.take()
        if not samples:
            return None
        return lambda: self._serve(samples)

    def _serve(self, samples: list[tuple[bytes, Any]]) -> None:
        for data, info in samples:
            try:
                guid, seq, body = _split_request(data)
                request = deserialize(body, self._request_type)
            except SerializationError as exc:
                if not self._warned:
                    self._node.get_logger().warning(f"dropping request on {self.srv_name}: {exc}")
                    self._warned = True
                continue
            response = self.callback(request, self.srv_type.Response())
            if type(response) is not self.srv_type.Response:
                self._node.get_logger().error(
                    f"service {self.srv_name}: callback returned {type(response).__name__}, "
                    f"not {type_name_of(self.srv_type.Response)}; no reply sent"
                )
                continue
            self._wait_for_reply_reader(info.publication_handle)
            self._writer.write(_join_request(guid, seq, serialize(response)))

    def _wait_for_reply_reader(self, publication_handle: int) -> None:
        """Like rmw_cyclonedds: wait (<= 100 ms) until the client's reply reader matched."""
        if publication_handle in self._ready_clients:
            return
        endpoint = self._reader.matched_publication(publication_handle)
        clientid = _userdata_value(endpoint, "clientid") if endpoint is not None else None
        if clientid is None:
            self._ready_clients.add(publication_handle)
            return
        deadline = time.monotonic() + _CLIENT_MATCH_WAIT_S
        while time.monotonic() < deadline:
            if any(
                _userdata_value(ep, "clientid") == clientid
                for ep in self._writer.matched_subscriptions()
            ):
                self._ready_clients.add(publication_handle)
                return
            time.sleep(0.001)

    def destroy(self) -> None:
        self._reader.close()
        self._writer.close()
        self._node._forget(self)


class Client:
    """``rclpy.client.Client``."""

    callback_group: CallbackGroup

    def __init__(
        self, node: Node, srv_type: type[Any], name: str, qos: QoSProfile, group: CallbackGroup
    ) -> None:
        self.srv_type = srv_type
        self.srv_name = node._resolve(name)
        self.callback_group = group
        self._response_type = type_name_of(srv_type.Response)
        participant = node.context.participant
        request_topic, reply_topic = names.service_to_dds(self.srv_name)
        self._reader = RawReader(
            participant, participant.topic(reply_topic, self._response_type, True), None
        )
        clientid = f"clientid={_csid(self._reader.gid)};".encode()
        # The reader was created only to get a unique id; recreate it with the USER_DATA.
        self._reader.close()
        self._reader = RawReader(
            participant,
            participant.topic(reply_topic, self._response_type, True),
            to_dds_qos(qos, clientid + typehash_userdata(self._response_type)),
        )
        self._writer = RawWriter(
            participant,
            participant.topic(request_topic, type_name_of(srv_type.Request), True),
            to_dds_qos(qos, clientid + typehash_userdata(type_name_of(srv_type.Request))),
        )
        self._guid = self._writer.instance_handle
        self._reply_ref = self._reader.condition_ref
        self._pending: dict[int, Future] = {}
        self._lock = threading.Lock()
        self._node = node
        self._waitset: Any = None

    def service_is_ready(self) -> bool:
        return self._writer.matched_count() > 0 and self._reader.matched_count() > 0

    def wait_for_service(self, timeout_sec: float | None = None) -> bool:
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while self._node.context.ok():
            if self.service_is_ready():
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return False

    def call_async(self, request: Any) -> Future:
        if type(request) is not self.srv_type.Request:
            raise TypeError(
                f"client of {self.srv_name} expects {type_name_of(self.srv_type.Request)}, "
                f"got {type(request).__name__}"
            )
        seq = next(_request_ids)
        future = Future()
        with self._lock:
            self._pending[seq] = future
        self._writer.write(_join_request(self._guid, seq, serialize(request)))
        return future

    def call(self, request: Any, timeout_sec: float | None = None) -> Any:
        """Send and wait for the response; ``TimeoutError`` after ``timeout_sec``.

        Unlike rclpy, this also works without another thread spinning the node: when no
        executor is spinning it (or it is called from a callback) the reply is taken here.
        """
        future = self.call_async(request)
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        executor = self._node.executor
        pump = in_executor_thread() or executor is None or not executor.is_spinning
        while not future.done():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                self.remove_pending_request(future)
                raise TimeoutError(f"service {self.srv_name} did not answer in {timeout_sec} s")
            if not self._node.context.ok():
                raise RuntimeError("context shut down while waiting for a service response")
            step = 0.1 if left is None else min(0.1, left)
            if pump:
                self._wait_reply(step)
                self._take_replies()
            else:
                future.wait(step)
        return future.result()

    def _wait_reply(self, timeout_s: float) -> None:
        if self._waitset is None:
            from cyclonedds.core import ReadCondition, WaitSet

            dp = self._node.context.participant.dp
            self._waitset = WaitSet(dp)
            self._condition = ReadCondition(self._reader._reader, 3 | 12 | 112)
            self._waitset.attach(self._condition)
        self._waitset.wait(int(timeout_s * 1e9))

    def remove_pending_request(self, future: Future) -> None:
        with self._lock:
            for seq, pending in list(self._pending.items()):
                if pending is future:
                    del self._pending[seq]

    def _take_replies(self) -> bool:
        with self._lock:
            samples = self._reader.take()
            if not samples:
                return False
            done = []
            for data, _info in samples:
                try:
                    guid, seq, body = _split_request(data)
                except SerializationError:
                    continue
                if guid != self._guid:
                    continue  # a reply to another client (replies go to every reader)
                future = self._pending.pop(seq, None)
                if future is not None:
                    done.append((future, body))
        for future, body in done:
            try:
                future.set_result(deserialize(body, self._response_type))
            except SerializationError as exc:
                future.set_exception(exc)
        return bool(done)

    def destroy(self) -> None:
        if self._waitset is not None:
            from arm_tools.embedded.dds import delete_entity

            delete_entity(self._waitset)
            delete_entity(self._condition)
            self._waitset = None
        self._reader.close()
        self._writer.close()
        self._node._forget(self)
