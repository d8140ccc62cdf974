"""sa-experiment push: one seeded scene end to end (the full study is bench/push.py)."""

import json
import subprocess

import numpy as np
import pytest

from shared_autonomy_planner.experiments.push import random_scene, summarise
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.problems.pushing.settings import StudySettings


def test_random_scenes_are_valid_seeded_and_inside_the_reach():
    first = [random_scene(np.random.default_rng([4, t]), StudySettings(), 's') for t in range(5)]
    again = [random_scene(np.random.default_rng([4, t]), StudySettings(), 's') for t in range(5)]
    assert first == again
    for document in first:
        scenario = load_push_scenario(document)     # raises on any invalid scene
        assert scenario.workspace.lower[0] >= 0.31 and scenario.workspace.upper[1] <= 0.17
        assert len(scenario.obstacles) > 10


def test_sa_experiment_push_writes_trials_summary_and_figures(tmp_path, child_env):
    out = tmp_path / 'study'
    result = subprocess.run(
        ['sa-experiment', 'push', '--trials', '1', '--seed', '3', '--out', str(out),
         '--conditions', 'C4,C4+reg'], capture_output=True, text=True, env=child_env,
        timeout=600)
    assert result.returncode == 0, result.stderr
    rows = [json.loads(line) for line in (out / 'trials.jsonl').read_text().splitlines()]
    assert [row['condition'] for row in rows] == ['C4', 'C4+reg']
    assert all(row['faces'] == row['demo_faces'] for row in rows)   # fixed modes keep z_H
    summary = json.loads((out / 'summary.json').read_text())
    assert set(summary) == {'C4', 'C4+reg'}
    assert 0.0 <= summary['C4']['success_rate'] <= 1.0
    for figure in ('trajectories.png', 'iterations.png'):
        assert (out / figure).stat().st_size > 10_000


def test_unknown_study_conditions_exit_2(tmp_path, child_env):
    result = subprocess.run(
        ['sa-experiment', 'push', '--trials', '1', '--out', str(tmp_path),
         '--conditions', 'C9'], capture_output=True, text=True, env=child_env, timeout=120)
    assert result.returncode == 2 and 'unknown study conditions' in result.stderr


def test_summary_reports_the_c5_to_c4_wall_time_ratio_where_c5_finished():
    rows = [
        {'trial': 0, 'condition': 'C5', 'success': True, 'converged': True, 'iterations': 0,
         'solve_time_s': 40.0, 'wall_time_s': 40.0, 'travel_m': 0.2},
        {'trial': 0, 'condition': 'C4@8', 'success': True, 'converged': True,
         'iterations': 10, 'solve_time_s': 0.2, 'wall_time_s': 0.5, 'travel_m': 0.2},
        {'trial': 1, 'condition': 'C5', 'success': False, 'converged': False,
         'iterations': 0, 'solve_time_s': 60.0, 'wall_time_s': 61.0, 'travel_m': 0.3},
        {'trial': 1, 'condition': 'C4@8', 'success': True, 'converged': True,
         'iterations': 12, 'solve_time_s': 0.2, 'wall_time_s': 0.4, 'travel_m': 0.3},
    ]
    summary = summarise(rows)
    assert summary['C5']['finished'] == 1
    assert summary['C5']['median_wall_time_ratio_to_c4'] == 80.0
    assert summary['C5']['success_rate'] == 0.5


def skill_manifest(**overrides):
    from argparse import Namespace

    from shared_autonomy_planner.experiments.push import new_manifest

    values = {'seed': 5, 'trials': 2, 'conditions': None, 'c5_trials': None,
              'c5_knots': None, 'settings': None, 'time_limit': None,
              'operator_levels': '0,3', 'families': 'fig4,wall', **overrides}
    args = Namespace(**values)
    return new_manifest(args)


