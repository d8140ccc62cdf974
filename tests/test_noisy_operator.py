"""The noisier operator of the study's operator axis (heuristics/noisy_operator.py): each
mistake it is made to make shows in the demonstration it gives, it is seeded, and the
level sets how often it errs."""

import numpy as np
import pytest
from ros_helpers import REPO_ROOT

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
from shared_autonomy_planner.heuristics.noisy_operator import (
    MISTAKES,
    NoisyOperator,
    operator_for,
)
from shared_autonomy_planner.heuristics.scripted_operator import ScriptedOperator
from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS, rotation
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

SCENES = REPO_ROOT / 'config' / 'scenarios'
RATE = 50.0   # the mapping's rate: samples per second


def contacts(demonstration):
    """(first sample, end sample exclusive, face) of every contact of a demonstration."""
    face = list(demonstration.face)
    runs, start = [], None
    for k, value in enumerate(face + [-1]):
        if start is not None and value != face[start]:
            runs.append((start, k, int(face[start])))
            start = None
        if start is None and k < len(face) and value >= 0:
            start = k
    return runs


def demonstrate(scene, forced, seed=3):
    scenario = load_push_scenario(SCENES / f'{scene}.yaml')
    operator = NoisyOperator(scenario, level=0.0, seed=seed, forced=forced)
    samples, _ = operator.record()
    return scenario, operator, demonstration_from_joy_samples(samples, scenario)


def long_contacts(demonstration):
    return [run for run in contacts(demonstration) if run[1] - run[0] >= 0.3 * RATE]


SCENES_TESTED = ('fig4_channel', 'long_box_slippery')


@pytest.mark.parametrize('scene', SCENES_TESTED)
def test_no_mistake_forced_gives_a_clean_demonstration(scene):
    scenario, operator, demonstration = demonstrate(scene, ())
    assert operator.mistakes == []
    faces = [face for _, _, face in contacts(demonstration)]
    assert faces == [segment.face for segment in operator.plan_segments()]
    error = np.linalg.norm(demonstration.box_pose[-1, :2] - scenario.goal.pose[:2])
    assert error <= scenario.goal.position_tolerance


@pytest.mark.parametrize('scene', SCENES_TESTED)
def test_wrong_face_first_puts_the_first_contact_on_another_face(scene):
    _, operator, demonstration = demonstrate(scene, ('wrong face first',))
    assert [kind for _, kind in operator.mistakes] == ['wrong face first']
    planned = [segment.face for segment in operator.plan_segments()]
    faces = [face for _, _, face in contacts(demonstration)]
    assert faces[0] not in (planned[0], (planned[0] + 2) % 4)   # a neighbouring face
    assert faces[1:] == planned


@pytest.mark.parametrize('scene', SCENES_TESTED)
def test_a_brush_is_a_contact_of_a_few_samples(scene):
    _, operator, demonstration = demonstrate(scene, ('brush',))
    assert [kind for _, kind in operator.mistakes].count('brush') == 2   # one per route
    short = [run for run in contacts(demonstration) if run[1] - run[0] <= 0.3 * RATE]
    assert len(short) == 2
    clean = demonstrate(scene, ())[2]
    assert all(run[1] - run[0] > 0.3 * RATE for run in contacts(clean))


@pytest.mark.parametrize('scene', SCENES_TESTED)
def test_early_contact_starts_while_the_pusher_still_moves_in(scene):
    def speed_before_contacts(demonstration):
        return [float(np.linalg.norm(demonstration.pusher_velocity[start - 1]))
                for start, _, _ in long_contacts(demonstration) if start > 0]

    _, operator, demonstration = demonstrate(scene, ('early contact',))
    assert 'early contact' in [kind for _, kind in operator.mistakes]
    _, _, clean = demonstrate(scene, ())
    # the scripted operator stands still for its reaction delay before pressing
    assert max(speed_before_contacts(clean)) < 0.01
    assert max(speed_before_contacts(demonstration)) > 0.03
    assert long_contacts(demonstration)[-1][0] < long_contacts(clean)[-1][0]


@pytest.mark.parametrize('scene', SCENES_TESTED)
def test_late_release_pushes_past_the_first_target(scene):
    def overshoot(operator, demonstration):
        segment = operator.plan_segments()[0]
        end = long_contacts(demonstration)[0][1] - 1
        pose = demonstration.box_pose[end]
        inward = -rotation(pose[2]) @ FACE_NORMALS[segment.face]
        return float((pose[:2] - np.array(segment.target_xy)) @ inward)

    _, operator, demonstration = demonstrate(scene, ('late release',))
    assert [kind for _, kind in operator.mistakes] == ['late release']
    _, clean_operator, clean = demonstrate(scene, ())
    # 0.2 to 0.5 s more at the operator's speed: 13 to 33 mm further
    assert overshoot(operator, demonstration) > overshoot(clean_operator, clean) + 0.008


@pytest.mark.parametrize('scene', SCENES_TESTED)
def test_a_slip_splits_a_push_on_one_face(scene):
    _, operator, demonstration = demonstrate(scene, ('slip',))
    assert [kind for _, kind in operator.mistakes].count('slip') == 2   # one per push
    runs = long_contacts(demonstration)
    assert len(runs) == 4
    for first, second in (runs[0:2], runs[2:4]):
        assert first[2] == second[2]
        assert 0 < second[0] - first[1] <= 0.5 * RATE   # let go for a moment


@pytest.mark.parametrize('scene', SCENES_TESTED)
def test_stopping_short_leaves_the_box_short_of_the_goal(scene):
    scenario, operator, demonstration = demonstrate(scene, ('stopping short',))
    assert [kind for _, kind in operator.mistakes] == ['stopping short']
    error = np.linalg.norm(demonstration.box_pose[-1, :2] - scenario.goal.pose[:2])
    assert error > scenario.goal.position_tolerance


def test_seeded_and_the_level_sets_how_often_it_errs():
    scenario = load_push_scenario(SCENES / 'fig4_channel.yaml')
    first, _ = NoisyOperator(scenario, level=2, seed=11).record()
    again, _ = NoisyOperator(scenario, level=2, seed=11).record()
    assert first == again

    def mistakes(level):
        count = 0
        for seed in range(6):
            operator = NoisyOperator(scenario, level=level, seed=seed)
            operator.record()
            count += len(operator.mistakes)
        return count

    assert mistakes(0.0) == 0
    assert mistakes(1.0) < mistakes(3.0)
    assert {kind for seed in range(6) for kind in _kinds(scenario, seed)} == set(MISTAKES)


def _kinds(scenario, seed):
    operator = NoisyOperator(scenario, level=3, seed=seed)
    operator.record()
    return [kind for _, kind in operator.mistakes]


def test_level_zero_is_the_scripted_operator_and_bad_levels_are_refused():
    scenario = load_push_scenario(SCENES / 'fig4_channel.yaml')
    assert type(operator_for(scenario, 0, seed=5)) is ScriptedOperator
    assert operator_for(scenario, 0, seed=5).record()[0] == \
        ScriptedOperator(scenario, seed=5).record()[0]
    assert isinstance(operator_for(scenario, 2, seed=5), NoisyOperator)
    with pytest.raises(InputError, match='within 0 to 3'):
        NoisyOperator(scenario, level=4)
    with pytest.raises(InputError, match='unknown operator mistakes'):
        NoisyOperator(scenario, forced=('sneeze',))
