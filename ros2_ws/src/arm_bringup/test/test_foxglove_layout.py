"""``foxglove/layout.json`` (read from the source tree: the installed share/ copy appears only
after a rebuild): a Foxglove layout whose panels exist, with a 3D panel on the view's /tf and
URDF and plots of energy and torques, every message path naming a channel ``armctl view``
serves and a field of that channel's JSON Schema."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from arm_bringup.live_view_core import SCHEMAS

LAYOUT = Path(__file__).resolve().parents[1] / "foxglove" / "layout.json"


def _leaves(tree: Any) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    assert set(tree) >= {"first", "second", "direction"}, tree
    return _leaves(tree["first"]) + _leaves(tree["second"])


def _paths(config: dict[str, Any]) -> list[str]:
    return [p["value"] for p in config.get("paths", [])]


def _field_schema(path: str) -> dict[str, Any]:
    """The JSON Schema of a message path like ``/arm/commands.command[1]``."""
    topic = max((t for t in SCHEMAS if path.startswith(t + ".")), key=len, default=None)
    assert topic is not None, f"{path}: no channel of armctl view ({sorted(SCHEMAS)})"
    schema = SCHEMAS[topic][1]
    for part in path[len(topic) + 1:].split("."):
        name, index = re.fullmatch(r"(\w+)(\[\d+\])?", part).groups()   # type: ignore[union-attr]
        assert name in schema["properties"], f"{path}: no field {name!r}"
        schema = schema["properties"][name]
        if index:
            assert schema["type"] == "array", f"{path}: {name} is not an array"
            schema = schema["items"]
    return schema


def test_layout_panels_and_paths_match_the_view() -> None:
    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    assert sorted(_leaves(layout["layout"])) == sorted(panels)
    three_d = [c for k, c in panels.items() if k.startswith("3D!")]
    assert len(three_d) == 1
    assert three_d[0]["followTf"] == "world"
    urdf = [layer for layer in three_d[0]["layers"].values()
            if layer["layerId"] == "foxglove.Urdf"]
    assert urdf and urdf[0]["sourceType"] == "topic" and urdf[0]["topic"] in SCHEMAS
    assert set(three_d[0]["topics"]) <= set(SCHEMAS)

    plotted = [p for k, c in panels.items() if k.startswith("Plot!") for p in _paths(c)]
    assert any(p.startswith("/arm/energy.energy_error") for p in plotted)
    assert any(p.startswith("/arm/commands.command") for p in plotted)
    assert any(p.startswith("/arm/commands.limit") for p in plotted)
    for key, config in panels.items():
        for path in _paths(config):
            leaf = _field_schema(path)
            numeric = leaf["type"] in ("number", "integer")
            assert numeric or not key.startswith("Plot!"), f"{key} plots non-number {path}"
        if "topicPath" in config:
            assert config["topicPath"] in SCHEMAS
