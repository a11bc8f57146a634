"""Parameters, presets and YAML: every validation error names its field and range."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from arm_model import ArmModel, ArmParameters, ParameterError, PresetNotFoundError, StateError
from arm_model.presets import preset_names

LAI_TABLE1 = {
    "links": [
        {"mass": 1.285, "length": 0.34, "com": 0.17, "inertia": 0.01218},
        {"mass": 5.686, "length": 0.29, "com": 0.145, "inertia": 0.03985},
        {"mass": 2.162, "length": 0.52, "com": 0.26, "inertia": 0.04781},
    ],
    "passive_joints": [2],
    "gravity": 9.8,
    "torque_limits": [30, 0, 40],
}


def with_change(path: str, value: Any) -> dict[str, Any]:
    doc = yaml.safe_load(yaml.safe_dump(LAI_TABLE1))
    target = doc
    keys = path.split(".")
    for key in keys[:-1]:
        target = target[int(key)] if key.isdigit() else target[key]
    last = keys[-1]
    if value is None:
        del target[last]
    else:
        target[int(last) if last.isdigit() else last] = value
    return doc


def test_presets_load_with_paper_values() -> None:
    assert set(preset_names()) >= {"lai2011_table1", "lai2011_table2", "chen2007_table1"}
    t1 = ArmModel.from_preset("lai2011_table1")
    assert t1.passive_joints == (2,)
    assert t1.active_joints == (1, 3)
    assert t1.params.gravity == 9.8
    assert [k.mass for k in t1.params.links] == [1.285, 5.686, 2.162]
    np.testing.assert_array_equal(t1.torque_limits(), [30.0, np.inf, 40.0])
    t2 = ArmModel.from_preset("lai2011_table2")
    assert [k.inertia for k in t2.params.links] == [0.00053, 0.0021, 0.0022]
    chen = ArmModel.from_preset("chen2007_table1")
    assert chen.params.gravity == 0.0
    flexible = chen.params.links[2].flexible
    assert flexible is not None
    assert flexible.youngs_modulus == 6.77e10
    assert flexible.flexural_rigidity == pytest.approx(6.77e10 * 6.1728e-12)
    assert flexible.linear_density * 0.5 == pytest.approx(chen.params.links[2].mass)


def test_yaml_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(LAI_TABLE1))
    from_file = ArmModel.from_yaml(path)
    assert from_file.params.name == "arm"
    preset = ArmModel.from_preset("lai2011_table1")
    q = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(from_file.mass_matrix(q), preset.mass_matrix(q))
    again = tmp_path / "again.yaml"
    again.write_text(yaml.safe_dump(from_file.params.to_mapping()))
    assert ArmParameters.from_yaml(again).links == from_file.params.links


@pytest.mark.parametrize(("path", "value", "message"), [
    ("links.0.mass", -1.0, r"links\[0\]\.mass must be > 0"),
    ("links.1.length", 0.0, r"links\[1\]\.length must be > 0"),
    ("links.2.inertia", float("nan"), r"links\[2\]\.inertia must be finite"),
    ("links.0.com", 0.5, r"links\[0\]\.com must be in \[0, length=0.34\]"),
    ("links.0.com", -0.01, r"links\[0\]\.com must be in \[0, length=0.34\]"),
    ("links.0.mass", "heavy", r"links\[0\]\.mass must be a number"),
    ("links.0.inertia", None, r"links\[0\]\.inertia is required"),
    ("passive_joints", [4], r"passive_joints entries must be integers in \[1, 3\]"),
    ("passive_joints", [0], r"passive_joints entries must be integers in \[1, 3\]"),
    ("passive_joints", [], r"passive_joints must name at least one joint"),
    ("passive_joints", [1, 2, 3], r"at least one joint must be active"),
    ("passive_joints", [2, 2], r"passive_joints has duplicates"),
    ("passive_joints", None, r"passive_joints is required"),
    ("gravity", -9.8, r"gravity must be >= 0"),
    ("gravity", float("inf"), r"gravity must be finite"),
    ("torque_limits", [30, 40], r"torque_limits must have 3 entries"),
    ("torque_limits", [30, 0, -1], r"torque_limits\[2\] must be >= 0"),
    ("friction", [0.1, float("inf"), 0], r"friction\[1\] must be finite"),
    ("links", None, r"links is required"),
])
def test_validation_errors_name_the_field(path: str, value: Any, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        ArmParameters.from_mapping(with_change(path, value))


def test_unknown_keys_and_flexible_errors() -> None:
    with pytest.raises(ParameterError, match=r"unknown key\(s\) \['mas'\]"):
        ArmParameters.from_mapping(with_change("links.0.mas", 1.0))
    doc = with_change("links.2.flexible", {"youngs_modulus": 7e10, "area_moment": 1e-12})
    with pytest.raises(ParameterError, match="linear_density is required"):
        ArmParameters.from_mapping(doc)
    doc = with_change("links.2.flexible", {"youngs_modulus": 7e10, "width": 0.07,
                                           "thickness": 0.001, "material_density": 2700,
                                           "modes": 0})
    with pytest.raises(ParameterError, match=r"modes must be an integer in \[1, 10\]"):
        ArmParameters.from_mapping(doc)
    doc["links"][2]["flexible"]["modes"] = 2
    flexible = ArmParameters.from_mapping(doc).links[2].flexible
    assert flexible is not None
    assert flexible.area_moment == pytest.approx(0.07 * 0.001**3 / 12)
    assert flexible.linear_density == pytest.approx(0.07 * 0.001 * 2700)


def test_file_and_preset_errors(tmp_path: Path) -> None:
    with pytest.raises(PresetNotFoundError, match="unknown preset 'nope'; available"):
        ArmModel.from_preset("nope")
    with pytest.raises(ParameterError, match="cannot read model file"):
        ArmModel.from_yaml(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("links: [\n")
    with pytest.raises(ParameterError, match="not valid YAML"):
        ArmModel.from_yaml(bad)


def test_state_errors_name_the_argument() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    with pytest.raises(StateError, match=r"q must have shape \(\.\.\., 3\)"):
        model.mass_matrix(np.zeros(2))
    with pytest.raises(StateError, match="dq must be finite"):
        model.coriolis(np.zeros(3), np.array([0.0, np.inf, 0.0]))
    with pytest.raises(StateError, match=r"tau must be 0 on passive joint\(s\) \[2\]"):
        model.forward_dynamics(np.zeros(3), np.zeros(3), np.array([0.0, 1.0, 0.0]))


def test_plant_variations() -> None:
    params = ArmModel.from_preset("lai2011_table1").params
    scaled = params.scaled(1.1)
    assert scaled.links[1].mass == pytest.approx(5.686 * 1.1)
    assert scaled.links[1].inertia == pytest.approx(0.03985 * 1.1)
    assert scaled.links[1].length == params.links[1].length
    changed = params.with_setting("links.2.mass", 6.25)
    assert changed.links[1].mass == 6.25
    with pytest.raises(ParameterError, match="link number must be in"):
        params.with_setting("links.4.mass", 1.0)
    with pytest.raises(ParameterError, match="unknown model setting"):
        params.with_setting("mass", 1.0)
    with pytest.raises(ParameterError, match=r"links\[1\]\.mass must be > 0"):
        params.with_setting("links.2.mass", -1.0)
