"""``Node``: names, entities, parameters and the time source (rclpy's Node API subset).

The entities live in ``topics`` (publishers, subscriptions), ``timers`` and ``services``
(services, clients); wire conventions are rmw_cyclonedds_cpp's (``shared/notes/ros2-dds.md``).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any

from arm_tools.embedded import arguments, names
from arm_tools.embedded.arguments import RosArgs, parse_ros_args
from arm_tools.embedded.context import Context, get_default_context
from arm_tools.embedded.executors import CallbackGroup, MutuallyExclusiveCallbackGroup, Waitable
from arm_tools.embedded.logs import RcutilsLogger
from arm_tools.embedded.parameters import Parameter, ParameterType, SetParametersResult
from arm_tools.embedded.qos import (
    QoSProfile,
    qos_from,
    qos_profile_clock,
    qos_profile_services_default,
)
from arm_tools.embedded.services import Client, Service
from arm_tools.embedded.timebase import Clock, ROSClock
from arm_tools.embedded.timers import Rate, Timer
from arm_tools.embedded.topics import Publisher, Subscription
from arm_tools.errors import (
    InvalidParameterTypeException,
    ParameterAlreadyDeclaredException,
    ParameterNotDeclaredException,
)


class Node:
    """``rclpy.node.Node`` (the subset listed in ``arm_tools.rclpy_api``)."""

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
        overrides = arguments.parameter_overrides(args, self.get_fully_qualified_name())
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
            from arm_tools.embedded.parameter_service import ParameterService

            self._parameter_service = ParameterService(self)
        # Graph announcement (ros_discovery_info) is optional; see arm_tools.embedded.graph.
        from arm_tools.embedded import graph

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
        from arm_tools.embedded import graph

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
        callback: Callable[..., Any],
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

    def create_rate(self, frequency: float, clock: Clock | None = None) -> Rate:
        """``rclpy``'s Rate at ``frequency`` Hz (sleep() needs another thread spinning)."""
        if frequency <= 0:
            raise ValueError(f"frequency must be positive, got {frequency}")
        timer = self.create_timer(1.0 / frequency, lambda: None, clock=clock)
        return Rate(timer)

    def destroy_rate(self, rate: Rate) -> bool:
        rate.destroy()
        return True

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
        from arm_tools.embedded import graph

        return graph.count_endpoints(self._context, self._resolve(topic_name), publishers=True)

    def count_subscribers(self, topic_name: str) -> int:
        from arm_tools.embedded import graph

        return graph.count_endpoints(self._context, self._resolve(topic_name), publishers=False)

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        from arm_tools.embedded import graph

        found = graph.topic_names_and_types(self._context)
        return [(name, sorted(types)) for name, types in sorted(found.items())]

    def get_service_names_and_types(self) -> list[tuple[str, list[str]]]:
        from arm_tools.embedded import graph

        found = graph.service_names_and_types(self._context)
        return [(name, sorted(types)) for name, types in sorted(found.items())]

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        from arm_tools.embedded import graph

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
        from arm_tools.embedded import graph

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
            from arm_tools.embedded.messages import get_message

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


__all__ = ["Client", "Node", "Publisher", "Rate", "Service", "Subscription", "Timer"]
