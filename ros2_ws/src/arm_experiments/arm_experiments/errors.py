"""The errors arm_experiments raises (ValueError subclasses: ``armctl`` exits 2 on them, with
the message naming the field or option and its allowed range)."""

from __future__ import annotations

from arm_controller.errors import ControllerError


class EpisodeError(ControllerError):
    """Bad episode or plant option (the message names it and its range)."""


class OptionError(EpisodeError):
    """Bad command-line option of an experiment verb (``--torque-limit``, ``--set``, ...)."""


class ExecutorError(ValueError):
    """Bad executor, scheduler address or worker count (the message names the field)."""


class AnimateError(ValueError):
    """Bad input for ``bag animate`` (armctl prints it and exits with code 2)."""
