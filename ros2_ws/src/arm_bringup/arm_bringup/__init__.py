"""Bringup of the arm graph: parameters, URDF, the graph description and its two launchers."""
