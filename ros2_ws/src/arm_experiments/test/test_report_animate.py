"""``armctl bag report --animate``: the report directory also gets arm.gif, the arm drawn from
the bag (frame count from the bag's duration, the frame size of make demo's GIF)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from arm_experiments.bag_io import read_bag
from arm_tools.cli import main
from PIL import Image


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report") / "ep"
    subprocess.run([sys.executable, "-m", "arm_tools.cli", "episode", "--duration", "2",
                    "--out", str(out), "--no-plots"], check=True, capture_output=True,
                   timeout=180)
    return out / "bag"


def test_report_animate_writes_the_gif_next_to_the_summary(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    assert main(["bag", "report", str(bag), "--out", str(out), "--animate",
                 "--animate-fps", "10", "--torque-limit", "30,40"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["message_counts"]["/joint_states"] > 0
    data = read_bag(bag)
    duration = float(data.joint_t[-1] - data.joint_t[0])
    with Image.open(out / "arm.gif") as gif:
        assert gif.size == (420, 504)
        frames = int(getattr(gif, "n_frames", 1))
    assert abs(frames - duration * 10) <= 1
    assert list(out.glob("*.png"))


def test_report_without_animate_writes_no_gif(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    assert main(["bag", "report", str(bag), "--out", str(out)]) == 0
    assert (out / "summary.json").exists() and not (out / "arm.gif").exists()


def test_bad_animate_fps_is_a_usage_error(bag: Path, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "report", str(bag), "--out", str(tmp_path / "r"), "--animate",
                 "--animate-fps", "0"]) == 2
    assert "--animate-fps" in capsys.readouterr().err
    assert not (tmp_path / "r" / "arm.gif").exists()
