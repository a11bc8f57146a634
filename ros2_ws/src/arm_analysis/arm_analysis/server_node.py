"""``controllability_server``: ``/arm_analysis/controllability`` (arm_interfaces/Controllability).

``ros2 run arm_analysis controllability_server``; parameter ``model`` (preset or YAML path)
answers requests whose ``model`` is empty, ``warm_up`` (default true) answers the default
query for it once at start-up. Each request is answered by
:func:`arm_analysis.report.answer_query`, whose report maps 1:1 to the response fields; the
models and the symbolic work are cached there, and whole answers are cached here by request.
A bad request (unknown model, out-of-range joint, malformed configuration, unknown test)
gets ``success: false`` and the error in ``message``; the node never dies of a request.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import Any

import arm_tools.node_main  # noqa: F401 - first: quiet signals during the imports below
from arm_interfaces.srv import Controllability
from arm_tools.node_main import run_node
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from arm_analysis.report import answer_query, error_response_fields

_CACHE_SIZE = 128
Key = tuple[str, tuple[int, ...], bool, tuple[float, ...], tuple[str, ...]]


class ControllabilityServer(Node):
    def __init__(self, **node_options: Any) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) for composition
        super().__init__("controllability_server", **node_options)
        descriptor = ParameterDescriptor(
            description="model used when a request's model is empty (preset or YAML path)")
        self.model = str(self.declare_parameter("model", "lai2011_table1", descriptor).value)
        warm = self.declare_parameter("warm_up", True, ParameterDescriptor(
            description="answer the default query for `model` once at start-up, so the first "
            "request does not wait for the symbolic work (a few seconds)")).value
        self._answers: OrderedDict[Key, dict[str, Any]] = OrderedDict()
        self.create_service(Controllability, "/arm_analysis/controllability", self._on_request)
        self.get_logger().info(f"serving /arm_analysis/controllability (model {self.model})")
        self._warm_timer = self.create_timer(0.1, self._warm_up) if warm else None

    def _warm_up(self) -> None:
        if self._warm_timer is not None:
            self._warm_timer.cancel()
            self._warm_timer = None
        start = time.monotonic()
        try:
            self._answer(Controllability.Request(model=self.model, gravity=True))
        except Exception as exc:  # a bad default model: each request reports it
            self.get_logger().warning(f"warm-up for {self.model!r} failed: {exc}")
            return
        self.get_logger().info(f"warm-up done in {time.monotonic() - start:.1f} s")

    def _answer(self, request: Controllability.Request) -> dict[str, Any]:
        key: Key = (request.model or self.model,
                    tuple(int(j) for j in request.passive_joints), bool(request.gravity),
                    tuple(float(v) for v in request.configuration),
                    tuple(str(t) for t in request.tests))
        cached = self._answers.get(key)
        if cached is not None:
            self._answers.move_to_end(key)
            return cached
        report = answer_query(key[0], list(key[1]), key[2], list(key[3]), list(key[4]))
        fields = report.to_response_fields()
        self._answers[key] = fields
        if len(self._answers) > _CACHE_SIZE:
            self._answers.popitem(last=False)
        return fields

    def _on_request(self, request: Controllability.Request,
                    response: Controllability.Response) -> Controllability.Response:
        try:
            fields = self._answer(request)
        except Exception as exc:
            self.get_logger().warning(f"request failed: {exc}")
            fields = error_response_fields(exc)
        for name, value in fields.items():
            setattr(response, name, value)
        return response


def main(args: list[str] | None = None) -> int:
    return run_node(ControllabilityServer, args, "controllability_server")


if __name__ == "__main__":
    raise SystemExit(main())
