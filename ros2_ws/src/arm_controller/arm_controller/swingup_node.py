"""``swingup``: a registered controller on the ROS graph (``ros2 run arm_controller swingup``).

Subscribes ``/joint_states`` (sensor_msgs/JointState, joints named joint1..N); for every state
it calls the core controller (``arm_controller.registry.make_controller``) with the header stamp
as time and publishes the active-joint torques on ``/effort_controller/commands``
(std_msgs/Float64MultiArray, ros2_control forward-command convention) and
``/arm_controller/status`` (arm_interfaces/ControllerStatus) on each mode transition and at
``status_rate_hz`` of state time. Status timing follows the state stamps, not a wall timer, so
a lockstep run publishes the same statuses every time.

States are read and commands written pre-serialized (:mod:`arm_tools.wire`; any other
JointState layout is deserialized in full); the status is a message with zeroed CDR padding.
With ``wait_for_recorder`` the first state is answered only once a recorder is matched on the
commands and the status (plus half a second), so a lockstep bag holds every command from t = 0.

Parameters (the table :mod:`arm_controller.swingup_parameters`): ``model``, ``controller``
(default ``torque_limited``), ``torque_limits`` (default: the model's own), ``status_rate_hz``,
``compute_time_in_status``, ``wait_for_recorder`` and every parameter of the chosen controller
as ``<controller>.<name>`` (e.g. ``lai2011.eta1``), with the controller's defaults. Any
controller an installed package declares in the entry-point group ``arm_controller.controllers``
works the same way (``-p controller:=my_pd_lqr -p my_pd_lqr.kd:=4.0``, examples/my_controller).
"""

from __future__ import annotations

import math
import struct
import time
from typing import Any

import arm_tools.node_main  # noqa: F401 - first: quiet signals during the imports below
import numpy as np
from arm_interfaces.msg import ControllerStatus
from arm_model import ArmModel
from arm_tools.node_main import run_node
from arm_tools.node_parameters import (
    declare_parameters,
    received_overrides,
    refuse_unknown_overrides,
)
from arm_tools.topics import COMMANDS, JOINT_STATES, STATUS
from arm_tools.wire import Float64ArrayCodec, JointStateDecoder, serialize_canonical
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_controller.interface import Controller
from arm_controller.registry import make_controller
from arm_controller.swingup_parameters import (
    PARAMETERS,
    WHERE,
    controller_parameters,
    find_parameter,
    model_torque_limits,
)

SETTLE_S = 0.5   # a writer sees a match before the reader does: wait this long after it
_STAMP = struct.Struct("<iI")   # a JointState's header stamp, right after the CDR header


class SwingupNode(Node):
    def __init__(self, **node_options: Any) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) for composition
        super().__init__("swingup", **node_options)
        p = declare_parameters(self, PARAMETERS)
        for key in ("model", "controller"):
            if not p[key]:
                raise ValueError(f"parameter {key} must be a non-empty string (got {p[key]!r})")
        limits_value = p["torque_limits"]
        name = p["controller"]
        # The controller's parameters from its class's defaults: nothing is built (or planned)
        # before every override is known to be a parameter of this node.
        sub = controller_parameters(name)
        values = declare_parameters(self, sub)
        refuse_unknown_overrides(self, WHERE, lambda other: find_parameter(other) is not None)
        unused = [other for other in received_overrides(self) if not self.has_parameter(other)]
        if unused:
            self.get_logger().info(f"not running those controllers, so not using "
                                   f"{', '.join(unused)} (controller is {name!r})")
        self.model = ArmModel.from_source(p["model"])
        limits = ([float(v) for v in limits_value] if limits_value
                  else model_torque_limits(self.model))
        overrides = {}
        for spec in sub:
            value = values[spec.name]
            if value is not None and value != spec.default:
                overrides[spec.name.partition(".")[2]] = value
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
        # Deep enough that a sample re-sent after the next heartbeat (~3 s) is still held: the
        # recorder must not lose commands when it lags.
        deep = QoSProfile(depth=10000)
        self.command_pub = self.create_publisher(Float64MultiArray,
                                                 COMMANDS, deep)
        self.status_pub = self.create_publisher(ControllerStatus, STATUS, deep)
        # Keep only the newest state: a controller that lags must act on fresh data.
        self.states = JointStateDecoder(self.names)
        self.commands = Float64ArrayCodec()
        self.create_subscription(JointState, JOINT_STATES, self._on_state,
                                 QoSProfile(depth=1), raw=True)
        # Until the recorder is matched, the newest state waits here (the sim waits for its
        # command in lockstep), so the recorder sees every command from t = 0 on.
        self._held: bytes | None = None
        self._matched_at = math.inf
        self._gate = (self.create_timer(0.02, self._check_recorder)
                      if p["wait_for_recorder"] else None)
        self._start_parameters = {spec.name for spec in (*PARAMETERS, *sub)}
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f"controller {name!r} on {self.model.params.name} "
                               f"(active joints {list(self.model.active_joints)}), "
                               f"torque limits {limits or 'none'} N m, "
                               f"parameters {overrides or 'default'}")

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Parameters are read once at start-up: a change at run time is refused (a NOT_SET
        value would undeclare it), naming the parameter and what it holds."""
        reasons = [f"parameter {p.name} ({self.describe_parameter(p.name).description}): read "
                   f"at start-up only; restart swingup with --ros-args -p {p.name}:=VALUE"
                   for p in params if p.name in self._start_parameters]
        return SetParametersResult(successful=not reasons, reason="; ".join(reasons))

    def _warn(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warning >= 1.0:   # throttled: one bad publisher must not flood
            self._last_warning = now
            self.get_logger().warning(text)

    def _state(self, data: bytes) -> tuple[float, list[float], list[float]] | None:
        """(t, q, dq) in joint1..N order, or None (warned) for a malformed message."""
        fast = self.states.decode(data)
        if fast is not None:
            if not all(math.isfinite(v) for v in fast[1] + fast[2]):
                self._warn("/joint_states holds NaN or inf; ignored")
                return None
            return fast
        try:
            msg = self.states.deserialize(data)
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

    def _check_recorder(self) -> None:
        now = time.monotonic()
        # The sim and the recorder take the commands; the recorder takes the status.
        if (self.command_pub.get_subscription_count() < 2
                or self.status_pub.get_subscription_count() < 1):
            self._matched_at = math.inf
            return
        if self._matched_at == math.inf:
            self._matched_at = now
        if now - self._matched_at < SETTLE_S or self._gate is None:
            return
        self._gate.cancel()
        self.destroy_timer(self._gate)
        self._gate = None
        held, self._held = self._held, None
        if held is not None:
            self._on_state(held)

    def _on_state(self, data: bytes) -> None:
        if self._gate is not None:
            self._held = bytes(data)
            return
        state = self._state(data)
        if state is None:
            return
        t, q, dq = state
        start = time.perf_counter()
        tau = self.controller.compute(t, np.array(q), np.array(dq))
        elapsed = time.perf_counter() - start
        self.command_pub.publish(self.commands.encode([float(v) for v in tau]))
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
        sec, nanosec = _STAMP.unpack(stamp_bytes)   # the state's own stamp
        msg.header.stamp = Time(sec=sec, nanosec=nanosec)
        # Zeroed CDR padding: the same status gives the same bytes in every run (bags).
        self.status_pub.publish(serialize_canonical(msg))


def main(args: list[str] | None = None) -> int:
    # unknown controller or a bad parameter: exit code 2
    return run_node(SwingupNode, args, "swingup")


if __name__ == "__main__":
    raise SystemExit(main())
