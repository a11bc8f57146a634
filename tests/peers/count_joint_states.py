"""Count /joint_states messages for SECONDS s; prints the count. Only rclpy and sensor_msgs."""

import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState


def main() -> int:
    seconds = float(sys.argv[1])
    rclpy.init()
    node = Node("joint_state_counter")
    count = [0]
    node.create_subscription(JointState, "/joint_states",
                             lambda _msg: count.__setitem__(0, count[0] + 1),
                             QoSProfile(depth=100), raw=True)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(count[0], flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
