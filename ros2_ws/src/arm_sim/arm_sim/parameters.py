"""sim_node's parameters: one table, read without ROS (no node module, no rclpy).

``PARAMETERS`` is a tuple of :class:`ParameterSpec` (name, default, ROS 2 type, range,
description). sim_node declares its parameters from it; tools that check
``--set sim_node.NAME=VALUE`` read it without importing the node. From the values::

    values = read({"rate_hz": 500, "coulomb": [0.3, 0.6, 0.2]})   # checked, defaults filled
    model = ArmModel.from_source(values["model"])
    settings = sim_settings(values, model)     # period, RK4 substeps, x0, watchdog, lockstep
    config = plant_config(values, model)       # arm_model.plant.PlantConfig

``plant_config`` is the one mapping of the node's parameters onto the plant: sim_node and the
launcher's headless summary both call it. ROS 2 parameters have no nested lists, so
``perturbations`` is a flat double array of (joint, t_c, sigma, amplitude) quadruples and
``plant_settings`` a string array of NAME=VALUE items (``links.2.mass=6.25``). Empty arrays
mean "none" (``torque_limits``: the model's own limits).
"""

from __future__ import annotations

import array
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from arm_model import ArmModel
from arm_model.plant import PlantConfig, check_state, integration_substeps
from arm_tools.parameter_specs import (
    ParameterSpec,
    ParameterSpecError,
    Range,
    check_value,
    unknown_parameter_message,
)

from arm_sim.errors import SimError

NODE = "sim_node"
#: where a user finds the list (named in the refusal of an unknown parameter)
WHERE = "arm_sim/parameters.py; README 'sim_node'"

#: Lai 2011 section 5: the initial state of the paper's simulations
PAPER_X0 = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)

def _at_least(low: float, unit: str = "", open_low: bool = False) -> Range:
    return Range(low, math.inf, low_open=open_low, high_open=True, unit=unit)


_STATE_BOUND = 1e6
PARAMETERS: tuple[ParameterSpec, ...] = (
    # -- the node --------------------------------------------------------------------------
    ParameterSpec("model", "lai2011_table1", "string", None,
                  "arm_model preset name or model YAML path"),
    ParameterSpec("rate_hz", 1000.0, "double", Range(0.0, 100_000.0, low_open=True, unit="Hz"),
                  "publication and stepping rate (the control period is 1/rate_hz)"),
    ParameterSpec("dt", 0.0, "double", _at_least(0.0, "s"),
                  "integrator (RK4) step; 0 = 1/rate_hz; must divide the period into whole "
                  "steps"),
    ParameterSpec("initial_state", [], "double_array",
                  Range(-_STATE_BOUND, _STATE_BOUND, True, True),
                  "[q1..qN, dq1..dqN] (rad, rad/s); empty = Lai 2011 x0 [pi, 0, pi/8, 0, 0, 0]"),
    ParameterSpec("command_timeout", 0.1, "double", _at_least(0.0, "s"),
                  "s of sim time after which a command counts as lost: zero torque (0 = off)"),
    ParameterSpec("torque_limits", [], "double_array", Range(0.0, math.inf, True, True, "N m"),
                  "plant saturation per active joint; empty = the model's own"),
    ParameterSpec("noise_position", 0.0, "double", _at_least(0.0, "rad"),
                  "Gaussian sigma added to the published angles"),
    ParameterSpec("noise_velocity", 0.0, "double", _at_least(0.0, "rad/s"),
                  "Gaussian sigma added to the published velocities"),
    ParameterSpec("seed", 0, "integer", _at_least(0.0),
                  "seed of the noise streams (measurement and torque noise)"),
    ParameterSpec("lockstep", False, "bool", None,
                  "step only when the command for the last state arrived (or timeout)"),
    ParameterSpec("lockstep_timeout", 1.0, "double", _at_least(0.0, "s", open_low=True),
                  "wall s to wait for that command before stepping anyway"),
    ParameterSpec("start_subscribers", 1, "integer", _at_least(0.0),
                  "lockstep: /joint_states subscribers to wait for before t = 0"),
    ParameterSpec("publish_clock", False, "bool", None,
                  "publish /clock and stamp messages with sim time (on in lockstep)"),
    ParameterSpec("clock_rate_hz", 0.0, "double", _at_least(0.0, "Hz"),
                  "rate of /clock (in sim time); 0 = every step"),
    ParameterSpec("energy_rate_hz", 50.0, "double", _at_least(0.0, "Hz"),
                  "rate of ~/energy [E, E - E0] (in sim time); 0 = off"),
    # -- the plant (arm_model.plant.PlantConfig) ----------------------------------------------
    ParameterSpec("plant_scale", 1.0, "double", Range(0.0, math.inf, True, True),
                  "every mass and inertia of the simulated arm times this (plant/model "
                  "mismatch)"),
    ParameterSpec("plant_settings", [], "string_array", None,
                  "single plant parameters NAME=VALUE, e.g. ['links.2.mass=6.25'] (after "
                  "plant_scale; names: gravity, links.<1-based>.<mass|length|com|inertia>)"),
    ParameterSpec("damping", [], "double_array", _at_least(0.0, "N m s/rad"),
                  "viscous damping per joint, added to the model's own; empty = none"),
    ParameterSpec("coulomb", [], "double_array", _at_least(0.0, "N m"),
                  "Coulomb friction f_c per joint, -f_c tanh(dq / coulomb_epsilon); empty = "
                  "none (3-link arms)"),
    ParameterSpec("coulomb_epsilon", 0.05, "double", Range(0.0, math.inf, True, True, "rad/s"),
                  "tanh regularization width of the Coulomb friction (too small for RK4 at "
                  "dt is refused)"),
    ParameterSpec("motor_lag", 1.0, "double", Range(0.0, 2.0, low_open=True),
                  "k of the motor lag u += k (u_cmd - u) per period; 1 = none, > 1 overshoots"),
    ParameterSpec("delay_steps", 0, "integer", _at_least(0.0),
                  "the command reaches the motors this many periods late"),
    ParameterSpec("torque_noise", 0.0, "double", _at_least(0.0, "N m"),
                  "Gaussian sigma added to the active torques (before saturation)"),
    ParameterSpec("perturbations", [], "double_array", None,
                  "external torque pulses amplitude exp(-(t - t_c)^2 / (2 sigma^2)), flat "
                  "(joint 1..N, t_c s, sigma s > 0, amplitude N m) quadruples; empty = none"),
)
SPECS: dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETERS}


