"""Vector options of ``armctl episode`` / ``armctl sweep`` accept a negative first value.

Issue 12 item 5: ``--x0 -0.84,0.73,...`` used to fail in argparse with "expected one
argument" (the word was read as an option). Each vector option is checked in both spellings
(``--opt -v,...`` and ``--opt=-v,...``) through armctl's own parser, and end to end: the
values reach the episode (summary.json) or the validation, which names the option.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
from arm_experiments.episode import EpisodeError
from arm_tools.cli import build_parser

X0 = "-0.84,0.73,0.12,0,0,0"
X0_VALUES = [-0.84, 0.73, 0.12, 0.0, 0.0, 0.0]


def parser() -> argparse.ArgumentParser:
    return build_parser()           # armctl's own parser, every verb registered


def spellings(option: str, value: str) -> list[list[str]]:
    return [[option, value], [f"{option}={value}"]]


@pytest.mark.parametrize("words", spellings("--x0", X0))
def test_episode_x0_negative_first_value_reaches_the_episode(words: list[str],
                                                              tmp_path: Path) -> None:
    args = parser().parse_args(["episode", *words, "--duration", "0.01", "--no-plots",
                                "--out", str(tmp_path / "o")])
    assert args.x0 == X0
    assert args.func(args) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["x0"] == pytest.approx(X0_VALUES)


@pytest.mark.parametrize("verb", ["episode", "sweep"])
@pytest.mark.parametrize("words", spellings("--torque-limit", "-30,40"))
def test_torque_limit_negative_first_value_is_a_value_and_rejected_by_name(
        verb: str, words: list[str], tmp_path: Path) -> None:
    args = parser().parse_args([verb, *words, "--duration", "0.01", "--out",
                                str(tmp_path / "o")])
    assert args.torque_limit == "-30,40"
    with pytest.raises(EpisodeError, match=r"--torque-limit must be 2 positive numbers"):
        args.func(args)


@pytest.mark.parametrize("words", spellings("--torque-limit", "30,40"))
def test_torque_limit_reaches_the_plant(words: list[str], tmp_path: Path) -> None:
    args = parser().parse_args(["episode", *words, "--x0", X0, "--duration", "0.01",
                                "--no-plots", "--out", str(tmp_path / "o")])
    assert args.func(args) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["controller_torque_limits"] == [30.0, 40.0]


@pytest.mark.parametrize(("words", "field"), [
    (["--dt", "-1e-3"], "dt"),                       # exponent: not a "negative number" to 3.11
    (["--duration", "-.5"], "duration"),
    (["--noise-velocity", "-1e-2"], "noise"),
    (["--x0", "-0.84,abc,0,0,0,0"], "--x0"),         # a value, so the parse error names --x0
    (["--x0", "-0.84,0.73"], "x0 must hold 6 values"),
    (["--x0", "-inf,0,0,0,0,0"], "x0 must be finite"),
])
def test_negative_scalars_and_bad_vectors_reach_validation(words: list[str], field: str,
                                                           tmp_path: Path) -> None:
    args = parser().parse_args(["episode", *words, "--out", str(tmp_path / "o")])
    with pytest.raises(EpisodeError, match=field):
        args.func(args)


def test_sweep_accepts_negative_values_too() -> None:
    args = parser().parse_args(["sweep", "--dt=-1e-3", "--torque-limit", "-1,2", "--out", "o"])
    assert args.dt == -1e-3 and args.torque_limit == "-1,2"


def test_options_are_still_options() -> None:
    """A word that is not a number keeps its meaning: a missing value is still an error."""
    with pytest.raises(SystemExit):
        parser().parse_args(["episode", "--x0", "--no-plots", "--out", "o"])
