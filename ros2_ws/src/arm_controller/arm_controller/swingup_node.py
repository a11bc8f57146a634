"""``swingup``: a registered controller on the ROS graph (``ros2 run arm_controller swingup``).

Subscribes ``/joint_states`` (sensor_msgs/JointState, joints named joint1..N); for every state
it calls the core controller (``arm_controller.base.make_controller``) with the header stamp
as time and publishes the active-joint torques on ``/effort_controller/commands``
(std_msgs/Float64MultiArray, ros2_control forward-command convention) and
``/arm_controller/status`` (arm_interfaces/ControllerStatus) on each mode transition and at
``status_rate_hz`` of state time. Status timing follows the state stamps, not a wall timer, so
a lockstep run publishes the same statuses every time.

Parameters: ``model``, ``controller``, ``torque_limits``, ``status_rate_hz``,
``compute_time_in_status`` and every parameter of the chosen controller as
``<controller>.<name>`` (e.g. ``lai2011.eta1``), with the controller's defaults.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from arm_model import ArmModel
from arm_runtime import rclpy_api as rclpy

from arm_controller.base import Controller, make_controller

JointState = rclpy.get_message("sensor_msgs/msg/JointState")
Float64MultiArray = rclpy.get_message("std_msgs/msg/Float64MultiArray")
ControllerStatus = rclpy.get_message("arm_interfaces/msg/ControllerStatus")
ParameterDescriptor = rclpy.get_message("rcl_interfaces/msg/ParameterDescriptor")

PARAMETERS: dict[str, tuple[Any, str]] = {
    "model": ("lai2011_table1", "the controller's nominal model: preset name or YAML path"),
    "controller": ("lai2011", "registered controller name (arm_controller.base)"),
    "torque_limits": ([], "controller saturation per active joint (N m); empty = none"),
    "status_rate_hz": (50.0, "status rate in state time (Hz), besides every transition"),
    "compute_time_in_status": (True, "false writes 0: lockstep bags become bit-identical"),
}


class SwingupNode(rclpy.Node):  # type: ignore[misc]
    def __init__(self) -> None:
        super().__init__("swingup")
        p = {name: self._declare(name, default, text)
             for name, (default, text) in PARAMETERS.items()}
        self.model = ArmModel.from_source(str(p["model"]))
        name = str(p["controller"])
        limits = [float(v) for v in p["torque_limits"]] if p["torque_limits"] else None
        defaults = make_controller(name, self.model, None, limits).parameters()
        overrides = {}
        for key, default in defaults.items():
            value = self._declare(f"{name}.{key}", default, f"{name} parameter {key}")
            if value is not None and value != default:
                overrides[key] = list(value) if isinstance(value, list | tuple) else value
        self.controller: Controller = make_controller(name, self.model, overrides, limits)
        self.n = self.model.n
        self.names = [f"joint{i + 1}" for i in range(self.n)]
        rate = float(p["status_rate_hz"])
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"status_rate_hz must be finite and > 0 (got {rate})")
        self.status_rate = rate
        self.with_compute_time = bool(p["compute_time_in_status"])
        self._status_slot = -1
        self._transitions = 0
        self._last_warning = -math.inf
        deep = rclpy.QoSProfile(depth=1000)  # the recorder must not lose samples when it lags
        self.command_pub = self.create_publisher(Float64MultiArray,
                                                 "/effort_controller/commands", deep)
        self.status_pub = self.create_publisher(ControllerStatus, "/arm_controller/status", deep)
        # Keep only the newest state: a controller that lags must act on fresh data.
        self.create_subscription(JointState, "/joint_states", self._on_state,
                                 rclpy.QoSProfile(depth=1))
        self.get_logger().info(f"controller {name!r} on {self.model.params.name} "
                               f"(active joints {list(self.model.active_joints)}), "
                               f"parameters {overrides or 'default'}")

    def _declare(self, name: str, default: Any, text: str) -> Any:
        descriptor = ParameterDescriptor(description=text, dynamic_typing=True)
        return self.declare_parameter(name, default, descriptor).value

    def _warn(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warning >= 1.0:   # throttled: one bad publisher must not flood
            self._last_warning = now
            self.get_logger().warning(text)

    def _state(self, msg: Any) -> tuple[list[float], list[float]] | None:
        """(q, dq) in joint1..N order, or None (warned) for a malformed message."""
        position, velocity = list(msg.position), list(msg.velocity)
        names = list(msg.name)
        if names and names != self.names:
            try:
                order = [names.index(j) for j in self.names]
            except ValueError:
                self._warn(f"/joint_states names {names} lack some of {self.names}; ignored")
                return None
            position = [position[i] for i in order] if len(position) == len(names) else []
            velocity = [velocity[i] for i in order] if len(velocity) == len(names) else []
        if len(position) != self.n or len(velocity) != self.n:
            self._warn(f"/joint_states needs {self.n} positions and velocities "
                       f"(got {len(position)}, {len(velocity)}); ignored")
            return None
        if not all(math.isfinite(v) for v in position + velocity):
            self._warn("/joint_states holds NaN or inf; ignored")
            return None
        return position, velocity

    def _on_state(self, msg: Any) -> None:
        state = self._state(msg)
        if state is None:
            return
        stamp = msg.header.stamp
        t = stamp.sec + stamp.nanosec * 1e-9
        start = time.perf_counter()
        tau = self.controller.compute(t, np.array(state[0]), np.array(state[1]))
        elapsed = time.perf_counter() - start
        self.command_pub.publish(Float64MultiArray(data=[float(v) for v in tau]))
        slot = math.floor(t * self.status_rate + 1e-9)
        transitions = len(self.controller.transitions)
        if slot != self._status_slot or transitions != self._transitions:
            self._status_slot, self._transitions = slot, transitions
            self._publish_status(stamp, elapsed)

    def _publish_status(self, stamp: Any, elapsed: float) -> None:
        s = self.controller.status()
        msg = ControllerStatus(
            controller=s.controller, mode=s.mode, last_transition=s.last_transition,
            energy=float(s.energy), energy_error=float(s.energy_error), v1=float(s.v1),
            v2=float(s.v2), saturated=[bool(b) for b in s.saturated],
            compute_time=elapsed if self.with_compute_time else 0.0)
        msg.header.stamp = stamp
        self.status_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    try:
        node = SwingupNode()
    except (ValueError, FileNotFoundError) as exc:  # unknown controller, bad parameter
        rclpy.get_logger("swingup").error(str(exc))
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
