"""The ``main()`` every node executable and armctl verb shares: init, spin, clean shutdown.

::

    def main(args: list[str] | None = None) -> int:
        return run_node(SimNode, args, "sim_node", on_exit=SimNode.on_exit)

    run_nodes([make_a, make_b], args, "graph_container", done=..., on_exit=...)  # composition

Why not ``rclpy.spin`` with rclpy's own signal handlers: those shut the context down from the
signal handler while a callback may still be running, and that callback then fails with
``RCLError: publisher's context is invalid`` or ``failed to initialize wait set`` (measured on
the Jazzy wheels). Here SIGINT and SIGTERM only set a flag; the executor is spun one callback
at a time (waiting at most ``SLICE_S``) and stops between callbacks, then ``on_exit`` runs
(the context is still valid, so its log lines reach /rosout), the node is destroyed and the
context shut down. Exit code 0.

A signal while the node is still being constructed (a controller planning its swing-up) ends
the process at once, also with exit code 0. So does one while the executable is still importing
(numpy, scipy, rclpy: about a second): importing this module makes an uncaught
``KeyboardInterrupt`` a quiet exit 0 and SIGTERM raise it, as long as nobody else handles them
(:func:`quiet_early_signals`; node modules import it before their heavy imports). Signals that
arrive while ``run_node`` starts (before its handlers are in place) end it the same way. Only the
interpreter's own start-up, before any Python code runs, keeps the default signal actions.

A node whose constructor rejects its parameters (a ``ValueError``/``FileNotFoundError`` naming
the parameter and its range) is a usage error: the message is logged, exit code 2, no traceback.

Executor: ``executor="events"`` (the default; rclpy.experimental.EventsExecutor, about four
times the lockstep round trips of the other here) or ``"single"`` (SingleThreadedExecutor);
``ARM_EXECUTOR`` overrides the default for a whole launch. Both pass tests/test_executors.py
(1 kHz wall timers, services, sim time from /clock, stopping between callbacks).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from types import FrameType, TracebackType
from typing import Any, TypeVar

from arm_tools.signals import received as _early_signal  # signals before run_node took over


def _early_handler(signum: int, _frame: FrameType | None) -> None:
    _early_signal.append(signum)
    raise KeyboardInterrupt


def _quiet_excepthook(kind: type[BaseException], exc: BaseException,
                      tb: TracebackType | None) -> None:
    # After an early signal any uncaught exception is its consequence: the KeyboardInterrupt
    # itself, or e.g. the ImportError a C extension makes of it while it initializes.
    if _early_signal or issubclass(kind, KeyboardInterrupt):
        for stream in (sys.stdout, sys.stderr):
            with suppress(OSError, ValueError):
                stream.flush()
        os._exit(0)
    sys.__excepthook__(kind, exc, tb)


def _quiet_unraisablehook(unraisable: Any) -> None:
    # The KeyboardInterrupt landed in a finalizer or import-lock callback, which swallows it;
    # run_node sees the recorded signal and returns at once.
    if _early_signal and isinstance(unraisable.exc_value, KeyboardInterrupt):
        return
    sys.__unraisablehook__(unraisable)


def quiet_early_signals() -> None:
    """SIGINT/SIGTERM before :func:`run_node` runs end the process with exit 0, no traceback.

    Both raise KeyboardInterrupt (SIGINT does anyway) and the uncaught exception that follows
    is a quiet exit. Changes nothing in a thread other than the main one or where the process
    already has its own handlers or excepthook (a test runner, an application embedding the
    node).
    """
    if threading.current_thread() is not threading.main_thread():
        return
    if sys.excepthook is sys.__excepthook__:
        sys.excepthook = _quiet_excepthook
    if sys.unraisablehook is sys.__unraisablehook__:
        sys.unraisablehook = _quiet_unraisablehook
    # An inherited SIG_IGN (a background job of a non-interactive shell) is replaced too: the
    # node's spin loop and rclpy stop on SIGINT whatever the start-up disposition was.
    if signal.getsignal(signal.SIGINT) in (signal.default_int_handler, signal.SIG_IGN):
        signal.signal(signal.SIGINT, _early_handler)
    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, signal.SIG_IGN):
        signal.signal(signal.SIGTERM, _early_handler)


quiet_early_signals()   # before rclpy: its import and the node's imports take a while

import rclpy  # noqa: E402 - after the guard above on purpose
from rclpy.context import Context  # noqa: E402
from rclpy.executors import (  # noqa: E402
    Executor,
    ExternalShutdownException,
    SingleThreadedExecutor,
)
from rclpy.signals import SignalHandlerOptions  # noqa: E402

N = TypeVar("N")
EXIT_USAGE = 2
SLICE_S = 0.1            # longest time between two looks at the stop flag
EXECUTORS = ("events", "single")
DEFAULT_EXECUTOR = "events"   # judged by tests/test_executors.py (timers, services, sim time)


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
    """SIGINT and SIGTERM set the returned flag instead of raising; handlers restored after.

    The flag starts set when a signal arrived before (``arm_tools.signals``): raised during an
    import, its KeyboardInterrupt may have been swallowed."""
    stop = StopRequest()
    if _early_signal:
        stop.set(_early_signal[-1])

    def handler(signum: int, _frame: FrameType | None) -> None:
        stop.set(signum)
        if stop.interruptible:
            # Recorded, so that a KeyboardInterrupt swallowed by a callback (numba's compiler
            # calls back through ctypes while a node is built) is not reported as an error.
            _early_signal.append(signum)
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


def make_executor(kind: str | None = None, context: Context | None = None) -> Executor:
    """``events``: rclpy.experimental's EventsExecutor (C++ event queue, several times the
    round trips per second of the other); ``single``: rclpy's SingleThreadedExecutor.

    ``None`` means ``$ARM_EXECUTOR``, else :data:`DEFAULT_EXECUTOR`. An rclpy without the
    EventsExecutor (older than Jazzy's 7.1 line) gets the SingleThreadedExecutor.
    ``context``: rclpy's default context unless given.
    """
    kind = kind or os.environ.get("ARM_EXECUTOR") or DEFAULT_EXECUTOR
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS} (got {kind!r}; from "
                         f"ARM_EXECUTOR or the caller)")
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            return SingleThreadedExecutor(context=context)
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin_until(executor: Executor, stop: StopRequest,
               done: Callable[[], bool] | None = None) -> None:
    """Spin until ``stop`` is set, ``done()`` is true or the context shuts down.

    One callback per ``spin_once``, so the flags are looked at between any two. (The
    EventsExecutor's ``spin_until_future_complete`` would save this Python loop, but while
    events keep coming it does not return at its timeout: measured, a busy lockstep graph
    never came back to look at ``done``.)
    """
    ok = executor.context.ok
    while not stop and ok() and not (done is not None and done()):
        executor.spin_once(timeout_sec=SLICE_S)


def run_node(make_node: Callable[[], N], args: list[str] | None, name: str, *,
             done: Callable[[N], bool] | None = None,
             on_exit: Callable[[N], None] | None = None,
             executor: str | None = None,
             usage_errors: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError),
             ) -> int:
    """Run one node until SIGINT/SIGTERM or ``done(node)``; returns the process exit code.

    ``on_exit(node)`` runs before the node is destroyed, after a signal too.
    """
    return run_nodes([make_node], args, name,
                     done=None if done is None else (lambda nodes: done(nodes[0])),
                     on_exit=on_exit, executor=executor, usage_errors=usage_errors)


def run_nodes(make_nodes: Sequence[Callable[[], N]], args: list[str] | None, name: str, *,
              done: Callable[[list[N]], bool] | None = None,
              on_exit: Callable[[N], None] | None = None,
              executor: str | None = None,
              usage_errors: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError),
              ) -> int:
    """Several nodes in this process on one executor (composition), built in order, until
    SIGINT/SIGTERM or ``done(nodes)``; ``on_exit(node)`` runs for each, in reverse order,
    before any is destroyed. ``name`` is the logger of usage errors. Returns the exit code.
    """
    with stop_on_signals() as stop:
        if _early_signal:   # raised during the imports but swallowed there
            return 0
        init(args)
        nodes: list[Any] = []
        try:
            stop.interruptible = True
            try:
                for make in make_nodes:
                    nodes.append(make())
            except KeyboardInterrupt:
                return 0
            except usage_errors as exc:
                if stop:
                    return 0
                rclpy.logging.get_logger(name).error(str(exc))
                return EXIT_USAGE
            except Exception:
                if stop:   # what an interrupted C extension made of the KeyboardInterrupt
                    return 0
                raise
            finally:
                stop.interruptible = False
            ex = make_executor(executor)
            for node in nodes:
                ex.add_node(node)
            try:
                spin_until(ex, stop, None if done is None else (lambda: done(nodes)))
            except ExternalShutdownException:
                pass
            finally:
                if on_exit is not None:
                    for node in reversed(nodes):
                        on_exit(node)
                for node in nodes:
                    ex.remove_node(node)
                ex.shutdown(timeout_sec=1.0)
        finally:
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
    return 0
