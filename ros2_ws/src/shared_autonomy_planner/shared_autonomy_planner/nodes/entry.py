"""The console entry point shared by the graph's nodes: help, exit 2 on bad input, 0 on signals.

``<node> --help`` (or ``-h``) prints the node's parameters with their defaults (from the
node module's ``PARAMETERS`` table) and exits 0 before anything starts. A params file that
does not exist, arguments rcl refuses and parameters the node refuses are one line on
stderr and exit code 2.

rclpy's own signal handling shuts the context down from its signal thread; a SIGTERM that
lands while a node is still being built then surfaces as an RCLError in ``rclpy.spin``.
So the signals only set a flag here, the spin loop looks at it at least every
``_WAKE_PERIOD_S``, and the node is destroyed while its context is still valid.

The nodes spin on rclpy's ``EventsExecutor`` (decision 0026) unless they ask for another:
the Python ``SingleThreadedExecutor`` spent most of an idle graph's CPU on its own
wait-set bookkeeping for the 100 Hz topics, on a machine where the planner's solve needs
it. A node with a subscription callback that takes the MessageInfo (heuristic_model's
/joy) must pass ``SingleThreadedExecutor``: Jazzy's EventsExecutor raises ``SystemError``
when it delivers one.
"""

from collections.abc import Callable
import os
from pathlib import Path
import signal
import sys
import threading

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.nodes.parameters import help_text

EXIT_OK = 0
EXIT_BAD_INPUT = 2
HELP_FLAGS = ('-h', '--help')
# The project's nodes discover only peers on this machine unless told otherwise
# (docs/network.md): export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET to reach a robot network.
DEFAULT_DISCOVERY_RANGE = 'LOCALHOST'
_WAKE_PERIOD_S = 0.1   # longest the spin loop waits before it looks for a signal


def wants_help(argv: list[str]) -> bool:
    """Whether the command line asks for help before any ``--ros-args``."""
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    return any(flag in own for flag in HELP_FLAGS)


def params_file_problem(argv: list[str]) -> str:
    """One line about the first ``--params-file`` that is not a readable file, or ''."""
    for index, token in enumerate(argv[:-1]):
        if token == '--params-file':
            path = Path(argv[index + 1])
            if not path.exists():
                return f'params file {path}: no such file'
            if not path.is_file():
                return f'params file {path}: not a file'
    return ''


def apply_network_defaults(environ=os.environ) -> str:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE to LOCALHOST unless it is set; return its value."""
    if not environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = DEFAULT_DISCOVERY_RANGE
    return environ['ROS_AUTOMATIC_DISCOVERY_RANGE']


def node_summary(node_class: type, program: str) -> str:
    """The first paragraph of the node module's docstring."""
    module = sys.modules[node_class.__module__]
    return (module.__doc__ or program).strip().split('\n\n')[0]


def node_executor(context=None) -> Executor:
    """The executor a node of the graph spins on: rclpy's EventsExecutor (C++ event queue,
    one thread, callbacks in arrival order) of ``context`` (default: rclpy's)."""
    return EventsExecutor(context=context)


def run_node(program: str, node_class: type, args: list[str] | None = None,
             executor: Callable[[], Executor] = node_executor) -> int:
    """Init, build ``node_class()``, spin it on ``executor()`` until SIGINT or SIGTERM;
    the exit code.

    ``args`` is the whole command line (default ``sys.argv``). ``--help`` prints the
    parameters of ``node_class``'s module and returns 0 without initialising ROS.
    """
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        parameters = getattr(sys.modules[node_class.__module__], 'PARAMETERS', {})
        sys.stdout.write(help_text(program, node_summary(node_class, program), parameters))
        return EXIT_OK
    problem = params_file_problem(argv)
    if problem:
        sys.stderr.write(f'{program}: {problem}\n')
        return EXIT_BAD_INPUT
    apply_network_defaults()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as error:
        sys.stderr.write(f'{program}: bad arguments: {" ".join(str(error).split())}\n')
        return EXIT_BAD_INPUT
    stop = threading.Event()
    previous = {signum: signal.signal(signum, lambda *_: stop.set())
                for signum in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        try:
            node = node_class()
        except InputError as error:
            sys.stderr.write(f'{program}: {error}\n')
            return EXIT_BAD_INPUT
        spinner = executor()
        spinner.add_node(node)
        while not stop.is_set() and node.context.ok():
            spinner.spin_once(timeout_sec=_WAKE_PERIOD_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return EXIT_OK
