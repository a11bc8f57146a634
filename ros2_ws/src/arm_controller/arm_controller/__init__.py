"""Swing-up and balance controllers for the underactuated arm (core: no ROS imports)."""
