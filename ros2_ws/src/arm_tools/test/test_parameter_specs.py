"""Parameter tables (issue 21 item 1): types, ranges and the nearest-name hint."""

from __future__ import annotations

import math

import pytest
from arm_tools.parameter_specs import (
    NON_NEGATIVE,
    POSITIVE,
    ParameterSpec,
    ParameterSpecError,
    Range,
    check_value,
    nearest_name,
    spec_for_value,
    unknown_parameter_message,
)

RATE = ParameterSpec("rate_hz", 1000.0, "double", Range(0.0, 1e5, low_open=True), "rate (Hz)")
LIMITS = ParameterSpec("torque_limits", [], "double_array", POSITIVE, "N m")
SEED = ParameterSpec("seed", 0, "integer", NON_NEGATIVE, "noise seed")


@pytest.mark.parametrize("spec, value", [
    (RATE, 1000), (RATE, 0.5), (RATE, 1e5), (LIMITS, []), (LIMITS, [30, 40.0]),
    (LIMITS, [math.inf, 1.0]), (SEED, 7),
    (ParameterSpec("lockstep", False, "bool", None, ""), True),
    (ParameterSpec("roa_level", None, "any", None, ""), "anything"),
])
def test_values_of_the_type_and_range_pass(spec: ParameterSpec, value: object) -> None:
    check_value(spec, value)


@pytest.mark.parametrize("spec, value, words", [
    (RATE, 0.0, "a number in (0, 100000]"), (RATE, math.nan, "a number in (0, 100000]"),
    (RATE, "fast", "a number"), (RATE, True, "a number"),
    (LIMITS, [30, 0], "a list of numbers, each > 0"), (LIMITS, 30.0, "a list of numbers"),
    (SEED, 1.5, "an integer >= 0"), (SEED, -1, "an integer >= 0"),
    (ParameterSpec("lockstep", False, "bool", None, ""), "yes", "true or false"),
])
def test_wrong_values_name_the_parameter_and_what_it_takes(spec: ParameterSpec, value: object,
                                                           words: str) -> None:
    with pytest.raises(ParameterSpecError, match=f"sim_node parameter {spec.name} must be "
                       f"{words.replace('(', '[(]').replace(')', '[)]')}"):
        check_value(spec, value, "sim_node")


def test_the_nearest_declared_name_is_suggested() -> None:
    names = ["rate_hz", "model", "dt", "lockstep", "lockstep_timeout"]
    assert nearest_name("rate", names) == "rate_hz"
    assert nearest_name("lockstep_timout", names) == "lockstep_timeout"
    assert nearest_name("xyzzy", names) is None
    text = unknown_parameter_message("sim_node", "rate", names, "arm_sim/parameters.py")
    assert text.startswith("unknown parameter 'rate' for sim_node; did you mean 'rate_hz'?")
    assert text.endswith("dt, lockstep, lockstep_timeout, model, rate_hz (arm_sim/parameters.py)")


def test_a_controller_default_gives_the_type() -> None:
    assert spec_for_value("lai2011.eta1", 0.058, "").type == "double"
    assert spec_for_value("lai2011.policy", "printed", "").type == "string"
    assert spec_for_value("torque_limited.q_track", [10, 10, 1], "").type == "double_array"
    assert spec_for_value("torque_limited.roa_level", None, "").type == "any"
    with pytest.raises(ValueError, match="type must be one of"):
        ParameterSpec("x", 0, "float", None, "")
