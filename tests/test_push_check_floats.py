"""The plan check on plain floats against the check as it was: NumPy arrays and
``push_step`` substep by substep (the simulator's step), on the same plans.

``reference_integrate`` below is ``check.integrate_interval`` before it moved to plain
floats (it steps the public ``push_step``); the float check must give the same box poses
and faces, and so the same figures and verdict, bit for bit (``==``), on passing and
failing plans and on every frozen interval (band entries included).
"""

from dataclasses import replace
import math

import numpy as np
from push_reference import BOXES, frozen_plan, REFERENCE, reference_scenario
import pytest

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.problems.pushing.check import check_plan, integrate_interval
from shared_autonomy_planner.problems.pushing.physics import (
    face_gaps,
    FACE_NORMALS,
    project_out_of_box,
    push_step,
    PushParams,
    to_box_frame_vector,
    touching_face,
)
from shared_autonomy_planner.problems.pushing.planner import plan_push
from shared_autonomy_planner.problems.pushing.scenario import (
    box_circle_distance,
)
from shared_autonomy_planner.problems.pushing.settings import CheckSettings, PushSettings

# the check's figures that come from the fine integration
INTEGRATED = ('box_step_position', 'box_step_yaw', 'contact_mismatches',
              'open_loop_rollout_position', 'rollout_goal_position_error',
              'rollout_goal_yaw_error')


def reference_integrate(box_pose, start_xy, end_xy, dt, substeps, params):
    """``integrate_interval`` as it was: arrays and ``push_step`` results per substep."""
    box = np.asarray(box_pose, dtype=float).copy()
    start_xy = np.asarray(start_xy, dtype=float)
    velocity = (np.asarray(end_xy, dtype=float) - start_xy) / dt
    step = dt / substeps
    reach = params.contact_tolerance + params.pusher_radius + math.hypot(*velocity) * step
    pushers = start_xy + np.outer(np.arange(substeps) * step, velocity)
    faces = set()
    for pusher in pushers:
        if box_circle_distance(box, params.half_size, pusher) > reach:
            faces.add(-1)
            continue
        pusher = project_out_of_box(box, pusher, params)
        result = push_step(box, pusher, velocity, step, params)
        if not result.in_contact:
            entry = reference_band_entry(box, pusher, velocity, step, params)
            if entry is None:
                faces.add(-1)
                continue
            result = push_step(box, pusher + velocity * entry, velocity, step - entry, params)
        box = result.box_pose
        faces.add(result.face if result.in_contact else -1)
    return box, faces


def reference_band_entry(box, pusher, velocity, step, params):
    """``check._band_entry`` as it was (arrays, ``FACE_NORMALS @``)."""
    gaps = face_gaps(box, pusher, params)[0].tolist()
    normal_speeds = (FACE_NORMALS @ to_box_frame_vector(box[2], velocity)).tolist()
    entry = None
    for face in range(4):
        if normal_speeds[face] >= 0.0 or gaps[face] <= params.contact_tolerance:
            continue
        time = (gaps[face] - params.contact_tolerance) / -normal_speeds[face]
        if time >= step:
            continue
        moved = pusher + velocity * time * (1.0 + 1e-9)
        if touching_face(box, moved, params) == face and (entry is None or time < entry):
            entry = time
    return entry


