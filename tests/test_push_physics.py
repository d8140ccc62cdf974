"""The NumPy pushing model: contact from geometry, sticking, sliding and its sign; the
frozen reference of the model and the plan check."""

import math

import numpy as np
from push_reference import BOXES, frozen_plan, REFERENCE, reference_scenario
import pytest

from shared_autonomy_planner.problems.pushing.check import check_plan, integrate_interval
from shared_autonomy_planner.problems.pushing.physics import (
    body_twist,
    contact_force,
    contact_jacobian,
    contact_point,
    FACE_NORMALS,
    FACE_TANGENTS,
    force_of_twist,
    limit_surface_matrix,
    limit_surface_radius,
    push_step,
    PushParams,
)
from shared_autonomy_planner.problems.pushing.scenario import (
    box_circle_distance,
)
from shared_autonomy_planner.problems.pushing.settings import CheckSettings
from shared_autonomy_planner.trajectories import ContactMode

PARAMS = PushParams(half_size=(0.045, 0.045), limit_radius=limit_surface_radius((0.045, 0.045)),
                    mu_p=0.3, pusher_radius=0.008)
TOUCH = 0.045 + 0.008   # pusher centre distance from the box centre when touching a face


def test_limit_surface_radius_of_a_square_matches_the_closed_form():
    # mean distance from the centre of a unit square: (sqrt(2) + ln(1 + sqrt(2))) / 6
    closed_form = (math.sqrt(2.0) + math.log(1.0 + math.sqrt(2.0))) / 6.0
    assert limit_surface_radius((0.5, 0.5)) == pytest.approx(closed_form, rel=1e-5)


@pytest.mark.parametrize('face', [0, 1, 2, 3])
def test_a_central_sticking_push_translates_the_box_along_the_push(face):
    pusher = TOUCH * FACE_NORMALS[face]
    velocity = -0.05 * FACE_NORMALS[face]
    result = push_step(np.zeros(3), pusher, velocity, 0.1, PARAMS)
    assert result.in_contact and result.face == face and result.mode is ContactMode.STICK
    np.testing.assert_allclose(result.box_twist, [*velocity, 0.0], atol=1e-12)
    np.testing.assert_allclose(result.box_pose, [*(0.1 * velocity), 0.0], atol=1e-12)
    # the pusher stays on the face it pushes
    np.testing.assert_allclose(result.pusher_xy, pusher + 0.1 * velocity, atol=1e-12)


def test_an_off_centre_sticking_push_turns_the_box_and_the_contact_point_does_not_slip():
    yaw = 0.4
    box = np.array([0.4, 0.1, yaw])
    frame = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    pusher = box[:2] + frame @ np.array([-TOUCH, 0.02])
    velocity = frame @ np.array([0.05, 0.0])
    result = push_step(box, pusher, velocity, 0.01, PARAMS)
    assert result.mode is ContactMode.STICK and result.face == 2
    assert result.box_twist[2] < 0.0     # pushed left of centre on the -x face: turns right
    assert abs(result.slip_velocity) < 1e-12
    assert result.force[0] > 0.0 and abs(result.force[1]) <= PARAMS.mu_p * result.force[0]


@pytest.mark.parametrize('tangential', [0.08, -0.08])
def test_sliding_puts_the_force_on_the_cone_edge_that_opposes_the_box_surface_slip(tangential):
    # face 2 (-x): normal push +x, tangent t = (0, -1); a large tangential pusher velocity
    velocity = np.array([0.02, tangential])
    result = push_step(np.zeros(3), [-TOUCH, 0.0], velocity, 0.01, PARAMS)
    assert result.in_contact and result.mode in (ContactMode.SLIDE_POS, ContactMode.SLIDE_NEG)
    f_n, f_t = result.force
    assert f_n > 0.0
    assert abs(f_t) == pytest.approx(PARAMS.mu_p * f_n, rel=1e-12)
    # the pusher slips along t with the sign of the mode ...
    assert np.sign(result.slip_velocity) == (1.0 if result.mode is ContactMode.SLIDE_POS else -1.0)
    # ... the friction on the pusher (-f_t) opposes its slip, i.e. the box surface, which
    # slips by -slip relative to the pusher, feels a friction force opposing that slip
    assert -f_t * result.slip_velocity < 0.0
    assert f_t * (-result.slip_velocity) < 0.0
    # pusher moving along -y on face 2 (t = (0, -1)) slips along +t: slide_pos
    assert result.mode is (ContactMode.SLIDE_NEG if tangential > 0 else ContactMode.SLIDE_POS)
    # and the box is dragged the way the pusher slips
    assert np.sign(result.box_twist[1]) == np.sign(tangential)
    # the pusher keeps touching: its normal velocity equals the contact point's
    contact = np.array([-0.045, 0.0])
    twist = result.box_twist
    point_velocity = twist[:2] + twist[2] * np.array([-contact[1], contact[0]])
    assert point_velocity[0] == pytest.approx(velocity[0], rel=1e-9)


