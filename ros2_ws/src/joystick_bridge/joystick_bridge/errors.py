"""Typed errors of joystick_bridge; each message is one line saying what was wrong."""


class JoystickBridgeError(ValueError):
    """Bad input at a boundary of this package: a parameter, a device, a bag, a terminal."""


class ParameterError(JoystickBridgeError):
    """A node parameter outside its valid range."""


class DeviceError(JoystickBridgeError):
    """A device path that exists but is not a joystick (js) device."""


class DeviceUnavailableError(JoystickBridgeError):
    """A joystick device that is absent or cannot be opened now; it may appear later."""


class BagError(JoystickBridgeError):
    """A rosbag2 path that cannot be read or written as a joystick session."""


class TerminalError(JoystickBridgeError):
    """key_joy was started without a terminal to read keys from."""
