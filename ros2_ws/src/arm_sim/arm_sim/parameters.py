"""sim_node's parameters: the one table the node declares from and ``armctl launch`` checks.

Plain data (:class:`arm_model.parameter_specs.ParameterSpec`: name, default, ROS type, range,
description), no rclpy: the launcher checks ``--set sim_node.PARAM=VALUE`` against it without
importing the node. Ranges that depend on other parameters or on the model (``dt`` divides the
period, one torque limit per active joint, ``initial_state`` of 2N finite values) are checked
by the node (:class:`arm_sim.plant.SimConfig`), which names them.
"""

from __future__ import annotations

from arm_model.parameter_specs import NON_NEGATIVE, POSITIVE, ParameterSpec, Range

NODE = "sim_node"

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("model", "lai2011_table1", "string", None,
                  "arm_model preset name or model YAML path"),
    ParameterSpec("rate_hz", 1000.0, "double", Range(0.0, 100_000.0, low_open=True),
                  "publication and stepping rate (Hz)"),
    ParameterSpec("dt", 0.0, "double", NON_NEGATIVE,
                  "integrator (RK4) step, s; 0 = 1/rate_hz; must divide the period"),
    ParameterSpec("initial_state", [], "double_array", None,
                  "[q1..qN, dq1..dqN]; empty = Lai 2011 x0 [pi, 0, pi/8, 0, 0, 0]"),
    ParameterSpec("command_timeout", 0.1, "double", NON_NEGATIVE,
                  "s of sim time after which a command counts as lost (0 = off)"),
    ParameterSpec("torque_limits", [], "double_array", POSITIVE,
                  "plant saturation per active joint (N m); empty = the model's own"),
    ParameterSpec("noise_position", 0.0, "double", NON_NEGATIVE,
                  "Gaussian sigma added to the published angles (rad)"),
    ParameterSpec("noise_velocity", 0.0, "double", NON_NEGATIVE,
                  "Gaussian sigma added to the published velocities (rad/s)"),
    ParameterSpec("seed", 0, "integer", NON_NEGATIVE, "noise seed"),
    ParameterSpec("lockstep", False, "bool", None,
                  "step only when the command for the last state arrived (or timeout)"),
    ParameterSpec("lockstep_timeout", 1.0, "double", POSITIVE,
                  "wall s to wait for that command before stepping anyway"),
    ParameterSpec("start_subscribers", 1, "integer", NON_NEGATIVE,
                  "lockstep: /joint_states subscribers to wait for before t = 0"),
    ParameterSpec("publish_clock", False, "bool", None,
                  "publish /clock and stamp messages with sim time (on in lockstep)"),
    ParameterSpec("clock_rate_hz", 0.0, "double", NON_NEGATIVE,
                  "rate of /clock (Hz, in sim time); 0 = every step"),
    ParameterSpec("energy_rate_hz", 50.0, "double", NON_NEGATIVE,
                  "rate of ~/energy (Hz, in sim time); 0 = off"),
)

#: Where a user finds this list (named in the error for an unknown parameter).
WHERE = "table: arm_sim/parameters.py; README, Nodes: sim_node"
