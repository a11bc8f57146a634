"""``Node`` and its entities: publishers, subscriptions, timers, services, clients.

Wire conventions are rmw_cyclonedds_cpp's (see ``shared/notes/ros2-dds.md``): topic ``rt<name>``,
services ``rq<name>Request`` / ``rr<name>Reply`` whose samples start with the 16-byte header
``uint64 guid; int64 seq`` (the client writer's instance handle and a process-wide counter,
echoed by the server), ``clientid=..;`` / ``serviceid=..;`` USER_DATA on service endpoints and
``typehash=RIHS01_..;`` on every endpoint.
"""

from __future__ import annotations

import itertools
import struct
import threading
import time
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

from arm_runtime import interfaces
from arm_runtime.embedded import names
from arm_runtime.embedded.arguments import RosArgs, parameter_overrides, parse_ros_args
from arm_runtime.embedded.context import Context, get_default_context
from arm_runtime.embedded.dds import RawReader, RawWriter
from arm_runtime.embedded.executors import (
    CallbackGroup,
    Future,
    MutuallyExclusiveCallbackGroup,
    Waitable,
    in_executor_thread,
)
from arm_runtime.embedded.logs import RcutilsLogger
from arm_runtime.embedded.messages import Message, deserialize, serialize, type_name_of
from arm_runtime.embedded.parameters import Parameter, ParameterType, SetParametersResult
from arm_runtime.embedded.qos import (
    QoSProfile,
    qos_from,
    qos_profile_clock,
    qos_profile_services_default,
    to_dds_qos,
)
from arm_runtime.embedded.timebase import Clock, ClockType, ROSClock
from arm_runtime.errors import (
    InvalidParameterTypeException,
    ParameterAlreadyDeclaredException,
    ParameterNotDeclaredException,
    SerializationError,
)

_HEADER = struct.Struct("<Qq")
_HEADER_BE = struct.Struct(">Qq")
_CLIENT_MATCH_WAIT_S = 0.1  # rmw_cyclonedds waits this long for a client's reply reader
_request_ids = itertools.count(1)  # process-wide, like rmw_cyclonedds's next_request_id


@cache
def _typehash_userdata(type_name: str) -> bytes:
    try:
        return f"typehash={interfaces.typestore().hash_rihs01(type_name)};".encode()
    except Exception:
        return b""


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


class _Entity:
    """Base of the executor's ``Waitable`` entities (see ``executors.Waitable``)."""

    callback_group: CallbackGroup
    _cond_ref: int | None = None  # the read condition the executor's waitset reports

    def _take_ready(self) -> Callable[[], None] | None:
        return None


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
            participant, dds_topic, to_dds_qos(qos, _typehash_userdata(self.type_name))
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


