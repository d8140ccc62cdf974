"""Every executable as a ROS user starts it: --help, bad start-ups, from any directory.

Each node is started as its installed executable (what ``ros2 run`` starts) from an empty
temporary working directory, with no arguments or with the one a user would give, so
nothing may depend on the repository being the working directory.
"""

import importlib
import signal
import subprocess

import pytest
from ros_helpers import console_scripts, INSTALL_DIR, installed_executable, wait_for_line

SESSION = (INSTALL_DIR / 'shared_autonomy_planner' / 'share' / 'shared_autonomy_planner'
           / 'data' / 'sessions' / 'fig4_a')
# Every node executable: (package, module holding PARAMETERS).
NODES = {
    'heuristic_model': ('shared_autonomy_planner',
                        'shared_autonomy_planner.nodes.heuristic_model_node'),
    'planner': ('shared_autonomy_planner', 'shared_autonomy_planner.nodes.planner_node'),
    'scene_viewer': ('shared_autonomy_planner', 'shared_autonomy_planner.nodes.scene_viewer_node'),
    'nextage_sim': ('pusher_sim', 'pusher_sim.nextage_sim_node'),
    'joy_bridge': ('joystick_bridge', 'joystick_bridge.nodes.joy_bridge'),
    'joy_record': ('joystick_bridge', 'joystick_bridge.nodes.joy_record'),
    'joy_replay': ('joystick_bridge', 'joystick_bridge.nodes.joy_replay'),
    'key_joy': ('joystick_bridge', 'joystick_bridge.nodes.key_joy'),
}
# What each long-running node logs once it is up, and what it needs besides defaults.
READY = {
    'heuristic_model': ('heuristic model on', ()),
    'planner': ('planning under', ()),
    'scene_viewer': ('drawing to', ('snapshot_path:=scene.png',)),
    'nextage_sim': ('arm at home', ()),
    'joy_bridge': ('reading /dev/input/js0', ()),
    'joy_record': ('recording /joy', ()),
}


ALL_EXECUTABLES = [(package, executable)
                   for package in ('joystick_bridge', 'shared_autonomy_planner', 'pusher_sim')
                   for executable in console_scripts(package)]


