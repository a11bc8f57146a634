"""``armctl bag report`` joins arm_runtime's ``bag`` verb whichever registers first."""

from __future__ import annotations

import argparse

import pytest
from arm_bringup.cli import register_bag_report
from arm_runtime.verbs.bag import register as register_runtime_bag


@pytest.mark.parametrize("bringup_first", [True, False])
def test_report_is_a_bag_sub_verb(bringup_first: bool) -> None:
    parser = argparse.ArgumentParser(prog="armctl")
    sub = parser.add_subparsers(dest="verb", required=True)
    for register in ((register_bag_report, register_runtime_bag) if bringup_first
                     else (register_runtime_bag, register_bag_report)):
        register(sub)
    args = parser.parse_args(["bag", "report", "some/bag", "--torque-limit", "30,40"])
    assert args.bag == "some/bag" and args.torque_limit == "30,40"
    assert parser.parse_args(["bag", "info", "some/bag"]).bag == "some/bag"
    # The hook removed itself: add_parser is argparse's own again.
    assert getattr(sub.add_parser, "__func__", None) is argparse._SubParsersAction.add_parser
    sub.add_parser("other")                            # and other verbs still register


def test_report_of_a_missing_bag_is_a_usage_error(tmp_path: object) -> None:
    from arm_runtime.cli import main

    assert main(["bag", "report", str(tmp_path) + "/nope"]) == 2