def test_the_operator_axis_runs_every_condition_at_every_level_on_the_families():
    from shared_autonomy_planner.experiments.push import _scene, calls, split_name
    from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
    from shared_autonomy_planner.heuristics.scripted_operator import ScriptedOperator

    manifest = skill_manifest()
    assert manifest['conditions'] == ['C2', 'C3', 'C4', 'C4+repair']
    keys = [key for key, _ in calls(manifest)]
    assert keys[:8] == [(0, f'{name}/L{level}') for level in (0, 3)
                        for name in ('C2', 'C3', 'C4', 'C4+repair')]
    assert len(keys) == 16 and split_name('C4+repair/L3') == ('C4+repair', 3.0)
    jobs = [call.argument for _, call in calls(manifest)]
    assert {job['families'][job['trial'] % 2] for job in jobs} == {'fig4', 'wall'}
    assert all(job['operator_levels'] == [0.0, 3.0] for job in jobs)
    settings = StudySettings()
    fig4, demonstration, mistakes = _scene(5, 0, settings, 0.0, ('fig4', 'wall'))
    wall, noisy, noisy_mistakes = _scene(5, 1, settings, 3.0, ('fig4', 'wall'))
    assert len(fig4.obstacles) > 10 and fig4.horizon.intervals == 60
    assert wall.box.start[0] < 0.46 < wall.goal.pose[0]   # the wall between them
    # level 0 is the study's scripted operator, as without the axis
    rng = np.random.default_rng([5, 0])
    random_scene(rng, settings, 'scene000')
    samples, _ = ScriptedOperator(fig4, seed=int(rng.integers(1 << 31))).record()
    scripted = demonstration_from_joy_samples(samples, fig4)
    assert mistakes == [] and np.array_equal(scripted.box_pose, demonstration.box_pose)
    assert noisy_mistakes, 'level 3 makes mistakes'


def test_the_skill_summary_reports_each_level_and_the_repair_steps():
    rows = []
    for level, steps in ((0.0, ['as demonstrated', 'as demonstrated']),
                         (3.0, ['contacts shifted', None])):
        for trial, step in enumerate(steps):
            rows.append({'trial': trial, 'condition': f'C4+repair/L{level:g}',
                         'operator_level': level, 'success': step is not None,
                         'converged': True, 'iterations': 40 + 30 * trial,
                         'kept_iterations': 40, 'solve_time_s': 1.0, 'wall_time_s': 2.0,
                         'travel_m': 0.1 + trial, 'repair_step': step})
    summary = summarise(rows)
    assert summary['C4+repair/L0']['operator_level'] == 0.0
    assert summary['C4+repair/L3']['condition'] == 'C4+repair'
    assert summary['C4+repair/L3']['success_rate'] == 0.5
    assert summary['C4+repair/L3']['repair_steps'] == {'contacts shifted': 1,
                                                       'none (no plan)': 1}
    assert summary['C4+repair/L0']['median_iterations'] == 55.0


def test_bad_operator_axis_options_exit_2(tmp_path, child_env):
    for option, value, message in (('--operator-levels', '0,4', 'within 0 to 3'),
                                   ('--operator-levels', 'x', 'numbers 0 to 3'),
                                   ('--families', 'fig4,mars', '--families')):
        result = subprocess.run(
            ['sa-experiment', 'push', '--trials', '1', '--out', str(tmp_path / 'x'),
             option, value], capture_output=True, text=True, env=child_env, timeout=120)
        assert result.returncode == 2 and message in result.stderr, result.stderr


@pytest.mark.timeout(1200)
def test_a_c4_repair_row_counts_every_attempt_of_the_ladder():
    from shared_autonomy_planner.experiments.push import calls, solve

    manifest = skill_manifest(conditions='C4+repair')
    job = dict(calls(manifest))[(1, 'C4+repair/L3')]
    row = solve(job.argument)['row']
    assert row['operator_level'] == 3.0 and row['family'] == 'wall'
    assert row['operator_mistakes'], 'level 3 makes mistakes'
    assert row['repair_attempts'][0]['step'] == 'as demonstrated'
    assert row['iterations'] == sum(a['iterations'] for a in row['repair_attempts'])
    if row['success']:
        assert row['repair_step'] == next(a['step'] for a in row['repair_attempts']
                                          if a['success'])
