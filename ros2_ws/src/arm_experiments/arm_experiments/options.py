"""The command-line options the experiment verbs share, parsed in one place.

``--preset``/``--model`` (a preset name or YAML path), ``--controller``, ``--set KEY=VALUE``
(controller parameters, values parsed as YAML), ``--torque-limit T1,T3`` and the executor
options of the chunked verbs. Bad values raise :class:`~arm_experiments.errors.OptionError`
(a ValueError: ``armctl`` prints it and exits 2), naming the option and its allowed range.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np
import yaml
from arm_controller.errors import ControllerError
from arm_controller.registry import controller_class
from arm_model import ArmModel

from .errors import OptionError

DEFAULT_MODEL = "lai2011_table1"


def add_model_option(parser: argparse.ArgumentParser, what: str = "") -> None:
    """``--preset``/``--model NAME|PATH`` into ``args.model`` (default lai2011_table1)."""
    parser.add_argument("--preset", "--model", dest="model", default=DEFAULT_MODEL,
                        help=f"model preset name or YAML path{what} (default {DEFAULT_MODEL})")


def add_set_option(parser: argparse.ArgumentParser, what: str = "controller") -> None:
    """``--set KEY=VALUE`` (repeatable) into ``args.params``."""
    parser.add_argument("--set", dest="params", action="append", metavar="KEY=VALUE",
                        help=f"{what} parameter (repeatable; values parsed as YAML)")


def add_torque_limit_option(parser: argparse.ArgumentParser, help_text: str) -> None:
    """``--torque-limit T1,T3`` into ``args.torque_limit`` (text; parse with
    :func:`torque_limits`)."""
    parser.add_argument("--torque-limit", default=None, metavar="T1,T3", help=help_text)


def add_executor_options(parser: argparse.ArgumentParser) -> None:
    """``--executor``, ``--scheduler``, ``--workers`` (:mod:`arm_experiments.chunk_runner`)."""
    parser.add_argument("--executor", default="local",
                        help="local (this process) or dask (a LocalCluster on this machine's "
                        "cores bound to 127.0.0.1, or --scheduler's cluster); default local")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                        help="a running Dask scheduler (with --executor dask)")
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster worker processes (default one per core)")


def floats(text: str, option: str) -> tuple[float, ...]:
    """Comma-separated numbers."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError as exc:
        raise OptionError(f"{option} must be comma-separated numbers (got {text!r})") from exc


def key_values(items: list[str] | None, option: str, numeric: bool) -> dict[str, Any]:
    """``KEY=VALUE`` words: values as numbers (``numeric``) or parsed as YAML."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise OptionError(f"{option} takes KEY=VALUE (got {item!r})")
        if numeric:
            try:
                out[key] = float(value)
            except ValueError as exc:
                raise OptionError(f"{option} {key}: value must be a number (got {value!r})"
                                  ) from exc
        else:
            try:
                out[key] = yaml.safe_load(value)
            except yaml.YAMLError as exc:
                raise OptionError(f"{option} {key}: cannot parse {value!r}") from exc
    return out


def positive_values(text: str, option: str = "--torque-limit",
                    allow_inf: bool = False) -> tuple[float, ...]:
    """Comma-separated numbers > 0 (``inf`` only with ``allow_inf``)."""
    values = floats(text, option)
    if not all(v > 0 and not math.isnan(v) and (allow_inf or math.isfinite(v))
               for v in values):
        kind = "positive numbers (inf: no limit)" if allow_inf else "finite positive numbers"
        raise OptionError(f"{option} must be {kind} (got {text!r})")
    return values


def preset_limits(model: ArmModel, every: bool = True) -> tuple[float, ...] | None:
    """The model's own torque limits on the active joints: None unless all of them
    (``every``) or any of them is finite."""
    limits = model.torque_limits()[list(model.active_index)]
    finite = np.isfinite(limits)
    if not (finite.all() if every else finite.any()):
        return None
    return tuple(float(v) for v in limits)


def torque_limits(text: str | None, model: ArmModel, default: str = "none",
                  allow_inf: bool = False) -> tuple[float, ...] | None:
    """``--torque-limit T1,T3``: one number > 0 per active joint of ``model``.

    Not given: None (``default="none"``), or the model's own limits when all of them are
    finite (``"model"``) or when any is (``"model_any"``). ``allow_inf``: ``inf`` = no limit
    on that joint."""
    if text is None:
        if default == "none":
            return None
        return preset_limits(model, every=default == "model")
    m = len(model.active_joints)
    values = floats(text, "--torque-limit")
    if len(values) != m or not all(v > 0 and not math.isnan(v) and (allow_inf or
                                                                     math.isfinite(v))
                                   for v in values):
        raise OptionError(f"--torque-limit must be {m} positive numbers, one per active "
                          f"joint {list(model.active_joints)} (got {text!r})")
    return values


def controller_option(name: str) -> None:
    """``--controller NAME`` names a built-in, registered or installed (entry point)
    controller."""
    try:
        controller_class(name)
    except ControllerError as exc:
        raise OptionError(f"--controller: {exc}") from exc
