"""Fuzz the model YAML parser of arm_model (``ArmParameters.from_yaml``) with random text,
schema-shaped documents holding values of every kind, and truncated or spliced documents.

Outcome: a model, or an ``ArmModelError`` (a ValueError) whose message names the field; never
another exception.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from arm_model import ArmParameters
from arm_model.errors import ArmModelError
from arm_model.presets import preset_path
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz.fuzzlib import counts, fuzz_settings

FIELDS = ("links", "passive_joints", "gravity", "torque_limits", "friction", "mass", "length",
          "com", "inertia", "flexible", "youngs_modulus", "area_moment", "linear_density",
          "modes", "width", "thickness", "material_density", "model")
TOP_KEYS = ("name", "description", "links", "passive_joints", "gravity", "torque_limits",
            "friction")
LINK_KEYS = ("mass", "length", "com", "inertia", "flexible")
FLEX_KEYS = ("youngs_modulus", "area_moment", "linear_density", "modes", "width", "thickness",
             "material_density")

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(), st.integers(min_value=-10**400, max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -1e308, 0.0, 1.0]),
    st.text(max_size=12), st.sampled_from([".inf", "-.inf", ".nan", "6.77e10", "1e400", "x"]))
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=5)
                      | st.dictionaries(st.text(max_size=6) | st.integers(), inner, max_size=4),
                      max_leaves=12)


def _mapping(keys: tuple[str, ...], inner: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    return st.dictionaries(st.sampled_from(keys) | st.text(max_size=6) | st.integers(), inner,
                           max_size=len(keys) + 1)


flex = _mapping(FLEX_KEYS, scalars)
link = _mapping(LINK_KEYS, scalars | flex)
documents = st.one_of(
    _mapping(TOP_KEYS, values | st.lists(link | values, max_size=5)),
    st.fixed_dictionaries({"links": st.lists(link, max_size=5),
                           "passive_joints": st.lists(scalars, max_size=4) | scalars},
                          optional={"gravity": scalars, "torque_limits": values,
                                    "friction": values}),
    values)


def _valid_text() -> str:
    return preset_path("lai2011_table1").read_text()


texts = st.one_of(
    st.text(max_size=300),
    documents.map(lambda d: yaml.safe_dump(d, allow_unicode=True)),
    st.tuples(st.just(_valid_text()), st.integers(0, 4000)).map(lambda a: a[0][: a[1]]),
    st.tuples(st.just(_valid_text()), st.integers(0, 4000), st.text(max_size=20)).map(
        lambda a: a[0][: a[1]] + a[2] + a[0][a[1]:]),
    # Nesting: beyond Python's recursion limit it costs PyYAML ~2 s, so explicit examples only.
    st.integers(1, 200).map(lambda n: "[" * n + "]" * n),
    st.integers(1, 3000).map(lambda n: "a: " * n + "1"))


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("yaml") / "fuzz_model.yaml"


def check_document(path: Path, text: str) -> None:
    c = counts("model YAML (arm_model parser)")
    c.tried += 1
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        params = ArmParameters.from_yaml(path)
    except ArmModelError as exc:
        c.errors += 1
        message = str(exc)
        assert any(f in message for f in FIELDS), f"error names no field: {message!r}"
        return
    except Exception:
        c.crashes += 1
        raise
    # Whatever parsed is a valid model: finite, positive parameters.
    assert params.n >= 1
    assert all(math.isfinite(k.mass) and k.mass > 0 for k in params.links)


@fuzz_settings(300)
@given(text=texts)
@example(text="links: [{1: 2, foo: 1}]\npassive_joints: [1]")        # mixed key types
@example(text="links:\n- {mass: 1" + "0" * 400 + ", length: 1, com: 0.5, inertia: 1}\n"
              "passive_joints: [1]")                                  # int beyond float
@example(text="[" * 2000 + "]" * 2000)                                # deep nesting
def test_model_yaml_documents(model_file: Path, text: str) -> None:
    check_document(model_file, text)
