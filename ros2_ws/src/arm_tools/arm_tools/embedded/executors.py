"""Futures, callback groups and executors with rclpy's behaviour.

An executor blocks on its context's DDS waitset (readers' read conditions plus a guard
condition), then runs what is ready: subscription callbacks, service callbacks, client replies
and due timers. Waits are capped at 100 ms so that a signal delivered to the main thread is
handled promptly (the C wait does not return on signals).

Differences from rclpy: ``spin_once`` runs everything that is ready, not exactly one callback;
client replies complete their futures in the executor's own thread, outside callback groups,
so ``client.call()`` from a callback of a ``MultiThreadedExecutor`` never deadlocks; future done
callbacks run in the thread that completes the future.
"""

from __future__ import annotations

import os
import threading
import time
import weakref
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any, Protocol

from arm_tools.embedded.context import Context, get_default_context
from arm_tools.errors import ExternalShutdownException

if TYPE_CHECKING:
    from arm_tools.embedded.node import Node

_MAX_WAIT_NS = 100_000_000
_local = threading.local()


def in_executor_thread() -> bool:
    """Whether the calling thread is running an executor's dispatch loop."""
    return bool(getattr(_local, "depth", 0))


class Future:
    """``rclpy.task.Future``."""

    def __init__(self, *, executor: Any = None) -> None:
        self._done = False
        self._event: threading.Event | None = None  # only for threads that block in wait()
        self._result: Any = None
        self._exception: BaseException | None = None
        self._cancelled = False
        self._callbacks: list[Callable[[Future], None]] = []
        self._lock = threading.Lock()

    def done(self) -> bool:
        return self._done

    def cancelled(self) -> bool:
        return self._cancelled

    def cancel(self) -> None:
        if not self._done:
            self._cancelled = True
            self._finish()

    def result(self) -> Any:
        if self._exception is not None:
            raise self._exception
        return self._result

    def exception(self) -> BaseException | None:
        return self._exception

    def set_result(self, result: Any) -> None:
        self._result = result
        self._finish()

    def set_exception(self, exception: BaseException) -> None:
        self._exception = exception
        self._finish()

    def _finish(self) -> None:
        with self._lock:
            if self._done:
                return
            self._done = True
            event = self._event
            callbacks, self._callbacks = self._callbacks, []
        if event is not None:
            event.set()
        for callback in callbacks:
            callback(self)

    def add_done_callback(self, callback: Callable[[Future], None]) -> None:
        with self._lock:
            if not self._done:
                self._callbacks.append(callback)
                return
        callback(self)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until done (embedded extra; rclpy users spin instead)."""
        with self._lock:
            if self._done:
                return True
            if self._event is None:
                self._event = threading.Event()
            event = self._event
        return event.wait(timeout)


class CallbackGroup:
    """Base of callback groups (``rclpy.callback_groups``)."""

    def can_execute(self) -> bool:
        return True

    def beginning_execution(self) -> bool:
        return True

    def ending_execution(self) -> None:
        return None


class ReentrantCallbackGroup(CallbackGroup):
    """Callbacks may run in parallel (with a MultiThreadedExecutor)."""


class MutuallyExclusiveCallbackGroup(CallbackGroup):
    """At most one callback of the group runs at a time (the node default)."""

    def __init__(self) -> None:
        self._busy = False
        self._lock = threading.Lock()

    def can_execute(self) -> bool:
        return not self._busy

    def beginning_execution(self) -> bool:
        with self._lock:
            if self._busy:
                return False
            self._busy = True
            return True

    def ending_execution(self) -> None:
        self._busy = False


class Waitable(Protocol):
    """What an executor dispatches: subscriptions, services and timers implement it."""

    callback_group: CallbackGroup
    # The read condition reported by the waitset when there is data; None for timers,
    # which the executor checks on every round.
    _cond_ref: int | None

    def _take_ready(self) -> Callable[[], None] | None:
        """Take what is ready and return the work to run, or None."""
        ...


class Executor:
    """Common dispatch loop; ``_dispatch`` decides where callbacks run."""

    def __init__(self, *, context: Context | None = None) -> None:
        self._context = context or get_default_context()
        self._nodes: list[Node] = []
        self._snapshot: tuple[Node, ...] = ()  # read without the lock by the dispatch loop
        self._lock = threading.RLock()
        self._spinning_thread: int | None = None
        self._is_shutdown = False

    @property
    def context(self) -> Context:
        return self._context

    def add_node(self, node: Node) -> bool:
        with self._lock:
            if node in self._nodes:
                return False
            self._nodes.append(node)
            self._snapshot = tuple(self._nodes)
            node.executor = self
        self._wake_other_thread()
        return True

    def remove_node(self, node: Node) -> None:
        with self._lock:
            if node in self._nodes:
                self._nodes.remove(node)
                self._snapshot = tuple(self._nodes)

    def get_nodes(self) -> list[Node]:
        with self._lock:
            return list(self._nodes)

    def wake(self) -> None:
        participant = self._context._participant
        if participant is not None:
            participant.wake()

    def _wake_other_thread(self) -> None:
        """Wake the spinning thread, if it is not the caller (which will look anyway)."""
        spinning = self._spinning_thread
        if spinning is not None and spinning != threading.get_ident():
            self.wake()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self._is_shutdown = True
        with self._lock:
            for node in self._nodes:
                if node.executor is self:
                    node.executor = None
            self._nodes = []
            self._snapshot = ()
        self.wake()
        return True

    @property
    def is_spinning(self) -> bool:
        return self._spinning_thread is not None

    # ------------------------------------------------------------------ spinning

    def spin(self) -> None:
        while self._context.ok() and not self._is_shutdown:
            self.spin_once(timeout_sec=None)
        self._check_external_shutdown()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        deadline = (
            None if timeout_sec is None or timeout_sec < 0 else time.monotonic() + timeout_sec
        )
        self._spin_some(deadline, until=None)

    def spin_until_future_complete(self, future: Future, timeout_sec: float | None = None) -> None:
        future.add_done_callback(lambda _f: self._wake_other_thread())
        deadline = (
            None if timeout_sec is None or timeout_sec < 0 else time.monotonic() + timeout_sec
        )
        while not future.done() and self._context.ok() and not self._is_shutdown:
            if deadline is not None and time.monotonic() >= deadline:
                return
            self._spin_some(deadline, until=future)
        self._check_external_shutdown()

    def spin_once_until_future_complete(
        self, future: Future, timeout_sec: float | None = None
    ) -> None:
        future.add_done_callback(lambda _f: self._wake_other_thread())
        self.spin_once(timeout_sec)

    def _check_external_shutdown(self) -> None:
        if self._context.shutdown_requested:
            self._context.try_shutdown()
            raise ExternalShutdownException("context was shut down while spinning")

    def _spin_some(self, deadline: float | None, until: Future | None) -> None:
        """Wait until work is ready (or ``deadline``), run it; returns after one round of work."""
        self._spinning_thread = threading.get_ident()
        _local.depth = getattr(_local, "depth", 0) + 1
        try:
            triggered = self._wait(0)  # what is ready right now
            while True:
                if self._context.shutdown_requested:
                    self._check_external_shutdown()
                if not self._context.ok() or self._is_shutdown:
                    return
                if self._run_ready(triggered):
                    return
                if until is not None and until.done():
                    return
                now = time.monotonic()
                if deadline is not None and now >= deadline:
                    return
                wait_ns = self._next_timer_wait_ns()
                if deadline is not None:
                    left = int((deadline - now) * 1e9)
                    wait_ns = left if wait_ns < 0 else min(wait_ns, left)
                wait_ns = _MAX_WAIT_NS if wait_ns < 0 else min(wait_ns, _MAX_WAIT_NS)
                triggered = self._wait(wait_ns)
        finally:
            _local.depth -= 1
            self._spinning_thread = None

    def _wait(self, wait_ns: int) -> set[int]:
        """Block on the waitset; the read conditions that triggered."""
        participant = self._context._participant
        if participant is None:
            return set()
        return participant.wait(max(0, wait_ns))

    def _next_timer_wait_ns(self) -> int:
        """Nanoseconds to the earliest wall-clock timer; -1 if none (sim time wakes by /clock)."""
        best = -1
        for node in self._snapshot:
            for timer in node._timers:
                left = timer._wall_wait_ns()
                if left >= 0 and (best < 0 or left < best):
                    best = left
        return best

    def _run_ready(self, triggered: set[int]) -> bool:
        """Dispatch the work of triggered readers and due timers; whether anything ran."""
        ran = False
        for node in self._snapshot:
            # Replies complete futures directly: cheap, and never blocked by a busy group.
            for client in node._clients:
                if client._reply_ref in triggered and client._take_replies():
                    ran = True
            for entity in node._waitable_list:
                ref = entity._cond_ref
                if ref is not None and ref not in triggered:
                    continue  # a reader with nothing to take (timers have no condition)
                group = entity.callback_group
                if not group.can_execute():
                    continue
                work = entity._take_ready()
                if work is None:
                    continue
                ran = True
                self._dispatch(group, work)
        return ran

    def _dispatch(self, group: CallbackGroup, work: Callable[[], None]) -> None:
        raise NotImplementedError


class SingleThreadedExecutor(Executor):
    """Runs every callback in the spinning thread."""

    def _dispatch(self, group: CallbackGroup, work: Callable[[], None]) -> None:
        work()


class MultiThreadedExecutor(Executor):
    """Runs callbacks on a thread pool, honouring callback groups."""

    def __init__(self, num_threads: int | None = None, *, context: Context | None = None) -> None:
        super().__init__(context=context)
        self._threads = num_threads or max(2, os.cpu_count() or 2)
        self._pool = ThreadPoolExecutor(max_workers=self._threads)
        self._idle = threading.Condition()
        self._errors: list[BaseException] = []

    def _dispatch(self, group: CallbackGroup, work: Callable[[], None]) -> None:
        if not group.beginning_execution():
            return
        self._pool.submit(self._run, group, work)

    def _run(self, group: CallbackGroup, work: Callable[[], None]) -> None:
        try:
            work()
        except BaseException as exc:
            self._errors.append(exc)
        finally:
            group.ending_execution()
            self.wake()

    def _spin_some(self, deadline: float | None, until: Future | None) -> None:
        super()._spin_some(deadline, until)
        if self._errors:
            raise self._errors.pop(0)

    def _wait(self, wait_ns: int) -> set[int]:
        # With a busy group the read condition stays triggered; do not spin on it.
        if any(
            not e.callback_group.can_execute() for n in self.get_nodes() for e in n._waitables()
        ):
            time.sleep(min(wait_ns, 1_000_000) / 1e9)
            return super()._wait(0)
        return super()._wait(wait_ns)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        super().shutdown(timeout_sec)
        self._pool.shutdown(wait=timeout_sec is None or timeout_sec > 0)
        return True


_global_executors: weakref.WeakKeyDictionary[Context, SingleThreadedExecutor] = (
    weakref.WeakKeyDictionary()
)


def get_global_executor(context: Context | None = None) -> SingleThreadedExecutor:
    """The executor ``rclpy.spin*`` use (one per context; rclpy has one for the default)."""
    ctx = context or get_default_context()
    executor = _global_executors.get(ctx)
    if executor is None:
        executor = _global_executors[ctx] = SingleThreadedExecutor(context=ctx)
    return executor


def _with_node(node: Node, executor: Executor | None, action: Callable[[Executor], None]) -> None:
    chosen = executor or get_global_executor(node.context)
    added = chosen.add_node(node)
    try:
        action(chosen)
    finally:
        if added:
            chosen.remove_node(node)


def spin(node: Node, executor: Executor | None = None) -> None:
    """``rclpy.spin``."""
    _with_node(node, executor, lambda e: e.spin())


def spin_once(
    node: Node, *, executor: Executor | None = None, timeout_sec: float | None = None
) -> None:
    """``rclpy.spin_once``."""
    _with_node(node, executor, lambda e: e.spin_once(timeout_sec=timeout_sec))


def spin_until_future_complete(
    node: Node, future: Future, executor: Executor | None = None, timeout_sec: float | None = None
) -> None:
    """``rclpy.spin_until_future_complete``."""
    _with_node(node, executor, lambda e: e.spin_until_future_complete(future, timeout_sec))
