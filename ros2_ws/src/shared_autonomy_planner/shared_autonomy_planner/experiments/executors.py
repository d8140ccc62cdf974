"""Where a study's solves run: local solve processes or a Dask cluster, both time-limited.

A call is ``(module, function, argument)``: ``function(argument)`` imported and run in a
solve process (``experiments.worker``). The process is kept between calls, so a problem
shape built once is reused, and it is killed when a call overruns its limit, so that a
solver that does not honour its own limit (bonmin checks it between nodes only) cannot
hold a study. ``LocalExecutor`` keeps ``jobs`` solve processes on this machine;
``DaskExecutor`` sends each call to a Dask worker, which runs it in a solve process of
its own the same way. Both yield ``(index, Outcome)`` as calls finish.
"""

from collections.abc import Iterator
from dataclasses import dataclass
import os
import pickle
import queue
import select
import subprocess
import sys
import threading
import time
from typing import Any

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.experiments.worker import read_frame, write_frame

KILL_GRACE_S = 2.0        # a call is killed at limit + max(this, KILL_GRACE_FRACTION * limit)
KILL_GRACE_FRACTION = 0.1
EXECUTORS = ('local', 'dask')


@dataclass(frozen=True)
class Call:
    """One unit of work: ``module.function(argument)`` within ``time_limit_s`` (0: none)."""

    module: str
    function: str
    argument: Any
    time_limit_s: float = 0.0


@dataclass(frozen=True)
class Outcome:
    """What became of a call: its result, or why there is none."""

    result: Any = None
    error: str | None = None      # the call raised (one line) or its process died
    timed_out: bool = False       # killed at its deadline
    elapsed_s: float = 0.0        # wall time from sending the call to its end

    @property
    def ok(self) -> bool:
        """Whether the call returned (it neither raised nor ran out of time)."""
        return self.error is None and not self.timed_out


def kill_deadline_s(time_limit_s: float) -> float | None:
    """Seconds after which a call with this limit is killed (None: never)."""
    if not time_limit_s:
        return None
    return time_limit_s + max(KILL_GRACE_S, KILL_GRACE_FRACTION * time_limit_s)


class SolveProcess:
    """A persistent ``experiments.worker`` child; ``run`` kills and restarts it on overrun."""

    def __init__(self, log=None):
        self._log = log
        self._process = None
        self._imported = set()

    def _start(self):
        env = dict(os.environ)
        env.setdefault('PYTHONUNBUFFERED', '1')
        self._process = subprocess.Popen(
            [sys.executable, '-m', 'shared_autonomy_planner.experiments.worker'],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log, env=env,
            start_new_session=True)

    def run(self, call: Call) -> Outcome:
        """Run ``call`` in the process, within its deadline (which starts once the process
        has imported the call's module: start-up is not the solve's time)."""
        if self._process is None or self._process.poll() is not None:
            self._start()
            self._imported = set()
        if call.module not in self._imported:
            loaded = self._call(Call(call.module, None, None))
            if not loaded.ok:
                return loaded
            self._imported.add(call.module)
        return self._call(call)

    def _call(self, call):
        started = time.perf_counter()
        try:
            write_frame(self._process.stdin,
                        pickle.dumps((call.module, call.function, call.argument)))
        except (BrokenPipeError, OSError) as error:
            self.close()
            return Outcome(error=f'solve process lost: {error}',
                           elapsed_s=time.perf_counter() - started)
        deadline = kill_deadline_s(call.time_limit_s)
        stdout = self._process.stdout
        while True:
            wait = 1.0 if deadline is None else deadline - (time.perf_counter() - started)
            if wait <= 0:
                self.close()
                return Outcome(timed_out=True, elapsed_s=time.perf_counter() - started)
            ready, _, _ = select.select([stdout], [], [], min(wait, 1.0))
            if ready:
                break
        frame = read_frame(stdout)
        elapsed = time.perf_counter() - started
        if frame is None:
            code = self._process.wait()
            self._process = None
            return Outcome(error=f'solve process died (exit code {code})', elapsed_s=elapsed)
        status, value = pickle.loads(frame)
        if status == 'ok':
            return Outcome(result=value, elapsed_s=elapsed)
        return Outcome(error=value, elapsed_s=elapsed)

    def close(self) -> None:
        """Kill the process (a call in progress is lost)."""
        if self._process is not None:
            self._process.kill()
            self._process.wait()
            for stream in (self._process.stdin, self._process.stdout):
                stream.close()
            self._process = None



