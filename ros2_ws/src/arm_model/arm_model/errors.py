"""Errors of arm_model. All are ValueError subclasses so CLIs map them to exit code 2."""


class ArmModelError(ValueError):
    """Base class of every arm_model error."""


class ParameterError(ArmModelError):
    """A model parameter is missing, malformed or out of range (the message names it)."""


class PresetNotFoundError(ArmModelError):
    """No preset of that name exists."""


class StateError(ArmModelError):
    """A state, torque or configuration array has the wrong shape or a non-finite value."""


class EquilibriumError(ArmModelError):
    """A configuration cannot be held: gravity loads a passive joint."""


class PlantError(ArmModelError):
    """A plant setting (``arm_model.plant.PlantConfig``) is out of range (the message names it)."""
