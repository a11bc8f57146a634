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
import struct
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from arm_model import ArmModel
from arm_tools import rclpy_api as rclpy
from arm_tools.interfaces import typestore
from arm_tools.node_main import run_node

from arm_controller.base import Controller, make_controller

JointState = rclpy.get_message("sensor_msgs/msg/JointState")
Float64MultiArray = rclpy.get_message("std_msgs/msg/Float64MultiArray")
ControllerStatus = rclpy.get_message("arm_interfaces/msg/ControllerStatus")
ParameterDescriptor = rclpy.get_message("rcl_interfaces/msg/ParameterDescriptor")
TimeMsg = rclpy.get_message("builtin_interfaces/msg/Time")

PARAMETERS: dict[str, tuple[Any, str]] = {
    "model": ("lai2011_table1", "the controller's nominal model: preset name or YAML path"),
    "controller": ("lai2011", "registered controller name (arm_controller.base)"),
    "torque_limits": ([], "controller saturation per active joint (N m); empty = none"),
    "status_rate_hz": (50.0, "status rate in state time (Hz), besides every transition"),
    "compute_time_in_status": (True, "false writes 0: lockstep bags become bit-identical"),
}


_SENTINEL = 1.2345678901234567e-300


class JointStateCodec:
    """Raw CDR in, numbers out, for the 1 kHz path (message objects cost more than the law).

    The template is a JointState with the expected names and an empty frame_id serialized by
    rosbags (the definitions ROS uses); a sample with the same bytes outside the stamp and the
    numbers is read with struct, anything else (other names, order, frame_id) through the
    full deserializer. Commands go out pre-serialized as Float64MultiArray with an empty
    layout. Both runtimes publish bytes and hand raw samples to ``raw=True`` callbacks.
    """

    def __init__(self, names: Sequence[str]) -> None:
        store = typestore()
        self.store = store
        n = len(names)
        fill = np.full(n, _SENTINEL)
        stamp = store.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
        header = store.types["std_msgs/msg/Header"](stamp=stamp, frame_id="")
        raw = bytes(store.serialize_cdr(store.types["sensor_msgs/msg/JointState"](
            header=header, name=list(names), position=fill, velocity=fill, effort=fill),
            "sensor_msgs/msg/JointState"))
        sentinel = struct.pack("<d", _SENTINEL)
        first = raw.index(sentinel)
        second = raw.index(sentinel * n, first + 8 * n)
        self.size = len(raw)
        self.prefix = raw[12:first]          # frame_id, names, position count
        self.first, self.second = first, second
        self.unpack = struct.Struct(f"<{n}d").unpack_from
        self.n = n

    def decode(self, data: bytes) -> tuple[float, list[float], list[float]] | None:
        """(t, q, dq), or None when the sample is not in the template's layout."""
        if len(data) != self.size or data[12:self.first] != self.prefix:
            return None
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        return (sec + nanosec * 1e-9, list(self.unpack(data, self.first)),
                list(self.unpack(data, self.second)))

    def deserialize(self, data: bytes) -> Any:
        return self.store.deserialize_cdr(data, "sensor_msgs/msg/JointState")

    @staticmethod
    def encode_command(values: Sequence[float]) -> bytes:
        m = len(values)
        pad = b"\0\0\0\0" if m else b""      # float64 alignment from the body origin
        return (b"\0\x01\0\0" + struct.pack("<III", 0, 0, m) + pad
                + struct.pack(f"<{m}d", *values))


