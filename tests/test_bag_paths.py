"""Every bag verb, whichever package contributes it, takes a bag's storage file as rosbag2 does
(``arm_tools.bag_paths.resolve_bag``), and says plainly when a directory is not a bag."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]


@pytest.fixture(scope="module")
def episode_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paths") / "ep"
    done = subprocess.run([*ARMCTL, "episode", "--controller", "torque_limited",
                           "--torque-limit", "30,40", "--duration", "0.05", "--no-plots",
                           "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    (meta,) = out.rglob("metadata.yaml")
    return meta.parent


@pytest.mark.parametrize("verb", ["info", "play", "report", "animate", "recover"])
def test_every_bag_verb_takes_the_storage_file(episode_bag: Path, tmp_path: Path,
                                               verb: str, ros_env: dict[str, str]) -> None:
    (mcap,) = episode_bag.glob("*.mcap")
    done = subprocess.run([*ARMCTL, "bag", verb, str(mcap), *_extra(verb, tmp_path)], env=ros_env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr


def _extra(verb: str, tmp_path: Path) -> list[str]:
    return {"play": ["-r", "100"], "report": ["--out", str(tmp_path / "report")],
            "animate": ["--out", str(tmp_path / "arm.gif"), "--fps", "5"],
            "recover": ["-o", str(tmp_path / "copy")]}.get(verb, [])


@pytest.mark.parametrize("verb", ["info", "play", "report", "animate"])
def test_a_directory_that_is_not_a_bag_is_named_so(episode_bag: Path, tmp_path: Path,
                                                   verb: str, ros_env: dict[str, str]) -> None:
    done = subprocess.run([*ARMCTL, "bag", verb, str(episode_bag.parent),
                           *_extra(verb, tmp_path)], env=ros_env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 2 and done.stderr.startswith("armctl: error: "), done.stderr
    assert f"'{episode_bag.parent}' is not a bag, but holds one: {episode_bag}" in done.stderr
