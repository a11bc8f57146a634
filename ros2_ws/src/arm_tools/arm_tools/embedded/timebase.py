"""``Time``, ``Duration`` and ``Clock`` with rclpy's constructors and arithmetic.

A ROS clock follows wall (system) time until a time source overrides it with values from
``/clock`` (``use_sim_time``); before the first ``/clock`` message an overridden clock reads zero,
as in rclpy.
"""

from __future__ import annotations

import enum
import threading
import time
from collections.abc import Callable
from typing import Any

from arm_tools.embedded.messages import get_message

_NS = 1_000_000_000


class ClockType(enum.IntEnum):
    """rcl clock types (values as rcl_clock_type_t)."""

    UNINITIALIZED = 0
    ROS_TIME = 1
    SYSTEM_TIME = 2
    STEADY_TIME = 3


class Duration:
    """A signed span of time in nanoseconds (``rclpy.duration.Duration``)."""

    __slots__ = ("_nanoseconds",)

    def __init__(self, *, seconds: float = 0, nanoseconds: int = 0) -> None:
        self._nanoseconds = int(seconds * _NS) + int(nanoseconds)

    @property
    def nanoseconds(self) -> int:
        return self._nanoseconds

    def to_msg(self) -> Any:
        """``builtin_interfaces/msg/Duration``."""
        sec, nsec = divmod(self._nanoseconds, _NS)
        return get_message("builtin_interfaces/msg/Duration")(sec=sec, nanosec=nsec)

    @classmethod
    def from_msg(cls, msg: Any) -> Duration:
        return cls(seconds=msg.sec, nanoseconds=msg.nanosec)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Duration) and other._nanoseconds == self._nanoseconds

    def __lt__(self, other: Duration) -> bool:
        return self._nanoseconds < other._nanoseconds

    def __le__(self, other: Duration) -> bool:
        return self._nanoseconds <= other._nanoseconds

    def __hash__(self) -> int:
        return hash(self._nanoseconds)

    def __repr__(self) -> str:
        return f"Duration(nanoseconds={self._nanoseconds})"


class Time:
    """A point in time of one clock type (``rclpy.time.Time``)."""

    __slots__ = ("_clock_type", "_nanoseconds")

    def __init__(
        self,
        *,
        seconds: float = 0,
        nanoseconds: int = 0,
        clock_type: ClockType = ClockType.SYSTEM_TIME,
    ) -> None:
        total = int(seconds * _NS) + int(nanoseconds)
        if total < 0:
            raise ValueError("Time must be non-negative")
        self._nanoseconds = total
        self._clock_type = clock_type

    @property
    def nanoseconds(self) -> int:
        return self._nanoseconds

    @property
    def clock_type(self) -> ClockType:
        return self._clock_type

    def seconds_nanoseconds(self) -> tuple[int, int]:
        return divmod(self._nanoseconds, _NS)

    def to_msg(self) -> Any:
        """``builtin_interfaces/msg/Time``."""
        sec, nsec = divmod(self._nanoseconds, _NS)
        return get_message("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec)

    @classmethod
    def from_msg(cls, msg: Any, clock_type: ClockType = ClockType.ROS_TIME) -> Time:
        return cls(seconds=msg.sec, nanoseconds=msg.nanosec, clock_type=clock_type)

    def __add__(self, other: Duration) -> Time:
        return Time(nanoseconds=self._nanoseconds + other.nanoseconds, clock_type=self._clock_type)

    def __sub__(self, other: Any) -> Any:
        if isinstance(other, Time):
            if other.clock_type != self._clock_type:
                raise TypeError("Can't subtract times with different clock types")
            return Duration(nanoseconds=self._nanoseconds - other._nanoseconds)
        if isinstance(other, Duration):
            return Time(
                nanoseconds=self._nanoseconds - other.nanoseconds, clock_type=self._clock_type
            )
        return NotImplemented

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Time)
            and other._nanoseconds == self._nanoseconds
            and other._clock_type == self._clock_type
        )

    def __lt__(self, other: Time) -> bool:
        return self._nanoseconds < other._nanoseconds

    def __le__(self, other: Time) -> bool:
        return self._nanoseconds <= other._nanoseconds

    def __hash__(self) -> int:
        return hash((self._nanoseconds, self._clock_type))

    def __repr__(self) -> str:
        return f"Time(nanoseconds={self._nanoseconds}, clock_type={self._clock_type.name})"


class Clock:
    """A clock; ROS_TIME clocks can be overridden by a time source (``use_sim_time``)."""

    def __init__(self, *, clock_type: ClockType = ClockType.SYSTEM_TIME) -> None:
        self._clock_type = clock_type
        self._override: int | None = None
        self._lock = threading.Lock()
        self._on_jump: list[Callable[[], None]] = []

    @property
    def clock_type(self) -> ClockType:
        return self._clock_type

    @property
    def ros_time_is_active(self) -> bool:
        return self._override is not None

    def now(self) -> Time:
        return Time(nanoseconds=self.now_ns(), clock_type=self._clock_type)

    def now_ns(self) -> int:
        """Current time in integer nanoseconds (cheaper than ``now()``)."""
        override = self._override
        if override is not None:
            return override
        if self._clock_type == ClockType.STEADY_TIME:
            return time.monotonic_ns()
        return time.time_ns()

    # Time-source side (embedded only; rclpy does this through TimeSource).
    def _set_ros_time_is_active(self, active: bool) -> None:
        with self._lock:
            self._override = 0 if active else None
        self._notify()

    def _set_ros_time_override(self, nanoseconds: int) -> None:
        with self._lock:
            if self._override is not None:
                self._override = nanoseconds
        self._notify()

    def _add_time_listener(self, callback: Callable[[], None]) -> None:
        self._on_jump.append(callback)

    def _notify(self) -> None:
        for callback in list(self._on_jump):
            callback()

    def sleep_for(self, duration: Duration) -> bool:
        """Sleep (wall time, or until ROS time advanced by ``duration`` under sim time)."""
        if self._override is None:
            time.sleep(max(0.0, duration.nanoseconds / _NS))
            return True
        end = self.now_ns() + duration.nanoseconds
        while self.now_ns() < end:
            time.sleep(0.001)
        return True


class ROSClock(Clock):
    """The node clock type (``rclpy.clock.ROSClock``)."""

    def __init__(self) -> None:
        super().__init__(clock_type=ClockType.ROS_TIME)
