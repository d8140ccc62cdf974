"""sa-experiment push: one seeded scene end to end (the full study is bench/push.py)."""

import json
import subprocess

import numpy as np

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
