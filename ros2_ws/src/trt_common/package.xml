<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trt_common</name>
  <version>0.1.0</version>
  <description>Middleware shared by the TRT packages: CDR codec and numba message kernels, node parameters and QoS, executors and the start gate, the intra-process bus, the jit cache.</description>
  <maintainer email="maintainers@trt-project.org">TRT developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <test_depend>sensor_msgs</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- pip: rosbags (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->
  <!-- pip: ruff (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
