<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_analysis</name>
  <version>0.1.0</version>
  <description>Controllability of underactuated rigid and flexible planar arms (Chen 2007):
    Kalman and PBH tests, exact Lie brackets and STLC verdicts, vibration controllability and
    modal reachability, configuration maps and the Chen 2007 reproduction. The core is pure
    Python (numpy, scipy, sympy, python-control, matplotlib) and imports nothing from ROS.</description>
  <maintainer email="maintainers@example.org">arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>arm_model</exec_depend>
  <exec_depend>arm_tools</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sympy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
