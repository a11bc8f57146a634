"""The seam between the arm nodes and ROS 2 (see ``arm_tools.rclpy_api``)."""
