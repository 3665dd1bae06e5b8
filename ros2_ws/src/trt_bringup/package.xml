<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trt_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, shared configuration and the trt command for the TRT stack.</description>
  <maintainer email="maintainers@trt-project.org">TRT developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>trt_common</exec_depend>
  <exec_depend>trt_msgs</exec_depend>
  <exec_depend>trt_sim</exec_depend>
  <exec_depend>trt_control</exec_depend>
  <exec_depend>trt_bridge</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
