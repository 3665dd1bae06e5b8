<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trt_control</name>
  <version>0.1.0</version>
  <description>LQR with integral action, attitude estimator, controller, RC setpoint mapper and altitude hold for the TRT.</description>
  <maintainer email="maintainers@trt-project.org">TRT developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trt_common</exec_depend>
  <exec_depend>trt_msgs</exec_depend>
  <exec_depend>trt_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-yaml</test_depend>
  <!-- pip: control (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->

  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- pip: ruff (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
