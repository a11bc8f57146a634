"""``armctl episode`` and ``armctl sweep`` (entry points of the group ``armctl.verbs``).

Both verbs share the model, controller and plant options; bad values raise ValueError
subclasses naming the option, which ``armctl`` reports with exit code 2.

Values may start with a minus: ``--x0 -0.84,0.73,0.12,0,0,0``, ``--x0=-0.84,...`` and
``--dt -1e-3`` (rejected by validation, with the option named) are values, not options
(``arm_tools.cli_args``, applied by ``armctl`` to every verb's parser).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from arm_controller.registry import make_controller
from arm_model import ArmModel
from arm_model.plant import PlantConfig, check_state

from .episode import EpisodeConfig, EpisodeError, run_episode, x0_from_text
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

def add_common_options(parser: argparse.ArgumentParser) -> None:
    add_model_option(parser)
    parser.add_argument("--controller", default="lai2011",
                        help="controller name: lai2011, torque_limited or one an installed "
                        "package declares (entry points arm_controller.controllers; "
                        "default lai2011)")
    add_set_option(parser)
    parser.add_argument("--duration", type=float, default=100.0, help="s (default 100)")
    parser.add_argument("--dt", type=float, default=1e-3, help="plant RK4 step, s (default 1e-3)")
    parser.add_argument("--control-dt", type=float, default=None,
                        help="controller period, a multiple of dt (default dt)")
    add_torque_limit_option(parser, "saturation per active joint (N m), applied by the plant "
                            "and given to the controller")
    parser.add_argument("--plant-scale", type=float, default=1.0,
                        help="multiply every mass and inertia of the simulated plant")
    parser.add_argument("--plant-set", action="append", metavar="KEY=VALUE",
                        help="set one plant parameter, e.g. links.2.mass=6.25 (repeatable)")
    parser.add_argument("--noise-position", type=float, default=0.0, help="sigma, rad")
    parser.add_argument("--noise-velocity", type=float, default=0.0, help="sigma, rad/s")
    parser.add_argument("--seed", type=int, default=0, help="noise seed")
    parser.add_argument("--delay-steps", type=int, default=0,
                        help="command applied this many control steps late")
    parser.add_argument("--out", type=Path, required=True, help="output directory")


def parse_common(args: argparse.Namespace) -> tuple[ArmModel, dict[str, Any],
                                                    tuple[float, ...] | None, PlantConfig]:
    model = ArmModel.from_source(args.model)
    controller_option(args.controller)
    params = key_values(args.params, "--set", numeric=False)
    limits = torque_limits(args.torque_limit, model)
    plant = PlantConfig(
        scale=args.plant_scale,
        settings=tuple(key_values(args.plant_set, "--plant-set", numeric=True).items()),
        torque_limits=limits, noise_position=args.noise_position,
        noise_velocity=args.noise_velocity, seed=args.seed, delay_steps=args.delay_steps)
    plant.validate(model)
    return model, params, limits, plant


def _episode(args: argparse.Namespace) -> int:
    # Everything is checked before the controller is built: building it may plan (minutes).
    model, params, limits, plant = parse_common(args)
    x0 = list(check_state(x0_from_text(args.x0), model.state_size, "--x0"))
    config = EpisodeConfig(duration=args.duration, dt=args.dt, control_dt=args.control_dt,
                           record_every=args.record_every, status_rate_hz=args.status_rate)
    config.timing()
    if (args.out / "bag").exists():
        raise EpisodeError(f"output bag {str(args.out / 'bag')!r} already exists: choose a new "
                           "--out")
    controller = make_controller(args.controller, model, params, limits)
    summary = run_episode(model, controller, x0, config, args.out, plant, plots=not args.no_plots)
    keys = ("balanced", "time_to_balance", "mode_entered_at", "peak_effort",
            "saturated_fraction", "final_state_max_abs", "final_energy_error",
            "real_time_factor")
    print(json.dumps({k: summary[k] for k in keys}, indent=1, default=str))
    print(f"wrote {args.out / 'summary.json'} and {args.out / 'bag'}")
    return 0


def register_episode(sub: SubParsers) -> None:
    parser = sub.add_parser("episode", help="headless closed-loop episode -> bag, summary, plots")
    add_common_options(parser)
    parser.add_argument("--x0", default="3.14159265,0,0.39269908,0,0,0",
                        help="initial state q1,q2,q3,dq1,dq2,dq3 (default the paper's)")
    parser.add_argument("--record-every", type=int, default=1,
                        help="record one sample every this many control steps (default 1)")
    parser.add_argument("--status-rate", type=float, default=50.0,
                        help="status publication rate, Hz (also on every transition)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.set_defaults(func=_episode)


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import SweepGrid, run_sweep_cli

    model, params, limits, plant = parse_common(args)
    grid = SweepGrid.from_args(args.grid, args.q1, args.q3, args.points)
    run_sweep_cli(model, args.controller, params, limits, plant, grid,
                  EpisodeConfig(duration=args.duration, dt=args.dt, control_dt=args.control_dt),
                  args.out, chunk=args.chunk, progress=not args.no_progress,
                  executor=args.executor, scheduler=args.scheduler, workers=args.workers)
    return 0


def register_sweep(sub: SubParsers) -> None:
    parser = sub.add_parser("sweep", help="closed-loop runs over a grid of initial states")
    add_common_options(parser)
    parser.add_argument("--grid", default="q1,q3",
                        help="two state coordinates to sweep (of q1,q2,q3; default q1,q3)")
    parser.add_argument("--points", type=int, default=None,
                        help="points per axis for both axes (overrides --q1/--q3)")
    parser.add_argument("--q1", type=int, default=20, help="points on the first axis")
    parser.add_argument("--q3", type=int, default=20, help="points on the second axis")
    parser.add_argument("--chunk-size", "--chunk", dest="chunk", type=int, default=4096,
                        help="trajectories per chunk: one vectorized batch, the unit of work "
                        "of an executor; noisy results depend on it (default 4096)")
    add_executor_options(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=_sweep)
