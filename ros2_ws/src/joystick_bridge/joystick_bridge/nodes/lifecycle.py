"""Start-up and shutdown shared by the executables: exit 2 on bad input, clean on signals."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from joystick_bridge.errors import JoystickBridgeError

EXIT_OK = 0
EXIT_BAD_INPUT = 2


def create_or_report(program, factory):
    """``factory()``, or None after writing its one-line input error to stderr."""
    try:
        return factory()
    except JoystickBridgeError as error:
        sys.stderr.write(f'{program}: error: {error}\n')
        return None


def run(program, factory, args=None, signal_handler_options=None):
    """The console entry points: init, build the node, spin it until shutdown, exit code.

    A node may end its own run (joy_replay when the bag is done) by completing the
    future in its ``done`` attribute; the others spin until SIGINT or SIGTERM (rclpy's
    handlers, unless ``signal_handler_options`` says the node installs its own).
    """
    rclpy.init(args=args, signal_handler_options=signal_handler_options)
    node = None
    try:
        node = create_or_report(program, factory)
        if node is None:
            return EXIT_BAD_INPUT
        done = getattr(node, 'done', None)
        if not node.context.ok():
            pass  # a signal came during start-up
        elif done is None:
            rclpy.spin(node)
        else:
            rclpy.spin_until_future_complete(node, done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        # A signal that arrived just before the spin began leaves a context the
        # executor cannot use: that is a shutdown like any other.
        if node is None or node.context.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return EXIT_OK
