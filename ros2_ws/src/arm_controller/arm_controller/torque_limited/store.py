"""The plan store of ``torque_limited``: shipped plans, the on-disk cache, and the markers of
searches that found no plan (lookup, caching and no-plan markers all live here).

Planning (collocation, TVLQR, the region-of-attraction estimate) takes 10-60 s; a stored plan
loads in milliseconds. A plan is stored as one compressed ``.npz`` named by its key,
``plan-<key>.npz``; the key is a hash of everything the stored arrays depend on: the model's
dynamic coefficients (Lai 2011 eq. (6): a_jk, beta_j, friction), the torque limits, the
controller parameters that enter the plan and the gains, the planner's settings and
:data:`PLANNER_VERSION`. Lookup order:

1. shipped: ``arm_controller/plans/`` (package data; the presets at their default limits,
   built by ``armctl plan --ship``);
2. cached: ``$XDG_CACHE_HOME/arm_controller/plans/`` (default ``~/.cache``), written after
   every on-demand planning and by ``armctl plan``.

Every load is validated: the stored key and version must match, the arrays must have the
expected shapes and be finite, the plan must start at the hanging rest within its torque
bounds, and the reference must be reproduced by re-integrating the stored knots with the
*current* dynamics (so a plan made for other coefficients is never flown). A file that fails
is ignored (and a cached one replaced). A search that found no plan leaves
``noplan-<key>.txt`` in the cache with its message, so the same request fails at once next
time (``armctl plan --force`` searches again). :func:`obtain` is the whole policy: find,
else (unless only stored plans are allowed) call the planner it is given, cache what it
returns, remember what it could not find.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from arm_model import ArmModel

from arm_controller.errors import ControllerError

from .collocation import resample
from .dynamics import HANGING_STATE, Array

#: Bump when the planner's algorithm changes what it returns (invalidates every stored plan).
PLANNER_VERSION = 4
#: the package data ``arm_controller/plans/`` (``armctl plan --ship`` writes there)
SHIPPED_DIR = Path(__file__).resolve().parent.parent / "plans"
#: the reference must match the re-integrated knots to this (rad, rad/s)
REPLAY_TOLERANCE = 1e-9


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/arm_controller/plans`` (``~/.cache/...`` when unset or empty)."""
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "arm_controller" / "plans"


#: How long planning takes here (README "Measured here": 51-61 s for lai2011_table1 at 30 / 40
#: N m, 12 s for it at 48 / 48 N m); told to the user before a plan starts.
PLANNING_TIME = ("usually 10-60 s here, minutes when it has to retry within smaller bounds")


def planning_notice(model_name: str, limits: Sequence[float], key: str) -> str:
    """What is said before planning starts: that it starts, how long it may take, and where
    the plan will be cached."""
    return (f"torque_limited: no stored swing-up plan for {model_name} at "
            f"{[round(float(v), 6) for v in limits]} N m (key {key}); planning one now, "
            f"{PLANNING_TIME}; it will be cached as {cache_dir() / f'plan-{key}.npz'} "
            "(`armctl plan --list` lists the stored plans)")


def json_floats(values: Any) -> list[float | str]:
    """JSON-stable floats (repr round-trips; inf as a string)."""
    out: list[float | str] = []
    for v in np.asarray(values, dtype=float).ravel().tolist():
        out.append(v if math.isfinite(v) else repr(v))
    return out


