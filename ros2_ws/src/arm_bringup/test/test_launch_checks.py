"""Issue 21 item 1: ``armctl launch --set NODE.PARAM=VALUE`` is checked against the nodes'
parameter tables before anything starts (exit 2, the nearest name, no process, no output)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ARMCTL = [sys.executable, "-m", "arm_tools.cli"]


@pytest.mark.parametrize("setting, message", [
    ("swingup.controler=lai2011", "unknown parameter 'controler' for swingup; did you mean "
     "'controller'?"),
    ("swingup.lai2011.eta=0.58", "unknown parameter 'lai2011.eta' for swingup; did you mean "
     "'lai2011.eta"),
    ("sim_node.rate=500.0", "unknown parameter 'rate' for sim_node; did you mean 'rate_hz'?"),
    ("sim_nod.rate_hz=500.0", "unknown node 'sim_nod'; did you mean 'sim_node'?"),
    ("sim_node.rate_hz=fast", "sim_node parameter rate_hz must be a number"),
    ("sim_node.rate_hz=-5", "sim_node parameter rate_hz must be a number in (0, 100000]"),
    ("graph_recorder.hold_s=[1]", "graph_recorder parameter hold_s must be a number >= 0"),
    ("controllability_server.max_links=4.5", "parameter max_links must be an integer in "
     "[2, 10]"),
])
def test_a_bad_set_is_refused_before_anything_starts(tmp_path: Path, ros_env: dict[str, str],
                                                     setting: str, message: str) -> None:
    out = tmp_path / "out"
    result = subprocess.run([*ARMCTL, "launch", "arm_bringup", "swingup", "--out", str(out),
                             "--set", setting], env=ros_env, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr.startswith("armctl: error: --set "), result.stderr
    assert message in result.stderr, result.stderr
    assert "started" not in result.stdout and not out.exists()


def test_known_names_pass_the_check() -> None:
    from arm_bringup.graph import SWINGUP
    from arm_bringup.launcher import _overrides

    sets = ["swingup.controller=lai2011", "swingup.lai2011.eta1=0.58",
            "swingup.torque_limited.max_rate=25", "sim_node.rate_hz=500",
            "swingup.use_sim_time=true", "graph_recorder.hold_s=0"]
    assert _overrides(sets, SWINGUP) == {
        "swingup": ["controller:=lai2011", "lai2011.eta1:=0.58", "torque_limited.max_rate:=25",
                    "use_sim_time:=true"],
        "sim_node": ["rate_hz:=500"], "graph_recorder": ["hold_s:=0"]}


@pytest.mark.ros
@pytest.mark.parametrize("setting, compose, message", [
    ("swingup.controller=foo", False, "swingup: unknown controller 'foo'; available: "),
    ("sim_node.dt=0.0003", True, "graph_container: parameter dt: dt must be > 0 and divide "
                                 "the period 1/rate_hz = 0.001 s into whole RK4 steps"),
])
def test_a_node_that_refuses_its_parameters_is_named_with_its_error(
        tmp_path: Path, ros_env: dict[str, str], setting: str, compose: bool,
        message: str) -> None:
    """Issue 21 item 5: a value only the node can judge (a controller name, dt against the
    rate) ends the launch with the node's own error line and exit 2, no report."""
    out = tmp_path / "out"
    result = subprocess.run([*ARMCTL, "launch", "arm_bringup", "swingup", "--out", str(out),
                             "--set", setting, "--timeout", "120",
                             *(["--compose"] if compose else [])],
                            env=ros_env, capture_output=True, text=True, timeout=180)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"armctl: error: {message}" in result.stderr, result.stderr
    assert "joint_states" not in result.stdout + result.stderr   # no report of an empty bag
    assert not (out / "summary.json").exists()