def run(executable, *arguments, cwd, env, timeout=120):
    package = NODES[executable][0] if executable in NODES else None
    path = installed_executable(package, executable) if package else executable
    return subprocess.run([str(path), *arguments], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def one_error_line(result, program):
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert 'Traceback' not in result.stderr, result.stderr
    assert len(lines) == 1 and lines[0].startswith(f'{program}:'), lines
    return lines[0]


@pytest.mark.parametrize('flag', ['--help', '-h'])
@pytest.mark.parametrize(('package', 'executable'), ALL_EXECUTABLES)
def test_help_prints_the_parameters_with_defaults_and_exits_0_doing_nothing(
        package, executable, flag, tmp_path, child_env):
    result = subprocess.run([str(installed_executable(package, executable)), flag],
                            cwd=tmp_path, env=child_env, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'usage' in result.stdout.lower()
    assert list(tmp_path.iterdir()) == [], 'help must not create anything'
    if executable in NODES:
        table = importlib.import_module(NODES[executable][1]).PARAMETERS
        for name in table:
            assert f'  {name} ' in result.stdout, f'{name} missing from --help'
        assert result.stderr == ''


@pytest.mark.parametrize(('executable', 'parameter', 'expected'), [
    ('planner', 'condition:=4', 'parameter condition must be of type string'),
    ('planner', 'regularise:=1', 'parameter regularise must be of type bool'),
    ('heuristic_model', 'rate_hz:=50', 'parameter rate_hz must be of type double'),
    ('heuristic_model', 'axis_x:=1.5', 'parameter axis_x must be of type integer'),
    ('scene_viewer', 'refresh_rate_hz:=fast', 'parameter refresh_rate_hz must be of type'),
    ('nextage_sim', 'rate:=100', 'parameter rate must be of type double'),
    ('joy_replay', 'rate:=4', 'parameter rate must be of type float'),
])
def test_a_parameter_of_the_wrong_type_is_one_line_and_exit_2(executable, parameter,
                                                              expected, tmp_path, child_env):
    result = run(executable, '--ros-args', '-p', parameter, cwd=tmp_path, env=child_env)
    assert result.returncode == 2, result.stdout + result.stderr
    assert expected in one_error_line(result, executable)


@pytest.mark.parametrize('executable', sorted(NODES))
def test_a_params_file_that_does_not_exist_is_one_line_and_exit_2(executable, tmp_path,
                                                                  child_env):
    missing = tmp_path / 'nowhere.yaml'
    result = run(executable, '--ros-args', '--params-file', str(missing), cwd=tmp_path,
                 env=child_env)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f'params file {missing}: no such file' in one_error_line(result, executable)


def test_an_unknown_solver_is_refused_at_start_up(tmp_path, child_env):
    result = run('planner', '--ros-args', '-p', 'solver:=nosuchsolver', cwd=tmp_path,
                 env=child_env)
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'nosuchsolver' in one_error_line(result, 'planner')


def start(executable, *arguments, cwd, env):
    package = NODES[executable][0]
    return subprocess.Popen([str(installed_executable(package, executable)), *arguments],
                            cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def stop(process):
    try:
        process.send_signal(signal.SIGINT)
        rest, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return process.returncode, rest


@pytest.mark.parametrize(('executable', 'typo', 'node_yaml'), [
    ('planner', 'condtion', 'condtion: C2'),
    ('heuristic_model', 'rate', 'rate: 10.0'),
    ('nextage_sim', 'status_hz', 'status_hz: 5.0'),
    ('joy_record', 'storag', 'storag: sqlite3'),
])
def test_a_params_file_key_the_node_does_not_declare_is_warned_about_by_name(
        executable, typo, node_yaml, tmp_path, child_env):
    params = tmp_path / 'params.yaml'
    params.write_text(f'{executable}:\n  ros__parameters:\n    {node_yaml}\n')
    arguments = ['--ros-args', '--params-file', str(params)]
    process = start(executable, *arguments, cwd=tmp_path, env=child_env)
    ready, output = wait_for_line(process, READY[executable][0])
    code, rest = stop(process)
    assert ready, output + rest
    warnings = [line for line in (output + rest).splitlines()
                if 'WARN' in line and typo in line]
    assert len(warnings) == 1, output + rest
    assert code == 0, output + rest


@pytest.mark.parametrize('executable', sorted(READY))
def test_every_node_starts_from_any_directory_with_its_installed_defaults(
        executable, tmp_path, child_env):
    ready_line, needed = READY[executable]
    arguments = ['--ros-args', *[item for value in needed for item in ('-p', value)]] \
        if needed else []
    process = start(executable, *arguments, cwd=tmp_path, env=child_env)
    ready, output = wait_for_line(process, ready_line)
    code, rest = stop(process)
    assert ready, output + rest
    assert code == 0, output + rest
    assert 'Traceback' not in output + rest


def test_joy_replay_plays_the_installed_session_from_any_directory(tmp_path, child_env):
    result = run('joy_replay', '--ros-args', '-p', f'bag:={SESSION}', '-p',
                 'wait_for_subscribers:=0', '-p', 'rate:=20.0', cwd=tmp_path, env=child_env)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'replay finished' in result.stdout + result.stderr


def test_the_installed_params_files_work_from_any_directory(tmp_path, child_env):
    """``--params-file share/<pkg>/config/<node>.yaml`` names only installed files."""
    share = INSTALL_DIR / 'shared_autonomy_planner' / 'share' / 'shared_autonomy_planner'
    process = start('planner', '--ros-args', '--params-file',
                    str(share / 'config' / 'planner.yaml'), '-p', 'condition:=C2',
                    cwd=tmp_path, env=child_env)
    ready, output = wait_for_line(process, 'planning under C2')
    code, rest = stop(process)
    assert ready and code == 0, output + rest
    assert 'ignoring parameter' not in output + rest


@pytest.mark.parametrize(('executable', 'parameter', 'expected'), [
    ('joy_record', 'storage:=3', 'parameter storage must be of type str'),
    ('joy_replay', 'loop:=2', 'parameter loop must be of type bool'),
    ('joy_bridge', 'coalesce_interval:=1', 'parameter coalesce_interval must be of type float'),
])
def test_joystick_nodes_refuse_wrong_types_in_one_line_too(executable, parameter, expected,
                                                           tmp_path, child_env):
    result = run(executable, '--ros-args', '-p', parameter, cwd=tmp_path, env=child_env)
    assert result.returncode == 2, result.stdout + result.stderr
    assert expected in one_error_line(result, executable)
    assert list(tmp_path.iterdir()) == []


def test_joy_bridge_dev_name_without_such_a_joystick_falls_back_to_dev(tmp_path, child_env):
    process = start('joy_bridge', '--ros-args', '-p', 'dev_name:=No Such Pad',
                    '-p', f'dev:={tmp_path / "js7"}', cwd=tmp_path, env=child_env)
    ready, output = wait_for_line(process, f'reading {tmp_path / "js7"}')
    code, rest = stop(process)
    assert ready and code == 0, output + rest
    assert "no joystick named 'No Such Pad' in /dev/input" in output


def test_find_joystick_by_name_passes_over_what_is_not_a_joystick(tmp_path):
    import os

    from joystick_bridge.device import find_joystick_by_name

    os.mkfifo(tmp_path / 'js0')
    (tmp_path / 'js1').write_bytes(b'\0' * 8)
    assert find_joystick_by_name('Any', str(tmp_path)) is None