def plan_key(model: ArmModel, limits: Array, settings: Mapping[str, Any]) -> str:
    """The hash that names a stored plan (see the module docstring)."""
    c = model.coefficients
    blob = {"version": PLANNER_VERSION,
            "model": {"a": json_floats(c.a), "beta": json_floats(c.beta),
                      "friction": json_floats(c.friction), "n": model.n,
                      "passive": list(model.passive_joints)},
            "limits": json_floats(limits),
            "settings": {k: (None if v is None else
                             v if isinstance(v, str) else json_floats(v))
                         for k, v in sorted(settings.items())}}
    text = json.dumps(blob, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class StoredPlan:
    """What a plan file holds: the collocated knots, the resampled plan with its TVLQR gains,
    the two LQR gains, the verified level c, and descriptive metadata."""

    key: str
    knots: Array        # (N+1, 6)
    knot_u: Array       # (N, 2)
    dt: float
    x: Array            # (K, 6)
    u: Array            # (K, 2)
    gains: Array        # (K, 2, 6)
    goal: Array         # (6,)
    bounds: Array       # (2,)
    defect: float
    k_bal: Array        # (2, 6)
    p_bal: Array        # (6, 6)
    k_hang: Array       # (2, 6)
    roa: float
    meta: dict[str, Any]

    @property
    def plan_duration(self) -> float:
        return self.x.shape[0] * self.dt


_ARRAYS = ("knots", "knot_u", "x", "u", "gains", "goal", "bounds", "k_bal", "p_bal", "k_hang")


def save(path: Path, plan: StoredPlan) -> None:
    """Write ``plan`` to ``path`` (compressed npz), atomically (temporary file + rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with tmp.open("wb") as handle:
        np.savez_compressed(handle, key=np.array(plan.key), version=np.array(PLANNER_VERSION),
                            dt=np.array(plan.dt), defect=np.array(plan.defect),
                            roa=np.array(plan.roa), meta=np.array(json.dumps(plan.meta)),
                            **{name: getattr(plan, name) for name in _ARRAYS})
    tmp.replace(path)


def _replay(model: ArmModel, knots: Array, knot_u: Array, dt: float, samples: int) -> Array:
    """The reference at dt re-integrated from every knot with the current dynamics (the
    planner's own resampling, :func:`.collocation.resample`)."""
    return resample(model, knots, knot_u, dt, samples // knot_u.shape[0])


def load(path: Path, key: str, model: ArmModel) -> StoredPlan | None:
    """The plan in ``path`` if it exists and is valid for ``key`` and ``model``, else None."""
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key or int(data["version"]) != PLANNER_VERSION:
                return None
            arrays = {name: np.array(data[name], dtype=float) for name in _ARRAYS}
            plan = StoredPlan(key=key, dt=float(data["dt"]), defect=float(data["defect"]),
                              roa=float(data["roa"]), meta=json.loads(str(data["meta"])),
                              **arrays)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        print(f"torque_limited: ignoring unreadable plan {path}: {exc}", file=sys.stderr)
        return None
    problem = _invalid(plan, model)
    if problem:
        print(f"torque_limited: ignoring plan {path}: {problem}", file=sys.stderr)
        return None
    return plan


def _invalid(plan: StoredPlan, model: ArmModel) -> str:
    """Why ``plan`` cannot be flown on ``model`` ("" if it can)."""
    n_int = plan.knot_u.shape[0] if plan.knot_u.ndim == 2 else -1
    k = plan.x.shape[0] if plan.x.ndim == 2 else -1
    shapes = {"knots": (n_int + 1, 6), "knot_u": (n_int, 2), "x": (k, 6), "u": (k, 2),
              "gains": (k, 2, 6), "goal": (6,), "bounds": (2,), "k_bal": (2, 6),
              "p_bal": (6, 6), "k_hang": (2, 6)}
    for name, shape in shapes.items():
        value = getattr(plan, name)
        if value.shape != shape or not np.all(np.isfinite(value)):
            return f"{name} must be a finite array of shape {shape} (got {value.shape})"
    if n_int < 1 or k < 1 or not (plan.dt > 0 and k % n_int == 0):
        return f"inconsistent sizes: {n_int} intervals, {k} samples at dt={plan.dt}"
    if not (math.isfinite(plan.roa) and plan.roa > 0):
        return f"roa must be > 0 (got {plan.roa})"
    if np.any(np.abs(plan.u) > plan.bounds * (1 + 1e-12)):
        return "feedforward torques exceed the plan's bounds"
    if np.max(np.abs(plan.knots[0] - HANGING_STATE)) > 1e-12:
        return "the plan does not start at the hanging rest"
    replay = _replay(model, plan.knots, plan.knot_u, plan.dt, k)
    gap = float(np.max(np.abs(replay - plan.x)))
    if gap > REPLAY_TOLERANCE:
        return (f"the stored reference is not reproduced by this model's dynamics "
                f"(gap {gap:.1e} > {REPLAY_TOLERANCE:g})")
    return ""


def find(key: str, model: ArmModel) -> tuple[StoredPlan, Path] | None:
    """The shipped, else the cached, valid plan for ``key`` (and its file)."""
    name = f"plan-{key}.npz"
    for folder in (SHIPPED_DIR, cache_dir()):
        plan = load(folder / name, key, model)
        if plan is not None:
            return plan, folder / name
    return None


def listing() -> list[dict[str, Any]]:
    """Every stored plan file: where (shipped / cached), its key and metadata."""
    rows: list[dict[str, Any]] = []
    for where, folder in (("shipped", SHIPPED_DIR), ("cached", cache_dir())):
        for path in sorted(folder.glob("plan-*.npz")):
            try:
                with np.load(path, allow_pickle=False) as data:
                    meta = json.loads(str(data["meta"]))
                    version = int(data["version"])
            except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
                rows.append({"where": where, "file": str(path), "error": str(exc)})
                continue
            rows.append({"where": where, "file": str(path), "version": version, **meta})
    for path in sorted(cache_dir().glob("noplan-*.txt")):
        rows.append({"where": "cached", "file": str(path), "no_plan": path.read_text().strip()})
    return rows


def plan_metrics(x: Array, dt: float) -> dict[str, Any]:
    """Peak |dq_i| (rad/s) and turns of each link (absolute angle phi = cumulative sum of q,
    total rotation int |dphi_j/dt| dt / 2 pi and net rotation / 2 pi) along a reference."""
    dphi = np.cumsum(x[:, 3:], axis=1)
    phi = np.cumsum(x[:, :3], axis=1)
    return {"peak_abs_dq": np.abs(x[:, 3:]).max(axis=0).round(3).tolist(),
            "turns_total": (np.abs(dphi).sum(axis=0) * dt / (2 * math.pi)).round(3).tolist(),
            "turns_net": ((phi[-1] - phi[0]) / (2 * math.pi)).round(3).tolist()}


def no_plan_marker(key: str) -> Path:
    """Where a search that found no plan for ``key`` is remembered (its message)."""
    return cache_dir() / f"noplan-{key}.txt"


def obtain(model: ArmModel, limits: Array, key: str, planner: Callable[[], StoredPlan],
           stored_only: bool = False, replan: bool = False) -> tuple[StoredPlan, Path]:
    """The plan for ``key`` and its file: shipped or cached (unless ``replan``), else made by
    ``planner`` and cached (a read-only cache only warns). ControllerError when
    ``stored_only`` and none is stored, when an earlier search for ``key`` found nothing
    (its marker, unless ``replan``), or when ``planner`` raises it (then remembered)."""
    found = None if replan else find(key, model)
    if found is not None:
        return found
    if stored_only:
        raise ControllerError(
            f"plan_source=stored: no stored torque_limited plan for model "
            f"{model.params.name!r}, limits {limits.tolist()} and these parameters "
            f"(key {key}; looked in {SHIPPED_DIR} and {cache_dir()}); "
            f"build it with `armctl plan --preset {model.params.name} "
            f"--torque-limit {','.join(f'{v:g}' for v in limits)}` or set "
            "plan_source=auto")
    # A search that found nothing is remembered too (it can take minutes).
    marker = no_plan_marker(key)
    if not replan and marker.is_file():
        raise ControllerError(f"{marker.read_text().strip()} (remembered in {marker}; "
                              "`armctl plan ... --force` searches again)")
    print(planning_notice(model.params.name, limits.tolist(), key), file=sys.stderr,
          flush=True)
    try:
        stored = planner()
    except ControllerError as exc:
        try:
            marker.parent.mkdir(parents=True, exist_ok=True)
            marker.write_text(f"{exc}\n")
        except OSError:
            pass
        raise
    marker.unlink(missing_ok=True)
    path = cache_dir() / f"plan-{key}.npz"
    try:
        save(path, stored)
    except OSError as exc:     # a read-only cache is not fatal: plan next time again
        print(f"torque_limited: cannot cache the plan in {path}: {exc}", file=sys.stderr)
    return stored, path
