"""graph_recorder's parameters: the table the node declares from and ``armctl launch`` checks
(plain data, :class:`arm_tools.parameter_specs.ParameterSpec`; no rclpy)."""

from __future__ import annotations

from arm_tools.parameter_specs import NON_NEGATIVE, ParameterSpec

NODE = "graph_recorder"

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("output", "bag", "string", None, "bag directory (must not exist)"),
    ParameterSpec("storage", "mcap", "string", None, "mcap or sqlite3"),
    ParameterSpec("hold_s", 2.0, "double", NON_NEGATIVE,
                  "stop after balance was held this long (sim s); 0 = never"),
    ParameterSpec("max_sim_time", 0.0, "double", NON_NEGATIVE,
                  "stop at this sim time (s); 0 = never"),
    ParameterSpec("pair_commands", True, "bool", None,
                  "stamp command k with state k's time (lockstep)"),
    ParameterSpec("tf_rate_hz", 100.0, "double", NON_NEGATIVE,
                  "write /tf from the joint states at this rate (Hz of sim time); 0 = off"),
)

#: Where a user finds the list (named in the error for an unknown parameter).
WHERE = "table: arm_bringup/recorder_parameters.py; README, Nodes: graph_recorder"
