"""Every armctl verb reads a word starting with a minus and a digit as a value (issue 12.5)."""

from __future__ import annotations

import argparse

import pytest
from arm_tools.cli import build_parser
from arm_tools.cli_args import accept_negative_values


@pytest.mark.parametrize("words", [["--torque-limit", "-30,40"], ["--torque-limit=-30,40"]])
def test_a_nested_verb_takes_a_negative_first_value(words: list[str]) -> None:
    # bag report is a sub-verb contributed by another package (armctl.bag_verbs): the rule
    # reaches parsers at any depth. The value's sign is then the validation's business.
    args = build_parser(["bag"]).parse_args(["bag", "report", "some_bag", *words])
    assert args.torque_limit == "-30,40"


@pytest.mark.parametrize("word", ["-0.84,0.73", "-1e-3", "-.5", "-inf", "-NaN"])
def test_a_minus_and_a_digit_is_a_value(word: str) -> None:
    p = accept_negative_values(argparse.ArgumentParser())
    p.add_argument("--x")
    assert p.parse_args(["--x", word]).x == word


def test_a_word_that_is_not_a_number_stays_an_option() -> None:
    p = accept_negative_values(argparse.ArgumentParser())
    p.add_argument("--x")
    p.add_argument("-v", action="store_true")
    with pytest.raises(SystemExit):
        p.parse_args(["--x", "-v"])


def test_a_parser_with_a_numeric_option_is_refused() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("-1", dest="one", action="store_true")
    with pytest.raises(ValueError, match="negative numbers"):
        accept_negative_values(p)


def test_topic_pub_keeps_its_dash_one_option() -> None:
    args = build_parser(["topic"]).parse_args(
        ["topic", "pub", "-1", "/x", "std_msgs/msg/Float64", "{data: 1.0}"])
    assert args.once is True
