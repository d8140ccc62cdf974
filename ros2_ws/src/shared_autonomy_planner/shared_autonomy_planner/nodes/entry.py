"""The console entry point shared by the graph's nodes: exit 2 on bad input, 0 on signals.

rclpy's own signal handling shuts the context down from its signal thread; a SIGTERM that
lands while a node is still being built then surfaces as an RCLError in ``rclpy.spin``.
So the signals only set a flag here, the spin loop looks at it at least every
``_WAKE_PERIOD_S``, and the node is destroyed while its context is still valid.
"""

import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from shared_autonomy_planner.errors import InputError

EXIT_OK = 0
EXIT_BAD_INPUT = 2
_WAKE_PERIOD_S = 0.1   # longest the spin loop waits before it looks for a signal


def run_node(program, node_class, args=None):
    """Init, build ``node_class()``, spin it until SIGINT or SIGTERM; the exit code."""
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {signum: signal.signal(signum, lambda *_: stop.set())
                for signum in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        try:
            node = node_class()
        except InputError as error:
            sys.stderr.write(f'{program}: {error}\n')
            return EXIT_BAD_INPUT
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=_WAKE_PERIOD_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return EXIT_OK
