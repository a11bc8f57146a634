"""A plain rclpy test node (nothing of the project), in several roles.

Usage: ``python probe.py ROLE [--ros-args ...]``; prints one JSON object per line on stdout.

* ``talker``: JointState on ``joint_states`` at 100 Hz, position[0] = 1, 2, 3, ...
* ``listener``: prints ``{"seq": ..., "names": [...]}`` for each JointState on ``joint_states``
* ``server``: ``set_state`` (arm_interfaces/srv/SetState) and ``trigger`` (std_srvs/srv/Trigger,
  answers ``message: "triggered <n>"``); parameters ``gain`` (1.5), ``label`` ("probe"),
  ``joints`` (["a", "b"]), ``limits`` ([], dynamically typed), ``lai2011.eta`` (0.5)
* ``sink``: prints ``{"data": ...}`` for each std_msgs/String on ``/chatter``
"""

from __future__ import annotations

import json
import signal
import sys
from typing import Any

import rclpy
from arm_interfaces.srv import SetState
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger


def emit(**fields: Any) -> None:
    print(json.dumps(fields), flush=True)


class Probe(Node):
    def __init__(self, role: str) -> None:
        super().__init__("probe")
        self.count = 0
        if role == "talker":
            self.pub = self.create_publisher(JointState, "joint_states", 10)
            self.create_timer(0.01, self.talk)
        elif role == "listener":
            self.create_subscription(JointState, "joint_states", self.listen, 10)
        elif role == "server":
            self.declare_parameter("gain", 1.5)
            self.declare_parameter("label", "probe")
            self.declare_parameter("joints", ["a", "b"])
            # as the project's nodes declare a list that may stay empty (torque_limits)
            self.declare_parameter("limits", [], ParameterDescriptor(dynamic_typing=True))
            self.declare_parameter("lai2011.eta", 0.5)
            self.create_service(SetState, "set_state", self.set_state)
            self.create_service(Trigger, "trigger", self.trigger)
        elif role == "sink":
            self.create_subscription(String, "/chatter", self.sink, 100)
        else:
            raise SystemExit(f"unknown role {role!r}")
        # Ready once spinning, so that a test's first action finds the entities created.
        self.ready = self.create_timer(0.01, self.ready_once)

    def ready_once(self) -> None:
        self.ready.cancel()
        emit(ready=True)

    def talk(self) -> None:
        self.count += 1
        msg = JointState(name=["j1", "j2"], position=[float(self.count), -1.0])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)

    def listen(self, msg: JointState) -> None:
        emit(seq=float(msg.position[0]), names=list(msg.name))

    def sink(self, msg: Any) -> None:
        emit(data=msg.data)

    def set_state(self, request: Any, response: Any) -> Any:
        response.success = len(request.position) == len(request.velocity)
        response.message = f"sum={sum(request.position) + sum(request.velocity):g}"
        return response

    def trigger(self, _request: Any, response: Any) -> Any:
        self.count += 1
        response.success = True
        response.message = f"triggered {self.count}"
        return response


def main() -> int:
    rclpy.init()
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM: KeyboardInterrupt
    node = Probe(sys.argv[1])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
