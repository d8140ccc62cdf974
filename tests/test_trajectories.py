"""Virtual-joint and arm trajectories: arrays to message lists and back, and validation."""

from dataclasses import replace

import numpy as np
import pytest

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.trajectories import (
    arm_joint_trajectory,
    joint_trajectory_arrays,
    JointTrajectoryLists,
    MODE_NONE,
    MODE_SLIDE_POS,
    MODE_STICK,
    NO_FACE,
    push_motion_from_arrays,
    push_motion_from_joint_trajectory,
    VIRTUAL_JOINT_NAMES,
    virtual_joint_trajectory,
)


def sample_motion(count=6):
    times = np.linspace(0.0, 1.0, count)
    pusher_xy = np.column_stack([np.linspace(0.35, 0.45, count), np.full(count, -0.05)])
    box_pose = np.column_stack([np.full(count, 0.40), np.full(count, -0.05),
                                np.linspace(0.0, 0.2, count)])
    velocity = np.column_stack([np.full(count, 0.1), np.zeros(count)])
    mode = np.array([MODE_NONE, MODE_STICK, MODE_STICK, MODE_SLIDE_POS, MODE_NONE,
                     MODE_NONE])[:count]
    face = np.array([NO_FACE, 2, 2, 2, NO_FACE, NO_FACE])[:count]
    return push_motion_from_arrays(times, pusher_xy, box_pose, velocity, mode, face)


def test_round_trip_keeps_every_field():
    motion = sample_motion()
    lists = virtual_joint_trajectory(motion)
    assert lists.joint_names == VIRTUAL_JOINT_NAMES
    assert len(lists.positions) == len(lists.times) == len(lists.velocities) == 6
    back = push_motion_from_joint_trajectory(lists)
    for field in ('times', 'pusher_xy', 'box_pose', 'pusher_velocity', 'mode', 'face'):
        np.testing.assert_array_equal(getattr(back, field), getattr(motion, field))
    assert back.mode.dtype.kind == 'i' and back.face.dtype.kind == 'i'


def test_velocities_hold_the_pusher_velocity_only():
    lists = virtual_joint_trajectory(sample_motion())
    velocities = np.array(lists.velocities)
    np.testing.assert_array_equal(velocities[:, 0], 0.1)
    np.testing.assert_array_equal(velocities[:, 2:], 0.0)


def test_joints_are_read_by_name_in_any_order():
    lists = virtual_joint_trajectory(sample_motion())
    order = [6, 3, 0, 5, 1, 4, 2]
    shuffled = JointTrajectoryLists(
        joint_names=tuple(lists.joint_names[i] for i in order),
        times=lists.times,
        positions=tuple(tuple(row[i] for i in order) for row in lists.positions),
        velocities=tuple(tuple(row[i] for i in order) for row in lists.velocities))
    back = push_motion_from_joint_trajectory(shuffled)
    np.testing.assert_array_equal(back.box_pose, sample_motion().box_pose)
    np.testing.assert_array_equal(back.face, sample_motion().face)


def test_contact_phases_are_runs_on_one_face():
    assert sample_motion().contact_phases() == [(0.2, 0.6000000000000001, 2)]


def test_per_interval_controls_are_completed_at_the_last_knot():
    motion = sample_motion()
    completed = push_motion_from_arrays(
        motion.times, motion.pusher_xy, motion.box_pose, motion.pusher_velocity[:-1],
        motion.mode[:-1], motion.face[:-1])
    np.testing.assert_array_equal(completed.pusher_velocity[-1], [0.0, 0.0])
    assert completed.mode[-1] == motion.mode[-2] and completed.face[-1] == motion.face[-2]


def _with_point(lists, index, position):
    positions = list(lists.positions)
    positions[index] = position
    return replace(lists, positions=tuple(positions))


