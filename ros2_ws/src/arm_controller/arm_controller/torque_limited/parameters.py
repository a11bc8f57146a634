"""The parameters of ``torque_limited``: defaults, checks (errors name the parameter and its
range), the switching thresholds of the law and the settings a plan depends on."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_controller.errors import ControllerError

from . import design
from .dynamics import Array

#: parameter name -> default (the controller's ``defaults``)
DEFAULTS: Mapping[str, Any] = {
    "margin": 0.85,              # the plan uses this fraction of each limit
    "plan_dt": 1e-3,             # s, sampling of the plan and of the TVLQR gains
    "q_track": [10, 10, 10, 1, 1, 1],
    "r_track": [0.01, 0.01],
    "q_balance": [10, 10, 10, 1, 1, 1],
    "r_balance": [0.05, 0.05],
    "q_hanging": [1, 1, 1, 3, 3, 3],
    "r_hanging": [0.01, 0.01],
    "roa_level": None,           # None: estimated by simulation (design.estimate_roa_level)
    "exit_factor": 20.0,         # leave balance when x^T P x > exit_factor * roa_level
    "start_angle_tol": 0.05,     # rad: how close to the hanging rest the plan may start
    "start_rate_tol": 0.2,       # rad/s
    "abort_angle": 0.6,          # rad: tracking error that aborts the plan
    "plan_source": "auto",       # auto: stored plan, else plan now and cache; stored: only
    "max_rate": 20.0,            # rad/s: the plan keeps every |dq_i| below this (inf: none)
}
PLAN_SOURCES = ("auto", "stored")


def positive(params: Mapping[str, Any], key: str, upper: float = math.inf) -> float:
    """``params[key]`` as a number in (0, upper]."""
    try:
        value = float(params[key])
    except (TypeError, ValueError) as exc:
        raise ControllerError(f"{key} must be a number (got {params[key]!r})") from exc
    if not (math.isfinite(value) and 0 < value <= upper):
        raise ControllerError(f"{key} must be in (0, {upper}] (got {value})")
    return value


def diagonal(value: Any, size: int, key: str) -> Array:
    """A diagonal weight matrix from ``size`` finite positive weights (or one for all)."""
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.shape != (size,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ControllerError(f"{key} must be {size} finite positive weights (or one) "
                              f"(got {value!r})")
    return np.diag(arr)


def rate_bound(params: Mapping[str, Any]) -> float:
    """``max_rate``: a joint-rate bound in rad/s, > 0 (``.inf`` for none)."""
    try:
        value = float(params["max_rate"])
    except (TypeError, ValueError) as exc:
        raise ControllerError(f"max_rate must be a number of rad/s > 0 or inf (got "
                              f"{params['max_rate']!r})") from exc
    if not value > 0:
        raise ControllerError(f"max_rate must be in (0, inf] rad/s (got {value})")
    return value


@dataclass(frozen=True)
class Switching:
    """The law's switching thresholds and where its plan may come from."""

    exit_factor: float      # leave balance when x^T P x > exit_factor * roa
    start_angle: float      # rad: start the plan this close to the hanging rest ...
    start_rate: float       # rad/s: ... and this slow
    abort: float            # rad: tracking error that aborts the plan
    plan_source: str        # "auto" (stored, else plan and cache) or "stored" (only)


def switching(params: Mapping[str, Any]) -> Switching:
    """The checked switching thresholds and plan source of ``params``."""
    checked = Switching(positive(params, "exit_factor"), positive(params, "start_angle_tol"),
                        positive(params, "start_rate_tol"), positive(params, "abort_angle"),
                        params["plan_source"])
    if checked.plan_source not in PLAN_SOURCES:
        raise ControllerError(f"plan_source must be 'auto' or 'stored' (got "
                              f"{checked.plan_source!r})")
    return checked


def plan_settings(params: Mapping[str, Any]) -> dict[str, Any]:
    """The checked parameters that enter the plan, plus the planner's own settings: what the
    plan key hashes (:func:`.store.plan_key`) and :func:`.design.design_plan` reads."""
    level = params["roa_level"]
    return {"margin": positive(params, "margin", 1.0),
            "plan_dt": positive(params, "plan_dt", 0.01),
            **{name: np.diag(diagonal(params[name], size, name)).tolist()
               for name, size in (("q_track", 6), ("r_track", 2), ("q_balance", 6),
                                  ("r_balance", 2), ("q_hanging", 6), ("r_hanging", 2))},
            "roa_level": None if level is None else
            positive({"roa_level": level}, "roa_level"),
            **{name: positive(params, name) for name in
               ("abort_angle", "exit_factor", "start_angle_tol", "start_rate_tol")},
            "max_rate": rate_bound(params),
            **design.PLANNER_SETTINGS}
