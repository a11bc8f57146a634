"""A small launcher: each node its own process (and process group), stopped cleanly.

For the bringup package's ``armctl launch``::

    from arm_tools.launch import ProcessGroup, node_command

    with ProcessGroup() as group:
        group.start("sim", node_command("arm_sim", "sim_node", ["--ros-args", "-p", "x:=1"]))
        group.start("swingup", node_command("arm_controller", "swingup"))
        group.wait_any()          # returns the name of the first process that exits
    # leaving the block stops the rest: SIGINT, then SIGTERM, then SIGKILL (whole groups)

Every child runs in a new session, so signals reach its own children too and nothing is left
behind; ``stop_all`` returns the exit codes by name. Children get
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the environment already sets a range: Fast
DDS's default discovery would multicast out of every interface.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path
from types import TracebackType
from typing import IO, Any

DISCOVERY_RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"


def local_discovery(env: Mapping[str, str]) -> dict[str, str]:
    """A copy of ``env`` with discovery on this machine unless it names a range itself.

    An empty value counts as unset: rcl then falls back to its default (the subnet).
    """
    out = dict(env)
    if not out.get(DISCOVERY_RANGE):
        out[DISCOVERY_RANGE] = "LOCALHOST"
    return out


def find_executable(package: str, executable: str) -> Path | None:
    """``<prefix>/lib/<package>/<executable>`` on ``AMENT_PREFIX_PATH`` (``ros2 run``'s rule)."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        path = Path(prefix) / "lib" / package / executable
        if path.is_file() and os.access(path, os.X_OK):
            return path
    return None


def _entry_point_command(package: str, executable: str, args: Sequence[str]) -> list[str]:
    """A fresh interpreter running the package's console script (no colcon install)."""
    try:
        found = {ep.name: ep.value for ep in distribution(package).entry_points
                 if ep.group == "console_scripts"}
    except PackageNotFoundError as exc:
        raise ValueError(f"package {package!r} not found (not on AMENT_PREFIX_PATH, not "
                         f"installed in {sys.executable})") from exc
    if executable not in found:
        raise ValueError(f"no executable {executable!r} in package {package!r} (executables: "
                         f"{', '.join(sorted(found)) or 'none'})")
    module, _, attr = found[executable].partition(":")
    call = "".join(f".{part}" for part in attr.split(".") if part)
    code = (f"import sys, importlib; sys.argv[0] = {executable!r}; "
            f"sys.exit(importlib.import_module({module.strip()!r}){call}())")
    return [sys.executable, "-c", code, *args]


def node_command(package: str, executable: str, args: Sequence[str] = ()) -> list[str]:
    """argv that runs a package's executable: the ``ros2 run`` layout when installed (colcon,
    apt), else the package's console script in this interpreter."""
    path = find_executable(package, executable)
    if path is not None:
        return [str(path), *args]
    return _entry_point_command(package, executable, args)


class ProcessGroup:
    """Processes started by name; ``stop_all`` ends them and their children."""

    def __init__(
        self,
        env: Mapping[str, str] | None = None,
        *,
        sigint_timeout_s: float = 5.0,
        sigterm_timeout_s: float = 3.0,
    ) -> None:
        self._env = dict(env) if env is not None else None
        self._procs: dict[str, subprocess.Popen[Any]] = {}
        self._codes: dict[str, int] = {}
        self._sigint_timeout = sigint_timeout_s
        self._sigterm_timeout = sigterm_timeout_s

    def start(
        self,
        name: str,
        argv: Sequence[str],
        *,
        env: Mapping[str, str] | None = None,
        stdout: int | IO[Any] | None = None,
        stderr: int | IO[Any] | None = None,
        cwd: str | os.PathLike[str] | None = None,
    ) -> subprocess.Popen[Any]:
        """Start ``argv`` as ``name`` (names are unique) in its own process group."""
        if name in self._procs:
            raise ValueError(f"a process named {name!r} was already started")
        child_env = dict(self._env if self._env is not None else os.environ)
        if env:
            child_env.update(env)
        child_env = local_discovery(child_env)
        proc = subprocess.Popen(
            list(argv),
            env=child_env,
            stdout=stdout,
            stderr=stderr,
            cwd=cwd,
            start_new_session=True,
            text=True,
        )
        self._procs[name] = proc
        return proc

    def running(self) -> list[str]:
        return sorted(n for n, p in self._procs.items() if p.poll() is None)

    def returncodes(self) -> dict[str, int | None]:
        return {n: p.poll() for n, p in self._procs.items()}

    def wait_any(self, timeout_s: float | None = None, poll_s: float = 0.05) -> str | None:
        """Name of the first process to exit (None on timeout)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while deadline is None or time.monotonic() < deadline:
            for name, proc in self._procs.items():
                if proc.poll() is not None:
                    return name
            time.sleep(poll_s)
        return None

    def wait_all(self, timeout_s: float | None = None) -> bool:
        """Whether every process exited within ``timeout_s``."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        for proc in self._procs.values():
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                proc.wait(timeout=left)
            except subprocess.TimeoutExpired:
                return False
        return True

    def _signal_all(self, signum: int) -> None:
        for proc in self._procs.values():
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signum)

    def stop_all(self) -> dict[str, int]:
        """SIGINT every group, then SIGTERM, then SIGKILL; exit codes by name."""
        for signum, timeout in (
            (signal.SIGINT, self._sigint_timeout),
            (signal.SIGTERM, self._sigterm_timeout),
            (signal.SIGKILL, 5.0),
        ):
            if not self.running():
                break
            self._signal_all(signum)
            self.wait_all(timeout)
        for name, proc in self._procs.items():
            # Reap and kill whatever a node left in its group (grandchildren).
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGKILL)
            code = proc.wait()
            self._codes[name] = code
        return dict(self._codes)

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop_all()