def test_sliding_dissipates_at_most_what_the_sticking_force_would_transmit():
    # maximum dissipation: the sliding force is the cone edge, not inside it
    force, mode = contact_force(2, 0.0, np.array([0.01, 0.09]), PARAMS)
    assert mode is ContactMode.SLIDE_NEG
    assert force[1] == pytest.approx(-PARAMS.mu_p * force[0])


def test_no_contact_leaves_the_box_still():
    box = np.array([0.4, 0.0, 0.3])
    result = push_step(box, [0.4, 0.2], [0.0, -0.05], 0.1, PARAMS)
    assert not result.in_contact and result.face is None and result.mode is ContactMode.NONE
    np.testing.assert_array_equal(result.box_pose, box)
    np.testing.assert_allclose(result.pusher_xy, [0.4, 0.195])


def test_a_pusher_touching_a_face_but_moving_away_does_not_push():
    result = push_step(np.zeros(3), [-TOUCH, 0.0], [-0.05, 0.0], 0.1, PARAMS)
    assert not result.in_contact
    np.testing.assert_array_equal(result.box_pose, np.zeros(3))


def test_a_pusher_moving_along_a_face_without_pushing_does_not_move_the_box():
    result = push_step(np.zeros(3), [-TOUCH, 0.0], [0.0, 0.05], 0.1, PARAMS)
    assert not result.in_contact
    np.testing.assert_array_equal(result.box_pose, np.zeros(3))


def test_a_step_that_would_penetrate_the_box_is_projected_out():
    # 5 mm away from the -x face, moving 2 cm into it within one step: no contact yet
    result = push_step(np.zeros(3), [-TOUCH - 0.005, 0.0], [0.2, 0.0], 0.1, PARAMS)
    assert not result.in_contact
    np.testing.assert_allclose(result.pusher_xy, [-TOUCH, 0.0], atol=1e-12)


def test_projection_out_of_a_corner_keeps_the_pusher_radius_from_the_corner():
    corner = np.array([0.045, 0.045])
    result = push_step(np.zeros(3), corner + 0.02, [-0.19, -0.19], 0.1, PARAMS)
    assert np.linalg.norm(result.pusher_xy - corner) == pytest.approx(0.008, abs=1e-12)


def test_the_force_of_a_twist_is_the_force_that_gives_it():
    # force_of_twist inverts body_twist at any scale (a displacement over a window), and a
    # sliding push's force gives the friction coefficient (decision 0051)
    rng = np.random.default_rng(7)
    for face in range(4):
        for _ in range(10):
            coordinate = rng.uniform(-0.04, 0.04)
            force = np.array([rng.uniform(0.01, 0.05), rng.normal(0.0, 0.01)])
            twist = 0.1 * body_twist(face, coordinate, force, PARAMS)
            np.testing.assert_allclose(force_of_twist(face, coordinate, twist, PARAMS),
                                       0.1 * force, rtol=1e-9, atol=1e-15)
        velocity = -0.05 * FACE_NORMALS[face] + 0.1 * FACE_TANGENTS[face]
        force, mode = contact_force(face, 0.02, velocity, PARAMS)
        assert mode is not ContactMode.STICK
        f_n, f_t = force_of_twist(face, 0.02, body_twist(face, 0.02, force, PARAMS), PARAMS)
        assert abs(f_t) / f_n == pytest.approx(PARAMS.mu_p, rel=1e-9)


