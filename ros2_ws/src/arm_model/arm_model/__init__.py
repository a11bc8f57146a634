"""Dynamics of planar N-link underactuated arms (Lai 2011; Chen 2007). No ROS imports."""

from .beam import BeamModes
from .errors import (
    ArmModelError,
    EquilibriumError,
    ParameterError,
    PlantError,
    PresetNotFoundError,
    StateError,
)
from .flexible import FlexibleArmModel, Partition, all_flexible, uniform_flexible_arm
from .integrators import rk4_step, simulate_reference, simulate_rk4, wrap_angle, wrap_state
from .model import ArmModel
from .parameters import ArmParameters, FlexibleLink, Link
from .plant import Plant, PlantBatch, PlantConfig
from .presets import load_model_source, load_preset, preset_names

__all__ = [
    "ArmModel",
    "ArmModelError",
    "ArmParameters",
    "BeamModes",
    "EquilibriumError",
    "FlexibleArmModel",
    "FlexibleLink",
    "Link",
    "ParameterError",
    "Partition",
    "Plant",
    "PlantBatch",
    "PlantConfig",
    "PlantError",
    "PresetNotFoundError",
    "StateError",
    "all_flexible",
    "load_model_source",
    "load_preset",
    "preset_names",
    "rk4_step",
    "simulate_reference",
    "simulate_rk4",
    "uniform_flexible_arm",
    "wrap_angle",
    "wrap_state",
]
