"""The planner's closed loop at start-up: bad mpc parameters are one line and exit 2."""

import subprocess

import pytest
from ros_helpers import installed_executable, REPO_ROOT


@pytest.mark.parametrize(('parameters', 'reason'), [
    (('execution:=closed',), 'execution must be open_loop or mpc'),
    (('execution:=mpc', 'mpc_rate:=0.0'), 'mpc_rate must be in (0, 200] Hz'),
    (('execution:=mpc', 'mpc_rate:=1000.0'), 'mpc_rate must be in (0, 200] Hz'),
    (('execution:=mpc', 'mpc_rate:=-5.0'), 'mpc_rate must be in (0, 200] Hz'),
    (('execution:=mpc', 'mpc_rate:=.nan'), 'mpc_rate must be in (0, 200] Hz'),
    (('execution:=mpc', 'mpc_rate:=fast'), 'parameter mpc_rate must be of type double'),
    (('execution:=mpc', 'mpc_intervals:=1'), 'mpc horizon intervals must be an integer'),
    (('execution:=mpc', 'mpc_intervals:=-3'), 'mpc horizon intervals must be an integer'),
    (('execution:=mpc', 'mpc_intervals:=100'), 'mpc horizon intervals must be an integer'),
    (('execution:=mpc', 'mpc_intervals:=ten'),
     'parameter mpc_intervals must be of type integer'),
    (('execution:=mpc', 'mpc_max_failed:=0'), 'mpc_max_failed must be >= 1'),
    (('execution:=mpc', 'mpc_solver:=bonmin'), 'mpc solver must be one of'),
])
def test_bad_mpc_parameters_are_one_line_and_exit_code_2(parameters, reason, child_env):
    arguments = [str(installed_executable('shared_autonomy_planner', 'planner')), '--ros-args',
                 '--params-file', str(REPO_ROOT / 'config' / 'planner.yaml')]
    for parameter in parameters:
        arguments += ['-p', parameter]
    process = subprocess.Popen(arguments, cwd=REPO_ROOT, env=child_env, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    output, _ = process.communicate(timeout=120)
    assert process.returncode == 2, output
    errors = [line for line in output.splitlines() if line.startswith('planner:')]
    assert len(errors) == 1 and reason in errors[0], output
    assert 'Traceback' not in output
