"""``armctl analyze ... --q`` accepts a negative first value (issue 12 item 5).

``--q -0.5,0.3,0.2`` used to fail in argparse ("expected at least one argument"): the word was
read as an option. Checked for every analysis verb in both spellings through the verbs' own
parser (as armctl registers it), and end to end through ``armctl`` itself:
the configuration reaches the analysis (the JSON details echo the state analysed).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
from arm_tools.cli import build_parser
from arm_tools.cli import main as armctl

Q = "-0.5,0.3,0.2"
Q_VALUES = [-0.5, 0.3, 0.2]
VERBS = ("controllability", "stlc", "vibration", "map")


def parse(argv: list[str]) -> argparse.Namespace:
    return build_parser(["analyze"]).parse_args(["analyze", *argv])


@pytest.mark.parametrize("verb", VERBS)
@pytest.mark.parametrize("words", [["--q", Q], [f"--q={Q}"], ["--q", "-0.5", "0.3", "0.2"],
                                   ["--q", "-5e-1,3e-1", "0.2"]])
def test_q_negative_first_value_every_verb(verb: str, words: list[str]) -> None:
    args = parse([verb, *words])
    assert [v for group in args.q for v in group] == pytest.approx(Q_VALUES)


@pytest.mark.parametrize("verb", ["controllability", "stlc", "vibration"])
@pytest.mark.parametrize("words", [["--q", Q], [f"--q={Q}"]])
def test_q_negative_first_value_reaches_the_analysis(verb: str, words: list[str],
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert armctl(["analyze", verb, "--no-gravity", *words, "--json"]) == 0
    details = json.loads(json.loads(capsys.readouterr().out)["details_json"])
    assert details["state"] == pytest.approx([*Q_VALUES, 0.0, 0.0, 0.0])


def test_q_negative_degrees(capsys: pytest.CaptureFixture[str]) -> None:
    assert armctl(["analyze", "controllability", "--no-gravity", "--degrees", "--q=-90,0,45",
                   "--json"]) == 0
    details = json.loads(json.loads(capsys.readouterr().out)["details_json"])
    assert details["state"] == pytest.approx([-1.5707963, 0.0, 0.7853982, 0.0, 0.0, 0.0])


def test_bad_q_word_is_a_value_error_naming_q(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        parse(["controllability", "--q", "-0.5,x"])
    assert "--q takes numbers" in capsys.readouterr().err


def test_map_step_and_rtol_accept_negative_values(tmp_path: Path) -> None:
    args = parse(["map", "--step", "-1e1", "--rtol=-1e-3", "--out", str(tmp_path)])
    assert args.step == -10.0 and args.rtol == -1e-3
