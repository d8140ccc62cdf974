"""The graph's executables as users start them: params files, clean exits, bad parameters."""

import signal
import subprocess

import pytest
from ros_helpers import installed_executable, REPO_ROOT, wait_for_line

PACKAGE = 'shared_autonomy_planner'
READY_LINES = {
    'heuristic_model': 'heuristic model on',
    'planner': 'planning under',
    'scene_viewer': 'drawing to',
}


def start(executable, *arguments, env):
    command = [str(installed_executable(PACKAGE, executable)), '--ros-args', '--params-file',
               str(REPO_ROOT / 'config' / f'{executable}.yaml'), *arguments]
    return subprocess.Popen(command, cwd=REPO_ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize('executable', sorted(READY_LINES))
def test_node_starts_from_its_params_file_and_exits_cleanly(executable, stop_signal, child_env,
                                                            tmp_path):
    extra = []
    if executable == 'scene_viewer':
        extra = ['-p', f'snapshot_path:={tmp_path / "scene.png"}']
    if executable == 'heuristic_model':
        extra = ['-p', f'output_dir:={tmp_path}']
    process = start(executable, *extra, env=child_env)
    try:
        ready, output = wait_for_line(process, READY_LINES[executable], timeout_s=60.0)
        assert ready, output
        process.send_signal(stop_signal)
        rest, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, output + rest
    assert 'Traceback' not in output + rest


@pytest.mark.parametrize(('executable', 'parameter', 'reason'), [
    ('planner', 'condition:=C9', 'unknown condition'),
    ('planner', 'scenario:=/nonexistent.yaml', 'no such file'),
    ('heuristic_model', 'idle_timeout_s:=-1.0', 'idle_timeout_s must be positive'),
    ('scene_viewer', 'refresh_rate_hz:=0.0', 'refresh_rate_hz must be positive'),
])
def test_bad_parameter_is_a_one_line_error_and_exit_code_2(executable, parameter, reason,
                                                           child_env):
    process = start(executable, '-p', parameter, env=child_env)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    errors = [line for line in output.splitlines() if line.startswith(f'{executable}:')]
    assert len(errors) == 1 and reason in errors[0], output
    assert 'Traceback' not in output
