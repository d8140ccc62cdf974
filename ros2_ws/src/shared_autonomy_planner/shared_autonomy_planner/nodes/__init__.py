"""Thin ROS 2 nodes around the core: messages in, core call, messages out."""