def defaults() -> dict[str, Any]:
    return {spec.name: spec.default for spec in PARAMETERS}


def converted(spec: ParameterSpec, value: Any) -> Any:
    """The value as the node uses it (arrays as tuples, doubles as finite floats), after the
    shared type and range check (``arm_tools.parameter_specs.check_value``); SimError naming
    the parameter, its type and range otherwise."""
    array_type = spec.type.endswith("_array")
    items = _sequence(value) if array_type else [value]
    try:
        check_value(spec, items if array_type and items is not None else value, NODE)
    except ParameterSpecError as exc:
        raise SimError(str(exc)) from exc
    assert items is not None     # check_value refused what is not a list
    if spec.type in ("double", "double_array") and not all(math.isfinite(v) for v in items):
        raise SimError(f"{NODE} parameter {spec.name} must be {spec.constraints()} "
                       f"(got {value!r}): {spec.description}")
    if spec.type == "string" and value == "":
        raise SimError(f"{NODE} parameter {spec.name} must be a non-empty string (got '')")
    if spec.type == "double":
        return float(value)
    if spec.type == "double_array":
        return tuple(float(v) for v in items)
    return tuple(items) if spec.type == "string_array" else value


def _sequence(value: Any) -> list[Any] | None:
    """The items of a ROS array value (list, tuple, array.array; [] / None / b'' = empty)."""
    if value is None or (isinstance(value, bytes | bytearray) and len(value) == 0):
        return []
    if isinstance(value, list | tuple | array.array):
        return list(value)
    return None


