"""The answer to a controllability query: ``answer_query`` and the report object it returns.

``ControllabilityReport.to_response_fields()`` has exactly the response fields of
``arm_interfaces/srv/Controllability.srv`` (success, message, state_dimension, linear_rank,
linearly_controllable, condition_number, stlc_verdict, accessibility_rank,
vibration_min_singular_value, modal_reachability, details_json), so the service node and
``armctl analyze --json`` say the same thing. Fields of tests that did not run keep their
zero/empty value (``stlc_verdict`` is then ""); ``details_json["tests_run"]`` lists what ran.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
from arm_model import ArmModel, ArmParameters
from arm_model.flexible import FlexibleArmModel

from .errors import NotAnEquilibriumError, QueryError
from .fields import RESPONSE_FIELDS as RESPONSE_FIELDS  # re-exported (their old home)
from .fields import dumps
from .fields import error_response_fields as error_response_fields
from .fields import json_safe as json_safe
from .linear import DEFAULT_RTOL, LinearControllability, linear_at_equilibrium
from .models import TESTS, build_model, parse_configuration, require_equilibrium
from .stlc import DEFAULT_DEPTH, StlcResult, stlc_test
from .vibration import VibrationResult, flexible_model, vibration_test


@dataclass(frozen=True)
class ControllabilityReport:
    """Everything one query found; the service response is ``to_response_fields()``."""

    model: str
    passive_joints: tuple[int, ...]
    gravity: float
    state: tuple[float, ...]
    tests_run: tuple[str, ...]
    linear: LinearControllability | None = None
    stlc: StlcResult | None = None
    vibration: VibrationResult | None = None
    skipped: dict[str, str] = field(default_factory=dict)

    @property
    def state_dimension(self) -> int:
        return len(self.state)

    def summary(self) -> str:
        """One line per test, for the service message and the CLI."""
        lines = []
        if self.linear is not None:
            lin = self.linear
            modes = ", ".join(f"{m.eigenvalue.real:.3g}{m.eigenvalue.imag:+.3g}j"
                              for m in lin.uncontrollable_modes) or "none"
            lines.append(f"linear: rank {lin.rank}/{lin.state_dimension} "
                         f"({'controllable' if lin.controllable else 'not controllable'}), "
                         f"condition number {lin.condition_number:.3g}, "
                         f"PBH-uncontrollable eigenvalues: {modes}")
        if self.stlc is not None:
            lines.append(f"stlc: {self.stlc.verdict} (accessibility rank "
                         f"{self.stlc.accessibility_rank}/{self.state_dimension} at depth "
                         f"{self.stlc.accessibility.depth}): {self.stlc.reason}")
        if self.vibration is not None:
            vib = self.vibration
            lines.append(f"vibration: rank Gamma {vib.rank}/{2 * vib.modes} "
                         f"({'controllable' if vib.controllable else 'not controllable'}), "
                         f"min singular value {vib.min_singular_value:.6g}, alpha = "
                         f"[{', '.join(f'{a:.6g}' for a in vib.modal_reachability)}]"
                         + (f"; {vib.remark}" if vib.remark else ""))
        for test, why in self.skipped.items():
            lines.append(f"{test}: not run ({why})")
        return "\n".join(lines)

    def details(self) -> dict[str, Any]:
        return {"model": self.model, "passive_joints": list(self.passive_joints),
                "gravity": self.gravity, "state": list(self.state),
                "tests_run": list(self.tests_run), "skipped": dict(self.skipped),
                "linear": None if self.linear is None else self.linear.to_dict(),
                "stlc": None if self.stlc is None else self.stlc.to_dict(),
                "vibration": None if self.vibration is None else self.vibration.to_dict()}

    def to_response_fields(self) -> dict[str, Any]:
        """The Controllability.srv response, field for field (condition_number may be inf)."""
        return {
            "success": True,
            "message": self.summary(),
            "state_dimension": self.state_dimension,
            "linear_rank": 0 if self.linear is None else self.linear.rank,
            "linearly_controllable": self.linear is not None and self.linear.controllable,
            "condition_number": 0.0 if self.linear is None else self.linear.condition_number,
            "stlc_verdict": "" if self.stlc is None else self.stlc.verdict,
            "accessibility_rank": 0 if self.stlc is None else self.stlc.accessibility_rank,
            "vibration_min_singular_value": (0.0 if self.vibration is None
                                             else self.vibration.min_singular_value),
            "modal_reachability": ([] if self.vibration is None
                                   else list(self.vibration.modal_reachability)),
            "details_json": dumps(self.details()),
        }


def _check_tests(tests: Sequence[str] | None) -> tuple[str, ...]:
    if tests is None:
        return ()
    if isinstance(tests, str):
        raise QueryError(f"tests must be a list of names from {list(TESTS)} (got {tests!r})")
    unknown = [t for t in tests if t not in TESTS]
    if unknown:
        raise QueryError(f"tests: unknown test(s) {unknown}; allowed: {list(TESTS)} "
                         "(empty = all that apply)")
    return tuple(dict.fromkeys(tests))


@lru_cache(maxsize=64)
def _cached_model(source: str | ArmParameters, passive: tuple[int, ...] | None,
                  gravity: bool | None) -> ArmModel:
    return build_model(source, passive, gravity)


@lru_cache(maxsize=32)
def _cached_flexible(source: str | ArmParameters, passive: tuple[int, ...] | None,
                     gravity: bool | None, all_links_flexible: bool) -> FlexibleArmModel:
    return flexible_model(_cached_model(source, passive, gravity).params, all_links_flexible)


def answer_query(model_source: str | ArmParameters, passive_joints: Sequence[int] | None = None,
                 gravity: bool | None = None, configuration: Sequence[float] | None = None,
                 tests: Sequence[str] | None = None, *, depth: int = DEFAULT_DEPTH,
                 rtol: float = DEFAULT_RTOL,
                 all_links_flexible: bool = False) -> ControllabilityReport:
    """Run the requested tests (Controllability.srv semantics) and return the report.

    ``model_source``: preset name, YAML path or parameters (a request from the network is
    resolved and checked by :mod:`arm_analysis.remote` first: never pass a peer's string here,
    it is opened as a path); ``passive_joints`` 1-based (empty/None = the model's own);
    ``gravity``: on/off (None = the model's own); ``configuration``: 0, N or 2N numbers (empty =
    upright at rest); ``tests``: any of "linear", "stlc", "vibration" (empty = all that apply:
    linear and stlc at equilibria, vibration when a link is flexible).
    """
    if not isinstance(model_source, ArmParameters) and (
            not isinstance(model_source, str) or not model_source):
        raise QueryError("model must be a preset name or a model YAML path (got empty)")
    requested = _check_tests(tests)
    passive = tuple(int(j) for j in passive_joints) if passive_joints else None
    model = _cached_model(model_source, passive, gravity)
    x = parse_configuration(configuration, model.n)
    chosen = list(requested or TESTS)
    skipped: dict[str, str] = {}
    if not requested:
        try:
            require_equilibrium(model, x, "linear/stlc")
        except NotAnEquilibriumError as exc:
            for test in ("linear", "stlc"):
                chosen.remove(test)
                skipped[test] = str(exc)
        if not any(link.flexible is not None for link in model.params.links) \
                and not all_links_flexible:
            chosen.remove("vibration")
            skipped["vibration"] = "the model has no flexible link"
    linear = linear_at_equilibrium(model, x, rtol) if "linear" in chosen else None
    stlc = stlc_test(model, x, depth, rtol, linear) if "stlc" in chosen else None
    vibration = None
    if "vibration" in chosen:
        flexible = _cached_flexible(model_source, passive, gravity, all_links_flexible)
        vibration = vibration_test(flexible, x[: model.n], rtol)
        notes = [vibration.remark] if vibration.remark else []
        if np.any(x[model.n:]):
            notes.append("velocities ignored: eq. (11) drops Coriolis/centrifugal terms")
        if model.params.gravity != 0.0:
            notes.append("gravity ignored: the assumed-modes model (11) has none")
        vibration = replace(vibration, remark="; ".join(notes))
    return ControllabilityReport(model.params.name, model.passive_joints, model.params.gravity,
                                 tuple(float(v) for v in x), tuple(chosen), linear, stlc,
                                 vibration, skipped)
