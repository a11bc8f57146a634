"""``armctl reproduce`` says how long a run takes before it starts and how long it took
(issue 21 item 10: the docs said 327 s and 16-64 min, the verb said nothing)."""

from __future__ import annotations

import importlib
from importlib.metadata import EntryPoint
from pathlib import Path
from typing import Any

import pytest
from arm_tools import cli

EXPECTED_DURATION = "about 0.2 s here"


def fake_reproducer(out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "report.md").write_text("# fake\n")
    return 0


def test_reproduce_prints_the_expected_and_the_measured_duration(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        tmp_path: Path) -> None:
    fake = EntryPoint(name="fake", value=f"{__name__}:fake_reproducer",
                      group=cli.REPRODUCERS_GROUP)
    real = cli.entry_points

    def entry_points(*, group: str) -> Any:
        return [fake] if group == cli.REPRODUCERS_GROUP else real(group=group)

    monkeypatch.setattr(cli, "entry_points", entry_points)
    assert cli.main(["reproduce", "fake", "--out", str(tmp_path / "r")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (f"armctl reproduce fake: starting, report in {tmp_path / 'r'}; "
                        "expected duration about 0.2 s here")
    assert lines[-1] == "armctl reproduce fake: finished in 0 s (exit 0)"
    assert (tmp_path / "r" / "report.md").exists()


def test_every_installed_reproducer_says_how_long_it_takes() -> None:
    targets = {ep.name: ep for ep in cli.entry_points(group=cli.REPRODUCERS_GROUP)}
    assert {"lai2011", "chen2007", "torque_limited"} <= set(targets)
    for name, ep in targets.items():
        expected = getattr(importlib.import_module(ep.module), "EXPECTED_DURATION", None)
        assert isinstance(expected, str) and any(c.isdigit() for c in expected), name
