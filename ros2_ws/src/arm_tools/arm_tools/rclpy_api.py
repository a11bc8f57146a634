"""The one import seam between the project's nodes and ROS 2.

Node code is written against rclpy's API and imports it only from here::

    from arm_tools import rclpy_api as rclpy

    JointState = rclpy.get_message("sensor_msgs/msg/JointState")

    class Sim(rclpy.Node):
        def __init__(self) -> None:
            super().__init__("sim")
            self.pub = self.create_publisher(JointState, "/joint_states", 10)
            self.create_timer(0.001, self.step)
            ...

    def main(args=None):
        rclpy.init(args=args)
        node = Sim()
        try:
            rclpy.spin(node)
        except (KeyboardInterrupt, rclpy.ExternalShutdownException):
            pass
        finally:
            node.destroy_node()
            rclpy.try_shutdown()

What is underneath:

* real ``rclpy`` with the generated interface modules (``rosidl_runtime_py.utilities``), when
  both import and ``ARM_RUNTIME`` is not ``embedded``;
* otherwise the embedded runtime (``arm_tools.embedded``) over Cyclone DDS, wire-compatible
  with rmw_cyclonedds_cpp.

``ARM_RUNTIME=rclpy`` insists on real rclpy (ImportError if missing), ``ARM_RUNTIME=embedded``
forces the embedded runtime, unset or ``auto`` picks as above. ``RUNTIME`` says which one
was chosen, for diagnostics only: node code must not branch on it.

Exported names (same meaning as in rclpy): ``init``, ``shutdown``, ``try_shutdown``, ``ok``,
``spin``, ``spin_once``, ``spin_until_future_complete``, ``Node``, ``QoSProfile``,
``ReliabilityPolicy``, ``DurabilityPolicy``, ``HistoryPolicy``, ``LivelinessPolicy``,
``qos_profile_sensor_data``, ``qos_profile_system_default``, ``qos_profile_services_default``,
``qos_profile_parameters``, ``SingleThreadedExecutor``, ``MultiThreadedExecutor``,
``ExternalShutdownException``, ``Future``, ``MutuallyExclusiveCallbackGroup``,
``ReentrantCallbackGroup``, ``Parameter``, ``SetParametersResult``, ``Time``, ``Duration``,
``Clock``, ``get_logger``, and ``get_message(type_name)`` / ``get_service(type_name)`` which
return interface classes by name (``"sensor_msgs/msg/JointState"``,
``"arm_interfaces/srv/Controllability"``).
"""

from __future__ import annotations

import os
from typing import Any

_choice = os.environ.get("ARM_RUNTIME", "auto").strip().lower() or "auto"
if _choice not in ("auto", "rclpy", "embedded"):
    raise ImportError(f"ARM_RUNTIME must be 'auto', 'rclpy' or 'embedded', not {_choice!r}")


