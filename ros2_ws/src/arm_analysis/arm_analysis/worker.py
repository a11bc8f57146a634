"""A time budget on the analysis of one query: it runs in a child process that is killed when
the budget is spent.

The symbolic work (sympy differentiation, ``lambdify`` with common subexpressions) runs inside
single library calls that take seconds to minutes for larger arms (a 4-link arm with two passive
joints: ~17 s cold) and cannot be interrupted from Python, so a budget checked between bracket
evaluations would not bound it. :class:`QueryWorker` keeps one child
(:func:`serve`) that holds arm_analysis's caches across queries; a query
that overruns its budget gets :class:`BudgetExceededError`, the child is killed and a fresh one
started (its caches start cold). The budget counts from the moment the query is sent to a
ready child, so the child's own start-up (imports, ~1.5 s) is not charged to a query.

The child ignores SIGINT (a terminal's Ctrl-C reaches the whole process group; the parent
decides when it ends), exits when its pipe closes, and exits when its parent is gone.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from typing import Any

from .errors import AnalysisError
from .remote import LimitError, PreparedQuery

STARTUP_TIMEOUT_S = 60.0
_PARENT_POLL_S = 0.5
# SIGINT is ignored before anything is imported, so a Ctrl-C never prints a traceback here.
_CHILD = ("import signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
          "from arm_analysis.worker import serve; "
          "sys.exit(serve(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])))")


class BudgetExceededError(LimitError):
    """The analysis did not finish within ``symbolic_budget_s``."""


class WorkerError(AnalysisError):
    """The analysis process died or did not start; the request was not answered."""


class QueryWorker:
    """One analysis child process; :meth:`answer` runs a query in it under a time budget."""

    def __init__(self, startup_timeout_s: float = STARTUP_TIMEOUT_S) -> None:
        self.startup_timeout_s = startup_timeout_s
        self._lock = threading.Lock()
        self._proc: subprocess.Popen[bytes] | None = None
        self._send: Connection | None = None
        self._recv: Connection | None = None
        self._ready = False
        self.restarts = 0

    def start(self) -> None:
        """Start the child unless it runs (non-blocking: it imports while the caller goes on)."""
        if self._proc is not None and self._proc.poll() is None:
            return
        self._discard()
        to_child_r, to_child_w = os.pipe()
        from_child_r, from_child_w = os.pipe()
        env = dict(os.environ)
        # The parent's import path, so the child finds the same arm_analysis (as spawn does).
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", _CHILD, str(to_child_r), str(from_child_w),
                 str(os.getpid())],
                pass_fds=(to_child_r, from_child_w), env=env, stdin=subprocess.DEVNULL)
        finally:
            os.close(to_child_r)
            os.close(from_child_w)
        self._send = Connection(to_child_w, readable=False)
        self._recv = Connection(from_child_r, writable=False)
        self._ready = False

    def _discard(self) -> None:
        for conn in (self._send, self._recv):
            if conn is not None:
                conn.close()
        self._send = self._recv = None
        if self._proc is not None:
            if self._proc.poll() is None:
                self._proc.kill()
            self._proc.wait()
            self._proc = None
        self._ready = False

    def _restart(self) -> None:
        self._discard()
        self.restarts += 1
        self.start()

    def _wait_ready(self) -> None:
        if self._ready:
            return
        assert self._recv is not None
        try:
            if not self._recv.poll(self.startup_timeout_s):
                self._restart()
                raise WorkerError(f"the analysis process did not start within "
                                  f"{self.startup_timeout_s} s; try again")
            self._recv.recv()   # the child's "ready"
        except (EOFError, OSError):
            code = self._proc.poll() if self._proc is not None else None
            self._restart()
            raise WorkerError(f"the analysis process exited at start-up (code {code}); "
                              "try again") from None
        self._ready = True

    def answer(self, query: PreparedQuery, budget_s: float) -> dict[str, Any]:
        """The response fields of ``answer_query(**query.arguments())``, success or error,
        computed in the child; BudgetExceededError after ``budget_s`` seconds of analysis."""
        with self._lock:
            self.start()
            self._wait_ready()
            assert self._send is not None and self._recv is not None
            start = time.monotonic()
            try:
                self._send.send(query.arguments())
                if self._recv.poll(budget_s):
                    fields: dict[str, Any] = self._recv.recv()
                    return fields
            except (EOFError, OSError):
                code = self._proc.poll() if self._proc is not None else None
                self._restart()
                raise WorkerError(f"the analysis process died during the request (code "
                                  f"{code}); the request was not answered") from None
            self._restart()   # kill it: that is what bounds the work
            raise BudgetExceededError(
                "symbolic_budget_s", budget_s,
                f"symbolic_budget_s: the analysis of model {query.name!r} did not finish "
                f"within the budget of {budget_s:g} s (stopped after "
                f"{time.monotonic() - start:.1f} s; node parameter symbolic_budget_s)")

    def close(self) -> None:
        with self._lock:
            self._discard()


def _watch_parent(parent: int) -> None:
    # A SIGKILLed parent closes no pipe this child is blocked on while it computes.
    while True:
        if os.getppid() != parent:
            os._exit(0)
        time.sleep(_PARENT_POLL_S)


def serve(read_fd: int, write_fd: int, parent: int) -> int:
    """The child's loop: answer each query sent on ``read_fd`` on ``write_fd``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    inbox, outbox = Connection(read_fd, writable=False), Connection(write_fd, readable=False)
    from .answer import answer_query
    from .fields import error_response_fields

    try:
        outbox.send("ready")
        while True:
            arguments = inbox.recv()
            try:
                fields = answer_query(**arguments).to_response_fields()
            except Exception as exc:  # every error is an answer; the child lives on
                fields = error_response_fields(exc)
            outbox.send(fields)
    except (EOFError, OSError):   # the parent closed the pipe or is gone
        return 0
