"""SIGINT or SIGTERM at any moment ends every node with exit code 0 and nothing on stderr that
looks like a crash: while the executable imports, while the node is built, while it spins.

"Any moment" starts when the node's own module is being imported. Before that (the first
~0.1-0.2 s: interpreter start-up and setuptools' console-script wrapper, the same for every
Python ROS 2 executable) Python's default actions apply, so the delays start at 0.3 s.

Each node executable is started the way ``ros2 run`` starts it (``lib/<pkg>/<exe>`` on
AMENT_PREFIX_PATH) and signalled after delays spread over its whole life; a few processes run
at once so the test stays short on a small machine.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from arm_tools.launch import node_command

pytestmark = pytest.mark.ros

CRASH_MARKS = ("Traceback", "RCLError", "Failed to publish log message to rosout",
               "Segmentation fault", "terminate called")


def _delays(count: int, last_s: float) -> list[float]:
    """``count`` delays from 0.3 s to ``last_s``, denser early (imports and construction)."""
    return [0.3 + (last_s - 0.3) * (k / (count - 1)) ** 1.5 for k in range(count)]


def _signal_runs(argv: list[str], delays: list[float], env: dict[str, str], *,
                 parallel: int = 3, preexec_fn: Callable[[], None] | None = None,
                 signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM),
                 ) -> list[tuple[float, int, int, str]]:
    """(delay, signal, exit code, stderr) of one process per delay, signals alternating."""
    results: list[tuple[float, int, int, str]] = []
    pending = list(enumerate(delays))
    while pending:
        batch, pending = pending[:parallel], pending[parallel:]
        procs = []
        for k, delay in batch:
            signum = signals[k % len(signals)]
            proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True, start_new_session=True,
                                    preexec_fn=preexec_fn)
            procs.append((time.monotonic() + delay, delay, signum, proc))
        for due, _delay, signum, proc in sorted(procs, key=lambda p: p[0]):
            time.sleep(max(0.0, due - time.monotonic()))
            proc.send_signal(signum)            # the node only, as a terminal or launcher does
        for _due, delay, signum, proc in procs:
            try:
                _out, err = proc.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                _out, err = proc.communicate()
                err += "\n<did not exit within 20 s of the signal>"
            results.append((delay, int(signum), proc.returncode, err))
    return results


def _check(results: list[tuple[float, int, int, str]]) -> None:
    bad = [(delay, signal.Signals(signum).name, code, err[-1500:])
           for delay, signum, code, err in results
           if code != 0 or any(mark in err for mark in CRASH_MARKS)]
    assert not bad, "\n\n".join(f"after {d:.2f} s {s}: exit {c}\n{e}" for d, s, c, e in bad)


def test_sim_node_exits_0_on_a_signal_at_any_moment(ros_env: dict[str, str]) -> None:
    argv = node_command("arm_sim", "sim_node")
    results = _signal_runs(argv, _delays(20, 4.0), ros_env)
    _check(results)
    # The late signals reached a spinning node: its statistics line is logged on the way out.
    spun = [err for delay, _s, _c, err in results if "steps/s" in err]
    assert len(spun) >= 5, [err[-300:] for _d, _s, _c, err in results[-3:]]


@pytest.mark.parametrize("package, executable, params, last_s", [
    ("arm_controller", "swingup", ["controller:=lai2011"], 4.0),
    ("arm_analysis", "controllability_server", [], 4.0),
])
def test_nodes_exit_0_on_a_signal_at_any_moment(ros_env: dict[str, str], package: str,
                                                executable: str, params: list[str],
                                                last_s: float) -> None:
    args = ["--ros-args", *[a for p in params for a in ("-p", p)]] if params else []
    _check(_signal_runs(node_command(package, executable, args), _delays(6, last_s), ros_env))


def test_recorder_exits_0_on_a_signal_and_keeps_its_bag(ros_env: dict[str, str],
                                                        tmp_path: Path) -> None:
    delays = _delays(6, 4.0)
    results = []
    for k, delay in enumerate(delays):
        bag = tmp_path / f"bag{k}"
        argv = node_command("arm_bringup", "graph_recorder",
                            ["--ros-args", "-p", f"output:={bag}"])
        results += _signal_runs(argv, [delay], ros_env)
    _check(results)
    # Once the recorder was up, a signal still leaves a readable (empty) bag behind.
    late = tmp_path / f"bag{len(delays) - 1}"
    assert (late / "metadata.yaml").exists(), sorted(p.name for p in late.iterdir())


def test_composed_graph_exits_0_on_a_signal_at_any_moment(ros_env: dict[str, str],
                                                          tmp_path: Path) -> None:
    import yaml
    from arm_bringup.graph import params_file

    results = []
    for k, delay in enumerate(_delays(5, 6.0)):
        params = yaml.safe_load(params_file().read_text())
        params["graph_recorder"]["ros__parameters"]["output"] = str(tmp_path / f"bag{k}")
        params["swingup"]["ros__parameters"]["controller"] = "lai2011"
        path = tmp_path / f"params{k}.yaml"
        path.write_text(yaml.safe_dump(params))
        argv = node_command("arm_bringup", "graph_container",
                            ["swingup", "--ros-args", "--params-file", str(path)])
        results += _signal_runs(argv, [delay], ros_env)
    _check(results)
    assert "steps/s" in results[-1][3], results[-1][3][-500:]     # it ran in lockstep


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # as a non-interactive shell starts `cmd &`


def test_early_guard_replaces_an_inherited_sigint_ignore(ros_env: dict[str, str]) -> None:
    """A process started with SIGINT ignored still gets the early guard (rclpy and the spin
    loop stop on SIGINT whatever the start-up disposition was; the guard must agree)."""
    code = ("import signal, arm_tools.node_main; "
            "print(getattr(signal.getsignal(signal.SIGINT), '__name__', 'none'))")
    out = subprocess.run([sys.executable, "-c", code], env=ros_env, capture_output=True,
                         text=True, timeout=60, preexec_fn=_ignore_sigint)
    assert out.returncode == 0 and out.stdout.strip() == "_early_handler", out


def test_sim_node_started_with_sigint_ignored_exits_0_on_an_early_sigint(
        ros_env: dict[str, str]) -> None:
    results = _signal_runs(node_command("arm_sim", "sim_node"), [0.3, 0.6, 1.0], ros_env,
                           preexec_fn=_ignore_sigint, signals=(signal.SIGINT,))
    _check(results)
