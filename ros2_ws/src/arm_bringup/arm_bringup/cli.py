"""``armctl bag report DIR``: metrics and plots of any bag of the arm graph.

``armctl bag`` belongs to arm_runtime (record, play, info); this package's ``bag`` entry
point adds the ``report`` sub-verb to it (see :func:`register_bag_report`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from arm_bringup.report import HEADLINE


def _report(args: argparse.Namespace) -> int:
    from arm_controller.episode import write_json
    from arm_model import ArmModel

    from arm_bringup.report import report

    bag = Path(args.bag)
    if not (bag / "metadata.yaml").exists():
        raise FileNotFoundError(f"no rosbag2 bag at {str(bag)!r} (metadata.yaml missing)")
    limits = None
    if args.torque_limit:
        try:
            limits = [float(v) for v in args.torque_limit.split(",")]
        except ValueError as exc:
            raise ValueError(f"--torque-limit must be comma-separated numbers "
                             f"(got {args.torque_limit!r})") from exc
    model = ArmModel.from_source(args.model)
    out = Path(args.out) if args.out else bag.parent / f"{bag.name}_report"
    summary, pngs = report(bag, out, model, torque_limits=limits)
    write_json(out / "summary.json", summary)
    print(json.dumps({k: summary.get(k) for k in HEADLINE}, indent=1, default=str))
    print(f"wrote {out / 'summary.json'} and {', '.join(p.name for p in pngs)}")
    return 0


def _subparsers(parser: argparse.ArgumentParser) -> Any:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return None


def _add_report(verbs: Any) -> None:
    p = verbs.add_parser("report", help="metrics and plots (energy, angles, torques, mode "
                         "timeline) of a bag of the arm graph")
    p.add_argument("bag", help="bag directory")
    p.add_argument("--model", default="lai2011_table1", help="model preset or YAML path")
    p.add_argument("--torque-limit", default=None, metavar="T1,T3",
                   help="plant limits, for the saturated fraction")
    p.add_argument("--out", default=None, help="output directory (default BAG_report/)")
    p.set_defaults(func=_report)


def register_bag_report(sub: Any) -> None:
    """Add ``report`` to arm_runtime's ``bag`` verb, whichever is registered first.

    This entry point is also named ``bag`` (armctl loads only the entry points named like the
    requested verb). If the runtime's ``bag`` is already there, ``report`` joins its
    sub-verbs; otherwise the runtime's parser is caught when it is created and ``report`` is
    added as soon as it makes its sub-verbs.
    """
    existing = sub.choices.get("bag")
    if existing is not None and _subparsers(existing) is not None:
        _add_report(_subparsers(existing))
        return
    original = sub.add_parser

    def add_parser(name: str, **kwargs: Any) -> argparse.ArgumentParser:
        parser: argparse.ArgumentParser = original(name, **kwargs)
        if name == "bag":
            setattr(sub, "add_parser", original)  # noqa: B010 - one-shot hook
            make = parser.add_subparsers

            def add_subparsers(**kw: Any) -> Any:
                action = make(**kw)
                _add_report(action)
                return action

            setattr(parser, "add_subparsers", add_subparsers)  # noqa: B010
        return parser

    setattr(sub, "add_parser", add_parser)  # noqa: B010
