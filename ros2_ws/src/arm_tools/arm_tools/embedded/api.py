"""The embedded runtime's rclpy-shaped namespace (what ``rclpy_api`` re-exports)."""

from __future__ import annotations

from arm_tools.embedded.context import (
    Context,
    get_default_context,
    init,
    ok,
    shutdown,
    try_shutdown,
)
from arm_tools.embedded.executors import (
    CallbackGroup,
    Executor,
    Future,
    MultiThreadedExecutor,
    MutuallyExclusiveCallbackGroup,
    ReentrantCallbackGroup,
    SingleThreadedExecutor,
    get_global_executor,
    spin,
    spin_once,
    spin_until_future_complete,
)
from arm_tools.embedded.logs import LoggingSeverity, get_logger
from arm_tools.embedded.messages import get_message, get_service
from arm_tools.embedded.node import Client, Node, Publisher, Service, Subscription, Timer
from arm_tools.embedded.parameters import Parameter, SetParametersResult
from arm_tools.embedded.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_clock,
    qos_profile_parameters,
    qos_profile_sensor_data,
    qos_profile_services_default,
    qos_profile_system_default,
)
from arm_tools.embedded.timebase import Clock, ClockType, Duration, ROSClock, Time
from arm_tools.errors import (
    ExternalShutdownException,
    InvalidParameterTypeException,
    ParameterAlreadyDeclaredException,
    ParameterNotDeclaredException,
)

qos_profile_default = QoSProfile(depth=10)

__all__ = [
    "CallbackGroup",
    "Client",
    "Clock",
    "ClockType",
    "Context",
    "DurabilityPolicy",
    "Duration",
    "Executor",
    "ExternalShutdownException",
    "Future",
    "HistoryPolicy",
    "InvalidParameterTypeException",
    "LivelinessPolicy",
    "LoggingSeverity",
    "MultiThreadedExecutor",
    "MutuallyExclusiveCallbackGroup",
    "Node",
    "Parameter",
    "ParameterAlreadyDeclaredException",
    "ParameterNotDeclaredException",
    "Publisher",
    "QoSProfile",
    "ROSClock",
    "ReentrantCallbackGroup",
    "ReliabilityPolicy",
    "Service",
    "SetParametersResult",
    "SingleThreadedExecutor",
    "Subscription",
    "Time",
    "Timer",
    "get_default_context",
    "get_global_executor",
    "get_logger",
    "get_message",
    "get_service",
    "init",
    "ok",
    "qos_profile_clock",
    "qos_profile_default",
    "qos_profile_parameters",
    "qos_profile_sensor_data",
    "qos_profile_services_default",
    "qos_profile_system_default",
    "shutdown",
    "spin",
    "spin_once",
    "spin_until_future_complete",
    "try_shutdown",
]
