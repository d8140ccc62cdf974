"""Studies that finish, resume and scale out: time limits, interruption and resume, Dask.

The resume and Dask tests run one small navigation study (the fastest solves we have)
uninterrupted on local solve processes and compare every other run's rows with it.
"""

import json
import os
from pathlib import Path
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest
from ros_helpers import installed_executable

from shared_autonomy_planner.experiments.executors import Call, LocalExecutor, SolveProcess
from shared_autonomy_planner.experiments.runner import read_jsonl, row_key

SA_EXPERIMENT = str(installed_executable('shared_autonomy_planner', 'sa-experiment'))
DASK = str(Path(sys.executable).with_name('dask'))
# a limit no solve reaches and worlds without RRT*'s time budget, even on a loaded
# machine: rows that do not depend on the load
STUDY = ['nav', '--trials', '4', '--seed', '5', '--no-plot', '--no-progress',
         '--time-limit', '900', '--config',
         str(Path(__file__).parent / 'data' / 'nav_study_no_rrt_budget.yaml')]
SOLVES = 12
TIMING = ('solve_time_s', 'wall_time_s')


def rows_of(directory):
    """Rows of a study by (trial, condition), without the timing fields."""
    rows = {}
    for row in read_jsonl(Path(directory) / 'trials.jsonl'):
        assert row_key(row) not in rows, f'duplicate row {row_key(row)}'
        rows[row_key(row)] = {k: v for k, v in row.items() if k not in TIMING}
    return rows


