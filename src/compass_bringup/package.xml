<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>compass_bringup</name>
  <version>0.1.0</version>
  <description>Compass bring-up: the whole stack in one process (compass-stack), the launch file, the stack's parameter files, RViz config, the demo and the offline pipeline on image files.</description>
  <maintainer email="compass@example.org">Compass developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>compass_msgs</exec_depend>
  <exec_depend>compass_common</exec_depend>
  <exec_depend>compass_perception</exec_depend>
  <exec_depend>compass_grasp</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
