"""ros2 launch arm_bringup swingup.launch.py [bag:=DIR] [hold_s:=S] [rviz_description:=true]

The swing-up graph of ``arm_bringup.graph.SWINGUP`` (the same description ``armctl launch
arm_bringup swingup`` starts) with ``config/swingup.yaml``: sim_node in lockstep, swingup,
controllability_server and graph_recorder, plus robot_state_publisher with ``urdf/arm.urdf``
(for RViz), each its own process. The launch shuts down when the recorder has finished
(balance held for ``hold_s`` of sim time, or ``max_sim_time``). Discovery stays on this
machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the environment sets a range:
export ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (or ``ROS_STATIC_PEERS``) to reach a robot.
"""

import os

from arm_bringup.graph import SWINGUP, params_file, urdf_file
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    RegisterEventHandler,
    SetEnvironmentVariable,
)
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description() -> LaunchDescription:
    params = str(params_file("swingup"))
    actions = [
        DeclareLaunchArgument("bag", default_value="swingup_bag",
                              description="bag directory the recorder writes (must not exist)"),
        DeclareLaunchArgument("hold_s", default_value="2.0",
                              description="stop once balance was held this long (sim s)"),
        DeclareLaunchArgument("rviz_description", default_value="true",
                              description="start robot_state_publisher with the URDF"),
    ]
    if not os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        # Fast DDS would multicast discovery out of every interface otherwise.
        actions.append(SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"))
    recorder = None
    for spec in SWINGUP:
        node_params: list = [params]
        if spec.ends_run:
            node_params.append({
                "output": LaunchConfiguration("bag"),
                "hold_s": ParameterValue(LaunchConfiguration("hold_s"), value_type=float),
            })
        if spec.executable == "sim_node":
            # t = 0 waits for every /joint_states reader: swingup, the recorder and, when
            # started, robot_state_publisher.
            node_params.append({"start_subscribers": ParameterValue(PythonExpression(
                ["3 if '", LaunchConfiguration("rviz_description"), "' == 'true' else 2"]),
                value_type=int)})
        node = Node(package=spec.package, executable=spec.executable, name=spec.name,
                    parameters=node_params, output="screen")
        if spec.ends_run:
            recorder = node
        actions.append(node)
    with open(urdf_file()) as f:
        description = f.read()
    actions.append(Node(package="robot_state_publisher", executable="robot_state_publisher",
                        parameters=[{"robot_description": description}], output="screen",
                        condition=IfCondition(LaunchConfiguration("rviz_description"))))
    if recorder is not None:
        actions.append(RegisterEventHandler(OnProcessExit(
            target_action=recorder,
            on_exit=[EmitEvent(event=Shutdown(reason="the recording is complete"))])))
    return LaunchDescription(actions)
