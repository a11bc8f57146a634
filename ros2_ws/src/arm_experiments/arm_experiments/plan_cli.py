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
import math
import shutil
from typing import Any

import numpy as np
import yaml
from arm_controller.errors import ControllerError
from arm_controller.interface import checked_limits
from arm_controller.torque_limited import TorqueLimitedController, law_plan_for
from arm_controller.torque_limited import store as plans
from arm_model import ArmModel

SubParsers = argparse._SubParsersAction


def preset_limits(model: ArmModel) -> tuple[float, ...] | None:
    """The preset's own torque limits on the active joints (None if it sets none)."""
    limits = model.torque_limits()[list(model.active_index)]
    return None if not np.any(np.isfinite(limits)) else tuple(float(v) for v in limits)


def parse_limits(text: str | None, model: ArmModel) -> tuple[float, ...] | None:
    """``--torque-limit T1,T3`` (positive numbers, one per active joint; ``inf`` = none)."""
    if text is None:
        return preset_limits(model)
    m = len(model.active_joints)
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError as exc:
        raise ControllerError(f"--torque-limit must be {m} comma-separated numbers "
                              f"(got {text!r})") from exc
    if len(values) != m or not all(v > 0 and not math.isnan(v) for v in values):
        raise ControllerError(f"--torque-limit must be {m} positive numbers, one per active "
                              f"joint {list(model.active_joints)} (got {text!r})")
    return values


def _params(items: list[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ControllerError(f"--set takes KEY=VALUE (got {item!r})")
        out[key] = yaml.safe_load(value)
    return out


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
    limits = parse_limits(args.torque_limit, model)
    row = build(model, limits, _params(args.params), force=args.force)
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
    parser.add_argument("--preset", "--model", dest="model", default="lai2011_table1",
                        help="model preset name or YAML path (default lai2011_table1)")
    parser.add_argument("--torque-limit", default=None, metavar="T1,T3",
                        help="limits per active joint (N m; default the preset's own)")
    parser.add_argument("--set", dest="params", action="append", metavar="KEY=VALUE",
                        help="torque_limited parameter (repeatable; values parsed as YAML)")
    parser.add_argument("--list", action="store_true", help="list shipped and cached plans")
    parser.add_argument("--force", action="store_true",
                        help="re-plan even if a cached plan exists")
    parser.add_argument("--ship", action="store_true",
                        help="also copy the plan into the package's shipped plans "
                        "(developers: then commit it)")
    parser.set_defaults(func=_run)