def test_the_closed_forms_equal_the_matrix_model():
    # V = L J_c^T f, and sticking solves (J_c L J_c^T) f = the pusher velocity
    rng = np.random.default_rng(5)
    limit = limit_surface_matrix(PARAMS)
    for face in range(4):
        for _ in range(20):
            coordinate = rng.uniform(-0.045, 0.045)
            jacobian = contact_jacobian(contact_point(face, coordinate, PARAMS))
            force = np.abs(rng.normal(0.0, 0.05, 2))
            direction = -force[0] * FACE_NORMALS[face] + force[1] * FACE_TANGENTS[face]
            np.testing.assert_allclose(body_twist(face, coordinate, force, PARAMS),
                                       limit @ jacobian.T @ direction, rtol=0.0, atol=1e-15)
            velocity = -0.05 * FACE_NORMALS[face] + rng.normal(0.0, 0.005, 2)
            sticking = np.linalg.solve(jacobian @ limit @ jacobian.T, velocity)
            force, mode = contact_force(face, coordinate, velocity, PARAMS)
            if mode is ContactMode.STICK:
                np.testing.assert_allclose(
                    force, [-sticking @ FACE_NORMALS[face], sticking @ FACE_TANGENTS[face]],
                    rtol=0.0, atol=1e-15)


def test_the_tangent_of_each_face_is_its_normal_turned_left():
    for normal, tangent in zip(FACE_NORMALS, FACE_TANGENTS, strict=True):
        assert normal[0] * tangent[1] - normal[1] * tangent[0] == pytest.approx(1.0)


# Frozen behaviour (tests/data/push_reference.json, made by scripts/freeze_push_reference.py
# on the model before its float fast paths): the model must reproduce it to 1e-12.


def assert_close(actual, expected):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), expected, rtol=0.0, atol=1e-12)


def test_the_reference_cases_cover_every_mode_and_face():
    seen = {(case['result']['mode'], case['result']['face']) for case in REFERENCE['push_step']}
    assert seen == {('none', None)} | {(mode, face) for mode in ('stick', 'slide_pos',
                                                                'slide_neg')
                                       for face in range(4)}
    entered = [case for case in REFERENCE['integrate_interval']
               if len(case['result']['faces']) == 2 and not case['decided_by_rounding']]
    assert len(entered) >= 3     # free, then pushing within one interval: a band entry


def test_push_step_reproduces_the_frozen_reference():
    for index, case in enumerate(REFERENCE['push_step']):
        result = push_step(np.array(case['box_pose']), np.array(case['pusher_xy']),
                           np.array(case['velocity']), case['dt'], BOXES[case['box']])
        expected = case['result']
        assert (result.in_contact, result.face, result.mode.label) == \
            (expected['in_contact'], expected['face'], expected['mode']), index
        for name in ('box_pose', 'box_twist', 'pusher_xy', 'force'):
            value = getattr(result, name)
            assert isinstance(value, np.ndarray) and value.shape == (len(expected[name]),)
            assert_close(value, expected[name])
        assert isinstance(result.slip_velocity, float)
        assert_close(result.slip_velocity, expected['slip_velocity'])


def test_integrate_interval_reproduces_the_frozen_reference():
    for index, case in enumerate(REFERENCE['integrate_interval']):
        start, end = np.array(case['start_xy']), np.array(case['end_xy'])
        box, faces = integrate_interval(np.array(case['box_pose']), start, end, case['dt'],
                                        case['substeps'], BOXES[case['box']])
        assert sorted(faces) == case['result']['faces'], index
        if not case['decided_by_rounding']:
            assert_close(box, case['result']['box_pose'])
        else:   # a push from the band's edge: no code reproduces the bits it hinges on
            shift = np.linalg.norm(box[:2] - case['result']['box_pose'][:2])
            assert shift <= np.linalg.norm(end - start), index


def test_box_circle_distance_reproduces_the_frozen_reference():
    for case in REFERENCE['box_circle_distance']:
        distance = box_circle_distance(case['box_pose'], np.array(case['half_size']),
                                       case['center'])
        assert isinstance(distance, float)
        assert_close(distance, case['distance'])


# The fig4 plan's rollout meets two band entries: its numbers hold only while the push
# at each entry is decided as it was (see decided_by_rounding); the float model takes no
# BLAS kernel's rounding, so it decides them alike on every CPU.
@pytest.mark.parametrize('case', REFERENCE['check_plan'], ids=lambda case: case['name'])
def test_check_plan_reproduces_the_frozen_verdict_and_numbers(case):
    scenario = reference_scenario()
    plan = frozen_plan(case, scenario)
    report = check_plan(scenario, PushParams.from_scenario(scenario), plan, CheckSettings())
    expected = case['report']
    assert (report.passed, report.failure) == (expected['passed'], expected['failure'])
    assert [(item.name, item.limit, item.passed) for item in report.items] == \
        [(item['name'], item['limit'], item['passed']) for item in expected['items']]
    assert_close([item.value for item in report.items],
                 [item['value'] for item in expected['items']])
