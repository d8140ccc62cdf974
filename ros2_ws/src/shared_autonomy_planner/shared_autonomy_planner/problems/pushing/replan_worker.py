"""Re-plans of the closed loop solved in a persistent worker process (decision 0040).

A re-plan solved on a thread of the loop's process shares its Python interpreter: the
problem's build and the plan's check and unpacking are Python, and every CasADi call the
loop's cycle makes waits for the interpreter lock when it returns. ``ReplanWorker``
starts one process (a fresh interpreter running this module: no copy of the parent's
threads or ROS state, no import of the parent's main script) that keeps
its own ``PushPlanner`` (its problems stay built from one re-plan to the next) and
solves the requests it is sent, one at a time; requests and results are plain data
(``tracking.ReplanRequest`` / ``ReplanResult``) through a pipe. Its CasADi is its own,
so its solvers are never created beside the parent's (``solvers.problem``'s nlpsol lock
is per process).
"""

from multiprocessing.connection import Connection
import os
import socket
import subprocess
import sys
import threading

from shared_autonomy_planner.errors import SolveError
from shared_autonomy_planner.problems.pushing.planner import PushPlanner
from shared_autonomy_planner.problems.pushing.tracking import (
    prepare_replan,
    replan_settings,
    ReplanResult,
    solve_replan,
)

_PARENT_CHECK_S = 1.0   # s between the idle worker's checks that its parent is alive


class ReplanWorker:
    """One worker process solving the re-plans of a tracker's pushes: ``settings`` (the
    planner's ``PushSettings``) and ``tracking`` (``TrackingSettings``: the re-plan
    conditions) as the tracker's. ``prepare`` and ``solve`` block their caller (a thread
    of the loop's process) until the worker answers, one request at a time."""

    def __init__(self, settings, tracking):
        ours, theirs = socket.socketpair()
        # the parent's import path, so that the worker imports the same packages
        path = os.pathsep.join(entry for entry in sys.path if entry)
        self._process = subprocess.Popen(
            [sys.executable, '-m', __name__, str(theirs.fileno())],
            pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
            env={**os.environ, 'PYTHONPATH': path})
        theirs.close()
        self._connection = Connection(ours.detach())
        self._connection.send((settings, tracking, os.getpid()))
        self._lock = threading.Lock()

    @property
    def pid(self) -> int:
        """The worker process's id."""
        return self._process.pid

    def is_alive(self) -> bool:
        """Whether the worker process runs."""
        return self._process.poll() is None

    def prepare(self, request) -> int:
        """Build ``request``'s problem and solvers in the worker; how many it built."""
        return self._ask('prepare', request)

    def solve(self, request) -> ReplanResult:
        """Solve ``request`` in the worker: its ``tracking.ReplanResult``."""
        return self._ask('solve', request)

    def close(self, timeout_s=2.0) -> None:
        """Stop the worker: asked to, then terminated when it is still inside a solve
        after ``timeout_s``."""
        try:
            self._connection.send(None)
        except (BrokenPipeError, OSError):
            pass
        try:
            self._process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self._process.terminate()
            self._process.wait(timeout_s)
        self._connection.close()

    def _ask(self, what, request):
        with self._lock:
            try:
                self._connection.send((what, request))
                kind, value = self._connection.recv()
            except (EOFError, BrokenPipeError, OSError) as error:
                raise SolveError(f're-plan worker is gone ({type(error).__name__}; '
                                 f'exit code {self._process.poll()})') from error
        if kind == 'error':
            raise SolveError(f're-plan worker: {value}')
        return value


def _serve(connection) -> None:
    """The worker's loop: its settings first, then answer (what, request) messages until
    None, a closed connection, or a parent that is gone."""
    try:
        settings, tracking, parent = connection.recv()
    except (EOFError, OSError):
        return
    planner = PushPlanner(replan_settings(settings, tracking))
    while True:
        if not connection.poll(_PARENT_CHECK_S):
            if os.getppid() != parent:
                return
            continue
        try:
            message = connection.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        what, request = message
        try:
            if what == 'prepare':
                answer = ('ok', prepare_replan(planner, tracking, request))
            else:
                answer = ('ok', solve_replan(planner, tracking, request))
        except Exception as error:  # noqa: BLE001 - the worker outlives any request
            answer = ('error', f'{type(error).__name__}: {error}')
        try:
            connection.send(answer)
        except (BrokenPipeError, OSError):
            return


if __name__ == '__main__':
    _serve(Connection(int(sys.argv[1])))
