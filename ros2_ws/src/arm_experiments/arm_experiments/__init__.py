"""Experiments on the arm, above the control laws: closed loop, episodes, sweeps, benchmark,
reproductions, bag summaries, plots and animations, and their armctl verbs (no ROS node)."""
