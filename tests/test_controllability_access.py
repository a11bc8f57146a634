"""A peer on the network (tests/peers/controllability_peer.py, its own process) against the real
controllability_server: model names never open files outside the presets and models_dir, no
reply quotes a file, and max_links, configuration lengths and symbolic_budget_s are enforced."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from arm_model import ArmParameters
from arm_model.parameters import Link
from arm_model.presets import preset_names, preset_path

from tests.conftest import Nodes

pytestmark = pytest.mark.ros

PEER = Path(__file__).parent / "peers" / "controllability_peer.py"
SECRET = "s3cr3t-abc"
BUDGET_S = 1.5


def _chain(n: int, passive: tuple[int, ...]) -> str:
    links = tuple(Link(1.0, 0.5, 0.25, 0.02) for _ in range(n))
    return yaml.safe_dump(ArmParameters(links, passive, 9.8, name=f"chain{n}").to_mapping())


def _ask(env: dict[str, str], requests: list[dict[str, Any]]) -> list[dict[str, Any]]:
    result = subprocess.run([sys.executable, str(PEER), json.dumps(requests)], env=env,
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    replies: list[dict[str, Any]] = json.loads(result.stdout.strip().splitlines()[-1])
    assert len(replies) == len(requests) and all("error" not in r for r in replies), replies
    return replies


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def test_peer_cannot_read_files_and_limits_hold(nodes: Nodes, ros_env: dict[str, str],
                                                tmp_path: Path) -> None:
    models = tmp_path / "models"
    models.mkdir()
    (models / "mine.yaml").write_text(preset_path("lai2011_table1").read_text())
    (models / "secret.yaml").write_text(f'token: "{SECRET}\n')
    (models / "five.yaml").write_text(_chain(5, (2,)))
    (models / "slow4.yaml").write_text(_chain(4, (2, 3)))     # ~17 s of cold symbolic work
    (tmp_path / "outside.yaml").write_text(f'token: "{SECRET}\n')
    nodes.start("server", "arm_analysis", "controllability_server", f"models_dir:={models}",
                "max_links:=4", f"symbolic_budget_s:={BUDGET_S}")
    nodes.wait_for_log("server", "warm-up done", 90)

    probes = ["/etc/passwd", "../outside", f"{models}/../outside.yaml", "/proc/self/environ",
              str(models / "secret.yaml"), "secret"]
    replies = _ask(ros_env, [
        *[{"model": p} for p in probes],
        {"model": "mine", "gravity": True},
        {"model": "lai2011_table1", "gravity": True},
        {"model": "five"},
        {"model": "mine", "configuration": [0.1] * 7},
        {"model": "slow4", "tests": ["stlc"]},
        {"model": "mine", "gravity": True, "tests": ["linear"]},
    ])
    by_probe, (mine, preset, five, config, slow, after) = replies[:6], replies[6:]

    text = json.dumps(replies)
    for fragment in (SECRET, "token", "root:", "PATH=", "ROS_DOMAIN_ID="):
        assert fragment not in text, fragment
    assert SECRET not in nodes.log("server")      # nor in its log (/rosout is public too)
    # the shipped presets (independent of how many there are), then the models directory's
    known = f"; known: {[*preset_names(), 'five', 'mine', 'secret', 'slow4']}"
    for probe, reply in zip(probes[:5], by_probe, strict=False):
        # The same answer whether the file exists, is readable or is a directory; long names
        # are cut.
        assert reply["success"] is False
        assert reply["message"] == f"unknown model {repr(probe)[:65]}" + (
            "" if len(probe) <= 64 else "...'") + known, reply["message"]
    assert by_probe[5]["success"] is False and "not a valid model file" in by_probe[5]["message"]

    assert mine["success"] is True and mine["stlc_verdict"] == "stlc", mine
    for key in ("linear_rank", "accessibility_rank", "condition_number", "state_dimension"):
        assert mine[key] == preset[key], key
    assert five["success"] is False and five["message"].startswith("max_links:")
    assert "max_links = 4" in five["message"] and "5 links" in five["message"]
    assert config["success"] is False and config["message"].startswith("configuration: 7 values")
    assert slow["success"] is False and slow["message"].startswith("symbolic_budget_s:")
    assert f"budget of {BUDGET_S:g} s" in slow["message"]
    assert BUDGET_S <= slow["seconds"] < BUDGET_S + 1.5, slow["seconds"]
    assert after["success"] is True and after["linear_rank"] == 6     # a fresh worker answers

    server = nodes.procs["server"].pid
    workers = _children(server)
    assert len(workers) == 1, workers
    assert nodes.stop() == {"server": 0}
    deadline = time.monotonic() + 5
    while os.path.exists(f"/proc/{workers[0]}") and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not os.path.exists(f"/proc/{workers[0]}"), "the analysis worker outlived the node"
