"""Every error arm_tools raises on purpose.

Usage errors (bad input on the command line or in a call) are ``ValueError``/``TypeError``
subclasses: ``armctl`` prints them as ``armctl: error: ...`` and exits with code 2. Things
that were asked for but are not there (a node, a service, a topic's publisher) are
``GraphLookupError`` (a ``LookupError``): exit code 1, like ``ros2``'s "not found" answers.
"""

from __future__ import annotations


class UsageError(ValueError):
    """A command-line argument out of its allowed range or form (the text names both)."""


class RosArgsError(UsageError):
    """``--ros-args`` that rcl rejects (unknown flag, malformed ``-p``/``-r``, bad params file)."""


class UnknownTypeError(ValueError):
    """A message or service type name that no installed interface package provides."""


class FieldTypeError(TypeError):
    """A message field was given a value of the wrong kind (the text names field and type)."""


class FieldValueError(ValueError):
    """A message field was given a value out of range, of the wrong size, or no such field."""


class MessageValuesError(ValueError):
    """Message values (``"{data: 1}"`` on a command line) that are not a YAML mapping."""


class InterfaceNotFoundError(FileNotFoundError):
    """An interface package or a ``.msg`` definition could not be located."""


class PackageNotFoundError(ValueError):
    """``armctl run PKG``: no package of that name on ``AMENT_PREFIX_PATH``."""


class ExecutableNotFoundError(ValueError):
    """``armctl run PKG EXE``: the package has no executable of that name."""


class BagError(ValueError):
    """A bag that cannot be written or read as asked (unknown topic, unsupported content)."""


class GraphLookupError(LookupError):
    """A node, service or topic that the ROS graph does not show (within the wait time)."""
