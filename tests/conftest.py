"""Fixtures of the cross-process tests: node processes started as ``ros2 run`` starts them."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from arm_tools.launch import node_command


class Nodes:
    """Node processes of one test (own process groups, logs in files), stopped at the end."""

    def __init__(self, env: dict[str, str], logs: Path) -> None:
        self.env, self.logs = env, logs
        self.procs: dict[str, subprocess.Popen[str]] = {}
        logs.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, package: str, executable: str, *params: str) -> None:
        """``package executable --ros-args -p P...``, output in ``logs/<name>.log``."""
        args = ["--ros-args", *[a for p in params for a in ("-p", p)]] if params else []
        with open(self.logs / f"{name}.log", "a") as log:   # the child keeps its own handle
            self.procs[name] = subprocess.Popen(
                node_command(package, executable, args), env=self.env, stdout=log,
                stderr=subprocess.STDOUT, text=True, start_new_session=True)

    def kill(self, name: str) -> None:
        proc = self.procs[name]
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)

    def log(self, name: str) -> str:
        return (self.logs / f"{name}.log").read_text()

    def wait_for_log(self, name: str, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while text not in self.log(name):
            proc = self.procs[name]
            if proc.poll() is not None:
                raise AssertionError(f"{name} exited ({proc.returncode}):\n{self.log(name)}")
            if time.monotonic() > deadline:
                raise AssertionError(f"no {text!r} from {name} in {timeout} s:\n"
                                     f"{self.log(name)}")
            time.sleep(0.05)

    def stop(self) -> dict[str, int]:
        """SIGINT to every node (SIGKILL after 10 s); exit codes by name."""
        for proc in self.procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        deadline = time.monotonic() + 10
        codes = {}
        for name, proc in self.procs.items():
            try:
                codes[name] = proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                codes[name] = proc.wait(5)
        return codes


@pytest.fixture
def nodes(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Nodes]:
    group = Nodes(ros_env, tmp_path / "logs")
    try:
        yield group
    finally:
        group.stop()
