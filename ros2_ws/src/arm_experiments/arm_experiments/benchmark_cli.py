"""``armctl benchmark robustness`` and ``armctl benchmark leaderboard`` (verb group armctl.verbs).

Bad values raise ValueError subclasses naming the option (``armctl`` exits 2).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace
from pathlib import Path

from arm_model import ArmModel

from .benchmark.categories import BenchmarkSpec
from .chunk_runner import validate
from .options import (
    add_executor_options,
    add_model_option,
    add_set_option,
    add_torque_limit_option,
    controller_option,
    key_values,
    torque_limits,
)

SubParsers = argparse._SubParsersAction


def _spec(args: argparse.Namespace) -> BenchmarkSpec:
    spec = BenchmarkSpec.quick() if args.quick else BenchmarkSpec()
    if args.seed is not None:
        spec = replace(spec, seed=args.seed)
    spec.validate()
    return spec


def _command(argv0: str = "armctl") -> str:
    return " ".join([argv0, *(shlex.quote(a) for a in sys.argv[1:])])


def _robustness(args: argparse.Namespace) -> int:
    from .benchmark.robustness import run_robustness, write_outputs

    model = ArmModel.from_source(args.model)
    controller_option(args.controller)
    params = key_values(args.params, "--set", numeric=False)
    limits = torque_limits(args.torque_limit, model, default="model")
    validate(args.executor, args.scheduler, args.workers)
    spec = _spec(args)
    result = run_robustness(model, args.controller, params, limits, spec, dt=args.dt,
                            control_dt=args.control_dt, executor=args.executor,
                            scheduler=args.scheduler, workers=args.workers,
                            chunk_size=args.chunk_size, progress=not args.no_progress)
    result.command = _command()
    write_outputs(args.out, result, model.params.name)
    for category, fraction in result.fractions.items():
        print(f"{category:>15s}: {fraction:.3f}")
    print(f"{'overall score':>15s}: {result.score:.3f} ({result.runs} runs, "
          f"{result.wall_time:.1f} s, {result.load})")
    print(f"wrote {args.out / 'robustness.md'}, runs.csv, robustness.json and one PNG per "
          f"category")
    return 0


def _leaderboard(args: argparse.Namespace) -> int:
    from .benchmark.leaderboard import markdown, run_leaderboard

    model = ArmModel.from_source(args.model)
    limits = torque_limits(args.torque_limit, model, default="model")
    validate(args.executor, args.scheduler, args.workers)
    spec = _spec(args)
    command = _command()
    table, wall = run_leaderboard(model, spec, args.work, limits, args.executor,
                                  args.scheduler, args.workers, not args.no_progress,
                                  command=command)
    text = markdown(table, model, spec, limits, command, wall, args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    print(f"wrote {args.out} ({wall:.0f} s)")
    return 0


def _add_shared(parser: argparse.ArgumentParser) -> None:
    add_model_option(parser)
    add_torque_limit_option(parser, "saturation per active joint (N m; default the preset's "
                            "limits)")
    parser.add_argument("--quick", action="store_true",
                        help="small smoke-test version: 3 values per axis, 1 repetition, "
                        "3 perturbation runs, 12 s runs")
    parser.add_argument("--seed", type=int, default=None, help="benchmark seed (default 0)")
    add_executor_options(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def register_benchmark(sub: SubParsers) -> None:
    parser = sub.add_parser("benchmark", help="robustness benchmark and leaderboard "
                            "(after dfki's double_pendulum)")
    verbs = parser.add_subparsers(dest="benchmark_verb", metavar="WHAT", required=True)

    robust = verbs.add_parser("robustness", help="six robustness categories for one controller")
    robust.add_argument("--controller", required=True, help="registered controller name")
    add_set_option(robust)
    robust.add_argument("--dt", type=float, default=1e-3, help="plant RK4 step, s")
    robust.add_argument("--control-dt", type=float, default=None,
                        help="controller period, a multiple of dt (default dt)")
    robust.add_argument("--chunk-size", type=int, default=256,
                        help="runs simulated together in one batch (default 256; Dask "
                        "workers get one chunk at a time)")
    robust.add_argument("--out", type=Path, required=True, help="output directory")
    _add_shared(robust)
    robust.set_defaults(func=_robustness)

    board = verbs.add_parser("leaderboard", help="nominal metrics and robustness of every "
                             "registered controller -> markdown")
    board.add_argument("--out", type=Path, default=Path("out/leaderboard.md"),
                       help="markdown file (default out/leaderboard.md; --out "
                       "docs/leaderboard.md regenerates the committed one)")
    board.add_argument("--work", type=Path, default=Path("out/leaderboard"),
                       help="per-controller robustness outputs (default out/leaderboard)")
    _add_shared(board)
    board.set_defaults(func=_leaderboard)
