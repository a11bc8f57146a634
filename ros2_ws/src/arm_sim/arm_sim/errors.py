"""Errors of arm_sim. Both are ValueError subclasses: sim_node exits with code 2 on them."""


class SimError(ValueError):
    """A bad sim_node parameter or service request (the message names it and its range)."""


class CommandError(SimError):
    """A malformed effort command (wrong length, NaN or inf): rejected, never applied."""
