"""The human seed cleared out of the circles (problems/navigation/seed.py) and the held-out
worlds whose failures it fixed (seed 2 of the study, trials 96 and 103)."""

import numpy as np
import pytest
from ros_helpers import REPO_ROOT

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.heuristics.clicks import heuristic_from_clicks
from shared_autonomy_planner.problems.navigation.planner import NavigationPlanner
from shared_autonomy_planner.problems.navigation.scenario import load_nav_scenario
from shared_autonomy_planner.problems.navigation.seed import cleared_seed, overlap_clusters
from shared_autonomy_planner.problems.navigation.settings import navigation_settings_from_mapping

DATA = REPO_ROOT / 'tests' / 'data'
MARGIN = 0.005


@pytest.fixture(scope='module')
def planners():
    return {'cleared': NavigationPlanner(),
            'as clicked': NavigationPlanner(navigation_settings_from_mapping(
                {'solver': {'clear_seed': False}}))}


def _inside(points, centers, radii):
    distances = np.linalg.norm(points[:, None, :] - centers[None], axis=2)
    return distances < radii[None]


def test_overlapping_circles_form_one_cluster():
    centers = np.array([[0.0, 0.0], [0.15, 0.0], [0.5, 0.0], [0.62, 0.0]])
    radii = np.array([0.1, 0.1, 0.05, 0.05])   # 0-1 overlap, 2-3 are 2 cm apart
    labels = overlap_clusters(centers, radii)
    assert labels[0] == labels[1]
    assert len({labels[1], labels[2], labels[3]}) == 3


def test_a_seed_through_an_overlap_leaves_on_one_side():
    # Two overlapping circles, weighted centre (0.475, 0.01); the line y = 0.03 crosses both.
    centers = np.array([[0.4, 0.0], [0.55, 0.02]])
    radii = np.array([0.1, 0.1])
    line = np.column_stack([np.linspace(0.0, 1.0, 41), np.full(41, 0.03)])
    seed = cleared_seed(line, centers, radii, MARGIN, passes=10)
    moved = np.any(seed != line, axis=1)
    assert moved.sum() > 0
    assert not _inside(seed, centers, radii + MARGIN / 2).any()
    # Every moved knot went the same way, straight up (the line runs above the weighted
    # centre), so no segment of the seed jumps across the pair.
    np.testing.assert_allclose(seed[moved, 0], line[moved, 0], atol=1e-12)
    assert np.all(seed[moved, 1] > line[moved, 1])
    np.testing.assert_array_equal(seed[~moved], line[~moved])
    np.testing.assert_array_equal(seed[[0, -1]], line[[0, -1]])


@pytest.mark.parametrize('condition', ['C2', 'C3'])
def test_held_out_world_through_overlapping_circles_now_solves(planners, condition):
    scenario = load_nav_scenario(DATA / 'nav_seed2_trial96.yaml')
    heuristic = heuristic_from_clicks(scenario.start, scenario.waypoints, scenario.goal,
                                      scenario.knots, scenario.dt)
    # The failure mode: x_H itself sits inside the circles, and from it the solve ends
    # locally infeasible even after the cold retry.
    assert _inside(heuristic.states, scenario.centers, scenario.radii).any()
    before = planners['as clicked'].plan(scenario, condition_from_name(condition))
    assert not before.success and not before.stats.converged and before.retried_cold
    plan = planners['cleared'].plan(scenario, condition_from_name(condition))
    assert plan.success, plan.failure_reason
    assert plan.check.passed and plan.check.min_segment_clearance >= 0.0
    assert not plan.retried_cold
    assert not _inside(plan.seed_states, scenario.centers, scenario.radii).any()


@pytest.mark.parametrize('condition', ['C2', 'C3'])
def test_seed_through_a_centre_needs_no_cold_retry(planners, condition):
    scenario = load_nav_scenario(DATA / 'nav_seed2_trial103.yaml')
    before = planners['as clicked'].plan(scenario, condition_from_name(condition))
    plan = planners['cleared'].plan(scenario, condition_from_name(condition))
    assert before.success and before.retried_cold
    assert plan.success, plan.failure_reason
    assert not plan.retried_cold
    assert plan.stats.iterations < before.stats.iterations