def reference_figures(scenario, params, plan, settings):
    """The integrated figures of ``check_plan`` computed with ``reference_integrate``."""
    box, pusher, faces = plan.box_pose, plan.pusher_xy, plan.face[:-1]
    knots = len(faces)
    dt = scenario.horizon.duration / knots
    substeps = settings.integration_substeps
    position, yaw, mismatches = 0.0, 0.0, 0
    for k in range(knots):
        end, pushed = reference_integrate(box[k], pusher[k], pusher[k + 1], dt, substeps,
                                          params)
        position = max(position, math.dist(end[:2], box[k + 1, :2]))
        yaw = max(yaw, abs(end[2] - box[k + 1, 2]))
        mismatches += int(faces[k]) not in pushed
    rolled, rollout = box[0].copy(), 0.0
    for k in range(knots):
        rolled, _ = reference_integrate(rolled, pusher[k], pusher[k + 1], dt, substeps,
                                        params)
        rollout = max(rollout, math.dist(rolled[:2], box[k + 1, :2]))
    goal = np.array(scenario.goal.pose)
    return {'box_step_position': position, 'box_step_yaw': yaw,
            'contact_mismatches': float(mismatches), 'open_loop_rollout_position': rollout,
            'rollout_goal_position_error': math.dist(rolled[:2], goal[:2]),
            'rollout_goal_yaw_error': abs(math.remainder(rolled[2] - goal[2], math.tau))}


def assert_same_figures(scenario, params, plan, settings):
    """The float check's integrated figures equal the reference's exactly; its verdict."""
    report = check_plan(scenario, params, plan, settings)
    expected = reference_figures(scenario, params, plan, settings)
    assert {name: report.value(name) for name in INTEGRATED} == expected
    return report


def test_every_frozen_interval_integrates_to_the_same_box_and_faces():
    assert len(REFERENCE['integrate_interval']) >= 100
    for index, case in enumerate(REFERENCE['integrate_interval']):
        arguments = (np.array(case['box_pose']), np.array(case['start_xy']),
                     np.array(case['end_xy']), case['dt'], case['substeps'],
                     BOXES[case['box']])
        box, faces = integrate_interval(*arguments)
        expected_box, expected_faces = reference_integrate(*arguments)
        assert faces == expected_faces, index
        assert isinstance(box, np.ndarray) and box.tolist() == expected_box.tolist(), index


def test_random_intervals_near_the_box_integrate_to_the_same_box_and_faces():
    params = BOXES[0]
    rng = np.random.default_rng(13)
    entered = 0
    for _ in range(300):
        box = np.array([*rng.uniform(-0.05, 0.05, 2), rng.uniform(-math.pi, math.pi)])
        angle = rng.uniform(-math.pi, math.pi)
        start = box[:2] + rng.uniform(0.04, 0.09) * np.array([math.cos(angle),
                                                              math.sin(angle)])
        end = start + rng.normal(0.0, 0.02, 2) - 0.3 * (start - box[:2])
        arguments = (box, start, end, 0.15, int(rng.integers(1, 40)), params)
        result, faces = integrate_interval(*arguments)
        expected, expected_faces = reference_integrate(*arguments)
        assert faces == expected_faces and result.tolist() == expected.tolist()
        entered += -1 in faces and len(faces) > 1
    assert entered >= 20     # free then pushing within an interval: band entries covered


@pytest.mark.parametrize('case', REFERENCE['check_plan'], ids=lambda case: case['name'])
def test_frozen_plans_give_the_same_figures_and_verdict(case):
    scenario = reference_scenario()
    report = assert_same_figures(scenario, PushParams.from_scenario(scenario),
                                 frozen_plan(case, scenario), CheckSettings())
    assert (report.passed, report.failure) == (case['report']['passed'],
                                               case['report']['failure'])


def test_a_planned_push_and_its_shifted_path_give_the_same_figures(fig4_short,
                                                                 demonstration):
    settings = PushSettings()
    plan = plan_push(fig4_short, demonstration, condition_from_name('C4'), settings=settings)
    params = PushParams.from_scenario(fig4_short, settings.check.contact_gap_tol)
    assert assert_same_figures(fig4_short, params, plan.trajectory, settings.check).passed
    # the same path 4 mm off the box from the second knot on: the rollout misses the goal
    shifted = plan.trajectory.pusher_xy.copy()
    shifted[1:] += [0.0, 0.004]
    failing = replace(plan.trajectory, pusher_xy=shifted)
    report = assert_same_figures(fig4_short, params, failing, settings.check)
    assert not report.passed