class LocalExecutor:
    """``jobs`` solve processes on this machine, fed in the order of the calls."""

    def __init__(self, jobs: int = 1, log=None):
        self.jobs = jobs
        self._log = log
        self._stop = threading.Event()
        self._processes = []

    def run(self, calls: list[Call]) -> Iterator[tuple[int, Outcome]]:
        """Yield ``(index, outcome)`` of every call as each finishes."""
        todo = queue.Queue()
        for item in enumerate(calls):
            todo.put(item)
        done = queue.Queue()
        threads = []
        for _ in range(min(self.jobs, len(calls))):
            process = SolveProcess(self._log)
            self._processes.append(process)
            thread = threading.Thread(target=self._serve, args=(process, todo, done),
                                      daemon=True)
            thread.start()
            threads.append(thread)
        for _ in range(len(calls)):
            while True:
                try:
                    yield done.get(timeout=0.2)
                    break
                except queue.Empty:
                    if not any(thread.is_alive() for thread in threads):
                        raise RuntimeError('every solve thread stopped') from None

    def _serve(self, process, todo, done):
        while not self._stop.is_set():
            try:
                index, call = todo.get_nowait()
            except queue.Empty:
                return
            outcome = process.run(call)
            if self._stop.is_set():
                return
            done.put((index, outcome))

    def close(self) -> None:
        """Stop: kill every solve process (calls in progress are lost)."""
        self._stop.set()
        for process in self._processes:
            process.close()
        self._processes = []


_DASK_PROCESSES = {}   # per Dask worker thread: its solve process


def run_on_dask_worker(call: Call) -> Outcome:
    """A Dask task: run ``call`` in this worker thread's solve process."""
    key = threading.get_ident()
    if key not in _DASK_PROCESSES:
        _DASK_PROCESSES[key] = SolveProcess()
    return _DASK_PROCESSES[key].run(call)


def close_dask_solve_processes() -> int:
    """Kill this Dask worker's solve processes (run on every worker when a study ends)."""
    count = len(_DASK_PROCESSES)
    while _DASK_PROCESSES:
        _DASK_PROCESSES.popitem()[1].close()
    return count


class DaskExecutor:
    """Calls sent to the Dask scheduler at ``address``, or to a LocalCluster of ``jobs``
    single-threaded worker processes when there is no address."""

    def __init__(self, address: str | None = None, jobs: int = 1):
        from dask.distributed import Client, LocalCluster

        self._cluster = None
        try:
            if address:
                self._client = Client(address, timeout='30s')
            else:
                self._cluster = LocalCluster(n_workers=jobs, threads_per_worker=1,
                                             processes=True, dashboard_address=None)
                self._client = Client(self._cluster)
        except OSError as error:
            raise InputError(f'--scheduler {address}: cannot reach a Dask scheduler '
                             f'({error})') from None
        self._futures = []

    def run(self, calls: list[Call]) -> Iterator[tuple[int, Outcome]]:
        """Yield ``(index, outcome)`` of every call as each finishes."""
        from dask.distributed import as_completed

        index_of = {}
        for index, call in enumerate(calls):
            future = self._client.submit(run_on_dask_worker, call, pure=False)
            index_of[future.key] = index
            self._futures.append(future)
        for future in as_completed(self._futures):
            try:
                outcome = future.result()
            except Exception as error:   # a worker lost or a task that raised in Dask
                outcome = Outcome(error=f'dask: {type(error).__name__}: {error}')
            yield index_of[future.key], outcome

    def close(self) -> None:
        """Cancel what is left and disconnect (stop the LocalCluster if it is ours)."""
        if self._futures:
            self._client.cancel(self._futures)
        if self._cluster is not None:    # our workers: stop their solve processes first
            try:
                self._client.run(close_dask_solve_processes)
            except Exception:    # a worker already gone has nothing left to stop
                pass
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(name: str, jobs: int = 1, scheduler: str | None = None,
                  log=None) -> LocalExecutor | DaskExecutor:
    """The executor ``name`` ('local' or 'dask'); ``scheduler`` only with 'dask'."""
    if name == 'local':
        if scheduler:
            raise InputError('--scheduler needs --executor dask')
        return LocalExecutor(jobs, log)
    if name == 'dask':
        return DaskExecutor(scheduler, jobs)
    raise InputError(f'--executor: expected one of {", ".join(EXECUTORS)}, got {name!r}')
