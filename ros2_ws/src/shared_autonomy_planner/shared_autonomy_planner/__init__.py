"""Shared-autonomy trajectory optimisation.

The subpackages other than ``nodes`` form the ROS-free core: they import neither rclpy
nor any message package, so experiments, CLIs and most tests run without a middleware.
"""
