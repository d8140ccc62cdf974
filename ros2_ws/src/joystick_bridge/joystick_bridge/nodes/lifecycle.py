"""Start-up and shutdown shared by the executables: help, exit 2 on bad input, clean on signals.

``-h``/``--help`` before ``--ros-args`` prints the node's ``PARAMETERS`` table with the
defaults and exits 0 before ROS starts (nothing is opened or created). A params file that
does not exist and arguments rcl refuses are one line and exit 2, like bad parameters.

rclpy's own SIGINT/SIGTERM handling shuts the context down from its signal thread. Under
load that was seen to leave a recorder blocked in the executor's wait after SIGTERM (the
bag then never closed), so these executables handle the two signals themselves: the
handler only sets a flag, the spin loop wakes at least every ``_WAKE_PERIOD`` to look at
it, and the node is destroyed (a recording closed, a safe /joy published) while its
context is still valid.
"""

import os
from pathlib import Path
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from joystick_bridge.errors import JoystickBridgeError
from joystick_bridge.nodes.parameters import help_text

EXIT_OK = 0
EXIT_BAD_INPUT = 2
_WAKE_PERIOD = 0.1  # s, longest the spin loop waits before looking for a signal


def asks_for_help(argv: list[str]) -> bool:
    """``-h`` or ``--help`` among the program's own arguments (before ``--ros-args``)."""
    end = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    return bool({'-h', '--help'} & set(argv[1:end]))


def missing_params_file(argv: list[str]) -> str:
    """A one-line complaint about a ``--params-file`` argument that is not a file, or ''."""
    for flag, value in zip(argv, argv[1:], strict=False):
        if flag == '--params-file' and not Path(value).is_file():
            return f'params file {value}: ' + ('not a file' if Path(value).exists()
                                               else 'no such file')
    return ''


def localhost_unless_set(environ=os.environ) -> str:
    """ROS_AUTOMATIC_DISCOVERY_RANGE, made LOCALHOST when unset (SUBNET opens it up)."""
    if not environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return environ['ROS_AUTOMATIC_DISCOVERY_RANGE']


def create_or_report(program, factory) -> Node | None:
    """``factory()``, or None after writing its one-line input error to stderr."""
    try:
        return factory()
    except JoystickBridgeError as error:
        sys.stderr.write(f'{program}: error: {error}\n')
        return None


def run(program: str, factory, args: list[str] | None = None) -> int:
    """The console entry points: init, build the node, spin it until told to stop.

    A node may end its own run (joy_replay when the bag is done, key_joy on Ctrl-C) by
    completing the future in its ``done`` attribute; otherwise it spins until SIGINT or
    SIGTERM. Returns the exit code: 2 when the node refused its input, else the node's
    ``exit_code`` if it has one (joy_record: 1 when the disk refused a write), else 0.
    """
    argv = list(sys.argv if args is None else args)
    if asks_for_help(argv):
        module = sys.modules[factory.__module__]
        summary = (module.__doc__ or program).strip().split('\n\n')[0]
        sys.stdout.write(help_text(program, summary, getattr(module, 'PARAMETERS', {})))
        return EXIT_OK
    complaint = missing_params_file(argv)
    if complaint:
        sys.stderr.write(f'{program}: error: {complaint}\n')
        return EXIT_BAD_INPUT
    localhost_unless_set()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as error:
        sys.stderr.write(f'{program}: error: {" ".join(str(error).split())}\n')
        return EXIT_BAD_INPUT
    stop = threading.Event()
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
