<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_controller</name>
  <version>0.1.0</version>
  <description>Swing-up and balance controllers for the underactuated three-link arm: the
    controller interface and registry, the region-switching law of Lai, Zhang and Wu (2011)
    with LQR balance and a torque-limited variant (core, no ROS), and the swingup node.</description>
  <maintainer email="maintainers@example.org">arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>arm_model</exec_depend>
  <exec_depend>arm_tools</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
