"""``armctl launch`` runs (issue 21 items 10 and 11): one exit-code rule with ``armctl
episode``, and ``--realtime`` for watching a run live.

* exit codes: 0 when the run completed and wrote its bag and summary, whether or not the arm
  balanced (``balanced`` in summary.json says); the same for ``armctl episode``;
* ``--realtime``: the sim runs on the wall clock at 1 kHz (not lockstep), the recorder still
  records every state.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]


def _armctl(env: dict[str, str], *args: str,
            timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*ARMCTL, *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_launch_and_episode_exit_0_for_a_completed_run_that_did_not_balance(
        ros_env: dict[str, str], tmp_path: Path) -> None:
    launch = _armctl(ros_env, "launch", "arm_bringup", "swingup", "--out", str(tmp_path / "l"),
                     "--no-plots", "--set", "graph_recorder.max_sim_time=2.0")
    assert launch.returncode == 0, launch.stdout + launch.stderr
    assert "recorder finished" in launch.stdout
    summary = json.loads((tmp_path / "l" / "summary.json").read_text())
    assert summary["balanced"] is False and summary["outcome"] == "recorder finished"
    episode = _armctl(ros_env, "episode", "--controller", "torque_limited", "--torque-limit",
                      "30,40", "--duration", "2", "--no-plots", "--out", str(tmp_path / "e"))
    assert episode.returncode == 0, episode.stdout + episode.stderr
    assert json.loads((tmp_path / "e" / "summary.json").read_text())["balanced"] is False


def test_realtime_launch_runs_the_sim_on_the_wall_clock(ros_env: dict[str, str],
                                                       tmp_path: Path) -> None:
    out = tmp_path / "rt"
    launch = _armctl(ros_env, "launch", "arm_bringup", "swingup", "--out", str(out),
                     "--no-plots", "--realtime", "--set", "graph_recorder.max_sim_time=3.0")
    assert launch.returncode == 0, launch.stdout + launch.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["lockstep"] is False, summary
    # Real time: about 1 s of wall time per s of sim time (lockstep runs 1.3-7x faster).
    assert 0.8 <= summary["real_time_factor"] <= 1.05, summary["real_time_factor"]
    states = summary["message_counts"]["/joint_states"]
    assert 2700 <= states <= 3001, states          # 1 kHz for 3 s (a late period may skip)
    assert (out / "logs" / "sim_node.log").read_text().split("\n")[0].endswith("real time")
