"""Queries from the network: which models a peer may name, and the limits of one request.

A peer's ``model`` is never a path. It is a preset name, or a bare name (``[A-Za-z0-9_.-]+``,
no ``..``) of a model the operator made available in ``models_dir``: ``<models_dir>/<name>.yaml``,
whose real path must stay inside ``models_dir``. Nothing else is opened. Every name that does not
resolve gets the same error (``unknown model 'x'; known: [...]``), so a peer learns nothing about
files outside the catalog, and a models_dir file that fails to parse is reported without
quoting it. Local use (``armctl analyze --model FILE``) calls ``answer_query`` with a path and
is not affected.

:func:`prepare_query` checks a request against :class:`Limits` (``max_links``, the lengths of
``configuration``, ``passive_joints`` and ``tests``) before any work is done; the time budget
of the analysis itself is enforced by :mod:`arm_analysis.worker`. No ROS imports.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml
from arm_model import ArmParameters
from arm_model.presets import preset_names, preset_path

from .errors import QueryError
from .models import TESTS, check_passive_joints

NAME_PATTERN = re.compile(r"[A-Za-z0-9_.-]+")
# A model file is a few hundred bytes; the cap bounds the YAML parse a request can trigger.
MAX_MODEL_BYTES = 64 * 1024
MAX_LINKS_RANGE = (2, 10)
BUDGET_RANGE_S = (0.1, 3600.0)
_SHOWN_CHARS = 64    # longest part of a peer's string echoed back


def shown(text: str) -> str:
    """repr of a peer's string, cut to a length that is safe to echo."""
    return repr(text if len(text) <= _SHOWN_CHARS else text[:_SHOWN_CHARS] + "...")


class UnknownModelError(QueryError):
    """A request names no preset and no model of models_dir (the same message for any cause)."""


class InvalidModelError(QueryError):
    """A models_dir file is not a valid model (its content is never quoted)."""


class LimitError(QueryError):
    """A request exceeds one of the server's limits; ``limit`` names it, ``value`` its value."""

    def __init__(self, limit: str, value: float, message: str) -> None:
        super().__init__(message)
        self.limit, self.value = limit, value


@dataclass(frozen=True)
class Limits:
    """Bounds on the work one request may cause (the server node's parameters)."""

    max_links: int = 4
    symbolic_budget_s: float = 5.0

    def __post_init__(self) -> None:
        low, high = MAX_LINKS_RANGE
        if (isinstance(self.max_links, bool) or not isinstance(self.max_links, int)
                or not low <= self.max_links <= high):
            raise ValueError(f"max_links must be an integer in [{low}, {high}] "
                             f"(got {self.max_links!r})")
        low_s, high_s = BUDGET_RANGE_S
        budget = self.symbolic_budget_s
        if (isinstance(budget, bool) or not isinstance(budget, int | float)
                or not math.isfinite(budget) or not low_s <= budget <= high_s):
            raise ValueError(f"symbolic_budget_s must be a number in [{low_s}, {high_s}] s "
                             f"(got {budget!r})")


def _models_root(models_dir: str | Path | None) -> Path | None:
    if models_dir is None or str(models_dir) == "":
        return None
    return Path(os.path.realpath(models_dir))


def _inside(path: str, root: Path) -> bool:
    return os.path.commonpath([path, str(root)]) == str(root) and path != str(root)


def _catalog_path(name: str, root: Path | None) -> Path | None:
    """``<root>/<name>.yaml`` if it is a regular file whose real path is inside root."""
    if root is None:
        return None
    real = os.path.realpath(root / f"{name}.yaml")
    return Path(real) if _inside(real, root) and os.path.isfile(real) else None


def known_models(models_dir: str | Path | None) -> list[str]:
    """Preset names, then the models_dir names a request may use (presets win on a clash)."""
    presets = preset_names()
    root = _models_root(models_dir)
    extra: list[str] = []
    if root is not None and root.is_dir():
        for entry in sorted(root.glob("*.yaml")):
            name = entry.name[: -len(".yaml")]
            if (valid_name(name) and name not in presets
                    and _catalog_path(name, root) is not None):
                extra.append(name)
    return presets + extra


def valid_name(name: str) -> bool:
    return NAME_PATTERN.fullmatch(name) is not None and ".." not in name


