"""sim_node's parameter table: its shape, the checks naming parameter and range, the one
mapping onto arm_model's PlantConfig, the ROS descriptors declared from it."""

from __future__ import annotations

import array
import math

import pytest
from arm_model import ArmModel, PlantError
from arm_model.plant import PlantConfig
from arm_sim.errors import SimError
from arm_sim.parameters import (
    PAPER_X0,
    PARAMETERS,
    converted,
    defaults,
    plant_config,
    read,
    sim_settings,
)
from arm_tools.parameter_specs import TYPES


@pytest.fixture(scope="module")
def model() -> ArmModel:
    return ArmModel.from_source("lai2011_table1")


def test_the_table_is_consistent() -> None:
    names = [spec.name for spec in PARAMETERS]
    assert len(names) == len(set(names))
    for spec in PARAMETERS:
        assert spec.type in TYPES and spec.description
        converted(spec, spec.default)            # every default passes its own check
    # every field of the plant is reachable from a parameter
    plant_fields = set(PlantConfig.__dataclass_fields__)
    renamed = {"scale": "plant_scale", "settings": "plant_settings"}
    assert {renamed.get(f, f) for f in plant_fields} <= set(names)


def test_defaults_are_todays_sim(model: ArmModel) -> None:
    values = read({})
    settings = sim_settings(values, model)
    assert (settings.rate_hz, settings.period, settings.dt, settings.substeps) == (
        1000.0, 1e-3, 1e-3, 1)
    assert settings.initial_state == PAPER_X0 and settings.command_timeout == 0.1
    assert not settings.lockstep and settings.lockstep_timeout == 1.0
    # an ideal plant saturating at the model's own limits
    assert plant_config(values, model) == PlantConfig(torque_limits=(30.0, 40.0))


def test_every_plant_option_maps_onto_the_plant_config(model: ArmModel) -> None:
    values = read({
        "plant_scale": 1.1, "plant_settings": ["links.2.mass=6.25", "gravity = 9.81"],
        "torque_limits": [20, 25.0], "noise_position": 0.001, "noise_velocity": 0.01,
        "seed": 3, "delay_steps": 2, "damping": [0.1, 0, 0.2], "coulomb": [0.3, 0.2, 0.1],
        "coulomb_epsilon": 0.1, "torque_noise": 0.5, "motor_lag": 0.4,
        "perturbations": array.array("d", [1.0, 2.0, 0.02, 3.0, 2.0, 4.0, 0.05, -1.5])})
    assert plant_config(values, model) == PlantConfig(
        scale=1.1, settings=(("links.2.mass", 6.25), ("gravity", 9.81)),
        torque_limits=(20.0, 25.0), noise_position=0.001, noise_velocity=0.01, seed=3,
        delay_steps=2, damping=(0.1, 0.0, 0.2), coulomb=(0.3, 0.2, 0.1), coulomb_epsilon=0.1,
        torque_noise=0.5, motor_lag=0.4,
        perturbations=((1, 2.0, 0.02, 3.0), (2, 4.0, 0.05, -1.5)))


@pytest.mark.parametrize("name, value, match", [
    ("rate_hz", "fast", "parameter rate_hz must be a number in \\(0, 100000\\] Hz"),
    ("rate_hz", 0.0, "parameter rate_hz must be a number in \\(0, 100000\\] Hz"),
    ("dt", True, "parameter dt must be a number >= 0 s"),
    ("initial_state", "pi", "parameter initial_state must be a list of numbers"),
    ("initial_state", [0.0] * 5 + [2e6], "a list of numbers, each in \\(-1e\\+06, 1e\\+06\\)"),
    ("torque_limits", [30, "x"], "parameter torque_limits must be a list of numbers"),
    ("torque_limits", [30.0, -1.0], "a list of numbers, each > 0 N m"),
    ("seed", -1, "parameter seed must be an integer >= 0"),
    ("seed", 1.5, "parameter seed must be an integer"),
    ("lockstep", "yes", "parameter lockstep must be true or false"),
    ("command_timeout", None, "parameter command_timeout must be a number"),
    ("lockstep_timeout", 0.0, "parameter lockstep_timeout must be a number > 0 s"),
    ("model", "", "parameter model must be a non-empty string"),
    ("plant_scale", 0.0, "parameter plant_scale must be a number > 0"),
    ("plant_settings", [1.0], "parameter plant_settings must be a list of strings"),
    ("damping", [-0.1, 0.0, 0.0], "parameter damping must be a list of numbers, each >= 0 "
                                  "N m s/rad"),
    ("coulomb", [math.nan, 0.0, 0.0], "parameter coulomb must be a list of numbers"),
    ("coulomb_epsilon", 0.0, "parameter coulomb_epsilon must be a number > 0 rad/s"),
    ("motor_lag", 2.5, "parameter motor_lag must be a number in \\(0, 2\\]"),
    ("delay_steps", 1.0, "parameter delay_steps must be an integer >= 0"),
    ("torque_noise", -1.0, "parameter torque_noise must be a number >= 0 N m"),
    ("perturbations", [1.0, "a"], "parameter perturbations must be a list of numbers"),
    ("no_such_parameter", 1.0, "unknown parameter 'no_such_parameter' for sim_node"),
])
def test_bad_values_name_the_parameter_and_its_range(name: str, value: object,
                                                     match: str) -> None:
    with pytest.raises(SimError, match=match):
        read({name: value})


