"""Timers on a node clock (wall time, or ``/clock`` under ``use_sim_time``)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from arm_tools.embedded.entity import Entity
from arm_tools.embedded.executors import CallbackGroup
from arm_tools.embedded.timebase import Clock

if TYPE_CHECKING:
    from arm_tools.embedded.node import Node


class Timer(Entity):
    """``rclpy.timer.Timer`` on the node clock (advances with ``/clock`` under sim time)."""

    def __init__(
        self,
        node: Node,
        period_sec: float,
        callback: Callable[[], Any],
        group: CallbackGroup,
        clock: Clock,
        autostart: bool,
    ) -> None:
        if period_sec < 0:
            raise ValueError(f"timer period must be non-negative, got {period_sec}")
        self.timer_period_ns = round(period_sec * 1e9)
        self.callback = callback
        self.callback_group = group
        self.clock = clock
        self._canceled = not autostart
        self._next_ns = clock.now_ns() + self.timer_period_ns
        self._node = node

    def _take_ready(self) -> Callable[[], None] | None:
        if self._canceled:
            return None
        now = self.clock.now_ns()
        if now < self._next_ns:
            return None
        period = self.timer_period_ns
        self._next_ns += period
        if self._next_ns <= now and period > 0:
            # Missed periods are skipped, as rcl does, keeping the phase.
            self._next_ns += ((now - self._next_ns) // period + 1) * period
        elif period == 0:
            self._next_ns = now
        return self.callback

    def _wall_wait_ns(self) -> int:
        if self._canceled or self.clock.ros_time_is_active:
            return -1
        return max(0, self._next_ns - self.clock.now_ns())

    def _clock_jumped(self) -> None:
        self._next_ns = self.clock.now_ns() + self.timer_period_ns

    def cancel(self) -> None:
        self._canceled = True

    def is_canceled(self) -> bool:
        return self._canceled

    def reset(self) -> None:
        self._canceled = False
        self._next_ns = self.clock.now_ns() + self.timer_period_ns
        self._node._wake()

    def is_ready(self) -> bool:
        return not self._canceled and self.clock.now_ns() >= self._next_ns

    def time_until_next_call(self) -> int | None:
        if self._canceled:
            return None
        return self._next_ns - self.clock.now_ns()

    @property
    def timer_period_sec(self) -> float:
        return self.timer_period_ns / 1e9

    def destroy(self) -> None:
        self._canceled = True
        self._node._forget(self)


class Rate:
    """``rclpy.timer.Rate``: ``sleep()`` blocks until the next period of a node timer.

    As in rclpy the node must be spun by another thread (the timer wakes the sleeper).
    """

    def __init__(self, timer: Timer) -> None:
        self._timer = timer
        self._event = threading.Event()
        timer.callback = self._event.set

    def sleep(self) -> None:
        if self._timer.is_canceled():
            raise RuntimeError("the rate was destroyed")
        self._event.wait()
        self._event.clear()

    def destroy(self) -> None:
        self._timer.destroy()
        self._event.set()  # release a sleeper
