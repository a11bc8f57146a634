<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_model</name>
  <version>0.1.0</version>
  <description>Dynamics of planar N-link underactuated arms (rigid links, and flexible links by
    assumed modes), the presets of Lai 2011 and Chen 2007, linearization and integrators.
    Pure Python (numpy, scipy); imports nothing from ROS.</description>
  <maintainer email="maintainers@example.org">arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
