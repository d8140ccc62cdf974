"""Loading and validating pushing scenarios."""

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from shared_autonomy_planner.errors import ScenarioError
from shared_autonomy_planner.problems.pushing.scenario import (
    box_circle_distance,
    box_circle_distances,
    load_push_scenario,
)

REPO = Path(__file__).resolve().parents[1]
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
# contracts.md: shipped scenes keep the pusher inside this part of the Nextage's reach
REACH_LOWER, REACH_UPPER = (0.31, -0.21), (0.59, 0.17)


def fig4_document():
    return yaml.safe_load(FIG4.read_text())


def test_fig4_loads_with_walls_expanded_into_circles_inside_the_reach():
    scenario = load_push_scenario(FIG4)
    assert scenario.name == 'fig4_channel'
    assert scenario.box.size == (0.09, 0.09)
    assert scenario.friction.pusher_box == 0.3 and scenario.friction.box_table == 0.35
    assert len(scenario.obstacles) > 10
    assert all(c.radius == 0.01 for c in scenario.obstacles)
    for lo, hi, reach_lo, reach_hi in zip(scenario.workspace.lower, scenario.workspace.upper,
                                          REACH_LOWER, REACH_UPPER, strict=True):
        assert reach_lo <= lo < hi <= reach_hi
    assert scenario.horizon.dt == pytest.approx(9.0 / 60)


def test_wall_circles_leave_no_gaps_along_the_polyline():
    scenario = load_push_scenario(FIG4)
    centers = [c.center for c in scenario.obstacles]
    # consecutive circles of one wall are at most 2 radii apart
    steps = [math.dist(a, b) for a, b in zip(centers[:-1], centers[1:], strict=True)]
    assert sum(step <= 0.02 + 1e-12 for step in steps) >= len(steps) - 1


def test_the_goal_lies_in_the_gap_between_the_walls():
    scenario = load_push_scenario(FIG4)
    gaps = [box_circle_distance(scenario.goal.pose, scenario.box.half_size, c.center)
            - c.radius for c in scenario.obstacles]
    assert 0.0 < min(gaps) < 0.03


def mutated(change):
    document = copy.deepcopy(fig4_document())
    change(document)
    return document


@pytest.mark.parametrize(('change', 'message'), [
    (lambda d: d['goal'].update(pose=[0.48, 0.05, 0.0]), 'goal.pose'),
    (lambda d: d['box'].update(size=[0.0, 0.09]), 'box.size must be positive'),
    (lambda d: d['friction'].update(pusher_box=-0.1), 'friction.pusher_box must not be negative'),
    (lambda d: d['friction'].update(box_table='x'), 'friction.box_table must be a number'),
    (lambda d: d.pop('box'), 'box must be a mapping'),
    (lambda d: d['pusher'].update(start=[0.9, 0.0]), 'outside the workspace'),
    (lambda d: d['pusher'].update(start=[0.38, 0.09]), 'overlaps the box'),
    (lambda d: d['horizon'].update(intervals=1), 'horizon.intervals'),
    (lambda d: d['horizon'].update(knots=61), 'write intervals: 61 for the old knots: 61'),
    (lambda d: d['workspace'].update(lower=[0.6, -0.2]), 'workspace.lower'),
    (lambda d: d['walls'][0].update(spacing=0.05), 'leaves gaps'),
    (lambda d: d.update(task='navigation'), "task must be 'pushing'"),
    (lambda d: d['box'].update(start=[0.38, float('nan'), 0.0]), 'must be finite'),
])
def test_bad_scenarios_raise_one_line_scenario_errors(change, message):
    with pytest.raises(ScenarioError) as caught:
        load_push_scenario(mutated(change))
    assert message in str(caught.value)
    assert '\n' not in str(caught.value)


def test_a_missing_file_names_the_file(tmp_path):
    with pytest.raises(ScenarioError, match='no such file'):
        load_push_scenario(tmp_path / 'absent.yaml')


@pytest.mark.parametrize('name', ['fig4_channel', 'push_straight', 'push_turn'])
def test_every_shipped_push_scene_loads_inside_the_reach(name):
    scenario = load_push_scenario(REPO / 'config' / 'scenarios' / f'{name}.yaml')
    for lo, hi, reach_lo, reach_hi in zip(scenario.workspace.lower, scenario.workspace.upper,
                                          REACH_LOWER, REACH_UPPER, strict=True):
        assert reach_lo <= lo < hi <= reach_hi
    assert scenario.workspace.contains(scenario.pusher.start)


def test_box_circle_distances_is_box_circle_distance_on_arrays():
    rng = np.random.default_rng(3)
    boxes = np.column_stack([rng.uniform(-0.1, 0.1, 40), rng.uniform(-0.1, 0.1, 40),
                             rng.uniform(-math.pi, math.pi, 40)])
    points = rng.uniform(-0.15, 0.15, (30, 2))   # inside, beside and beyond the corners
    half = (0.045, 0.06)
    table = box_circle_distances(boxes, half, points)
    expected = [[box_circle_distance(box, half, point) for point in points] for box in boxes]
    np.testing.assert_allclose(table, expected, rtol=0.0, atol=1e-15)
    assert (table < 0.0).any() and (table > 0.0).any()


def test_a_demonstration_is_refused_when_the_box_is_measured_far_from_its_start():
    from shared_autonomy_planner.problems.pushing.scenario import demonstration_start_mismatch

    shown = (0.39, 0.07, 0.0)
    assert demonstration_start_mismatch(shown, (0.40, 0.07, 0.1), 0.05, 0.5) == ''
    # the yaw compares modulo a turn
    assert demonstration_start_mismatch(shown, (0.39, 0.07, 6.2), 0.05, 0.5) == ''
    far = demonstration_start_mismatch(shown, (0.51, -0.07, 0.0), 0.05, 0.5)
    assert '0.184 m' in far and 'reset the heuristic model' in far
    turned = demonstration_start_mismatch(shown, (0.39, 0.07, 1.0), 0.05, 0.5)
    assert '1.00 rad away' in turned
