"""The swing-up graph, described once for both launchers.

``launch/swingup.launch.py`` (``ros2 launch arm_bringup swingup.launch.py``) turns each
:class:`NodeSpec` into a ``launch_ros.actions.Node``; ``armctl launch arm_bringup swingup``
(:mod:`arm_bringup.launcher`) starts each as its own process through ``armctl run``'s
resolution, or with ``--compose`` all of them in one process (``graph_container``,
:mod:`arm_bringup.compose`, which builds each node from its ``component`` class). Both pass
``config/swingup.yaml`` as the parameters file, so a parameter changed there changes both. The
recorder ends the run (balance held, or ``max_sim_time``); both launchers shut the graph down
when it exits.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from arm_tools.parameter_specs import (
    ParameterSpec,
    ParameterSpecError,
    check_value,
    find_spec,
    unknown_parameter_message,
)

PACKAGE = "arm_bringup"


@dataclass(frozen=True)
class NodeSpec:
    package: str
    executable: str
    name: str          # node name = key of its section in the parameters file
    component: str     # "module:Class" of the node, for composition in one process
    # The non-node module of the node's parameter table: PARAMETERS (ParameterSpecs), WHERE
    # and, where names are dynamic, find_parameter(name) and parameter_names(prefix).
    parameters: str
    ends_run: bool = False


# Start order matters for lockstep determinism: listeners first, the sim (t = 0) last.
SWINGUP = (
    NodeSpec("arm_bringup", "graph_recorder", "graph_recorder",
             "arm_bringup.recorder_node:RecorderNode", "arm_bringup.recorder_parameters",
             ends_run=True),
    NodeSpec("arm_analysis", "controllability_server", "controllability_server",
             "arm_analysis.server_node:ControllabilityServer", "arm_analysis.server_parameters"),
    NodeSpec("arm_controller", "swingup", "swingup", "arm_controller.swingup_node:SwingupNode",
             "arm_controller.swingup_parameters"),
    NodeSpec("arm_sim", "sim_node", "sim_node", "arm_sim.sim_node:SimNode", "arm_sim.parameters"),
)

GRAPHS = {"swingup": SWINGUP}
#: Declared by every rclpy node itself (rclpy's TimeSource, rcl's type description service).
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")


def check_parameter(spec: NodeSpec, name: str, value: Any) -> None:
    """Raise ParameterSpecError (a ValueError) unless ``name`` is a parameter of the node and
    ``value`` fits its type and range: the node's table decides, nothing is imported but it."""
    table = importlib.import_module(spec.parameters)
    specs: tuple[ParameterSpec, ...] = table.PARAMETERS
    find = getattr(table, "find_parameter", None)
    found = find(name) if find is not None else find_spec(specs, name)
    if found is None:
        if name in ROS_PARAMETERS:
            return
        names_of = getattr(table, "parameter_names", None)
        names = (names_of(name.partition(".")[0]) if names_of is not None
                 else [s.name for s in specs])
        raise ParameterSpecError(unknown_parameter_message(spec.name, name, names, table.WHERE))
    check_value(found, value, spec.name)


def share_dir() -> Path:
    """``share/arm_bringup`` when installed by colcon, else the source package directory."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE))
    except Exception:
        return Path(__file__).resolve().parent.parent


def params_file(graph: str = "swingup") -> Path:
    return share_dir() / "config" / f"{graph}.yaml"


def urdf_file() -> Path:
    return share_dir() / "urdf" / "arm.urdf"
