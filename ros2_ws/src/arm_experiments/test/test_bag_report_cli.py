"""``armctl bag report`` is a sub-verb of arm_tools's ``bag`` verb."""

from __future__ import annotations

from pathlib import Path

from arm_tools.cli import build_parser, main


def test_report_is_a_bag_sub_verb() -> None:
    parser = build_parser(["bag"])
    args = parser.parse_args(["bag", "report", "some/bag", "--torque-limit", "30,40"])
    assert args.bag == "some/bag"
    assert args.torque_limit == "30,40"
    assert parser.parse_args(["bag", "info", "some/bag"]).bag == "some/bag"


def test_report_of_a_missing_bag_is_a_usage_error(tmp_path: Path) -> None:
    assert main(["bag", "report", str(tmp_path / "nope")]) == 2