def read(values: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter checked (``check_value``); missing ones take their default."""
    unknown = sorted(set(values) - set(SPECS))
    if unknown:
        raise SimError(unknown_parameter_message(NODE, unknown[0], SPECS, WHERE))
    merged = {**defaults(), **values}
    return {spec.name: converted(spec, merged[spec.name]) for spec in PARAMETERS}


@dataclass(frozen=True)
class SimSettings:
    """The node's own settings (not physics) from its parameters."""

    rate_hz: float
    period: float                       # s, 1 / rate_hz: the control period
    dt: float                           # s, the RK4 step: period / substeps
    substeps: int
    initial_state: tuple[float, ...]
    command_timeout: float              # s of sim time; 0 = no watchdog
    lockstep: bool
    lockstep_timeout: float             # wall s
    start_subscribers: int
    publish_clock: bool
    clock_rate_hz: float
    energy_rate_hz: float


def sim_settings(values: Mapping[str, Any], model: ArmModel) -> SimSettings:
    """The node's settings from ``read`` values (period, substeps, initial state checked
    against the model; SimError naming the parameter)."""
    rate = values["rate_hz"]
    period = 1.0 / rate
    try:
        substeps = (1 if values["dt"] == 0 else
                    integration_substeps(period, values["dt"], "the period 1/rate_hz"))
    except ValueError as exc:
        raise SimError(f"parameter dt: {exc}") from exc
    size = model.state_size
    if values["initial_state"]:
        try:
            initial = check_state(values["initial_state"], size, "initial_state")
        except ValueError as exc:
            raise SimError(f"parameter {exc}") from exc
    elif model.n == 3:
        initial = PAPER_X0
    else:
        raise SimError(f"parameter initial_state is required for a {model.n}-link model "
                       f"({size} values [q1..q{model.n}, dq1..dq{model.n}])")
    return SimSettings(rate_hz=rate, period=period, dt=period / substeps, substeps=substeps,
                       initial_state=initial, command_timeout=values["command_timeout"],
                       lockstep=values["lockstep"], lockstep_timeout=values["lockstep_timeout"],
                       start_subscribers=values["start_subscribers"],
                       publish_clock=values["publish_clock"],
                       clock_rate_hz=values["clock_rate_hz"],
                       energy_rate_hz=values["energy_rate_hz"])


def _settings(items: Sequence[str]) -> tuple[tuple[str, float], ...]:
    out = []
    for item in items:
        key, sep, text = item.partition("=")
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not sep or not key.strip() or not math.isfinite(value):
            raise SimError(f"parameter plant_settings: each item is NAME=NUMBER such as "
                           f"links.2.mass=6.25 (got {item!r})")
        out.append((key.strip(), value))
    return tuple(out)


def _pulses(values: Sequence[float], n: int) -> tuple[tuple[int, float, float, float], ...]:
    if len(values) % 4:
        raise SimError(f"parameter perturbations must hold (joint, t_c, sigma, amplitude) "
                       f"quadruples: a multiple of 4 numbers (got {len(values)})")
    out = []
    for i in range(0, len(values), 4):
        joint, centre, sigma, amplitude = values[i:i + 4]
        if joint != int(joint) or not 1 <= joint <= n:
            raise SimError(f"parameter perturbations: joint must be a joint number in [1, {n}] "
                           f"(got {joint} in quadruple {i // 4 + 1})")
        out.append((int(joint), centre, sigma, amplitude))
    return tuple(out)


def plant_config(values: Mapping[str, Any], model: ArmModel) -> PlantConfig:
    """The plant of sim_node's ``read`` parameter values, checked against the model (SimError
    or PlantError naming the parameter and its range)."""
    m = len(model.active_joints)
    limits = values["torque_limits"] or tuple(
        float(model.torque_limits()[j - 1]) for j in model.active_joints)
    if len(limits) != m:
        raise SimError(f"parameter torque_limits must be {m} positive values, one per active "
                       f"joint {list(model.active_joints)} (got {list(limits)})")
    config = PlantConfig(
        scale=values["plant_scale"], settings=_settings(values["plant_settings"]),
        torque_limits=limits, noise_position=values["noise_position"],
        noise_velocity=values["noise_velocity"], seed=values["seed"],
        delay_steps=values["delay_steps"], damping=values["damping"] or None,
        coulomb=values["coulomb"] or None, coulomb_epsilon=values["coulomb_epsilon"],
        torque_noise=values["torque_noise"], motor_lag=values["motor_lag"],
        perturbations=_pulses(values["perturbations"], model.n))
    config.validate(model)
    try:
        config.plant_model(model)
    except ValueError as exc:
        raise SimError(f"parameter plant_settings: {exc}") from exc
    return config
