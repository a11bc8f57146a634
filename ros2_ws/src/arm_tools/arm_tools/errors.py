"""Every error arm_tools raises on purpose.

Usage errors are ``ValueError``/``TypeError`` subclasses so that ``armctl`` reports them as
``armctl: error: ...`` with exit code 2 (see ``arm_tools.cli``).
"""

from __future__ import annotations


class ArmRuntimeError(Exception):
    """Base class of the runtime's own errors that are not usage errors."""


class RosArgsError(ValueError):
    """Malformed ``--ros-args`` (unknown flag, missing value, bad ``name:=value``)."""


class ParamsFileError(ValueError):
    """A ``--params-file`` that cannot be read or does not have ROS 2's layout."""


class UnknownTypeError(ValueError):
    """A message or service type name that no interface definition provides."""


class FieldTypeError(TypeError):
    """A message field was given a value of the wrong type (the message names the field)."""


class FieldValueError(ValueError):
    """A message field was given a value out of range or of the wrong size."""


class SerializationError(ArmRuntimeError):
    """Bytes that do not decode as the expected message type."""


class ParameterError(ArmRuntimeError):
    """Base of parameter errors (the embedded counterparts of rclpy.exceptions)."""


class ParameterNotDeclaredException(ParameterError):  # noqa: N818 - rclpy\'s name
    """Access to a parameter that was not declared (rclpy raises the same name)."""


class ParameterAlreadyDeclaredException(ParameterError):  # noqa: N818 - rclpy\'s name
    """``declare_parameter`` of a name that is already declared."""


class InvalidParameterTypeException(ParameterError, TypeError):  # noqa: N818 - rclpy\'s name
    """A parameter value whose type does not match the declared type."""


class NotInitializedException(ArmRuntimeError):  # noqa: N818 - rclpy\'s name
    """The runtime was used before ``init()`` or after ``shutdown()``."""


class ExternalShutdownException(ArmRuntimeError):  # noqa: N818 - rclpy\'s name
    """The context was shut down from outside the executor (e.g. by SIGTERM) while spinning."""
