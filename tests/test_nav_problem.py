"""Navigation core: scenario validation, clicks heuristic, NLP on both solvers, verifier."""

import numpy as np
import pytest
from ros_helpers import REPO_ROOT

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError, ScenarioError
from shared_autonomy_planner.heuristics.clicks import heuristic_from_clicks
from shared_autonomy_planner.problems.navigation.check import check_plan
from shared_autonomy_planner.problems.navigation.planner import NavigationPlanner
from shared_autonomy_planner.problems.navigation.scenario import (
    load_nav_scenario,
    save_nav_scenario,
)
from shared_autonomy_planner.problems.navigation.settings import (
    CheckSettings,
    load_navigation_settings,
    NavigationSettings,
    paper_settings,
)

CLUTTER = {
    'task': 'navigation', 'start': [0.05, 0.05], 'goal': [0.95, 0.95],
    'bounds': {'lower': [0.0, 0.0], 'upper': [1.0, 1.0]},
    'obstacles': [{'center': [0.5, 0.5], 'radius': 0.15},
                  {'center': [0.25, 0.3], 'radius': 0.06},
                  {'center': [0.72, 0.75], 'radius': 0.07}],
    'horizon': {'knots': 30, 'duration': 1.0},
    # The middle click is inside the big obstacle: H need not be feasible.
    'operator': {'waypoints': [[0.2, 0.55], [0.45, 0.55], [0.6, 0.9]]},
}


@pytest.fixture(scope='module')
def planner():
    return NavigationPlanner()


@pytest.fixture(scope='module')
def scenario():
    return load_nav_scenario(CLUTTER)


def test_clicks_heuristic_resamples_the_polyline_by_arc_length():
    heuristic = heuristic_from_clicks([0, 0], [[1, 0]], [1, 1], knots=5, dt=0.5)
    np.testing.assert_allclose(heuristic.states,
                               [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]], atol=1e-12)
    np.testing.assert_allclose(heuristic.controls, np.diff(heuristic.states, axis=0) / 0.5)


@pytest.mark.parametrize('solver', ['fatrop', 'ipopt'])
@pytest.mark.parametrize('condition', ['C1', 'C2', 'C3'])
def test_every_condition_solves_and_verifies_on_both_solvers(planner, scenario, condition,
                                                             solver):
    plan = planner.plan(scenario, condition_from_name(condition), solver)
    assert plan.success, plan.failure_reason
    assert plan.stats.solver == solver and plan.stats.iterations > 0
    assert plan.check.min_segment_clearance >= 0.0
    np.testing.assert_allclose(plan.states[0], scenario.start, atol=1e-6)
    np.testing.assert_allclose(plan.states[-1], scenario.goal, atol=1e-6)


def test_both_solvers_reach_the_same_plan_from_the_human_seed(planner, scenario):
    fatrop = planner.plan(scenario, condition_from_name('C2'), 'fatrop')
    ipopt = planner.plan(scenario, condition_from_name('C2'), 'ipopt')
    np.testing.assert_allclose(fatrop.states, ipopt.states, atol=5e-3)
    assert fatrop.effort == pytest.approx(ipopt.effort, rel=1e-3)


def test_shapes_are_built_once_and_reused(scenario):
    planner = NavigationPlanner()
    for _ in range(3):
        planner.plan(scenario, condition_from_name('C1'), 'fatrop')
    assert planner.shapes_built == 1
    moved = scenario.with_waypoints([[0.3, 0.7]])
    planner.plan(moved, condition_from_name('C1'), 'fatrop')
    assert planner.shapes_built == 1


def test_corridor_leaves_far_obstacles_out_but_the_plan_is_checked_against_all(planner):
    far = dict(CLUTTER, obstacles=CLUTTER['obstacles'] + [
        {'center': [0.9, 0.1], 'radius': 0.05}, {'center': [0.1, 0.9], 'radius': 0.05}])
    scenario = load_nav_scenario(far)
    plan = planner.plan(scenario, condition_from_name('C3'))
    assert plan.success, plan.failure_reason
    assert plan.obstacles_in_nlp < scenario.obstacle_count


def test_modes_other_than_free_are_rejected(planner, scenario):
    for name in ('C4', 'C5'):
        with pytest.raises(InputError, match='modes'):
            planner.plan(scenario, condition_from_name(name))


