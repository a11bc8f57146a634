"""Test node with several roles, written like a project node (only ``rclpy_api``).

Usage: ``python probe.py ROLE [--ros-args ...]``; prints one JSON object per line on stdout.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

from arm_tools import rclpy_api as rclpy

JointState = rclpy.get_message("sensor_msgs/msg/JointState")
SetState = rclpy.get_service("arm_interfaces/srv/SetState")


def emit(**fields: Any) -> None:
    print(json.dumps(fields), flush=True)


class Probe(rclpy.Node):
    def __init__(self, role: str) -> None:
        super().__init__("probe")
        self.role = role
        self.count = 0
        if role == "talker":
            self.pub = self.create_publisher(JointState, "joint_states", 10)
            self.create_timer(0.01, self.talk)
        elif role == "listener":
            self.create_subscription(JointState, "joint_states", self.listen, 10)
            emit(ready=True)
        elif role == "server":
            self.create_service(SetState, "set_state", self.serve)
            emit(ready=True)
        elif role == "params":
            gain = self.declare_parameter("gain", 1.0).value
            name = self.declare_parameter("label", "none").value
            steps = self.declare_parameter("steps", 0).value
            joints = self.declare_parameter("joints", ["a"]).value
            nested = self.declare_parameter("limits.effort", 0.0).value
            emit(
                name=self.get_fully_qualified_name(),
                gain=gain,
                label=name,
                steps=steps,
                joints=joints,
                nested=nested,
                topic=self.resolve_topic_name("joint_states"),
            )
        elif role == "timer":
            self.ticks: list[float] = []
            self.create_timer(0.02, self.tick)
        elif role == "simtime":
            self.create_timer(0.5, self.sim_tick)
            emit(ready=True, use_sim_time=self.get_parameter("use_sim_time").value)
        elif role == "spin":
            # Announce readiness from inside spin, so a signal cannot land before it.
            self.once = self.create_timer(0.01, self.ready_once)

    def ready_once(self) -> None:
        self.once.cancel()
        emit(ready=True)

    def talk(self) -> None:
        self.count += 1
        msg = JointState(name=["j1", "j2"], position=[float(self.count), -1.0])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)

    def listen(self, msg: Any) -> None:
        emit(seq=float(msg.position[0]), names=list(msg.name))

    def serve(self, request: Any, response: Any) -> Any:
        response.success = len(request.position) == len(request.velocity)
        response.message = f"sum={sum(request.position) + sum(request.velocity):g}"
        return response

    def tick(self) -> None:
        self.ticks.append(time.monotonic())
        if len(self.ticks) == 26:
            gaps = [b - a for a, b in zip(self.ticks, self.ticks[1:], strict=False)]
            emit(mean=sum(gaps) / len(gaps), max=max(gaps), min=min(gaps))
            raise SystemExit(0)

    def sim_tick(self) -> None:
        emit(ros_ns=self.get_clock().now().nanoseconds)


def main() -> int:
    role = sys.argv[1]
    rclpy.init()
    node = Probe(role)
    try:
        if role == "params":
            return 0
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.ExternalShutdownException):
        emit(shutdown=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
