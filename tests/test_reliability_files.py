"""Issue 14 items 9 and 10: unbounded and malformed scenario files get one line, exit 2."""

import subprocess
import sys

import pytest
from ros_helpers import installed_executable, REPO_ROOT
import yaml

from shared_autonomy_planner.errors import ScenarioError
from shared_autonomy_planner.problems.navigation.scenario import load_nav_scenario
from shared_autonomy_planner.problems.pushing.scenario import (
    load_push_scenario,
    MAX_CIRCLES,
    MAX_INTERVALS,
)

FIG4 = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'
NAV = REPO_ROOT / 'config' / 'scenarios' / 'nav_simple.yaml'


def fig4(**changes):
    document = yaml.safe_load(FIG4.read_text())
    document['operator'] = None
    for dotted, value in changes.items():
        target = document
        *parents, last = dotted.split('.')
        for key in parents:
            target = target[key]
        target[last] = value
    return document


def write(tmp_path, document, name='scenario.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize(('changes', 'reason'), [
    ({'horizon.intervals': 100_000},
     f'horizon.intervals 100000 is above the limit of {MAX_INTERVALS}'),
    ({'walls': [{'points': [[0.3, 0.2], [0.6, 0.2]], 'radius': 0.01, 'spacing': 1e-9}]},
     f'under the limit of {MAX_CIRCLES} circles'),
    ({'goal.pose': [5.0, 5.0, 0.0]}, 'goal.pose [5.0, 5.0, 0.0] with box.size'),
    ({'box.size': [0.6, 0.6]}, 'does not fit the workspace'),
])
def test_unbounded_or_misfit_pushing_scenarios_are_refused_in_one_line(tmp_path, changes,
                                                                       reason):
    path = write(tmp_path, fig4(**changes))
    with pytest.raises(ScenarioError) as error:
        load_push_scenario(path)
    assert reason in str(error.value) and '\n' not in str(error.value)


def test_navigation_knots_and_obstacles_are_bounded(tmp_path):
    document = yaml.safe_load(NAV.read_text())
    document['horizon'] = {'knots': 100_000, 'duration': 1.0}
    with pytest.raises(ScenarioError, match='above the limit of 1000'):
        load_nav_scenario(write(tmp_path, document))
    document = yaml.safe_load(NAV.read_text())
    document['obstacles'] = [{'center': [0.5, 0.5], 'radius': 0.001}] * 3000
    with pytest.raises(ScenarioError, match='3000 circles, above the limit'):
        load_nav_scenario(write(tmp_path, document))


def malformed(tmp_path, kind):
    path = tmp_path / 'scenario.yaml'
    if kind == 'nested_flow':
        path.write_text('a: ' + '[' * 100_000 + ']' * 100_000 + '\n')
    elif kind == 'nested_block':
        path.write_text(''.join('  ' * depth + '-\n' for depth in range(600)))
    elif kind == 'binary':
        path.write_bytes(bytes(range(256)) * 8)
    elif kind == 'directory':
        path.mkdir()
    return path


@pytest.mark.parametrize(('kind', 'reason'), [
    ('nested_flow', 'nested deeper than 50 levels'),
    ('nested_block', 'nested deeper than 50 levels'),
    ('binary', 'not a text file'),
    ('directory', 'is a directory, not a YAML file'),
])
def test_sa_plan_gives_one_line_and_exit_2_for_a_malformed_scenario(tmp_path, kind, reason):
    path = malformed(tmp_path, kind)
    done = subprocess.run([sys.executable, '-m', 'shared_autonomy_planner.cli.plan', str(path),
                           '--condition', 'C4'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and reason in lines[0], done.stderr[-2000:]


@pytest.mark.parametrize('kind', ['binary', 'nested_flow', 'directory'])
def test_nextage_sim_gives_one_line_and_exit_2_for_a_malformed_scenario(tmp_path, child_env,
                                                                        kind):
    path = malformed(tmp_path, kind)
    done = subprocess.run([str(installed_executable('pusher_sim', 'nextage_sim')),
                           '--ros-args', '-p', f'scenario:={path}', '-p',
                           f'robot_config:={REPO_ROOT / "config" / "robot.yaml"}'],
                          capture_output=True, text=True, timeout=120, env=child_env)
    assert done.returncode == 2, done.stderr[-2000:]
    lines = [line for line in done.stderr.strip().splitlines() if line]
    assert len(lines) == 1 and str(path) in lines[0], done.stderr[-2000:]


SESSION = REPO_ROOT / 'data' / 'sessions' / 'fig4_a'


def damaged_session(tmp_path, kind):
    import shutil

    bag = tmp_path / kind
    shutil.copytree(SESSION, bag)
    metadata = bag / 'metadata.yaml'
    if kind == 'garbage':
        metadata.write_bytes(b'\x00\xff\xfe garbage: [')
    else:
        metadata.write_text('rosbag2_bagfile_information: ' + '[' * 100_000
                            + ']' * 100_000 + '\n')
    return bag


@pytest.mark.parametrize(('kind', 'reason'), [
    ('garbage', 'unusable metadata.yaml: not a text file'),
    ('nested', 'unusable metadata.yaml: nested deeper than 50 levels'),
])
def test_sa_plan_session_with_a_damaged_metadata_yaml_is_one_line_and_exit_2(tmp_path, kind,
                                                                             reason):
    bag = damaged_session(tmp_path, kind)
    done = subprocess.run([sys.executable, '-m', 'shared_autonomy_planner.cli.plan', str(FIG4),
                           '--condition', 'C4', '--session', str(bag)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and reason in lines[0], done.stderr[-2000:]


@pytest.mark.parametrize('kind', ['garbage', 'nested'])
def test_joy_replay_reads_past_a_damaged_metadata_yaml_like_reindex(tmp_path, kind):
    from joystick_bridge.bag_io import read_joy_session

    intact = read_joy_session(SESSION)
    session = read_joy_session(damaged_session(tmp_path, kind))
    assert len(session.samples) == len(intact.samples)
    assert 'cannot be read as it is' in session.recovered
    assert '\n' not in session.recovered
