"""The arm graph's topics and services: one table of names and ROS 2 types.

Every node, the recorder, the live view and the bag code take their names from here (no ROS
import: the nodes import the message classes themselves).

==================================  =========================================  ==============
name                                type                                       published by
==================================  =========================================  ==============
``/joint_states``                   ``sensor_msgs/msg/JointState``             sim_node
``/effort_controller/commands``     ``std_msgs/msg/Float64MultiArray``         swingup
``/arm_controller/status``          ``arm_interfaces/msg/ControllerStatus``    swingup
``/clock``                          ``rosgraph_msgs/msg/Clock``                sim_node
``/robot_description``              ``std_msgs/msg/String``                    recorder (bag)
``/tf``                             ``tf2_msgs/msg/TFMessage``                 recorder (bag)
``/arm_analysis/controllability``   ``arm_interfaces/srv/Controllability``     server (service)
==================================  =========================================  ==============

``/joint_states`` carries joint1..N: position, velocity and effort = the applied torque (0 on
passive joints); the commands are the active joints' torques (the ros2_control
forward-command convention); ``/robot_description`` and ``/tf`` are written into the bag by
the recorder (and served by the live view), not published on the graph.
"""

from __future__ import annotations

JOINT_STATES = "/joint_states"
COMMANDS = "/effort_controller/commands"
STATUS = "/arm_controller/status"
CLOCK = "/clock"
ROBOT_DESCRIPTION = "/robot_description"
TF = "/tf"
CONTROLLABILITY = "/arm_analysis/controllability"

#: topic -> message type
TYPES: dict[str, str] = {
    JOINT_STATES: "sensor_msgs/msg/JointState",
    COMMANDS: "std_msgs/msg/Float64MultiArray",
    STATUS: "arm_interfaces/msg/ControllerStatus",
    CLOCK: "rosgraph_msgs/msg/Clock",
    ROBOT_DESCRIPTION: "std_msgs/msg/String",
    TF: "tf2_msgs/msg/TFMessage",
}
#: service -> service type
SERVICE_TYPES: dict[str, str] = {CONTROLLABILITY: "arm_interfaces/srv/Controllability"}

JOINT_STATE_TYPE = TYPES[JOINT_STATES]
COMMAND_TYPE = TYPES[COMMANDS]
STATUS_TYPE = TYPES[STATUS]
CLOCK_TYPE = TYPES[CLOCK]
STRING_TYPE = TYPES[ROBOT_DESCRIPTION]
TF_TYPE = TYPES[TF]
