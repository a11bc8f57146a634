"""Dynamics of planar N-link underactuated arms (Lai 2011; Chen 2007). No ROS imports."""

from .errors import (
    ArmModelError,
    EquilibriumError,
    ParameterError,
    PresetNotFoundError,
    StateError,
)
from .integrators import rk4_step, simulate_reference, simulate_rk4, wrap_angle, wrap_state
from .model import ArmModel
from .parameters import ArmParameters, FlexibleLink, Link
from .presets import load_model_source, load_preset, preset_names

__all__ = [
    "ArmModel",
    "ArmModelError",
    "ArmParameters",
    "EquilibriumError",
    "FlexibleLink",
    "Link",
    "ParameterError",
    "PresetNotFoundError",
    "StateError",
    "load_model_source",
    "load_preset",
    "preset_names",
    "rk4_step",
    "simulate_reference",
    "simulate_rk4",
    "wrap_angle",
    "wrap_state",
]
