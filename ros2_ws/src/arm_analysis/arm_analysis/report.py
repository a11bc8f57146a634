"""Deprecated (one release): :mod:`arm_analysis.answer` is the new name of this module.

``from arm_analysis.report import answer_query`` (the README's snippet before issue 18) still
works and warns with a DeprecationWarning.
"""

from __future__ import annotations

import warnings

from arm_analysis.answer import ControllabilityReport, answer_query
from arm_analysis.fields import RESPONSE_FIELDS, dumps, error_response_fields, json_safe

__all__ = ["RESPONSE_FIELDS", "ControllabilityReport", "answer_query", "dumps",
           "error_response_fields", "json_safe"]

warnings.warn("arm_analysis.report is deprecated: import from arm_analysis.answer",
              DeprecationWarning, stacklevel=2)