def _load_rclpy() -> dict[str, Any] | None:
    try:
        import rclpy
        import rclpy.callback_groups
        import rclpy.clock
        import rclpy.duration
        import rclpy.executors
        import rclpy.logging
        import rclpy.node
        import rclpy.parameter
        import rclpy.qos
        import rclpy.task
        import rclpy.time
        from rcl_interfaces.msg import SetParametersResult
        from rosidl_runtime_py import utilities
    except ImportError:
        if _choice == "rclpy":
            raise
        return None
    qos = rclpy.qos
    return {
        "init": rclpy.init,
        "shutdown": rclpy.shutdown,
        "try_shutdown": rclpy.try_shutdown,
        "ok": rclpy.ok,
        "spin": rclpy.spin,
        "spin_once": rclpy.spin_once,
        "spin_until_future_complete": rclpy.spin_until_future_complete,
        "Node": rclpy.node.Node,
        "QoSProfile": qos.QoSProfile,
        "ReliabilityPolicy": qos.ReliabilityPolicy,
        "DurabilityPolicy": qos.DurabilityPolicy,
        "HistoryPolicy": qos.HistoryPolicy,
        "LivelinessPolicy": qos.LivelinessPolicy,
        "qos_profile_sensor_data": qos.qos_profile_sensor_data,
        "qos_profile_system_default": qos.qos_profile_system_default,
        "qos_profile_services_default": qos.qos_profile_services_default,
        "qos_profile_parameters": qos.qos_profile_parameters,
        "SingleThreadedExecutor": rclpy.executors.SingleThreadedExecutor,
        "MultiThreadedExecutor": rclpy.executors.MultiThreadedExecutor,
        "ExternalShutdownException": rclpy.executors.ExternalShutdownException,
        "Future": rclpy.task.Future,
        "MutuallyExclusiveCallbackGroup": rclpy.callback_groups.MutuallyExclusiveCallbackGroup,
        "ReentrantCallbackGroup": rclpy.callback_groups.ReentrantCallbackGroup,
        "Parameter": rclpy.parameter.Parameter,
        "SetParametersResult": SetParametersResult,
        "Time": rclpy.time.Time,
        "Duration": rclpy.duration.Duration,
        "Clock": rclpy.clock.Clock,
        "get_logger": rclpy.logging.get_logger,
        "get_message": utilities.get_message,
        "get_service": utilities.get_service,
    }


def _load_embedded() -> dict[str, Any]:
    from arm_tools.embedded import api

    return {name: getattr(api, name) for name in api.__all__}


_names = None if _choice == "embedded" else _load_rclpy()
RUNTIME = "rclpy" if _names is not None else "embedded"
if _names is None:
    _names = _load_embedded()

init = _names["init"]
shutdown = _names["shutdown"]
try_shutdown = _names["try_shutdown"]
ok = _names["ok"]
spin = _names["spin"]
spin_once = _names["spin_once"]
spin_until_future_complete = _names["spin_until_future_complete"]
Node: Any = _names["Node"]
QoSProfile: Any = _names["QoSProfile"]
ReliabilityPolicy: Any = _names["ReliabilityPolicy"]
DurabilityPolicy: Any = _names["DurabilityPolicy"]
HistoryPolicy: Any = _names["HistoryPolicy"]
LivelinessPolicy: Any = _names["LivelinessPolicy"]
qos_profile_sensor_data: Any = _names["qos_profile_sensor_data"]
qos_profile_system_default: Any = _names["qos_profile_system_default"]
qos_profile_services_default: Any = _names["qos_profile_services_default"]
qos_profile_parameters: Any = _names["qos_profile_parameters"]
SingleThreadedExecutor: Any = _names["SingleThreadedExecutor"]
MultiThreadedExecutor: Any = _names["MultiThreadedExecutor"]
ExternalShutdownException: Any = _names["ExternalShutdownException"]
Future: Any = _names["Future"]
MutuallyExclusiveCallbackGroup: Any = _names["MutuallyExclusiveCallbackGroup"]
ReentrantCallbackGroup: Any = _names["ReentrantCallbackGroup"]
Parameter: Any = _names["Parameter"]
SetParametersResult: Any = _names["SetParametersResult"]
Time: Any = _names["Time"]
Duration: Any = _names["Duration"]
Clock: Any = _names["Clock"]
get_logger = _names["get_logger"]
get_message = _names["get_message"]
get_service = _names["get_service"]

__all__ = [
    "RUNTIME",
    "Clock",
    "DurabilityPolicy",
    "Duration",
    "ExternalShutdownException",
    "Future",
    "HistoryPolicy",
    "LivelinessPolicy",
    "MultiThreadedExecutor",
    "MutuallyExclusiveCallbackGroup",
    "Node",
    "Parameter",
    "QoSProfile",
    "ReentrantCallbackGroup",
    "ReliabilityPolicy",
    "SetParametersResult",
    "SingleThreadedExecutor",
    "Time",
    "get_logger",
    "get_message",
    "get_service",
    "init",
    "ok",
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
