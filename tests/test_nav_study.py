"""Random worlds, RRT*, the synthetic operator and a small sa-experiment nav study."""

import json
import subprocess

import numpy as np
import pytest
from ros_helpers import installed_executable

from shared_autonomy_planner.problems.navigation.check import segment_clearance
from shared_autonomy_planner.problems.navigation.settings import OperatorSettings, WorldSettings
from shared_autonomy_planner.problems.navigation.study import fit_line
from shared_autonomy_planner.problems.navigation.synthetic_operator import synthetic_clicks
from shared_autonomy_planner.problems.navigation.worlds import GOAL, make_world, START

SA_EXPERIMENT = str(installed_executable('shared_autonomy_planner', 'sa-experiment'))
SETTINGS = WorldSettings(rrt_iterations=600)


def test_same_seed_same_worlds_and_other_seed_other_worlds():
    first = [make_world(3, trial, SETTINGS) for trial in range(3)]
    again = [make_world(3, trial, SETTINGS) for trial in range(3)]
    other = make_world(4, 0, SETTINGS)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.scenario.centers, b.scenario.centers)
        np.testing.assert_array_equal(a.scenario.radii, b.scenario.radii)
        np.testing.assert_array_equal(a.rrt_path, b.rrt_path)
    assert not np.array_equal(other.scenario.centers, first[0].scenario.centers)


def test_worlds_keep_start_and_goal_free_and_the_rrt_path_is_clear():
    for trial in range(4):
        world = make_world(0, trial, SETTINGS)
        scenario = world.scenario
        assert 0 <= scenario.obstacle_count <= SETTINGS.max_obstacles
        assert np.all(scenario.radii >= SETTINGS.min_radius)
        assert np.all(scenario.radii <= SETTINGS.max_radius)
        for point in (START, GOAL):
            gaps = np.linalg.norm(scenario.centers - point, axis=1) - scenario.radii
            assert np.all(gaps > SETTINGS.free_radius)
        np.testing.assert_allclose(world.rrt_path[0], START)
        np.testing.assert_allclose(world.rrt_path[-1], GOAL, atol=1e-3)
        if scenario.obstacle_count:
            assert segment_clearance(world.rrt_path, scenario.centers, scenario.radii).min() > 0


def test_synthetic_operator_clicks_along_the_path_with_seeded_noise():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    settings = OperatorSettings(waypoints=3, noise_std=0.02)
    clicks = synthetic_clicks(path, np.zeros(2), np.ones(2), settings,
                              np.random.default_rng(1))
    again = synthetic_clicks(path, np.zeros(2), np.ones(2), settings,
                             np.random.default_rng(1))
    np.testing.assert_array_equal(clicks, again)
    np.testing.assert_allclose(clicks, [[0.5, 0.0], [1.0, 0.0], [1.0, 0.5]], atol=0.1)
    assert np.all(clicks >= 0) and np.all(clicks <= 1)


def test_line_fit_recovers_a_known_line():
    x = np.arange(10)
    fit = fit_line(x, 1.5 * x + 20)
    assert abs(fit['m'] - 1.5) < 1e-9 and abs(fit['c'] - 20) < 1e-9 and fit['rho'] < 1e-9


@pytest.mark.timeout(900)   # two studies of 12 solves each on a loaded machine
def test_sa_experiment_nav_writes_trials_summary_and_figure(child_env, tmp_path):
    outputs = {}
    for jobs in (1, 2):
        out = tmp_path / f'jobs{jobs}'
        result = subprocess.run(
            [SA_EXPERIMENT, 'nav', '--trials', '4', '--seed', '5', '--out', str(out),
             '--jobs', str(jobs)], capture_output=True, text=True, env=child_env, timeout=600)
        assert result.returncode == 0, result.stderr
        assert '12/12' in result.stderr   # the progress bar: one tick per solve
        outputs[jobs] = out
    out = outputs[1]
    rows = [json.loads(line) for line in (out / 'trials.jsonl').read_text().splitlines()]
    assert len(rows) == 12
    assert {row['condition'] for row in rows} == {'C1', 'C2', 'C3'}
    summary = json.loads((out / 'summary.json').read_text())
    for name in ('C1', 'C2', 'C3'):
        entry = summary['conditions'][name]
        assert {'success_rate', 'median_iterations', 'median_solve_time_s', 'fit'} <= set(entry)
        assert set(entry['fit']) == {'m', 'c', 'rho'}
    assert (out / 'fig3_iterations.png').stat().st_size > 20_000
    # Same seed, same worlds, whatever the number of jobs.
    assert (out / 'worlds.jsonl').read_text() == (outputs[2] / 'worlds.jsonl').read_text()


def test_sa_experiment_nav_rejects_bad_options(child_env, tmp_path):
    for extra in (['--conditions', 'C4'], ['--config', str(tmp_path / 'missing.yaml')]):
        result = subprocess.run(
            [SA_EXPERIMENT, 'nav', '--trials', '1', '--out', str(tmp_path), *extra],
            capture_output=True, text=True, env=child_env, timeout=300)
        assert result.returncode == 2, result.stderr
