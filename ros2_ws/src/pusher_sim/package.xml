<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pusher_sim</name>
  <version>0.1.0</version>
  <description>Simulated Kawada Nextage arm with Pinocchio kinematics and a quasi-static pushed box.</description>
  <maintainer email="maintainers@shared-autonomy-to.invalid">Shared autonomy TO maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>shared_autonomy_planner</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>pinocchio</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-ruff-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
