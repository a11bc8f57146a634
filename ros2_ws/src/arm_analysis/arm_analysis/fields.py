"""The Controllability.srv response as a dictionary: JSON helpers and the error response.

Kept apart from ``report`` (which imports sympy through the STLC test) so the service node,
which only relays answers its worker computed, starts without the symbolic stack.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

RESPONSE_FIELDS = ("success", "message", "state_dimension", "linear_rank",
                   "linearly_controllable", "condition_number", "stlc_verdict",
                   "accessibility_rank", "vibration_min_singular_value", "modal_reachability",
                   "details_json")


def json_safe(value: Any) -> Any:
    """Plain JSON: non-finite floats become null, complex numbers [re, im], arrays lists."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, complex):
        return [json_safe(value.real), json_safe(value.imag)]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    return value


def dumps(value: Any, indent: int | None = None) -> str:
    return json.dumps(json_safe(value), indent=indent, allow_nan=False)


def error_response_fields(error: Exception) -> dict[str, Any]:
    """The response for a query that failed: success false and the error's message."""
    return {"success": False, "message": str(error), "state_dimension": 0, "linear_rank": 0,
            "linearly_controllable": False, "condition_number": 0.0, "stlc_verdict": "",
            "accessibility_rank": 0, "vibration_min_singular_value": 0.0,
            "modal_reachability": [],
            "details_json": dumps({"error": type(error).__name__, "message": str(error)})}
