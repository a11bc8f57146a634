"""Fixtures: a private DDS domain per test on the shipped loopback config, process helpers."""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from arm_tools.embedded.dds import loopback_config_path

NODES = Path(__file__).parent / "nodes"
_counter = itertools.count()


def _domain_id() -> int:
    # Distinct per process and per test so parallel runs do not cross-talk (0..232 valid).
    return 1 + (os.getpid() * 31 + next(_counter) * 7) % 230


@pytest.fixture
def dds_env(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """Environment for this test's processes: own ROS_DOMAIN_ID, loopback config, embedded."""
    domain = str(_domain_id())
    uri = loopback_config_path().as_uri()
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    monkeypatch.setenv("CYCLONEDDS_URI", uri)
    monkeypatch.setenv("ARM_RUNTIME", "embedded")
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=domain, CYCLONEDDS_URI=uri, ARM_RUNTIME="embedded", PYTHONUNBUFFERED="1"
    )
    return env


class Proc:
    """A child process in its own process group, read line by line as JSON."""

    def __init__(self, argv: list[str], env: dict[str, str]) -> None:
        self.popen = subprocess.Popen(
            argv,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )

    def read_json(self, timeout: float = 10.0, want: str | None = None) -> dict[str, Any]:
        """Next JSON line on stdout (with key ``want`` if given)."""
        import selectors

        deadline = time.monotonic() + timeout
        assert self.popen.stdout is not None
        selector = selectors.DefaultSelector()
        selector.register(self.popen.stdout, selectors.EVENT_READ)
        try:
            while time.monotonic() < deadline:
                if not selector.select(timeout=max(0.0, deadline - time.monotonic())):
                    break
                line = self.popen.stdout.readline()
                if not line:
                    break
                try:
                    data = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if want is None or want in data:
                    return dict(data)
        finally:
            selector.close()
        raise AssertionError(
            f"no JSON line{f' with {want!r}' if want else ''} in {timeout} s; "
            f"stderr: {self.stderr_text()}"
        )

    def stderr_text(self) -> str:
        if self.popen.poll() is None:
            return "(still running)"
        assert self.popen.stderr is not None
        return self.popen.stderr.read()

    def signal(self, signum: int) -> None:
        self.popen.send_signal(signum)

    def wait(self, timeout: float) -> int:
        return self.popen.wait(timeout=timeout)

    def kill(self) -> None:
        if self.popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.popen.pid, signal.SIGKILL)
            self.popen.wait(timeout=5)


@pytest.fixture
def spawn(dds_env: dict[str, str]) -> Iterator[Any]:
    """``spawn(argv)`` starts a process in the test's domain; all are killed at the end."""
    procs: list[Proc] = []

    def start(argv: list[str]) -> Proc:
        proc = Proc(argv, dds_env)
        procs.append(proc)
        return proc

    try:
        yield start
    finally:
        for proc in procs:
            proc.kill()


def _probe(role: str, *ros_args: str) -> list[str]:
    argv = [sys.executable, str(NODES / "probe.py"), role]
    return [*argv, "--ros-args", *ros_args] if ros_args else argv


def _armctl(*args: str) -> list[str]:
    return [sys.executable, "-m", "arm_tools.cli", *args]


@pytest.fixture
def probe() -> Any:
    """``probe(role, *ros_args)``: argv of the test node (see nodes/probe.py)."""
    return _probe


@pytest.fixture
def armctl() -> Any:
    """``armctl(*args)``: argv of the CLI."""
    return _armctl
