"""ROS 2 nodes of joystick_bridge: messages and parameters in, the ROS-free core underneath."""
