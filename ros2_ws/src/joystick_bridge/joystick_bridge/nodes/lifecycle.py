"""Start-up and shutdown shared by the executables: exit 2 on bad input, clean on signals.

rclpy's own SIGINT/SIGTERM handling shuts the context down from its signal thread. Under
load that was seen to leave a recorder blocked in the executor's wait after SIGTERM (the
bag then never closed), so these executables handle the two signals themselves: the
handler only sets a flag, the spin loop wakes at least every ``_WAKE_PERIOD`` to look at
it, and the node is destroyed (a recording closed, a safe /joy published) while its
context is still valid.
"""

import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from joystick_bridge.errors import JoystickBridgeError

EXIT_OK = 0
EXIT_BAD_INPUT = 2
_WAKE_PERIOD = 0.1  # s, longest the spin loop waits before looking for a signal


def create_or_report(program, factory):
    """``factory()``, or None after writing its one-line input error to stderr."""
    try:
        return factory()
    except JoystickBridgeError as error:
        sys.stderr.write(f'{program}: error: {error}\n')
        return None


def run(program, factory, args=None):
    """The console entry points: init, build the node, spin it until told to stop.

    A node may end its own run (joy_replay when the bag is done, key_joy on Ctrl-C) by
    completing the future in its ``done`` attribute; otherwise it spins until SIGINT or
    SIGTERM. Returns the exit code: 2 when the node refused its input, else the node's
    ``exit_code`` if it has one (joy_record: 1 when the disk refused a write), else 0.
    """
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {signum: signal.signal(signum, lambda *_: stop.set())
                for signum in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        node = create_or_report(program, factory)
        if node is None:
            return EXIT_BAD_INPUT
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        done = getattr(node, 'done', None)
        while not stop.is_set() and node.context.ok() and not (done and done.done()):
            executor.spin_once(timeout_sec=_WAKE_PERIOD)
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return getattr(node, 'exit_code', EXIT_OK)
