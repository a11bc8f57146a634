"""The errors arm_controller raises (ValueError subclasses: ``armctl`` exits 2 on them)."""

from __future__ import annotations


class ControllerError(ValueError):
    """Bad controller name, parameter name or value (the message names it and its range)."""
