<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_sim</name>
  <version>0.1.0</version>
  <description>Simulator node of the underactuated arm: steps arm_model's plant at a fixed rate (or
    in lockstep with the controller), every plant option a parameter, publishes /joint_states and
    /clock, takes ros2_control-style effort commands, with a command watchdog and reset /
    set_state / pause / step services.</description>
  <maintainer email="maintainers@example.org">arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>arm_model</exec_depend>
  <exec_depend>arm_tools</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
