"""The errors arm_sim raises (ValueError subclasses: the node exits 2 on a bad parameter)."""

from __future__ import annotations


class SimError(ValueError):
    """A bad simulator setting or service request (the message names the field and range)."""


class CommandError(SimError):
    """A malformed effort command (wrong length, NaN or inf): rejected, never integrated."""
