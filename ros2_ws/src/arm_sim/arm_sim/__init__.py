"""Simulated underactuated arm for the ROS 2 graph: a plant core (no ROS) and sim_node."""
