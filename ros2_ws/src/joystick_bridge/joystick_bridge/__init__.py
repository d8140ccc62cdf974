"""joystick_bridge."""