def sa_experiment(*args, env, timeout=900):
    return subprocess.run([SA_EXPERIMENT, *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """The study run uninterrupted on two local solve processes."""
    out = tmp_path_factory.mktemp('reference')
    env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
    result = sa_experiment(*STUDY, '--jobs', '2', '--out', out, env=env)
    assert result.returncode == 0, result.stderr
    rows = rows_of(out)
    assert len(rows) == SOLVES
    return out, rows


def test_a_call_that_overruns_its_limit_is_killed_and_the_process_serves_on():
    process = SolveProcess()
    try:
        stopped = process.run(Call('time', 'sleep', 3600.0, time_limit_s=0.5))
        assert stopped.timed_out and not stopped.ok and stopped.result is None
        assert stopped.elapsed_s >= 0.5
        assert process.run(Call('math', 'sqrt', 16.0)).result == 4.0   # a new process
        failed = process.run(Call('math', 'sqrt', -1.0))
        assert not failed.ok and failed.error == 'ValueError: math domain error'
    finally:
        process.close()


def test_local_executor_returns_every_call_once():
    executor = LocalExecutor(jobs=2)
    try:
        calls = [Call('math', 'factorial', n) for n in range(6)]
        outcomes = dict(executor.run(calls))
    finally:
        executor.close()
    assert sorted(outcomes) == list(range(6))
    assert [outcomes[n].result for n in range(6)] == [1, 1, 2, 6, 24, 120]


@pytest.mark.timeout(900)
def test_a_solve_that_would_run_long_is_stopped_and_recorded(tmp_path, child_env):
    # C5 (bonmin) at 8 knots on a fig4-family scene runs for minutes without a limit
    out = tmp_path / 'c5'
    result = sa_experiment('push', '--trials', '1', '--conditions', 'C5', '--c5-trials', '1',
                           '--time-limit', '2', '--out', out, '--no-progress',
                           env=child_env)
    assert result.returncode == 0, result.stderr
    rows = {row['condition']: row for row in read_jsonl(out / 'trials.jsonl')}
    assert set(rows) == {'C5', 'C4@8'}
    c5 = rows['C5']
    assert c5['failure_reason'] == 'time_limit' and not c5['success']
    assert c5['time_limit_s'] == 2.0 and c5['solve_time_s'] >= 2.0
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['C5']['trials'] == 1 and summary['C5']['success_rate'] == 0.0
    assert summary['C5']['time_limited'] == 1
    assert f'rows in {out / "trials.jsonl"}' in result.stderr


def _wait_for_rows(process, path, count):
    while process.poll() is None:
        if path.exists() and path.read_bytes().count(b'\n') >= count:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.timeout(1800)
def test_a_killed_study_resumes_to_the_rows_of_an_uninterrupted_run(reference, tmp_path,
                                                                      child_env):
    out = tmp_path / 'resumed'
    trials = out / 'trials.jsonl'
    command = [SA_EXPERIMENT, *STUDY, '--out', str(out)]
    for interruption, expected_code, rows_before in ((signal.SIGKILL, -9, 2),
                                                     (signal.SIGTERM, 130, 6)):
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True, env=child_env)
        assert _wait_for_rows(process, trials, rows_before), 'finished before the signal'
        process.send_signal(interruption)
        _, stderr = process.communicate(timeout=120)
        assert process.returncode == expected_code, stderr
        partial = rows_of(out)                  # whole lines only, no duplicates
        assert rows_before <= len(partial) < SOLVES
        if interruption == signal.SIGTERM:
            assert '--resume' in stderr
            summary = json.loads((out / 'summary.json').read_text())
            assert sum(entry['trials'] for entry in summary['conditions'].values()) \
                == len(partial)
        command = [SA_EXPERIMENT, 'nav', '--resume', str(out), '--no-progress']
    result = subprocess.run(command, capture_output=True, text=True, env=child_env,
                            timeout=900)
    assert result.returncode == 0, result.stderr
    reference_dir, reference_rows = reference
    assert rows_of(out) == reference_rows
    assert (out / 'worlds.jsonl').read_text() == (reference_dir / 'worlds.jsonl').read_text()
    summary = json.loads((out / 'summary.json').read_text())
    assert sum(entry['trials'] for entry in summary['conditions'].values()) == SOLVES
    # summarize rebuilds the same summary from the rows
    (out / 'summary.json').unlink()
    rebuilt = sa_experiment('summarize', out, env=child_env)
    assert rebuilt.returncode == 0, rebuilt.stderr
    assert json.loads((out / 'summary.json').read_text()) == summary


@pytest.mark.timeout(900)
def test_resume_refuses_options_the_study_fixes(reference, tmp_path, child_env):
    directory = tmp_path / 'copy'
    shutil.copytree(reference[0], directory)
    result = sa_experiment('nav', '--resume', directory, '--seed', '3', env=child_env)
    assert result.returncode == 2 and 'study.json fixes --seed' in result.stderr
    result = sa_experiment('push', '--resume', directory, env=child_env)
    assert result.returncode == 2 and 'a nav study' in result.stderr
    result = sa_experiment('summarize', tmp_path / 'nothing', env=child_env)
    assert result.returncode == 2 and 'not a study directory' in result.stderr


def _free_port():
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


@pytest.mark.timeout(1800)
def test_a_dask_cluster_of_two_workers_gives_the_rows_of_the_local_run(reference, tmp_path,
                                                                        child_env):
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    processes = [subprocess.Popen([DASK, 'scheduler', '--host', '127.0.0.1', '--port',
                                   str(port), '--no-dashboard'],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  env=child_env)]
    try:
        for _ in range(2):
            processes.append(subprocess.Popen(
                [DASK, 'worker', address, '--nworkers', '1', '--nthreads', '1',
                 '--no-dashboard'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                env=child_env))
        out = tmp_path / 'dask'
        result = sa_experiment(*STUDY, '--executor', 'dask', '--scheduler', address,
                               '--out', out, env=child_env)
        assert result.returncode == 0, result.stderr
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
    reference_dir, reference_rows = reference
    assert rows_of(out) == reference_rows
    assert (out / 'worlds.jsonl').read_text() == (reference_dir / 'worlds.jsonl').read_text()


def test_executor_options_are_checked(tmp_path, child_env):
    result = sa_experiment(*STUDY, '--scheduler', 'tcp://127.0.0.1:1', '--out', tmp_path,
                           env=child_env)
    assert result.returncode == 2 and '--scheduler needs --executor dask' in result.stderr
    result = sa_experiment(*STUDY, '--time-limit', '-1', '--out', tmp_path, env=child_env)
    assert result.returncode == 2 and 'non-negative seconds' in result.stderr