@pytest.mark.parametrize("values, error, match", [
    ({"torque_limits": [30.0]}, SimError, "torque_limits must be 2 positive values"),
    ({"damping": [0.1, 0.1]}, PlantError, "damping must be 3 finite values"),
    ({"perturbations": [1.0, 0.5, 0.1]}, SimError, "multiple of 4 numbers \\(got 3\\)"),
    ({"perturbations": [4.0, 0.5, 0.1, 1.0]}, SimError, "joint must be a joint number in "
                                                        "\\[1, 3\\]"),
    ({"perturbations": [1.5, 0.5, 0.1, 1.0]}, SimError, "joint must be a joint number"),
    ({"perturbations": [1.0, 0.5, 0.0, 1.0]}, PlantError, "sigma in \\(0, inf\\) s"),
    ({"plant_settings": ["links.2.mass"]}, SimError, "NAME=NUMBER"),
    ({"plant_settings": ["links.2.mass=heavy"]}, SimError, "NAME=NUMBER"),
    ({"plant_settings": ["links.9.mass=1.0"]}, SimError, "parameter plant_settings: links.9"),
    ({"coulomb": [5.0, 5.0, 5.0], "coulomb_epsilon": 1e-4}, PlantError,
     "coulomb_epsilon 0.0001 rad/s is too small"),
])
def test_values_checked_against_the_model(model: ArmModel, values: dict[str, object],
                                          error: type[Exception], match: str) -> None:
    from arm_sim.schedule import SimulatedArm

    checked = read(values)
    with pytest.raises(error, match=match):
        SimulatedArm(model, plant_config(checked, model), sim_settings(checked, model))


def test_settings_checked_against_the_model(model: ArmModel) -> None:
    with pytest.raises(SimError, match="initial_state must hold 6 values"):
        sim_settings(read({"initial_state": [0.0] * 5}), model)
    with pytest.raises(SimError, match="parameter dt: dt must be > 0 and divide the period"):
        sim_settings(read({"dt": 3e-4}), model)
    fine = sim_settings(read({"rate_hz": 500, "dt": 5e-4, "initial_state": [0] * 6}), model)
    assert (fine.period, fine.substeps, fine.dt) == (0.002, 4, 0.0005)
    assert fine.initial_state == (0.0,) * 6


def test_descriptors_give_type_and_range() -> None:
    from arm_sim.parameters import SPECS
    from arm_tools.node_parameters import parameter_descriptor as descriptor

    rate = descriptor(SPECS["rate_hz"])
    assert rate.dynamic_typing and "stepping rate" in rate.description
    assert (rate.floating_point_range[0].from_value,
            rate.floating_point_range[0].to_value) == (0.0, 100_000.0)
    assert rate.additional_constraints == "a number in (0, 100000] Hz"
    seed = descriptor(SPECS["seed"])
    assert seed.integer_range[0].from_value == 0 and seed.integer_range[0].to_value > 1e18
    damping = descriptor(SPECS["damping"])
    assert damping.additional_constraints == "a list of numbers, each >= 0 N m s/rad"
    assert not damping.floating_point_range
    assert descriptor(SPECS["model"]).additional_constraints == "a string"
    assert set(defaults()) == set(SPECS)
