"""joystick_bridge: joystick device reader, rosbag2 recorder and replayer of sensor_msgs/Joy.

Everything outside ``nodes/`` is ROS-free (event parsing, deadzone, timing, bag access,
the keyboard stand-in's state); the nodes convert between those and messages.
"""
