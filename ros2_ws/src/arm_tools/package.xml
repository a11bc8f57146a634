<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_tools</name>
  <version>0.1.0</version>
  <description>The one seam between the arm nodes and ROS 2: real rclpy where it imports, otherwise an
    embedded rclpy-compatible client over Eclipse Cyclone DDS that follows rmw_cyclonedds_cpp's wire
    conventions. Also message types from .msg/.srv files, rosbag2 record/play, and the armctl CLI.</description>
  <maintainer email="maintainers@example.org">arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
