"""Controllability of underactuated rigid and flexible planar arms (Chen 2007). No ROS imports.

Modules: ``linear`` (Kalman rank, PBH), ``lie`` (exact Lie brackets of the partially
feedback-linearized system), ``stlc`` (accessibility rank, Sussmann's condition, verdicts),
``vibration`` (reduced flexible model, vibration controllability matrix, modal reachability),
``maps`` (configuration maps), ``report`` (the report objects and ``answer_query``).
"""

from .errors import AnalysisError, NoFlexibleLinkError, NotAnEquilibriumError, QueryError

__all__ = ["AnalysisError", "NoFlexibleLinkError", "NotAnEquilibriumError", "QueryError"]