def resolve_model(name: str, models_dir: str | Path | None) -> Path:
    """The file behind a peer's model name: a preset's YAML or ``<models_dir>/<name>.yaml``.

    UnknownModelError, with the same message for every cause (a path, ``..``, a missing file, a
    symlink out of models_dir), otherwise.
    """
    if isinstance(name, str) and valid_name(name):
        if name in preset_names():
            return preset_path(name)
        path = _catalog_path(name, _models_root(models_dir))
        if path is not None:
            return path
    text = name if isinstance(name, str) else str(name)
    raise UnknownModelError(f"unknown model {shown(text)}; known: {known_models(models_dir)}")


@lru_cache(maxsize=64)
def _parse(path: Path, mtime_ns: int, size: int, name: str) -> ArmParameters:
    # mtime and size in the key: an edited file is read again.
    # O_NOFOLLOW: a symlink swapped in after resolve_model's check is not followed.
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as stream:
        text = stream.read(MAX_MODEL_BYTES + 1)
    if len(text) > MAX_MODEL_BYTES:
        raise ValueError("too large")
    return ArmParameters.from_mapping(yaml.safe_load(text), default_name=name)


def load_model(name: str, models_dir: str | Path | None) -> ArmParameters:
    """The parameters of a peer's model name (see :func:`resolve_model`). A file that cannot be
    read or parsed raises InvalidModelError without its content or the parser's message (both
    may quote the file)."""
    path = resolve_model(name, models_dir)
    try:
        info = path.stat()
        return _parse(path, info.st_mtime_ns, info.st_size, name)
    except Exception:  # whatever the cause, the message must not carry the file's text
        raise InvalidModelError(
            f"model {shown(name)} is not a valid model file (at most {MAX_MODEL_BYTES} bytes "
            "of model YAML); the server does not quote it: check it where it is stored with "
            "`armctl analyze controllability --model FILE`") from None


@dataclass(frozen=True)
class PreparedQuery:
    """A request that passed every check; the arguments of ``answer_query``."""

    name: str
    params: ArmParameters
    passive_joints: tuple[int, ...]
    gravity: bool | None
    configuration: tuple[float, ...]
    tests: tuple[str, ...]

    def arguments(self) -> dict[str, Any]:
        return {"model_source": self.params, "passive_joints": list(self.passive_joints),
                "gravity": self.gravity, "configuration": list(self.configuration),
                "tests": list(self.tests)}


def check_links(name: str, params: ArmParameters, limits: Limits) -> None:
    if params.n > limits.max_links:
        raise LimitError("max_links", limits.max_links,
                         f"max_links: model {shown(name)} has {params.n} links; this server "
                         f"analyzes at most max_links = {limits.max_links}")


def prepare_query(name: str, params: ArmParameters, limits: Limits,
                  passive_joints: Sequence[int], gravity: bool | None,
                  configuration: Sequence[float], tests: Sequence[str]) -> PreparedQuery:
    """Check a request's fields against ``limits`` and the model's size, cheaply, before any
    analysis. QueryError (LimitError for a limit) naming the field and its allowed range."""
    check_links(name, params, limits)
    n = params.n
    if len(passive_joints) > n - 1:
        raise LimitError("passive_joints", n - 1,
                         f"passive_joints: {len(passive_joints)} entries; the {n}-link model "
                         f"{shown(name)} allows 0 (the model's own) to {n - 1}")
    passive = check_passive_joints(list(passive_joints), n) if len(passive_joints) else ()
    if len(configuration) not in (0, n, 2 * n):
        raise LimitError("configuration", 2 * n,
                         f"configuration: {len(configuration)} values; the {n}-link model "
                         f"{shown(name)} takes 0 (upright at rest), {n} (angles, rad) or "
                         f"{2 * n} (angles and velocities)")
    if len(tests) > len(TESTS):
        raise LimitError("tests", len(TESTS),
                         f"tests: {len(tests)} entries; at most {len(TESTS)} of "
                         f"{list(TESTS)}")
    unknown = [shown(str(t)) for t in tests if t not in TESTS]
    if unknown:
        raise QueryError(f"tests: unknown test(s) [{', '.join(unknown)}]; allowed: "
                         f"{list(TESTS)} (empty = all that apply)")
    return PreparedQuery(name, params, passive, gravity,
                         tuple(float(v) for v in configuration), tuple(str(t) for t in tests))
