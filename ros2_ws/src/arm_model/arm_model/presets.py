"""Named parameter sets from the two papers, shipped as YAML beside this module."""

from __future__ import annotations

from pathlib import Path

from .errors import PresetNotFoundError
from .parameters import ArmParameters

PRESET_DIR = Path(__file__).with_name("preset_data")


def preset_names() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def preset_path(name: str) -> Path:
    path = PRESET_DIR / f"{name}.yaml"
    if not path.is_file():
        raise PresetNotFoundError(f"unknown preset {name!r}; available: {preset_names()}")
    return path


def load_preset(name: str) -> ArmParameters:
    return ArmParameters.from_yaml(preset_path(name))


def load_model_source(source: str) -> ArmParameters:
    """A preset name, or a path to a model YAML file (anything with a '/' or '.yaml')."""
    if source.endswith((".yaml", ".yml")) or "/" in source:
        return ArmParameters.from_yaml(source)
    return load_preset(source)
