"""Node loggers with ROS severities and rcutils' console format.

Output goes to stderr as ``[INFO] [1718000000.123456789] [node_name]: message``; the format can
be changed with ``RCUTILS_CONSOLE_OUTPUT_FORMAT`` (``{severity}``, ``{time}``, ``{name}``,
``{message}``, ``{file_name}``, ``{line_number}``, ``{function_name}``) as with rcutils. Levels
are set with ``--ros-args --log-level [name:=]level``. Not published on ``/rosout``.
"""

from __future__ import annotations

import enum
import inspect
import os
import sys
import threading
import time
from typing import Any

_DEFAULT_FORMAT = "[{severity}] [{time}]: {message}"
_DEFAULT_NAMED_FORMAT = "[{severity}] [{time}] [{name}]: {message}"


class LoggingSeverity(enum.IntEnum):
    """rcutils severities (``rclpy.logging.LoggingSeverity``)."""

    UNSET = 0
    DEBUG = 10
    INFO = 20
    WARN = 30
    ERROR = 40
    FATAL = 50


_levels: dict[str, LoggingSeverity] = {}
_default_level = LoggingSeverity.INFO
_lock = threading.Lock()


def set_logger_levels(levels: dict[str, str]) -> None:
    """Apply ``--log-level`` values (``""`` is the default level)."""
    global _default_level
    for name, level in levels.items():
        severity = LoggingSeverity[level.upper()]
        if name:
            _levels[name] = severity
        else:
            _default_level = severity


def _effective(name: str) -> LoggingSeverity:
    probe = name
    while probe:
        level = _levels.get(probe)
        if level is not None and level != LoggingSeverity.UNSET:
            return level
        probe = probe.rpartition(".")[0]
    return _default_level


class RcutilsLogger:
    """The logger ``node.get_logger()`` returns (``rclpy.impl.rcutils_logger.RcutilsLogger``)."""

    def __init__(self, name: str = "") -> None:
        self.name = name
        self._once: set[tuple[str, int]] = set()
        self._last: dict[tuple[str, int], float] = {}
        self._skipped: set[tuple[str, int]] = set()

    def get_child(self, name: str) -> RcutilsLogger:
        return RcutilsLogger(f"{self.name}.{name}" if self.name else name)

    def set_level(self, level: LoggingSeverity | int) -> None:
        _levels[self.name] = LoggingSeverity(level)

    def get_effective_level(self) -> LoggingSeverity:
        return _effective(self.name)

    def is_enabled_for(self, severity: LoggingSeverity | int) -> bool:
        return severity >= _effective(self.name)

    def log(self, message: Any, severity: LoggingSeverity | int, **kwargs: Any) -> bool:
        """Log at ``severity`` (rclpy's ``once``, ``skip_first``, ``throttle_duration_sec``)."""
        severity = LoggingSeverity(severity)
        if not self.is_enabled_for(severity):
            return False
        caller = inspect.currentframe()
        frame = caller.f_back.f_back if caller and caller.f_back else None
        site = (frame.f_code.co_filename, frame.f_lineno) if frame else ("", 0)
        if kwargs.get("once"):
            if site in self._once:
                return False
            self._once.add(site)
        if kwargs.get("skip_first") and site not in self._skipped:
            self._skipped.add(site)
            return False
        throttle = kwargs.get("throttle_duration_sec")
        if throttle:
            now = time.monotonic()
            if now - self._last.get(site, -1e18) < float(throttle):
                return False
            self._last[site] = now
        self._emit(str(message), severity, frame)
        return True

    def _emit(self, message: str, severity: LoggingSeverity, frame: Any) -> None:
        fmt = os.environ.get("RCUTILS_CONSOLE_OUTPUT_FORMAT") or (
            _DEFAULT_NAMED_FORMAT if self.name else _DEFAULT_FORMAT
        )
        now = time.time_ns()
        fields = {
            "severity": severity.name,
            "time": f"{now // 1_000_000_000}.{now % 1_000_000_000:09d}",
            "name": self.name,
            "message": message,
            "file_name": frame.f_code.co_filename if frame else "",
            "line_number": frame.f_lineno if frame else 0,
            "function_name": frame.f_code.co_name if frame else "",
        }
        try:
            line = fmt.format(**fields)
        except (KeyError, IndexError, ValueError):
            line = _DEFAULT_NAMED_FORMAT.format(**fields)
        with _lock:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

    def debug(self, message: Any, **kwargs: Any) -> bool:
        return self.log(message, LoggingSeverity.DEBUG, **kwargs)

    def info(self, message: Any, **kwargs: Any) -> bool:
        return self.log(message, LoggingSeverity.INFO, **kwargs)

    def warning(self, message: Any, **kwargs: Any) -> bool:
        return self.log(message, LoggingSeverity.WARN, **kwargs)

    warn = warning

    def error(self, message: Any, **kwargs: Any) -> bool:
        return self.log(message, LoggingSeverity.ERROR, **kwargs)

    def fatal(self, message: Any, **kwargs: Any) -> bool:
        return self.log(message, LoggingSeverity.FATAL, **kwargs)


def get_logger(name: str) -> RcutilsLogger:
    """``rclpy.logging.get_logger``."""
    return RcutilsLogger(name)
