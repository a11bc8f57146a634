"""Process context: ``init``/``shutdown``/``ok``, global ``--ros-args``, signal handling.

One DDS participant per context (as rmw_cyclonedds does since Galactic), shared by its nodes.
SIGINT and SIGTERM mark every context for shutdown and wake its executors; a spinning executor
then shuts the context down and raises ``ExternalShutdownException`` (SIGTERM) or lets the
``KeyboardInterrupt`` of the default SIGINT handler propagate, as rclpy does.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from arm_tools.embedded import logs
from arm_tools.embedded.arguments import RosArgs, parse_ros_args
from arm_tools.embedded.dds import Participant, domain_id_from_env
from arm_tools.errors import NotInitializedException, ParamsFileError, RosArgsError

if TYPE_CHECKING:
    from arm_tools.embedded.node import Node


class Context:
    """``rclpy.context.Context``."""

    def __init__(self) -> None:
        self._ok = False
        self._shutdown_requested = False
        self._lock = threading.RLock()
        self.ros_args = RosArgs()
        self.argv: list[str] = []
        self.domain_id = 0
        self._participant: Participant | None = None
        self._nodes: weakref.WeakSet[Node] = weakref.WeakSet()
        self._on_shutdown: list[Callable[[], None]] = []

    def init(self, args: list[str] | None = None, *, domain_id: int | None = None) -> None:
        with self._lock:
            if self._ok:
                raise RuntimeError("Context.init() must only be called once")
            argv = list(sys.argv if args is None else args)
            self.ros_args = parse_ros_args(argv)
            logs.set_logger_levels(self.ros_args.log_levels)
            self.argv = argv
            self.domain_id = domain_id_from_env() if domain_id is None else int(domain_id)
            self._participant = Participant(self.domain_id)
            self._ok = True
            self._shutdown_requested = False

    @property
    def participant(self) -> Participant:
        if self._participant is None or not self._ok:
            raise NotInitializedException("rclpy.init() has not been called (or shutdown already)")
        return self._participant

    def ok(self) -> bool:
        return self._ok and not self._shutdown_requested

    def request_shutdown(self) -> None:
        """Signal-safe: mark for shutdown and wake executors (they finish the job)."""
        self._shutdown_requested = True
        participant = self._participant
        if participant is not None:
            participant.wake()

    @property
    def shutdown_requested(self) -> bool:
        return self._shutdown_requested

    def shutdown(self) -> None:
        with self._lock:
            if not self._ok:
                raise RuntimeError("Context must be initialized before it can be shutdown")
            self._finish_shutdown()

    def try_shutdown(self) -> None:
        with self._lock:
            if self._ok:
                self._finish_shutdown()

    def _finish_shutdown(self) -> None:
        for node in list(self._nodes):
            node.destroy_node()
        self._ok = False
        participant, self._participant = self._participant, None
        if participant is not None:
            participant.wake()
            participant.close()
        for callback in self._on_shutdown:
            callback()

    def on_shutdown(self, callback: Callable[[], None]) -> None:
        self._on_shutdown.append(callback)

    def _add_node(self, node: Node) -> None:
        self._nodes.add(node)

    def _remove_node(self, node: Node) -> None:
        self._nodes.discard(node)


_default_context = Context()
_all_contexts: weakref.WeakSet[Context] = weakref.WeakSet()
_handlers_installed = False
_previous: dict[int, Any] = {}


def get_default_context() -> Context:
    return _default_context


def _handle_signal(signum: int, frame: Any) -> None:
    for context in list(_all_contexts):
        context.request_shutdown()
    previous = _previous.get(signum)
    if signum == signal.SIGINT and callable(previous):
        previous(signum, frame)  # default_int_handler raises KeyboardInterrupt, like rclpy


_atexit_installed = False


def _shutdown_all() -> None:
    for context in list(_all_contexts):
        context.try_shutdown()


def _install_atexit() -> None:
    """Delete DDS entities before interpreter teardown (late __del__ calls can hang)."""
    global _atexit_installed
    if not _atexit_installed:
        import atexit

        atexit.register(_shutdown_all)
        _atexit_installed = True


def install_signal_handlers() -> None:
    """SIGINT and SIGTERM handlers (only from the main thread; a no-op elsewhere)."""
    global _handlers_installed
    if _handlers_installed or threading.current_thread() is not threading.main_thread():
        return
    for signum in (signal.SIGINT, signal.SIGTERM):
        _previous[signum] = signal.getsignal(signum)
        signal.signal(signum, _handle_signal)
    _handlers_installed = True


def init(
    *,
    args: list[str] | None = None,
    context: Context | None = None,
    domain_id: int | None = None,
    signal_handler_options: Any = None,
) -> None:
    """``rclpy.init``: parse the ``--ros-args`` of ``args`` (``sys.argv``), create participant."""
    ctx = context or _default_context
    try:
        ctx.init(args, domain_id=domain_id)
    except (RosArgsError, ParamsFileError) as exc:
        if args is not None:
            raise
        # The command line of a node process: a usage error, reported like armctl's (exit 2).
        prog = os.path.basename(sys.argv[0]) if sys.argv else "node"
        print(f"{prog}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    _all_contexts.add(ctx)
    _install_atexit()
    if signal_handler_options is None or bool(signal_handler_options):
        install_signal_handlers()


def shutdown(*, context: Context | None = None, uninstall_handlers: bool | None = None) -> None:
    (context or _default_context).shutdown()


def try_shutdown(*, context: Context | None = None, uninstall_handlers: bool | None = None) -> None:
    (context or _default_context).try_shutdown()


def ok(*, context: Context | None = None) -> bool:
    return (context or _default_context).ok()
