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

from dataclasses import dataclass
from pathlib import Path

PACKAGE = "arm_bringup"


@dataclass(frozen=True)
class NodeSpec:
    package: str
    executable: str
    name: str          # node name = key of its section in the parameters file
    component: str     # "module:Class" of the node, for composition in one process
    ends_run: bool = False


# Start order matters for lockstep determinism: listeners first, the sim (t = 0) last.
SWINGUP = (
    NodeSpec("arm_bringup", "graph_recorder", "graph_recorder",
             "arm_bringup.recorder_node:RecorderNode", ends_run=True),
    NodeSpec("arm_analysis", "controllability_server", "controllability_server",
             "arm_analysis.server_node:ControllabilityServer"),
    NodeSpec("arm_controller", "swingup", "swingup", "arm_controller.swingup_node:SwingupNode"),
    NodeSpec("arm_sim", "sim_node", "sim_node", "arm_sim.sim_node:SimNode"),
)

GRAPHS = {"swingup": SWINGUP}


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
