"""Bad input is refused before anything slow starts (issue 21 item 7).

``armctl episode --controller torque_limited --x0 3.14,0,0.39`` planned for 18 s before it
rejected x0, and without ``--torque-limit`` it planned silently into ~/.cache. Every case here
runs with an empty plan cache (``XDG_CACHE_HOME`` in the test's directory): a bad option is
``armctl: error`` with exit 2 and nothing is planned or cached; a plan that must be made is
announced first (that it starts, how long it may take, where it will be cached).
"""

from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]
NO_LIMIT = ["--controller", "torque_limited", "--duration", "0.1", "--no-plots"]


@pytest.fixture
def cold_env(ros_env: dict[str, str], tmp_path: Path) -> dict[str, str]:
    return {**ros_env, "XDG_CACHE_HOME": str(tmp_path / "cache")}


@pytest.mark.parametrize("args, message", [
    (["--x0", "3.14,0,0.39"], "--x0"),
    (["--x0", "3.14,0,0.39,0,0,nan"], "--x0"),
    (["--duration", "-1"], "duration"),
    (["--dt", "0"], "dt"),
    (["--control-dt", "0.0015"], "control"),
    (["--record-every", "0"], "record"),
    (["--status-rate", "0"], "status"),
    (["--set", "max_rate=-1"], "max_rate"),
    (["--set", "no_such=1"], "no_such"),
])
def test_episode_refuses_bad_input_before_it_plans(cold_env: dict[str, str], tmp_path: Path,
                                                   args: list[str], message: str) -> None:
    out = tmp_path / "out"
    result = subprocess.run([*ARMCTL, "episode", *NO_LIMIT, *args, "--out", str(out)],
                            env=cold_env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr.startswith("armctl: error:") and message in result.stderr, \
        result.stderr
    assert "planning" not in result.stderr, result.stderr
    assert not (tmp_path / "cache").exists() and not out.exists()


def test_a_plan_is_announced_before_it_starts(cold_env: dict[str, str], tmp_path: Path) -> None:
    """No --torque-limit: no stored plan fits, so one is planned; it is said first, with how
    long it may take and where it goes. Stopped there (the plan itself takes a minute)."""
    proc = subprocess.Popen([*ARMCTL, "episode", *NO_LIMIT, "--out", str(tmp_path / "out")],
                            env=cold_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    assert proc.stderr is not None
    said = ""
    try:
        deadline = time.monotonic() + 120
        with selectors.DefaultSelector() as selector:
            selector.register(proc.stderr, selectors.EVENT_READ)
            while "planning one now" not in said and time.monotonic() < deadline:
                if selector.select(timeout=1.0):
                    line = proc.stderr.readline()
                    if not line:
                        break
                    said += line
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        proc.wait(30)
    notice = next(line for line in said.splitlines() if "planning one now" in line)
    assert notice.startswith("torque_limited: no stored swing-up plan for lai2011_table1")
    assert "usually 10-60 s here" in notice
    assert str(tmp_path / "cache" / "arm_controller" / "plans" / "plan-") in notice
