"""Building the model a query names, and validating configurations (shared by every test)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from arm_model import ArmModel, ArmParameters, load_model_source
from arm_model.errors import ArmModelError
from numpy.typing import NDArray

from .errors import NotAnEquilibriumError, QueryError

Array = NDArray[np.floating[Any]]

TESTS = ("linear", "stlc", "vibration")   # the tests a query may ask for
# Gravity used when a query asks for gravity on a model whose own gravity is 0 (Lai 2011's g).
STANDARD_GRAVITY = 9.8
# A passive joint counts as unloaded when its gravity torque is at most this (N m).
EQUILIBRIUM_ATOL = 1e-9


def check_passive_joints(passive_joints: Sequence[Any], n: int) -> tuple[int, ...]:
    """1-based passive joint numbers: integers in [1, n], no duplicates, at least one joint
    left active; QueryError naming ``passive_joints`` otherwise."""
    joints = []
    for j in passive_joints:
        if isinstance(j, bool) or not isinstance(j, int | np.integer) or not 1 <= int(j) <= n:
            raise QueryError(f"passive_joints entries must be integers in [1, {n}] "
                             f"(1-based; got {list(passive_joints)!r})")
        joints.append(int(j))
    if len(set(joints)) != len(joints):
        raise QueryError(f"passive_joints has duplicates ({joints})")
    if not 1 <= len(joints) < n:
        raise QueryError(f"passive_joints must name between 1 and {n - 1} of the {n} joints "
                         f"(got {joints})")
    return tuple(sorted(joints))


def build_model(source: str | ArmParameters, passive_joints: Sequence[int] | None = None,
                gravity: bool | None = None) -> ArmModel:
    """The model of a query: a preset name or YAML path (or parameters), with the passive
    joints replaced when given (1-based) and gravity switched on/off when given.

    ``gravity=True`` keeps the model's own g, or uses STANDARD_GRAVITY when the model's g is 0
    (the Chen 2007 preset is horizontal); ``gravity=False`` sets g = 0 (horizontal plane).
    """
    try:
        params = source if isinstance(source, ArmParameters) else load_model_source(source)
    except ArmModelError as exc:
        raise QueryError(f"model: {exc}") from exc
    changes: dict[str, Any] = {}
    if passive_joints is not None and len(passive_joints) > 0:
        changes["passive_joints"] = check_passive_joints(passive_joints, params.n)
    if gravity is not None:
        if not isinstance(gravity, bool | np.bool_):
            raise QueryError(f"gravity must be true or false (got {gravity!r})")
        changes["gravity"] = (params.gravity or STANDARD_GRAVITY) if gravity else 0.0
    return ArmModel(params.with_changes(**changes) if changes else params)


def parse_configuration(configuration: Sequence[float] | Array | None, n: int) -> Array:
    """A state x = (q, dq) of shape (2n,): empty/None = upright at rest, n values = angles at
    rest, 2n values = angles and velocities. QueryError naming ``configuration`` otherwise."""
    if configuration is None:
        return np.zeros(2 * n)
    values = np.asarray(configuration, dtype=float)
    if values.ndim != 1 or values.size not in (0, n, 2 * n):
        raise QueryError(f"configuration must hold 0, {n} (angles, rad) or {2 * n} "
                         f"(angles and velocities) numbers (got shape {values.shape})")
    if not np.all(np.isfinite(values)):
        raise QueryError(f"configuration must be finite (got {values.tolist()})")
    if values.size == 0:
        return np.zeros(2 * n)
    if values.size == n:
        return np.concatenate([values, np.zeros(n)])
    return values


def require_equilibrium(model: ArmModel, x: Array, test: str) -> None:
    """NotAnEquilibriumError unless x is at rest and gravity leaves every passive joint
    unloaded (then f(x) = 0 for the system (6) with some holding torque on active joints)."""
    n = model.n
    if np.any(x[n:] != 0.0):
        raise NotAnEquilibriumError(
            f"the {test} test is defined at equilibria only: configuration velocities must be "
            f"0 (got {x[n:].tolist()} rad/s)")
    load = model.gravity(x[:n])[model.passive_index]
    if np.any(np.abs(load) > EQUILIBRIUM_ATOL):
        raise NotAnEquilibriumError(
            f"the {test} test is defined at equilibria only: at q={x[:n].tolist()} gravity "
            f"loads passive joint(s) {list(model.passive_joints)} with {load.tolist()} N m "
            f"(must be within {EQUILIBRIUM_ATOL}); try the upright (all zero) or --no-gravity")