def test_human_conditions_need_waypoints(planner):
    bare = {key: value for key, value in CLUTTER.items() if key != 'operator'}
    with pytest.raises(InputError, match='operator.waypoints'):
        planner.plan(load_nav_scenario(bare), condition_from_name('C2'))


@pytest.fixture(scope='module')
def good_plan(planner, scenario):
    plan = planner.plan(scenario, condition_from_name('C3'))
    assert plan.check.passed
    return plan


def _check(scenario, states, controls):
    return check_plan(scenario, states, controls, scenario.dt, CheckSettings())


def test_verifier_rejects_a_knot_inside_an_obstacle(scenario, good_plan):
    states, controls = good_plan.states.copy(), good_plan.controls.copy()
    k = 15
    states[k] = scenario.centers[0]
    controls[k - 1] = (states[k] - states[k - 1]) / scenario.dt
    controls[k] = (states[k + 1] - states[k]) / scenario.dt
    check = _check(scenario, states, controls)
    assert not check.passed and 'inside obstacles[0]' in check.reason


def test_verifier_rejects_a_segment_that_cuts_a_corner():
    # Both middle knots are 0.16 m from the centre of the 0.15 m circle; their chord is not.
    four_knots = load_nav_scenario(dict(CLUTTER, obstacles=CLUTTER['obstacles'][:1],
                                        horizon={'knots': 4, 'duration': 1.0}))
    states = np.array([[0.05, 0.05], [0.34, 0.5], [0.5, 0.66], [0.95, 0.95]])
    controls = np.diff(states, axis=0) / four_knots.dt
    check = _check(four_knots, states, controls)
    assert check.min_knot_clearance > 0.0
    assert not check.passed and 'segment' in check.reason


def test_verifier_rejects_a_broken_dynamics_step(scenario, good_plan):
    controls = good_plan.controls.copy()
    controls[10] += [0.1, 0.0]
    check = _check(scenario, good_plan.states, controls)
    assert not check.passed and 'dynamics' in check.reason


def test_verifier_rejects_a_moved_goal(scenario, good_plan):
    moved = load_nav_scenario(dict(CLUTTER, goal=[0.9, 0.95]))
    check = _check(moved, good_plan.states, good_plan.controls)
    assert not check.passed and 'goal' in check.reason


def test_verifier_rejects_leaving_the_bounds(scenario, good_plan):
    states, controls = good_plan.states.copy(), good_plan.controls.copy()
    states[1:] += [0.0, 0.0]
    states[5, 0] = -0.01
    controls = np.diff(states, axis=0) / scenario.dt
    check = _check(scenario, states, controls)
    assert not check.passed and 'bounds' in check.reason


def test_verifier_rejects_nan(scenario, good_plan):
    states = good_plan.states.copy()
    states[3, 1] = np.nan
    assert not _check(scenario, states, good_plan.controls).passed


def test_scenario_round_trips_through_a_file(tmp_path, scenario):
    save_nav_scenario(scenario, tmp_path / 'copy.yaml')
    again = load_nav_scenario(tmp_path / 'copy.yaml')
    np.testing.assert_array_equal(again.centers, scenario.centers)
    np.testing.assert_array_equal(again.waypoints, scenario.waypoints)
    assert (again.knots, again.duration) == (scenario.knots, scenario.duration)


@pytest.mark.parametrize(('change', 'message'), [
    ({'start': [0.5, 0.5]}, 'start: .* inside obstacles'),
    ({'goal': [1.5, 0.5]}, 'goal: .* outside the bounds'),
    ({'horizon': {'knots': 0}}, 'horizon.knots'),
    ({'obstacles': [{'center': [0.5, 0.5], 'radius': -0.1}]}, 'radius: must be positive'),
    ({'operator': {'waypoints': [[0.5, 1.2]]}}, r'waypoints\[0\].*outside'),
    ({'obstacle': []}, "unknown key 'obstacle'"),
    ({'start': [0.1, 'a']}, 'start: expected numbers'),
])
def test_bad_scenarios_raise_one_line_errors(change, message):
    with pytest.raises(ScenarioError, match=message) as error:
        load_nav_scenario(dict(CLUTTER, **change))
    assert '\n' not in str(error.value)


def test_shipped_config_files_match_the_code():
    shipped = load_navigation_settings(REPO_ROOT / 'config' / 'navigation.yaml')
    assert shipped == NavigationSettings()
    paper = load_navigation_settings(REPO_ROOT / 'config' / 'navigation_paper.yaml')
    assert paper == paper_settings()
    assert paper != NavigationSettings()