class SwingupNode(rclpy.Node):
    def __init__(self) -> None:
        super().__init__("swingup")
        p = {name: self._declare(name, default, text)
             for name, (default, text) in PARAMETERS.items()}
        for key in ("model", "controller"):
            if not isinstance(p[key], str) or not p[key]:
                raise ValueError(f"parameter {key} must be a non-empty string (got {p[key]!r})")
        limits_value = p["torque_limits"]
        if limits_value and (not isinstance(limits_value, list | tuple) or any(
                isinstance(v, bool) or not isinstance(v, int | float) for v in limits_value)):
            raise ValueError(f"parameter torque_limits must be a list of numbers "
                             f"(got {limits_value!r})")
        if not isinstance(p["compute_time_in_status"], bool):
            raise ValueError(f"parameter compute_time_in_status must be true or false "
                             f"(got {p['compute_time_in_status']!r})")
        self.model = ArmModel.from_source(p["model"])
        name = p["controller"]
        limits = [float(v) for v in limits_value] if limits_value else None
        defaults = make_controller(name, self.model, None, limits).parameters()
        overrides = {}
        for key, default in defaults.items():
            value = self._declare(f"{name}.{key}", default, f"{name} parameter {key}")
            if value is not None and value != default:
                overrides[key] = list(value) if isinstance(value, list | tuple) else value
        self.controller: Controller = make_controller(name, self.model, overrides, limits)
        self.n = self.model.n
        self.names = [f"joint{i + 1}" for i in range(self.n)]
        rate = p["status_rate_hz"]
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not (
                math.isfinite(rate) and rate > 0):
            raise ValueError(f"parameter status_rate_hz must be a number > 0 Hz (got {rate!r})")
        self.status_rate = float(rate)
        self.with_compute_time = bool(p["compute_time_in_status"])
        self._status_slot = -1
        self._transitions = 0
        self._last_warning = -math.inf
        deep = rclpy.QoSProfile(depth=1000)  # the recorder must not lose samples when it lags
        self.command_pub = self.create_publisher(Float64MultiArray,
                                                 "/effort_controller/commands", deep)
        self.status_pub = self.create_publisher(ControllerStatus, "/arm_controller/status", deep)
        # Keep only the newest state: a controller that lags must act on fresh data.
        self.codec = JointStateCodec(self.names)
        self.create_subscription(JointState, "/joint_states", self._on_state,
                                 rclpy.QoSProfile(depth=1), raw=True)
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

    def _state(self, data: bytes) -> tuple[float, list[float], list[float]] | None:
        """(t, q, dq) in joint1..N order, or None (warned) for a malformed message."""
        fast = self.codec.decode(data)
        if fast is not None:
            if not all(math.isfinite(v) for v in fast[1] + fast[2]):
                self._warn("/joint_states holds NaN or inf; ignored")
                return None
            return fast
        try:
            msg = self.codec.deserialize(data)
        except Exception as exc:
            self._warn(f"/joint_states sample could not be read ({exc}); ignored")
            return None
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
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
        return t, position, velocity

    def _on_state(self, data: bytes) -> None:
        state = self._state(data)
        if state is None:
            return
        t, q, dq = state
        start = time.perf_counter()
        tau = self.controller.compute(t, np.array(q), np.array(dq))
        elapsed = time.perf_counter() - start
        self.command_pub.publish(self.codec.encode_command([float(v) for v in tau]))
        slot = math.floor(t * self.status_rate + 1e-9)
        transitions = len(self.controller.transitions)
        if slot != self._status_slot or transitions != self._transitions:
            self._status_slot, self._transitions = slot, transitions
            self._publish_status(data[4:12], elapsed)

    def _publish_status(self, stamp_bytes: bytes, elapsed: float) -> None:
        s = self.controller.status()
        msg = ControllerStatus(
            controller=s.controller, mode=s.mode, last_transition=s.last_transition,
            energy=float(s.energy), energy_error=float(s.energy_error), v1=float(s.v1),
            v2=float(s.v2), saturated=[bool(b) for b in s.saturated],
            compute_time=elapsed if self.with_compute_time else 0.0)
        sec, nanosec = struct.unpack("<iI", stamp_bytes)   # the state's own stamp
        msg.header.stamp = TimeMsg(sec=sec, nanosec=nanosec)
        self.status_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    # unknown controller or a bad parameter: exit code 2
    return run_node(SwingupNode, args, "swingup")


if __name__ == "__main__":
    raise SystemExit(main())
