<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>compass_grasp</name>
  <version>0.1.0</version>
  <description>Compass grasping: AnyGrasp-style parallel-jaw grasp candidates ranked by grasp confidence x affordance.</description>
  <maintainer email="compass@example.org">Compass developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>compass_msgs</exec_depend>
  <exec_depend>compass_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- open3d (normals, RANSAC) has no rosdep key on every distribution: pip install open3d-cpu -->
  <!-- Optional: the licensed AnyGrasp SDK (gsnet), only for backend "anygrasp". -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
