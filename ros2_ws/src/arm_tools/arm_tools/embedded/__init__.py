"""The embedded rclpy-compatible runtime over Cyclone DDS (cyclonedds-python).

Node code does not import this package: it uses ``arm_tools.rclpy_api``, which picks this
implementation only when real rclpy is unavailable or ``ARM_RUNTIME=embedded``.
"""
