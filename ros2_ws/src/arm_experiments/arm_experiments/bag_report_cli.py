"""``armctl bag report DIR``: metrics and plots of any bag of the arm graph.

``armctl bag`` belongs to arm_tools (record, play, info, recover); this package adds the
``report`` sub-verb through the runtime's ``armctl.bag_verbs`` entry-point group.

``--animate`` also writes ``arm.gif`` into the report directory: ``armctl bag animate``
(:mod:`arm_experiments.bag_animate`) at ``--animate-fps`` (15) and 420 px, as ``make demo``
draws it; the torque bars span ``--torque-limit`` when given.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from arm_experiments.bag_report import HEADLINE

ANIMATION = "arm.gif"
ANIMATION_WIDTH = 420      # px, as make demo and the README's GIF


def _report(args: argparse.Namespace) -> int:
    from arm_model import ArmModel

    from arm_experiments.bag_report import report
    from arm_experiments.episode import write_json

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
    if args.animate and not (args.animate_fps > 0):
        raise ValueError(f"--animate-fps must be > 0 (got {args.animate_fps})")
    summary, pngs = report(bag, out, model, torque_limits=limits)
    write_json(out / "summary.json", summary)
    print(json.dumps({k: summary.get(k) for k in HEADLINE}, indent=1, default=str))
    written = [p.name for p in pngs]
    if args.animate:
        from arm_experiments.bag_animate import animate

        info = animate(bag, out / ANIMATION, fps=args.animate_fps, model=args.model,
                       torque_limits=limits, width_px=ANIMATION_WIDTH)
        written.append(f"{ANIMATION} ({info['frames']} frames)")
    print(f"wrote {out / 'summary.json'} and {', '.join(written)}")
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
    p.add_argument("--animate", action="store_true",
                   help=f"also write {ANIMATION} (armctl bag animate) into the output directory")
    p.add_argument("--animate-fps", type=float, default=15.0,
                   help="frames per second of the animation (> 0; default 15)")
    p.set_defaults(func=_report)
