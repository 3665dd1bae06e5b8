<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trt_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, shared configuration and the trt command for the TRT stack.</description>
  <maintainer email="maintainers@trt-project.org">TRT developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>trt_common</exec_depend>
  <exec_depend>trt_msgs</exec_depend>
  <exec_depend>trt_sim</exec_depend>
  <exec_depend>trt_control</exec_depend>
  <exec_depend>trt_bridge</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip: rosbags (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->
  <!-- pip: mcap (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->
  <!-- pip: bokeh (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->
  <!-- pip: backports.zstd (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->

  <test_depend>python3-pytest</test_depend>
  <!-- pip: ruff (requirements.txt; no apt rosdep key: docs/PACKAGING.md) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
