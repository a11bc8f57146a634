"""``armctl plan``: build and cache a ``torque_limited`` swing-up plan, or list stored plans.

    armctl plan --preset lai2011_table1 --torque-limit 30,40     # plan (or find) and cache
    armctl plan --preset lai2011_table2                           # the preset's default limits
    armctl plan --list                                            # shipped and cached plans
    armctl plan --preset lai2011_table1 --torque-limit 30,40 --ship   # into the package data

A plan that is already stored (shipped or cached, validated on load) is reported, not
rebuilt, unless ``--force``. Bad values raise ValueError subclasses naming the option (exit
code 2 from ``armctl``).
"""

from __future__ import annotations

import argparse
import json
import shutil
from typing import Any

from arm_controller.interface import checked_limits
from arm_controller.torque_limited import TorqueLimitedController, law_plan_for
from arm_controller.torque_limited import store as plans
from arm_model import ArmModel

from .options import (
    add_model_option,
    add_set_option,
    add_torque_limit_option,
    key_values,
    torque_limits,
)

SubParsers = argparse._SubParsersAction


def build(model: ArmModel, limits: tuple[float, ...] | None, params: dict[str, Any],
          force: bool = False) -> dict[str, Any]:
    """Find (or, if there is none or ``force``, plan and cache) the plan of
    ``torque_limited`` for this model, limits and parameters; returns its listing row."""
    # The controller's own checks of parameter names and limits (nothing is planned there).
    checked = TorqueLimitedController.checked_parameters(params)
    plan = law_plan_for(model, checked, checked_limits(model, limits), replan=force)
    return {"key": plan.key, "file": str(plan.plan_file), **plan.stored.meta}


def _run(args: argparse.Namespace) -> int:
    if args.list:
        rows = plans.listing()
        if not rows:
            print(f"no stored plans (shipped: {plans.SHIPPED_DIR}, cache: {plans.cache_dir()})")
        for row in rows:
            print(json.dumps(row))
        return 0
    model = ArmModel.from_source(args.model)
    limits = torque_limits(args.torque_limit, model, default="model_any", allow_inf=True)
    row = build(model, limits, key_values(args.params, "--set", numeric=False), force=args.force)
    if args.ship:
        target = plans.SHIPPED_DIR / f"plan-{row['key']}.npz"
        target.parent.mkdir(parents=True, exist_ok=True)
        if str(target) != row["file"]:
            shutil.copyfile(row["file"], target)
        row["file"] = str(target)
    print(json.dumps(row))
    return 0


def register_plan(sub: SubParsers) -> None:
    parser = sub.add_parser("plan", help="build and cache a torque_limited swing-up plan, or "
                            "--list the stored ones")
    add_model_option(parser)
    add_torque_limit_option(parser, "limits per active joint (N m, inf: none; default the "
                            "preset's own)")
    add_set_option(parser, "torque_limited")
    parser.add_argument("--list", action="store_true", help="list shipped and cached plans")
    parser.add_argument("--force", action="store_true",
                        help="re-plan even if a cached plan exists")
    parser.add_argument("--ship", action="store_true",
                        help="also copy the plan into the package's shipped plans "
                        "(developers: then commit it)")
    parser.set_defaults(func=_run)
