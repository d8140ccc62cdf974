"""The model-rolled C4 seed (problems/pushing/rollout.py): the fixed-mode rows hold."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.cli import load_operator_demonstration
from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS, rotation
from shared_autonomy_planner.problems.pushing.planner import (
    _goal_blended,
    _seed_forces,
    PushPlanner,
)
from shared_autonomy_planner.problems.pushing.rollout import box_defect, rolled_seed
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.problems.pushing.settings import load_push_settings, PushSettings
from shared_autonomy_planner.trajectories import ContactMode

REPO = Path(__file__).resolve().parents[1]
SESSIONS = REPO / 'data' / 'sessions'


def _session(name):
    note = yaml.safe_load((SESSIONS / name / 'session.yaml').read_text())
    scenario = load_push_scenario(REPO / note['scenario'])
    return scenario, load_operator_demonstration(scenario, SESSIONS / name)


def _human_seed(name):
    """(scenario, planner's NLP, z_H, the plain human seed) of a keyboard session."""
    scenario, demonstration = _session(name)
    settings = PushSettings()
    planner = PushPlanner(settings)
    shape, params, reference, pattern = planner._shape(
        scenario, demonstration, condition_from_name('C4'), None, None, False)
    return scenario, planner._nlp(shape, params), pattern, _goal_blended(reference, scenario,
                                                                         settings)


def _row_residuals(seed, forces, pattern, model, gap, only=None):
    """Largest residual of the fixed-mode rows, evaluated with the model's per-face
    Functions (not the face-as-input ones the rollout solves): box dynamics (implicit
    midpoint), pusher dynamics, stick / cone edge, the pusher on the face at ``gap``
    (over the intervals ``only``, or all)."""
    box, pusher, velocity = seed.box_pose, seed.pusher_xy, seed.pusher_velocity
    dt = np.diff(seed.times)
    worst = {'box_dynamics': 0.0, 'pusher_dynamics': 0.0, 'mode': 0.0, 'touch': 0.0}
    for k, (face, mode) in enumerate(pattern):
        if only is not None and k not in only:
            continue
        middle_q, middle_p = 0.5 * (box[k] + box[k + 1]), 0.5 * (pusher[k] + pusher[k + 1])
        twist = np.zeros(3) if face < 0 else np.array(
            model.body_twist[face](middle_q, middle_p, forces[k, face])).ravel()
        step = box[k + 1] - box[k] - dt[k] * np.array(model.world_twist(middle_q,
                                                                        twist)).ravel()
        worst['box_dynamics'] = max(worst['box_dynamics'], np.abs(step).max())
        worst['pusher_dynamics'] = max(worst['pusher_dynamics'], np.abs(
            pusher[k + 1] - pusher[k] - dt[k] * velocity[k]).max())
        if face < 0:
            continue
        gaps, _ = model.face_gaps(box[k + 1], pusher[k + 1])
        worst['touch'] = max(worst['touch'], abs(float(gaps[face]) - gap))
        if mode == ContactMode.STICK:
            row = float(model.slip_velocity[face](middle_q, middle_p, velocity[k], twist))
        else:
            sign = 1.0 if mode == ContactMode.SLIDE_POS else -1.0
            row = forces[k, face, 1] - sign * model.params.mu_p * forces[k, face, 0]
        worst['mode'] = max(worst['mode'], abs(row))
    return worst


@pytest.mark.parametrize('name', ['human_wall_a', 'human_wall_b'])
def test_the_rolled_seed_holds_the_fixed_mode_rows_where_the_human_seed_breaks_them(name):
    scenario, nlp, pattern, seed = _human_seed(name)
    gap = PushSettings().problem.contact_gap
    assert sum(face >= 0 for face, _ in pattern) > 10
    plain = _row_residuals(seed, _seed_forces(seed, nlp.params, pattern), pattern,
                           nlp.model, gap)
    assert plain['box_dynamics'] > 1e-2 and plain['mode'] > 1e-2
    rolled = rolled_seed(seed, pattern, nlp.model, gap, scenario.pusher.start)
    worst = _row_residuals(rolled.seed, rolled.forces, pattern, nlp.model, gap)
    assert max(worst.values()) < 1e-9, worst
    # it starts where the scene starts; a free interval leaves the box where it was
    np.testing.assert_array_equal(rolled.seed.box_pose[0], scenario.box.start)
    np.testing.assert_array_equal(rolled.seed.pusher_xy[0], scenario.pusher.start)
    for k, (face, _) in enumerate(pattern):
        if face < 0:
            np.testing.assert_array_equal(rolled.seed.box_pose[k + 1],
                                          rolled.seed.box_pose[k])
    # the box was pushed (not held still) on nearly every contact interval
    pushed = [k for k, (face, _) in enumerate(pattern) if face >= 0
              and rolled.forces[k, face, 0] > 0.0]
    assert rolled.held + len(pushed) == sum(face >= 0 for face, _ in pattern)
    assert rolled.held <= 0.2 * len(pushed)
    assert np.linalg.norm(rolled.seed.box_pose[-1, :2] - scenario.box.start[:2]) > 0.05


def test_a_contact_that_pulls_away_holds_the_box_and_the_rows_still_hold():
    scenario, nlp, pattern, seed = _human_seed('human_wall_a')
    gap = PushSettings().problem.contact_gap
    first = next(k for k, (face, _) in enumerate(pattern) if face >= 0)
    face = pattern[first][0]
    # the human's pusher runs straight out of the face over the first contact interval
    pulled = seed.pusher_xy.copy()
    pulled[first + 1:] += 0.02 * rotation(seed.box_pose[first, 2]) @ FACE_NORMALS[face]
    rolled = rolled_seed(replace(seed, pusher_xy=pulled), pattern, nlp.model, gap,
                         scenario.pusher.start)
    assert rolled.held >= 1
    np.testing.assert_array_equal(rolled.forces[first, face], [0.0, 0.0])
    np.testing.assert_array_equal(rolled.seed.box_pose[first + 1],
                                  rolled.seed.box_pose[first])
    worst = _row_residuals(rolled.seed, rolled.forces, pattern, nlp.model, gap)
    assert max(worst.values()) < 1e-9, worst


def test_the_planner_plans_c4_from_the_rolled_seed():
    scenario, demonstration = _session('human_wall_b')
    settings = PushSettings()
    rolled = replace(settings, problem=replace(settings.problem, seed_box_rollout='rolled'))
    plan = PushPlanner(rolled).plan(scenario, demonstration, condition_from_name('C4'))
    assert plan.success, plan.failure_reason
    assert plan.check.passed


def test_an_unknown_rollout_in_a_settings_file_is_a_one_line_error(tmp_path):
    path = tmp_path / 'pushing.yaml'
    path.write_text('problem:\n  seed_box_rollout: sideways\n')
    with pytest.raises(InputError, match='seed_box_rollout') as error:
        load_push_settings(path)
    assert '\n' not in str(error.value)


def test_the_anchored_rollout_starts_every_later_contact_from_the_human_box():
    scenario, nlp, pattern, seed = _human_seed('human_wall_a')
    gap = PushSettings().problem.contact_gap
    starts = [k for k, (face, _) in enumerate(pattern)
              if face >= 0 and (k == 0 or pattern[k - 1][0] != face)]
    assert len(starts) >= 2
    rolled = rolled_seed(seed, pattern, nlp.model, gap, scenario.pusher.start,
                         anchored=True)
    for k in starts[1:]:
        np.testing.assert_allclose(rolled.seed.box_pose[k], seed.box_pose[k], atol=1e-12)
    free = rolled_seed(seed, pattern, nlp.model, gap, scenario.pusher.start)
    assert np.abs(free.seed.box_pose[starts[1]] - seed.box_pose[starts[1]]).max() > 1e-3
    # within the contacts the rows still hold; the free knots before a later contact
    # carry the move onto the human's box
    contact = {k for k, (face, _) in enumerate(pattern) if face >= 0}
    worst = _row_residuals(rolled.seed, rolled.forces, pattern, nlp.model, gap, contact)
    assert max(worst.values()) < 1e-9, worst
    everywhere = _row_residuals(rolled.seed, rolled.forces, pattern, nlp.model, gap)
    assert everywhere['box_dynamics'] > 1e-5 and everywhere['pusher_dynamics'] < 1e-9


def test_only_a_seed_that_breaks_the_box_rows_is_rolled_out():
    """The scripted operator's seed breaks a box row by less than
    ``seed_box_rollout_defect``, a keyboard one by more; the planner rolls out only the
    latter, so that fig4_a's C4 is planned from its seed as without the rollout."""
    settings = PushSettings()
    threshold = settings.problem.seed_box_rollout_defect
    assert settings.problem.seed_box_rollout == 'rolled_blended'
    _, nlp, pattern, seed = _human_seed('human_wall_b')
    assert box_defect(seed, _seed_forces(seed, nlp.params, pattern), pattern,
                      nlp.model) > threshold
    scenario = load_push_scenario(REPO / 'config' / 'scenarios' / 'fig4_channel.yaml')
    demonstration = load_operator_demonstration(scenario, SESSIONS / 'fig4_a')
    planner = PushPlanner(settings)
    shape, params, reference, pattern = planner._shape(
        scenario, demonstration, condition_from_name('C4'), None, None, False)
    nlp = planner._nlp(shape, params)
    scripted = _goal_blended(reference, scenario, settings)
    assert box_defect(scripted, _seed_forces(scripted, params, pattern), pattern,
                      nlp.model) < threshold
    plans = [PushPlanner(replace(settings, problem=replace(settings.problem,
                                                           seed_box_rollout=rollout)))
             .plan(scenario, demonstration, condition_from_name('C4'))
             for rollout in ('rolled_blended', 'off')]
    assert plans[0].success and plans[1].success
    np.testing.assert_array_equal(plans[0].trajectory.box_pose, plans[1].trajectory.box_pose)
    assert plans[0].stats.iterations == plans[1].stats.iterations


@pytest.mark.parametrize('name', ['human_wall_b', 'human_fig4_a'])
def test_box_defect_is_the_largest_box_row_residual_interval_by_interval(name):
    """``box_defect`` evaluates the model once per face over its intervals (CasADi map):
    it gives exactly the largest box dynamics residual of the model's functions called
    interval by interval, on the human seed and on its rolled-out seed."""
    scenario, nlp, pattern, seed = _human_seed(name)
    gap = PushSettings().problem.contact_gap
    rolled = rolled_seed(seed, pattern, nlp.model, gap, scenario.pusher.start)
    for candidate, forces in ((seed, _seed_forces(seed, nlp.params, pattern)),
                              (rolled.seed, rolled.forces)):
        expected = _row_residuals(candidate, forces, pattern, nlp.model, gap)['box_dynamics']
        assert box_defect(candidate, forces, pattern, nlp.model) == expected
    # an all-free pattern has no twist: the defect is the box's own move
    free = [(-1, ContactMode.NONE)] * len(pattern)
    moved = np.abs(np.diff(seed.box_pose, axis=0)).max()
    assert box_defect(seed, np.zeros((len(pattern), 4, 2)), free, nlp.model) == moved