class Subscription(_Entity):
    """``rclpy.subscription.Subscription``; ``raw=True`` hands the callback CDR bytes."""

    def __init__(
        self,
        node: Node,
        msg_type: type[Any],
        topic: str,
        callback: Callable[[Any], Any],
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
        participant = node.context.participant
        dds_topic = participant.topic(names.topic_to_dds(self.topic_name), self.type_name)
        self._reader = RawReader(
            participant, dds_topic, to_dds_qos(qos, _typehash_userdata(self.type_name))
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
        if self.raw:
            for data, _info in samples:
                callback(data)
            return
        type_name = self.type_name
        for data, _info in samples:
            try:
                msg = deserialize(data, type_name)
            except SerializationError as exc:
                if not self._warned:  # one warning per subscription, never a crash
                    self._node.get_logger().warning(f"dropping sample on {self.topic_name}: {exc}")
                    self._warned = True
                continue
            callback(msg)

    def get_publisher_count(self) -> int:
        return self._reader.matched_count()

    @property
    def gid(self) -> bytes:
        return self._reader.gid

    def destroy(self) -> None:
        self._reader.close()
        self._node._forget(self)


class Timer(_Entity):
    """``rclpy.timer.Timer`` on the node clock (advances with ``/clock`` under sim time)."""

    def __init__(
        self,
        node: Node,
        period_sec: float,
        callback: Callable[[], Any],
        group: CallbackGroup,
        clock: Clock,
        autostart: bool,
    ) -> None:
        if period_sec < 0:
            raise ValueError(f"timer period must be non-negative, got {period_sec}")
        self.timer_period_ns = round(period_sec * 1e9)
        self.callback = callback
        self.callback_group = group
        self.clock = clock
        self._canceled = not autostart
        self._next_ns = clock.now_ns() + self.timer_period_ns
        self._node = node

    def _take_ready(self) -> Callable[[], None] | None:
        if self._canceled:
            return None
        now = self.clock.now_ns()
        if now < self._next_ns:
            return None
        period = self.timer_period_ns
        self._next_ns += period
        if self._next_ns <= now and period > 0:
            # Missed periods are skipped, as rcl does, keeping the phase.
            self._next_ns += ((now - self._next_ns) // period + 1) * period
        elif period == 0:
            self._next_ns = now
        return self.callback

    def _wall_wait_ns(self) -> int:
        if self._canceled or self.clock.ros_time_is_active:
            return -1
        return max(0, self._next_ns - self.clock.now_ns())

    def _clock_jumped(self) -> None:
        self._next_ns = self.clock.now_ns() + self.timer_period_ns

    def cancel(self) -> None:
        self._canceled = True

    def is_canceled(self) -> bool:
        return self._canceled

    def reset(self) -> None:
        self._canceled = False
        self._next_ns = self.clock.now_ns() + self.timer_period_ns
        self._node._wake()

    def is_ready(self) -> bool:
        return not self._canceled and self.clock.now_ns() >= self._next_ns

    def time_until_next_call(self) -> int | None:
        if self._canceled:
            return None
        return self._next_ns - self.clock.now_ns()

    @property
    def timer_period_sec(self) -> float:
        return self.timer_period_ns / 1e9

    def destroy(self) -> None:
        self._canceled = True
        self._node._forget(self)


class Service(_Entity):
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
            to_dds_qos(qos, serviceid + _typehash_userdata(type_name_of(srv_type.Response))),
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
            to_dds_qos(qos, clientid + _typehash_userdata(self._response_type)),
        )
        self._writer = RawWriter(
            participant,
            participant.topic(request_topic, type_name_of(srv_type.Request), True),
            to_dds_qos(qos, clientid + _typehash_userdata(type_name_of(srv_type.Request))),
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
            from arm_runtime.embedded.dds import delete_entity

            delete_entity(self._waitset)
            delete_entity(self._condition)
            self._waitset = None
        self._reader.close()
        self._writer.close()
        self._node._forget(self)


class Node:
    """``rclpy.node.Node`` (the subset listed in ``arm_runtime.rclpy_api``)."""

    def __init__(
        self,
        node_name: str,
        *,
        context: Context | None = None,
        cli_args: Sequence[str] | None = None,
        namespace: str | None = None,
        use_global_arguments: bool = True,
        enable_rosout: bool = True,
        start_parameter_services: bool = True,
        parameter_overrides: list[Parameter] | None = None,
        allow_undeclared_parameters: bool = False,
        automatically_declare_parameters_from_overrides: bool = False,
    ) -> None:
        self._context = context or get_default_context()
        participant = self._context.participant  # raises if not initialized
        args = RosArgs()
        if use_global_arguments:
            args.extend(self._context.ros_args)
        if cli_args:
            local = list(cli_args)
            if "--ros-args" not in local:
                local = ["--ros-args", *local]
            args.extend(parse_ros_args(local))
        self._args = args
        new_name, new_ns = names.node_remaps(args.remaps, node_name)
        self._name = names.validate_node_name(new_name or node_name)
        self._namespace = names.normalize_namespace(new_ns or namespace)
        self._logger = RcutilsLogger(
            ".".join(p for p in (self._namespace.strip("/").replace("/", "."), self._name) if p)
        )
        self.executor: Any = None
        self.default_callback_group: CallbackGroup = MutuallyExclusiveCallbackGroup()
        self._publishers: list[Publisher] = []
        self._subscriptions: list[Subscription] = []
        self._timers: list[Timer] = []
        self._services: list[Service] = []
        self._clients: list[Client] = []
        self._waitable_list: list[Waitable] = []
        self._destroyed = False
        self._participant = participant

        self._allow_undeclared = allow_undeclared_parameters
        self._parameters: dict[str, Parameter] = {}
        self._descriptors: dict[str, Any] = {}
        self._on_set: list[Callable[[list[Parameter]], SetParametersResult]] = []
        overrides = parameter_overrides_from(args, self.get_fully_qualified_name())
        for param in parameter_overrides or []:
            overrides[param.name] = param.value
        self._overrides = overrides

        self._clock = ROSClock()
        self._clock_sub: Subscription | None = None
        self._context._add_node(self)
        self.declare_parameter("use_sim_time", False)
        if automatically_declare_parameters_from_overrides:
            for name, value in overrides.items():
                if name not in self._parameters:
                    self.declare_parameter(name, value)
        if start_parameter_services:
            from arm_runtime.embedded.parameter_service import ParameterService

            self._parameter_service = ParameterService(self)
        # Graph announcement (ros_discovery_info) is optional; see arm_runtime.embedded.graph.
        from arm_runtime.embedded import graph

        graph.announce(self)

    # ------------------------------------------------------------------ identity

    @property
    def context(self) -> Context:
        return self._context

    def get_name(self) -> str:
        return self._name

    def get_namespace(self) -> str:
        return self._namespace

    def get_fully_qualified_name(self) -> str:
        return names.fq_node_name(self._name, self._namespace)

    def get_logger(self) -> RcutilsLogger:
        return self._logger

    def get_clock(self) -> Clock:
        return self._clock

    def _resolve(self, name: str) -> str:
        fq = names.expand_topic_name(name, self._name, self._namespace)
        return names.remap_name(fq, self._args.remaps, self._name, self._namespace)

    def resolve_topic_name(self, topic: str, *, only_expand: bool = False) -> str:
        if only_expand:
            return names.expand_topic_name(topic, self._name, self._namespace)
        return self._resolve(topic)

    # ------------------------------------------------------------------ entities

    def _group(self, group: CallbackGroup | None) -> CallbackGroup:
        return group or self.default_callback_group

    def _added(self) -> None:
        self._waitable_list = [*self._subscriptions, *self._services, *self._timers]
        from arm_runtime.embedded import graph

        graph.announce(self)
        self._wake()

    def _wake(self) -> None:
        participant = self._context._participant
        if participant is not None:
            participant.wake()

    def _waitables(self) -> list[Waitable]:
        return self._waitable_list

    def _forget(self, entity: Any) -> None:
        for bucket in (
            self._publishers,
            self._subscriptions,
            self._timers,
            self._services,
            self._clients,
        ):
            if entity in bucket:
                bucket.remove(entity)
        if not self._destroyed:
            self._added()

    def create_publisher(
        self,
        msg_type: type[Any],
        topic: str,
        qos_profile: QoSProfile | int,
        *,
        callback_group: CallbackGroup | None = None,
        **_ignored: Any,
    ) -> Publisher:
        publisher = Publisher(self, msg_type, topic, qos_from(qos_profile))
        self._publishers.append(publisher)
        self._added()
        return publisher

    def create_subscription(
        self,
        msg_type: type[Any],
        topic: str,
        callback: Callable[[Any], Any],
        qos_profile: QoSProfile | int,
        *,
        callback_group: CallbackGroup | None = None,
        raw: bool = False,
        **_ignored: Any,
    ) -> Subscription:
        sub = Subscription(
            self, msg_type, topic, callback, qos_from(qos_profile), self._group(callback_group), raw
        )
        self._subscriptions.append(sub)
        self._added()
        return sub

    def create_timer(
        self,
        timer_period_sec: float,
        callback: Callable[[], Any],
        callback_group: CallbackGroup | None = None,
        clock: Clock | None = None,
        autostart: bool = True,
    ) -> Timer:
        timer = Timer(
            self,
            timer_period_sec,
            callback,
            self._group(callback_group),
            clock or self._clock,
            autostart,
        )
        self._timers.append(timer)
        self._added()
        return timer

    def create_service(
        self,
        srv_type: type[Any],
        srv_name: str,
        callback: Callable[[Any, Any], Any],
        *,
        qos_profile: QoSProfile = qos_profile_services_default,
        callback_group: CallbackGroup | None = None,
    ) -> Service:
        service = Service(
            self, srv_type, srv_name, callback, qos_profile, self._group(callback_group)
        )
        self._services.append(service)
        self._added()
        return service

    def create_client(
        self,
        srv_type: type[Any],
        srv_name: str,
        *,
        qos_profile: QoSProfile = qos_profile_services_default,
        callback_group: CallbackGroup | None = None,
    ) -> Client:
        client = Client(self, srv_type, srv_name, qos_profile, self._group(callback_group))
        self._clients.append(client)
        self._added()
        return client

    def destroy_publisher(self, publisher: Publisher) -> bool:
        publisher.destroy()
        return True

    def destroy_subscription(self, subscription: Subscription) -> bool:
        subscription.destroy()
        return True

    def destroy_timer(self, timer: Timer) -> bool:
        timer.destroy()
        return True

    def destroy_service(self, service: Service) -> bool:
        service.destroy()
        return True

    def destroy_client(self, client: Client) -> bool:
        client.destroy()
        return True

    @property
    def publishers(self) -> list[Publisher]:
        return list(self._publishers)

    @property
    def subscriptions(self) -> list[Subscription]:
        return list(self._subscriptions)

    @property
    def timers(self) -> list[Timer]:
        return list(self._timers)

    @property
    def services(self) -> list[Service]:
        return list(self._services)

    @property
    def clients(self) -> list[Client]:
        return list(self._clients)

    def count_publishers(self, topic_name: str) -> int:
        from arm_runtime.embedded import graph

        return graph.count_endpoints(self._context, self._resolve(topic_name), publishers=True)

    def count_subscribers(self, topic_name: str) -> int:
        from arm_runtime.embedded import graph

        return graph.count_endpoints(self._context, self._resolve(topic_name), publishers=False)

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        from arm_runtime.embedded import graph

        found = graph.topic_names_and_types(self._context)
        return [(name, sorted(types)) for name, types in sorted(found.items())]

    def get_service_names_and_types(self) -> list[tuple[str, list[str]]]:
        from arm_runtime.embedded import graph

        found = graph.service_names_and_types(self._context)
        return [(name, sorted(types)) for name, types in sorted(found.items())]

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        from arm_runtime.embedded import graph

        return [(name, ns) for ns, name in graph.node_names(self._context)]

    def get_node_names(self) -> list[str]:
        return [name for name, _ns in self.get_node_names_and_namespaces()]

    def destroy_node(self) -> bool:
        if self._destroyed:
            return True
        self._destroyed = True
        entities: list[Any] = [
            *self._publishers,
            *self._subscriptions,
            *self._timers,
            *self._services,
            *self._clients,
        ]
        for entity in entities:
            entity.destroy()
        self._waitable_list = []
        if self.executor is not None:
            self.executor.remove_node(self)
        from arm_runtime.embedded import graph

        graph.withdraw(self)
        self._context._remove_node(self)
        return True

    # ------------------------------------------------------------------ parameters

    def declare_parameter(
        self,
        name: str,
        value: Any = None,
        descriptor: Any = None,
        ignore_override: bool = False,
    ) -> Parameter:
        if name in self._parameters:
            raise ParameterAlreadyDeclaredException(f"parameter {name!r} is already declared")
        declared_type: ParameterType | None = None
        if isinstance(value, ParameterType):
            declared_type, value = value, None
        dynamic = bool(getattr(descriptor, "dynamic_typing", False))
        if not ignore_override and name in self._overrides:
            override = self._overrides[name]
            expected = declared_type or (
                ParameterType.from_parameter_value(value) if value is not None else None
            )
            if expected is not None and not dynamic and not expected.check(override):
                raise InvalidParameterTypeException(
                    f"parameter {name!r} of node {self.get_fully_qualified_name()} is declared as "
                    f"{expected.name} but was given {override!r} "
                    f"({ParameterType.from_parameter_value(override).name})"
                )
            value = override
        param = Parameter(name, value=value)
        if declared_type is not None and value is None:
            param = Parameter(name, ParameterType.NOT_SET, None)
        self._parameters[name] = param
        self._descriptors[name] = (declared_type or param.type_, descriptor)
        if name == "use_sim_time":
            self._set_sim_time(bool(param.value))
        return param

    def declare_parameters(
        self, namespace: str, parameters: list[tuple[Any, ...]], ignore_override: bool = False
    ) -> list[Parameter]:
        out = []
        for entry in parameters:
            full = f"{namespace}.{entry[0]}" if namespace else entry[0]
            value = entry[1] if len(entry) > 1 else None
            descriptor = entry[2] if len(entry) > 2 else None
            out.append(self.declare_parameter(full, value, descriptor, ignore_override))
        return out

    def undeclare_parameter(self, name: str) -> None:
        if name not in self._parameters:
            raise ParameterNotDeclaredException(f"parameter {name!r} is not declared")
        del self._parameters[name]
        self._descriptors.pop(name, None)

    def has_parameter(self, name: str) -> bool:
        return name in self._parameters

    def get_parameter(self, name: str) -> Parameter:
        if name in self._parameters:
            return self._parameters[name]
        if self._allow_undeclared:
            return Parameter(name, ParameterType.NOT_SET, None)
        raise ParameterNotDeclaredException(
            f"parameter {name!r} is not declared on node {self.get_fully_qualified_name()}"
        )

    def get_parameter_or(self, name: str, alternative_value: Parameter | None = None) -> Parameter:
        if name in self._parameters:
            return self._parameters[name]
        return alternative_value or Parameter(name, ParameterType.NOT_SET, None)

    def get_parameters(self, names_: list[str]) -> list[Parameter]:
        return [self.get_parameter(n) for n in names_]

    def get_parameters_by_prefix(self, prefix: str) -> dict[str, Parameter]:
        pre = prefix + "." if prefix else ""
        return {k[len(pre) :]: v for k, v in self._parameters.items() if k.startswith(pre)}

    def add_on_set_parameters_callback(
        self, callback: Callable[[list[Parameter]], SetParametersResult]
    ) -> Callable[[list[Parameter]], SetParametersResult]:
        self._on_set.insert(0, callback)
        return callback

    def remove_on_set_parameters_callback(self, callback: Any) -> None:
        self._on_set.remove(callback)

    def set_parameters(self, parameter_list: list[Parameter]) -> list[SetParametersResult]:
        return [self._set_one(p) for p in parameter_list]

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        for param in parameter_list:
            reason = self._check(param)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        for callback in self._on_set:
            result = callback(list(parameter_list))
            if not result.successful:
                return result
        for param in parameter_list:
            self._store(param)
        return SetParametersResult(successful=True)

    def _check(self, param: Parameter) -> str:
        if param.name not in self._parameters:
            if not self._allow_undeclared:
                raise ParameterNotDeclaredException(f"parameter {param.name!r} is not declared")
            return ""
        declared_type, descriptor = self._descriptors.get(param.name, (None, None))
        if descriptor is not None and getattr(descriptor, "read_only", False):
            return f"parameter {param.name!r} is read-only"
        dynamic = bool(getattr(descriptor, "dynamic_typing", False))
        if (
            not dynamic
            and declared_type not in (None, ParameterType.NOT_SET)
            and param.type_ != declared_type
        ):
            return (
                f"Wrong parameter type, parameter {{{param.name}}} is of type "
                f"{{{declared_type.name}}}, setting it to {{{param.type_.name}}} is not allowed."
            )
        return ""

    def _set_one(self, param: Parameter) -> SetParametersResult:
        return self.set_parameters_atomically([param])

    def _store(self, param: Parameter) -> None:
        self._parameters[param.name] = param
        if param.name not in self._descriptors:
            self._descriptors[param.name] = (param.type_, None)
        if param.name == "use_sim_time":
            self._set_sim_time(bool(param.value))

    # ------------------------------------------------------------------ time source

    def _set_sim_time(self, enabled: bool) -> None:
        if enabled and self._clock_sub is None:
            self._clock._set_ros_time_is_active(True)
            from arm_runtime.embedded.messages import get_message

            self._clock_sub = self.create_subscription(
                get_message("rosgraph_msgs/msg/Clock"),
                "/clock",
                self._on_clock,
                qos_profile_clock,
                callback_group=MutuallyExclusiveCallbackGroup(),
                raw=True,
            )
            for timer in self._timers:
                timer._clock_jumped()
        elif not enabled and self._clock_sub is not None:
            self._clock_sub.destroy()
            self._clock_sub = None
            self._clock._set_ros_time_is_active(False)
            for timer in self._timers:
                timer._clock_jumped()

    def _on_clock(self, data: bytes) -> None:
        # rosgraph_msgs/Clock is {int32 sec; uint32 nanosec} after the encapsulation.
        if len(data) < 12:
            return
        sec, nsec = struct.unpack_from("<iI" if data[1] else ">iI", data, 4)
        self._clock._set_ros_time_override(sec * 1_000_000_000 + nsec)


def parameter_overrides_from(args: RosArgs, fq_name: str) -> dict[str, Any]:
    return parameter_overrides(args, fq_name)


# Re-exported for isinstance checks by tools.
__all__ = [
    "Client",
    "ClockType",
    "Message",
    "Node",
    "Publisher",
    "Service",
    "Subscription",
    "Timer",
]
