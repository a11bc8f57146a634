"""Progress in a log (issue 21 item 11): a verb's bar written to a pipe or file is a few whole
short lines, not one line of carriage-return redraws (10 kB seen for one plan)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]


def test_a_sweeps_progress_in_a_pipe_is_whole_lines(ros_env: dict[str, str],
                                                    tmp_path: Path) -> None:
    result = subprocess.run([*ARMCTL, "sweep", "--controller", "lai2011", "--points", "2",
                             "--duration", "2", "--out", str(tmp_path / "sweep")],
                            env=ros_env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    bar = [line for line in result.stderr.splitlines() if line.startswith("sweep lai2011")]
    assert "\r" not in result.stderr, result.stderr[:500]
    assert len(bar) >= 2 and all(len(line) <= 100 for line in bar), bar
    assert "100%" in bar[-1] and "2000/2000" in bar[-1], bar[-1]


def test_episode_times_print_at_the_step_resolution(ros_env: dict[str, str],
                                                    tmp_path: Path) -> None:
    """`armctl episode` printed "pumping": 3.2950000000000004 (a stamp times 1e-9)."""
    result = subprocess.run([*ARMCTL, "episode", "--controller", "torque_limited",
                             "--torque-limit", "30,40", "--duration", "4", "--no-plots",
                             "--out", str(tmp_path / "ep")],
                            env=ros_env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert '"pumping": 3.295,' in result.stdout, result.stdout
    summary = (tmp_path / "ep" / "summary.json").read_text()
    assert '"duration_s": 4.0' in summary or '"duration_s": 3.999' in summary, summary[-800:]
    assert "3.2950000000000004" not in summary
