"""sa-plan on navigation scenarios and sa-experiment nav, run as a user runs them."""

import json
import subprocess

import pytest
from ros_helpers import installed_executable, REPO_ROOT
import yaml

SA_PLAN = str(installed_executable('shared_autonomy_planner', 'sa-plan'))
SA_EXPERIMENT = str(installed_executable('shared_autonomy_planner', 'sa-experiment'))
SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'nav_fig2.yaml'
DOCUMENTED_KEYS = {'task', 'condition', 'solver', 'success', 'solver_status', 'iterations',
                   'solve_time_s', 'cost', 'dt', 'states', 'controls'}


def run(command, env):
    return subprocess.run(command, capture_output=True, text=True, env=env, timeout=300)


@pytest.mark.parametrize('condition', ['C1', 'C2', 'C3'])
def test_sa_plan_prints_every_documented_key(condition, child_env, tmp_path):
    plot = tmp_path / 'plan.png'
    result = run([SA_PLAN, str(SCENARIO), '--condition', condition, '--json',
                  '--plot', str(plot)], child_env)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert DOCUMENTED_KEYS <= set(report)
    assert report['task'] == 'navigation' and report['condition'] == condition
    assert report['success'] is True and report['check']['passed'] is True
    knots = yaml.safe_load(SCENARIO.read_text())['horizon']['knots']
    assert len(report['states']) == knots and len(report['controls']) == knots - 1
    assert plot.stat().st_size > 10_000


def test_sa_plan_ipopt_and_paper_settings(child_env):
    result = run([SA_PLAN, str(SCENARIO), '--solver', 'ipopt', '--paper-settings', '--json'],
                 child_env)
    assert result.returncode in (0, 1), result.stderr
    assert json.loads(result.stdout)['solver'] == 'ipopt'


def test_sa_plan_exit_1_when_the_plan_fails(child_env, tmp_path):
    # A wall of overlapping circles from bottom to top: no path exists.
    wall = [{'center': [0.5, 0.05 * i], 'radius': 0.04} for i in range(21)]
    document = yaml.safe_load(SCENARIO.read_text())
    document['obstacles'] = wall
    document['operator'] = {'waypoints': [[0.5, 0.5]]}
    path = tmp_path / 'wall.yaml'
    path.write_text(yaml.safe_dump(document))
    result = run([SA_PLAN, str(path), '--condition', 'C1', '--json'], child_env)
    assert result.returncode == 1, result.stderr
    report = json.loads(result.stdout)
    assert report['success'] is False and report['failure_reason']


BAD_INPUTS = {
    'missing_key': lambda d: d.pop('goal'),
    'mistyped_key': lambda d: d.update(obstacle=d.pop('obstacles')),
    'mistyped_value': lambda d: d.update(start='origin'),
    'negative_radius': lambda d: d['obstacles'][0].update(radius=-0.05),
    'start_inside_obstacle': lambda d: d.update(start=[0.45, 0.45]),
    'goal_outside_bounds': lambda d: d.update(goal=[1.2, 0.95]),
    'waypoint_outside_bounds': lambda d: d['operator'].update(waypoints=[[0.5, -0.3]]),
    'zero_knots': lambda d: d['horizon'].update(knots=0),
    'unknown_task': lambda d: d.update(task='flying'),
}


@pytest.mark.parametrize('name', sorted(BAD_INPUTS))
def test_bad_input_exits_2_with_one_line(name, child_env, tmp_path):
    document = yaml.safe_load(SCENARIO.read_text())
    BAD_INPUTS[name](document)
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(document))
    result = run([SA_PLAN, str(path), '--json'], child_env)
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('sa-plan: '), result.stderr
    assert result.stdout == ''


@pytest.mark.parametrize('arguments', [['--condition', 'C4'], ['--condition', 'C5'],
                                       ['--solver', 'bonmin'], ['--modes', 'fixed']])
def test_conditions_and_solvers_navigation_lacks_exit_2(arguments, child_env):
    result = run([SA_PLAN, str(SCENARIO), *arguments], child_env)
    assert result.returncode == 2, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_missing_and_unparsable_files_exit_2(child_env, tmp_path):
    assert run([SA_PLAN, str(tmp_path / 'none.yaml')], child_env).returncode == 2
    broken = tmp_path / 'broken.yaml'
    broken.write_text('task: [navigation\n')
    assert run([SA_PLAN, str(broken)], child_env).returncode == 2