@pytest.mark.parametrize(('spoil', 'reason'), [
    (lambda t: replace(t, times=(0.0, 0.2, 0.2, 0.6, 0.8, 1.0)), 'not strictly increasing'),
    (lambda t: replace(t, times=(0.0, 0.4, 0.3, 0.6, 0.8, 1.0)), 'not strictly increasing'),
    (lambda t: replace(t, times=t.times[:-1]), '5 times for 6 points'),
    (lambda t: _with_point(t, 2, (float('nan'),) + t.positions[2][1:]), 'NaN'),
    (lambda t: _with_point(t, 2, (float('inf'),) + t.positions[2][1:]), 'NaN or infinite'),
    (lambda t: _with_point(t, 1, t.positions[1][:-1]), 'point 1 has 6 positions'),
    (lambda t: replace(t, joint_names=t.joint_names[:-1] + ('elbow',)), 'unknown joints: elbow'),
    (lambda t: replace(t, joint_names=t.joint_names[:-1] + ('box_x',)), 'repeats joint names'),
    (lambda t: replace(t, velocities=()), 'no velocities'),
    (lambda t: replace(t, positions=t.positions[:1], times=t.times[:1],
                       velocities=t.velocities[:1]), 'needs at least 2'),
    (lambda t: _with_point(t, 1, t.positions[1][:5] + (1.5, 2.0)), 'mode at sample 1 is 1.5'),
    (lambda t: _with_point(t, 1, t.positions[1][:5] + (7.0, 2.0)), 'integer in 0..3'),
    (lambda t: _with_point(t, 1, t.positions[1][:5] + (1.0, -1.0)), 'exactly when in contact'),
])
def test_malformed_virtual_trajectories_are_rejected_with_a_reason(spoil, reason):
    lists = spoil(virtual_joint_trajectory(sample_motion()))
    with pytest.raises(InputError, match=reason):
        push_motion_from_joint_trajectory(lists)


def test_missing_virtual_joint_is_named():
    lists = virtual_joint_trajectory(sample_motion())
    short = JointTrajectoryLists(
        joint_names=lists.joint_names[:-1], times=lists.times,
        positions=tuple(row[:-1] for row in lists.positions),
        velocities=tuple(row[:-1] for row in lists.velocities))
    with pytest.raises(InputError, match='lacks joints: contact_face'):
        push_motion_from_joint_trajectory(short)


def test_arm_trajectory_lists_and_validation():
    names = ('RARM_JOINT0', 'CHEST_JOINT0')
    lists = arm_joint_trajectory(names, [0.5, 1.0], [[0.1, 0.2], [0.3, 0.4]], np.zeros((2, 2)))
    assert lists.joint_names == names and lists.times == (0.5, 1.0)
    times, positions, velocities = joint_trajectory_arrays(lists, known_names=names)
    np.testing.assert_array_equal(positions, [[0.1, 0.2], [0.3, 0.4]])
    with pytest.raises(InputError, match='unknown joints: CHEST_JOINT0'):
        joint_trajectory_arrays(lists, known_names=('RARM_JOINT0',))
    with pytest.raises(InputError, match='negative'):
        arm_joint_trajectory(names, [-0.1, 1.0], np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(InputError, match='velocity rows'):
        joint_trajectory_arrays(replace(lists, velocities=((0.0, 0.0),)))


def test_push_motion_rejects_wrong_shapes_and_inconsistent_contact():
    motion = sample_motion()
    with pytest.raises(InputError, match='box_pose has shape'):
        push_motion_from_arrays(motion.times, motion.pusher_xy, motion.box_pose[:, :2],
                                motion.pusher_velocity, motion.mode, motion.face)
    with pytest.raises(InputError, match='pusher_velocity has shape'):
        push_motion_from_arrays(motion.times, motion.pusher_xy, motion.box_pose,
                                motion.pusher_velocity[:-3], motion.mode, motion.face)
    face = motion.face.copy()
    face[0] = 1
    with pytest.raises(InputError, match='sample 0'):
        push_motion_from_arrays(motion.times, motion.pusher_xy, motion.box_pose,
                                motion.pusher_velocity, motion.mode, face)
