"""``armctl bag report DIR``: metrics and plots of any bag of the arm graph.

``armctl bag`` belongs to arm_tools (record, play, info, recover); this package adds the
``report`` sub-verb through the runtime's ``armctl.bag_verbs`` entry-point group.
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


def add_report(verbs: Any) -> None:
    """Add ``report`` to the sub-parsers of ``armctl bag`` (an ``armctl.bag_verbs`` entry)."""
    p = verbs.add_parser("report", help="metrics and plots (energy, angles, torques, mode "
                         "timeline) of a bag of the arm graph")
    p.add_argument("bag", help="bag directory")
    p.add_argument("--model", default="lai2011_table1", help="model preset or YAML path")
    p.add_argument("--torque-limit", default=None, metavar="T1,T3",
                   help="plant limits, for the saturated fraction")
    p.add_argument("--out", default=None, help="output directory (default BAG_report/)")
    p.set_defaults(func=_report)
