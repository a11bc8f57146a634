"""``armctl view [--port 8765] [--host 127.0.0.1]``: the live Foxglove view of the running graph.

Registered in the ``armctl.verbs`` entry-point group; the server is
:mod:`arm_bringup.live_view` (imported only when the verb runs: rclpy and foxglove-sdk take a
while to load).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

DEFAULT_PORT = 8765


def _run(args: argparse.Namespace) -> int:
    from arm_bringup.live_view import make_feed, serve
    from arm_bringup.live_view_core import parse_limits

    feed = make_feed(args.model, args.urdf, parse_limits(args.torque_limit), args.rate)
    return serve(feed, args.host, args.port)


def register_view(sub: Any) -> None:
    p = sub.add_parser("view", help="live Foxglove WebSocket view of the running graph: the arm "
                       "(/tf, URDF), joint states, energy, controller status, commands")
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help=f"TCP port (default {DEFAULT_PORT}; 0 picks a free one, printed)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--rate", type=float, default=50.0,
                   help="Hz of sim time at which joint states are forwarded (default 50)")
    p.add_argument("--model", default="lai2011_table1",
                   help="model preset or YAML path, for the energy and the torque limits")
    p.add_argument("--urdf", type=Path, default=None,
                   help="URDF file (default the package's urdf/arm.urdf)")
    p.add_argument("--torque-limit", default=None, metavar="T1,T3",
                   help="command limits per active joint (N m; default the model's)")
    p.set_defaults(func=_run)
