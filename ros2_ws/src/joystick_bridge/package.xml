<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>joystick_bridge</name>
  <version>0.1.0</version>
  <description>Joystick device reader, rosbag2 recorder and replayer publishing sensor_msgs/Joy.</description>
  <maintainer email="maintainers@shared-autonomy-to.invalid">Shared autonomy TO maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>  <!-- pip only: see docs/ros-install.md and ros2_ws/rosdep.yaml -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-ruff-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
