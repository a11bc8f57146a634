"""rcl's parameter services on a node (``~/list_parameters``, ``~/get_parameters``, ...).

They use ``qos_profile_parameters`` and ``rcl_interfaces/srv/*`` as in rclpy, so ``ros2 param``
on a ROS 2 machine and ``armctl param`` both work. Callbacks run in the node's executor.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from arm_tools.embedded.executors import MutuallyExclusiveCallbackGroup
from arm_tools.embedded.messages import get_message, get_service
from arm_tools.embedded.parameters import Parameter, ParameterType
from arm_tools.embedded.qos import qos_profile_parameters
from arm_tools.errors import ParameterError

if TYPE_CHECKING:
    from arm_tools.embedded.node import Node

SERVICES = (
    "describe_parameters",
    "get_parameter_types",
    "get_parameters",
    "list_parameters",
    "set_parameters",
    "set_parameters_atomically",
)


def _result(successful: bool, reason: str = "") -> Any:
    return get_message("rcl_interfaces/msg/SetParametersResult")(
        successful=successful, reason=reason
    )


def _from_msgs(msgs: list[Any]) -> list[Parameter]:
    return [Parameter.from_parameter_msg(m) for m in msgs]


class ParameterService:
    """The six services, bound to one node."""

    def __init__(self, node: Node) -> None:
        self._node = node
        group = MutuallyExclusiveCallbackGroup()
        handlers = {
            "describe_parameters": ("DescribeParameters", self._describe),
            "get_parameter_types": ("GetParameterTypes", self._types),
            "get_parameters": ("GetParameters", self._get),
            "list_parameters": ("ListParameters", self._list),
            "set_parameters": ("SetParameters", self._set),
            "set_parameters_atomically": ("SetParametersAtomically", self._set_atomically),
        }
        for name, (srv, handler) in handlers.items():
            node.create_service(
                get_service(f"rcl_interfaces/srv/{srv}"),
                f"~/{name}",
                handler,
                qos_profile=qos_profile_parameters,
                callback_group=group,
            )

    def _get(self, request: Any, response: Any) -> Any:
        values = []
        for name in request.names:
            param = self._node.get_parameter_or(name)
            values.append(param.get_parameter_value())
        response.values = values
        return response

    def _types(self, request: Any, response: Any) -> Any:
        response.types = [int(self._node.get_parameter_or(n).type_) for n in request.names]
        return response

    def _describe(self, request: Any, response: Any) -> Any:
        Descriptor = get_message("rcl_interfaces/msg/ParameterDescriptor")
        out = []
        for name in request.names:
            declared, descriptor = self._node._descriptors.get(name, (ParameterType.NOT_SET, None))
            out.append(
                Descriptor(
                    name=name,
                    type=int(declared or 0),
                    description=str(getattr(descriptor, "description", "") or ""),
                    read_only=bool(getattr(descriptor, "read_only", False)),
                    dynamic_typing=bool(getattr(descriptor, "dynamic_typing", False)),
                )
            )
        response.descriptors = out
        return response

    def _list(self, request: Any, response: Any) -> Any:
        depth = int(request.depth)
        prefixes = list(request.prefixes)
        names = []
        for name in sorted(self._node._parameters):
            if prefixes and not any(name == p or name.startswith(p + ".") for p in prefixes):
                continue
            if depth and name.count(".") >= depth:
                continue
            names.append(name)
        result = get_message("rcl_interfaces/msg/ListParametersResult")(
            names=names, prefixes=sorted({n.rpartition(".")[0] for n in names if "." in n})
        )
        response.result = result
        return response

    def _set(self, request: Any, response: Any) -> Any:
        results = []
        for param in _from_msgs(list(request.parameters)):
            try:
                (res,) = self._node.set_parameters([param])
                results.append(_result(res.successful, res.reason))
            except ParameterError as exc:
                results.append(_result(False, str(exc)))
        response.results = results
        return response

    def _set_atomically(self, request: Any, response: Any) -> Any:
        try:
            res = self._node.set_parameters_atomically(_from_msgs(list(request.parameters)))
            response.result = _result(res.successful, res.reason)
        except ParameterError as exc:
            response.result = _result(False, str(exc))
        return response
