"""What the ROS 2 Jazzy wheels do not ship, on real rclpy and rosbags (see README.md)."""
