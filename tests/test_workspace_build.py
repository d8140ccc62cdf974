"""The repository as a user's colcon workspace sees it: ``ws/src/<this repo>``.

A clean copy of the tracked files is built in a temporary workspace, with and without
``--symlink-install``, by colcon as a user runs it (``colcon build`` in ``ws``, no
colcon.meta of ours, no flags): nothing may appear outside ``ws``, nothing in the
sources, no installed link may point outside ``ws``, the CLIs are on ``PATH`` after
sourcing it, and the nodes find their installed defaults from any directory.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from ros_helpers import REPO_ROOT

PACKAGES = ('joystick_bridge', 'pusher_sim', 'shared_autonomy_planner')


def copy_tracked_files(destination):
    """The repository's tracked files (links kept as links) under ``destination``."""
    listed = subprocess.run(['git', 'ls-files', '-z'], cwd=REPO_ROOT, capture_output=True,
                            check=True).stdout.decode().split('\0')
    for name in filter(None, listed):
        source, target = REPO_ROOT / name, destination / name
        if not source.exists() and not source.is_symlink():
            continue   # deleted in the work tree, not yet committed
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_symlink():
            target.symlink_to(os.readlink(source))
        else:
            shutil.copy2(source, target)


def tree(root):
    """Every path under ``root`` (relative), links not followed."""
    return {str(path.relative_to(root)) for path in root.rglob('*')}


def outside(outer, ws):
    """Paths under ``outer`` that are not ``ws`` or inside it."""
    inside = ws.relative_to(outer).as_posix()
    return {path for path in tree(outer)
            if path != inside and not path.startswith(inside + '/')}


def user_env():
    """The venv's tools, none of this checkout's overlay."""
    env = {key: value for key, value in os.environ.items()
           if not key.startswith(('AMENT_', 'COLCON_', 'CMAKE_PREFIX', 'ROS_PACKAGE'))}
    env.pop('PYTHONPATH', None)
    env['PATH'] = os.pathsep.join([str(Path(sys.executable).parent), '/usr/bin', '/bin'])
    return env


@pytest.mark.parametrize('symlink_install', [False, True], ids=['copy', 'symlink'])
def test_a_clean_build_in_a_standard_workspace_stays_inside_it(symlink_install, tmp_path):
    outer = tmp_path / 'outer'
    ws = outer / 'ws'
    repo = ws / 'src' / 'shared_autonomy_to'
    copy_tracked_files(repo)
    (outer / 'beside_ws').mkdir()
    outside_before, sources_before = outside(outer, ws), tree(repo)
    command = ['colcon', 'build', '--event-handlers', 'console_direct-']
    if symlink_install:
        command.append('--symlink-install')
    build = subprocess.run(command, cwd=ws, env=user_env(), capture_output=True, text=True,
                           timeout=1500)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    assert outside(outer, ws) == outside_before, 'the build wrote outside the workspace'
    assert tree(repo) == sources_before, 'the build wrote into the sources'
    for path in (ws / 'install').rglob('*'):
        if path.is_symlink():
            target = path.resolve()
            assert target.is_relative_to(ws.resolve()), f'{path} -> {target}'
            assert target.exists(), f'{path} -> {target} (dangling)'
    for package in PACKAGES:
        share = ws / 'install' / package / 'share' / package
        assert (share / 'package.xml').is_file()
        assert sorted(p.name for p in (share / 'config').glob('*.yaml')), package
    share = ws / 'install' / 'shared_autonomy_planner' / 'share' / 'shared_autonomy_planner'
    assert (share / 'config' / 'scenarios' / 'fig4_channel.yaml').is_file()
    assert (share / 'data' / 'sessions' / 'fig4_a' / 'metadata.yaml').is_file()

    # A user's shell: the workspace sourced, an unrelated working directory.
    elsewhere = tmp_path / 'elsewhere'
    elsewhere.mkdir()
    script = (f'source {ws}/install/setup.bash && command -v sa-plan && sa-plan '
              f'{share}/config/scenarios/nav_simple.yaml --condition C1 --json '
              '> plan.json && heuristic_model_exe=$(python -c "from ament_index_python '
              'import get_package_prefix as p; print(p(\'shared_autonomy_planner\'))")'
              '/lib/shared_autonomy_planner/heuristic_model && $heuristic_model_exe --help')
    shell = subprocess.run(['bash', '-c', script], cwd=elsewhere, env=user_env(),
                           capture_output=True, text=True, timeout=600)
    assert shell.returncode == 0, shell.stdout[-2000:] + shell.stderr[-2000:]
    assert shell.stdout.splitlines()[0] == str(ws / 'install' / 'shared_autonomy_planner'
                                               / 'bin' / 'sa-plan')
    assert '"success": true' in (elsewhere / 'plan.json').read_text()
    assert 'package://shared_autonomy_planner/config/scenarios' in shell.stdout
