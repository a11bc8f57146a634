<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_bringup</name>
  <version>0.1.0</version>
  <description>Bringup of the underactuated arm graph: one parameters file, the URDF, the graph
    description read by launch/swingup.launch.py (ros2 launch) and by `armctl launch`, the
    sim-time graph recorder and `armctl bag report`.</description>
  <maintainer email="maintainers@example.org">arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>arm_sim</exec_depend>
  <exec_depend>arm_controller</exec_depend>
  <exec_depend>arm_analysis</exec_depend>
  <exec_depend>arm_experiments</exec_depend>
  <exec_depend>arm_tools</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
