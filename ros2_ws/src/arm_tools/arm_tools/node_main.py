"""The ``main()`` every node executable and armctl verb shares: init, spin, clean shutdown.

::

    def main(args: list[str] | None = None) -> int:
        return run_node(SimNode, args, "sim_node", on_exit=lambda n: n.get_logger().info(...))

Why not ``rclpy.spin`` with rclpy's own signal handlers: those shut the context down from the
signal handler while a callback may still be running, and that callback then fails with
``RCLError: publisher's context is invalid`` or ``failed to initialize wait set`` (measured on
the Jazzy wheels). Here SIGINT and SIGTERM only set a flag; the executor is spun in slices of at
most ``SLICE_S`` and stops between callbacks, then ``on_exit`` runs (the context is still valid,
so its log lines reach /rosout), the node is destroyed and the context shut down. Exit code 0.

A signal while the node is still being constructed (a controller planning its swing-up) ends
the process at once, also with exit code 0.

A node whose constructor rejects its parameters (a ``ValueError``/``FileNotFoundError`` naming
the parameter and its range) is a usage error: the message is logged, exit code 2, no traceback.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, TypeVar

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

N = TypeVar("N")
EXIT_USAGE = 2
SLICE_S = 0.1            # longest time between two looks at the stop flag
EXECUTORS = ("single", "events")


class StopRequest:
    """Set by SIGINT/SIGTERM (or by code); the spin loops look at it between callbacks."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.signal: int | None = None
        # While True (a long constructor, e.g. planning), a signal also raises KeyboardInterrupt.
        self.interruptible = False

    def set(self, signum: int | None = None) -> None:
        self.signal = signum
        self._event.set()

    def __bool__(self) -> bool:
        return self._event.is_set()

    def wait(self, timeout: float) -> bool:
        return self._event.wait(timeout)


@contextmanager
def stop_on_signals() -> Iterator[StopRequest]:
    """SIGINT and SIGTERM set the returned flag instead of raising; handlers restored after."""
    stop = StopRequest()

    def handler(signum: int, _frame: FrameType | None) -> None:
        stop.set(signum)
        if stop.interruptible:
            raise KeyboardInterrupt

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def init(args: list[str] | None = None) -> None:
    """``rclpy.init`` without rclpy's signal handlers (see the module docstring)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


def make_executor(kind: str = "single") -> Executor:
    """``single``: rclpy's SingleThreadedExecutor; ``events``: rclpy.experimental's
    EventsExecutor (C++ event queue, several times the round trips per second)."""
    if kind == "single":
        return SingleThreadedExecutor()
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    raise ValueError(f"executor must be one of {EXECUTORS} (got {kind!r})")


def spin_until(executor: Executor, stop: StopRequest,
               done: Callable[[], bool] | None = None) -> None:
    """Spin in slices until ``stop`` is set, ``done()`` is true or the context shuts down."""
    ok = executor.context.ok
    while not stop and ok() and not (done is not None and done()):
        executor.spin_once(timeout_sec=SLICE_S)


def run_node(make_node: Callable[[], N], args: list[str] | None, name: str, *,
             done: Callable[[N], bool] | None = None,
             on_exit: Callable[[N], None] | None = None,
             executor: str = "single",
             usage_errors: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError),
             ) -> int:
    """Run one node until SIGINT/SIGTERM or ``done(node)``; returns the process exit code.

    ``on_exit(node)`` runs before the node is destroyed, after a signal too.
    """
    with stop_on_signals() as stop:
        init(args)
        try:
            stop.interruptible = True
            try:
                node = make_node()
            except usage_errors as exc:
                rclpy.logging.get_logger(name).error(str(exc))
                return EXIT_USAGE
            except KeyboardInterrupt:
                return 0
            finally:
                stop.interruptible = False
            ros_node: Any = node
            ex = make_executor(executor)
            ex.add_node(ros_node)
            try:
                spin_until(ex, stop, None if done is None else (lambda: done(node)))
            except ExternalShutdownException:
                pass
            finally:
                if on_exit is not None:
                    on_exit(node)
                ex.remove_node(ros_node)
                ex.shutdown(timeout_sec=1.0)
                ros_node.destroy_node()
        finally:
            rclpy.try_shutdown()
    return 0
