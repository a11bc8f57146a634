"""The errors arm_bringup raises (ValueError subclasses: ``armctl`` exits 2 on them)."""

from __future__ import annotations


class ViewError(ValueError):
    """Bad input for ``armctl view`` (armctl prints it and exits with code 2)."""
