"""controllability_server's parameters: the table the node declares from and ``armctl launch``
checks (plain data, :class:`arm_tools.parameter_specs.ParameterSpec`; no rclpy)."""

from __future__ import annotations

from arm_tools.parameter_specs import ParameterSpec, Range

from .remote import BUDGET_RANGE_S, MAX_LINKS_RANGE

NODE = "controllability_server"

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("model", "lai2011_table1", "string", None,
                  "model for requests whose model is empty: a preset, a models_dir name or a "
                  "YAML path (read once at start-up)"),
    ParameterSpec("models_dir", "", "string", None,
                  "directory of <name>.yaml models requests may name (bare names only); "
                  "empty = presets only"),
    ParameterSpec("max_links", 4, "integer", Range(*MAX_LINKS_RANGE),
                  "requests for models with more links are rejected"),
    ParameterSpec("symbolic_budget_s", 5.0, "double", Range(*BUDGET_RANGE_S),
                  "seconds of analysis one request may take; the worker process doing it is "
                  "killed after that"),
    ParameterSpec("warm_up", True, "bool", None,
                  "answer the default query for `model` once at start-up, so the first request "
                  "does not wait for the symbolic work (a few seconds)"),
)

#: Where a user finds the list (named in the error for an unknown parameter).
WHERE = ("table: arm_analysis/server_parameters.py; README, Nodes: "
         "controllability_server")
