"""Simulated underactuated arm for the ROS 2 graph: sim_node (drives arm_model's plant), its
parameter table and its schedule (command checks, watchdog, lockstep, real time; no ROS)."""
