<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_experiments</name>
  <version>0.1.0</version>
  <description>Experiments on the underactuated three-link arm, above the control laws: the
    headless closed loop (episodes, batch sweeps, Dask chunks), the robustness benchmark and
    leaderboard, the Lai 2011 and torque_limited reproductions, bag summaries, plots and
    animations, and their armctl verbs (episode, sweep, plan, benchmark, bag report, bag
    animate, reproduce).</description>
  <maintainer email="maintainers@example.org">arm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>arm_model</exec_depend>
  <exec_depend>arm_controller</exec_depend>
  <exec_depend>arm_tools</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
