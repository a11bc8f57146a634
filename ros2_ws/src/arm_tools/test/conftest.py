"""Process helpers for the armctl tests (domain and discovery come from the root conftest).

* ``spawn(argv)`` starts a process in the test's ROS domain (``ros_env``), in its own
  session; every process is killed when the test ends.
* ``run(argv, timeout=30)`` runs one to completion and returns the CompletedProcess (text).
* ``probe(role, *ros_args)`` is the argv of the plain-rclpy test node (``nodes/probe.py``),
  ``armctl(*args)`` the argv of the CLI (``python -m arm_tools.cli``).
"""

from __future__ import annotations

import contextlib
import json
import os
import selectors
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

NODES = Path(__file__).parent / "nodes"


class Proc:
    """A child process in its own session; stdout read line by line (bytes from the pipe,
    so that lines already buffered are never missed by ``select``)."""

    def __init__(self, argv: list[str], env: dict[str, str]) -> None:
        self.popen = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, start_new_session=True)
        self.lines: list[str] = []
        self._pending = b""

    def read_line(self, timeout: float = 15.0,
                  match: Callable[[str], bool] = lambda _line: True) -> str:
        """The next stdout line for which ``match`` is true (AssertionError after timeout)."""
        assert self.popen.stdout is not None
        fd = self.popen.stdout.fileno()
        deadline = time.monotonic() + timeout
        with selectors.DefaultSelector() as selector:
            selector.register(fd, selectors.EVENT_READ)
            while True:
                # Lines already read from the pipe first (select would not see them).
                while b"\n" in self._pending:
                    raw, self._pending = self._pending.split(b"\n", 1)
                    line = raw.decode() + "\n"
                    self.lines.append(line)
                    if match(line):
                        return line
                left = deadline - time.monotonic()
                if left <= 0 or not selector.select(timeout=left):
                    break
                chunk = os.read(fd, 65536)
                if not chunk:
                    break
                self._pending += chunk
        raise AssertionError(f"no matching line in {timeout} s; stdout so far: "
                             f"{''.join(self.lines)!r}; stderr: {self.stderr_text()}")

    def read_json(self, want: str, timeout: float = 15.0) -> dict[str, Any]:
        """The next JSON line on stdout that has the key ``want``."""
        def has_key(line: str) -> bool:
            try:
                return want in json.loads(line)
            except (json.JSONDecodeError, TypeError):
                return False

        return dict(json.loads(self.read_line(timeout, has_key)))

    def stderr_text(self) -> str:
        if self.popen.poll() is None:
            return "(still running)"
        assert self.popen.stderr is not None
        return self.popen.stderr.read().decode(errors="replace")

    def finish(self, timeout: float = 15.0) -> tuple[int, str, str]:
        """Wait for the exit: (code, all of stdout, stderr)."""
        out, err = self.popen.communicate(timeout=timeout)
        rest = (self._pending + out).decode(errors="replace")
        self._pending = b""
        return self.popen.returncode, "".join(self.lines) + rest, err.decode(errors="replace")

    def signal(self, signum: int) -> None:
        self.popen.send_signal(signum)

    def kill(self) -> None:
        if self.popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.popen.pid, signal.SIGKILL)
            self.popen.wait(timeout=5)
        for stream in (self.popen.stdout, self.popen.stderr):
            if stream is not None:
                stream.close()


@pytest.fixture
def spawn(ros_env: dict[str, str]) -> Iterator[Callable[[list[str]], Proc]]:
    procs: list[Proc] = []

    def start(argv: list[str]) -> Proc:
        proc = Proc(argv, ros_env)
        procs.append(proc)
        return proc

    try:
        yield start
    finally:
        for proc in procs:
            proc.kill()


@pytest.fixture
def run(ros_env: dict[str, str]) -> Callable[..., subprocess.CompletedProcess[str]]:
    def run_one(argv: list[str], timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run(argv, env=ros_env, capture_output=True, text=True,
                              timeout=timeout)

    return run_one


def _probe(role: str, *ros_args: str) -> list[str]:
    argv = [sys.executable, str(NODES / "probe.py"), role]
    return [*argv, "--ros-args", *ros_args] if ros_args else argv


def _armctl(*args: str) -> list[str]:
    return [sys.executable, "-m", "arm_tools.cli", *args]


@pytest.fixture
def probe() -> Callable[..., list[str]]:
    return _probe


@pytest.fixture
def armctl() -> Callable[..., list[str]]:
    return _armctl
