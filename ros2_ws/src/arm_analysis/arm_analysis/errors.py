"""Errors of arm_analysis. All are ValueError subclasses, so ``armctl`` maps them to exit code 2
and the controllability service answers ``success: false`` with the message."""


class AnalysisError(ValueError):
    """Base class of every arm_analysis error."""


class QueryError(AnalysisError):
    """A request field is malformed or out of range (the message names the field)."""


class NotAnEquilibriumError(AnalysisError):
    """An equilibrium-only test was given a state that is not an equilibrium."""


class NoFlexibleLinkError(AnalysisError):
    """The vibration test needs a model with at least one flexible link."""
