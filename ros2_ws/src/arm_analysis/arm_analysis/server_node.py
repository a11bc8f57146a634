"""``controllability_server``: ``/arm_analysis/controllability`` (arm_interfaces/Controllability).

``ros2 run arm_analysis controllability_server``. A request's ``model`` is a preset name or the
bare name of a model the operator put in ``models_dir`` (``<models_dir>/<name>.yaml``; see
:mod:`arm_analysis.remote`): never a path, nothing else is opened, and any other name gets
``unknown model 'x'; known: [...]``. An empty ``model`` means the node's ``model`` parameter,
which the operator may also set to a YAML path (loaded once at start-up).

Parameters: ``model`` (default ``lai2011_table1``), ``models_dir`` (default empty = presets
only), ``max_links`` (default 4, in [2, 10]: larger models are rejected), ``symbolic_budget_s``
(default 5.0 s, in [0.1, 3600]: the analysis of one request runs in a child process,
:mod:`arm_analysis.worker`, which is killed when the budget is spent), ``warm_up`` (default
true: answer the default query once at start-up, so the first request finds the caches warm).

Each request is checked first (model name, max_links, the lengths of ``configuration``,
``passive_joints`` and ``tests``), then answered by :func:`arm_analysis.answer.answer_query` in
the worker, whose report maps 1:1 to the response fields; the models and the symbolic work are
cached in the worker, whole answers here by request. A bad request, or one over a limit, gets
``success: false`` and the reason in ``message`` (a limit's message starts with its parameter
name and gives its value); a message never quotes a model file. The node never dies of a
request.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import Any

import arm_tools.node_main  # noqa: F401 - first: quiet signals during the imports below
from arm_interfaces.srv import Controllability
from arm_model import ArmParameters, load_model_source
from arm_model.errors import ArmModelError
from arm_tools.node_main import run_node
from arm_tools.node_parameters import declare_parameters, refuse_unknown_overrides
from arm_tools.parameter_specs import find_spec
from arm_tools.topics import CONTROLLABILITY
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from arm_analysis.fields import error_response_fields
from arm_analysis.remote import (
    Limits,
    PreparedQuery,
    UnknownModelError,
    check_links,
    load_model,
    prepare_query,
)
from arm_analysis.server_parameters import PARAMETERS, WHERE
from arm_analysis.worker import QueryWorker

_CACHE_SIZE = 128
Key = tuple[str, ArmParameters, tuple[int, ...], bool, tuple[float, ...], tuple[str, ...]]


class ControllabilityServer(Node):
    def __init__(self, **node_options: Any) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) for composition
        super().__init__("controllability_server", **node_options)
        p = declare_parameters(self, PARAMETERS)
        refuse_unknown_overrides(self, WHERE)
        self.model = str(p["model"])
        self.models_dir = str(p["models_dir"])
        self.limits = Limits(p["max_links"], p["symbolic_budget_s"])
        warm = bool(p["warm_up"])
        self.default_params = self._default_model()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._answers: OrderedDict[Key, dict[str, Any]] = OrderedDict()
        self.worker = QueryWorker()
        self.worker.start()      # it imports while the node comes up
        self.create_service(Controllability, CONTROLLABILITY, self._on_request)
        self.get_logger().info(
            f"serving /arm_analysis/controllability (model {self.model}, models_dir "
            f"{self.models_dir or '(none: presets only)'}, max_links {self.limits.max_links}, "
            f"symbolic_budget_s {self.limits.symbolic_budget_s:g})")
        self._warm_timer = self.create_timer(0.1, self._warm_up) if warm else None

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Parameters are read once at start-up: a change at run time is refused (a NOT_SET
        value would undeclare it), with the limit's range when the value is out of it."""
        reasons = []
        for param in params:
            if find_spec(PARAMETERS, param.name) is None:
                continue
            problem = ""
            if param.name in ("max_links", "symbolic_budget_s"):
                limits = {"max_links": self.limits.max_links,
                          "symbolic_budget_s": self.limits.symbolic_budget_s, param.name:
                          param.value}
                try:
                    Limits(**limits)
                except ValueError as exc:
                    problem = f"{exc}; "
            reasons.append(f"parameter {param.name} "
                           f"({self.describe_parameter(param.name).description}): {problem}"
                           "read at start-up only; restart controllability_server with "
                           f"--ros-args -p {param.name}:=VALUE to change it")
        return SetParametersResult(successful=not reasons, reason="; ".join(reasons))

    def _default_model(self) -> ArmParameters:
        """The ``model`` parameter: operator configuration, so a path is allowed here (a
        ValueError naming the parameter ends the node with exit code 2)."""
        try:
            params = load_model(self.model, self.models_dir)
        except UnknownModelError:
            if "/" not in self.model and not self.model.endswith((".yaml", ".yml")):
                raise ValueError(f"parameter model: {self.model!r} is no preset, no models_dir "
                                 "model and no YAML path") from None
            try:
                params = load_model_source(self.model)
            except ArmModelError as exc:
                raise ValueError(f"parameter model: {exc}") from exc
        try:
            check_links(self.model, params, self.limits)
        except ValueError as exc:
            raise ValueError(f"parameter model: {exc}") from exc
        return params

    def _warm_up(self) -> None:
        if self._warm_timer is not None:
            self._warm_timer.cancel()
            self._warm_timer = None
        start = time.monotonic()
        fields = self._answer(Controllability.Request(model="", gravity=True))
        if not fields["success"]:
            self.get_logger().warning(f"warm-up for {self.model!r} failed: {fields['message']}")
            return
        self.get_logger().info(f"warm-up done in {time.monotonic() - start:.1f} s")

    def _prepare(self, request: Controllability.Request) -> PreparedQuery:
        name = str(request.model)
        params = load_model(name, self.models_dir) if name else self.default_params
        return prepare_query(name or self.model, params, self.limits,
                             [int(j) for j in request.passive_joints], bool(request.gravity),
                             request.configuration, [str(t) for t in request.tests])

    def _answer(self, request: Controllability.Request) -> dict[str, Any]:
        try:
            query = self._prepare(request)
        except ValueError as exc:
            return error_response_fields(exc)
        key: Key = (query.name, query.params, query.passive_joints, bool(query.gravity),
                    query.configuration, query.tests)
        cached = self._answers.get(key)
        if cached is not None:
            self._answers.move_to_end(key)
            return cached
        try:
            fields = self.worker.answer(query, self.limits.symbolic_budget_s)
        except ValueError as exc:     # over the budget, or the worker died
            return error_response_fields(exc)
        if fields["success"]:
            self._answers[key] = fields
            if len(self._answers) > _CACHE_SIZE:
                self._answers.popitem(last=False)
        return fields

    def _on_request(self, request: Controllability.Request,
                    response: Controllability.Response) -> Controllability.Response:
        try:
            fields = self._answer(request)
        except Exception as exc:   # a bug must not end the node
            fields = error_response_fields(exc)
        if not fields["success"]:
            self.get_logger().warning(f"request failed: {fields['message']}")
        for name, value in fields.items():
            setattr(response, name, value)
        return response

    def destroy_node(self) -> None:
        self.worker.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(ControllabilityServer, args, "controllability_server")


if __name__ == "__main__":
    raise SystemExit(main())
