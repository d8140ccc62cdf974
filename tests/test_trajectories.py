"""Push trajectories and contact modes, virtual-joint and arm trajectories: arrays to
message lists and back, validation, contact phases and resampling."""

from dataclasses import replace

import numpy as np
import pytest

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.trajectories import (
    arm_joint_trajectory,
    ContactMode,
    joint_trajectory_arrays,
    JointTrajectoryLists,
    NO_FACE,
    PushTrajectory,
    VIRTUAL_JOINT_NAMES,
)


def sample_trajectory(count=6, forces=None):
    times = np.linspace(0.0, 1.0, count)
    pusher_xy = np.column_stack([np.linspace(0.35, 0.45, count), np.full(count, -0.05)])
    box_pose = np.column_stack([np.full(count, 0.40), np.full(count, -0.05),
                                np.linspace(0.0, 0.2, count)])
    velocity = np.column_stack([np.full(count, 0.1), np.zeros(count)])
    mode = np.array([ContactMode.NONE, ContactMode.STICK, ContactMode.STICK,
                     ContactMode.SLIDE_POS, ContactMode.NONE, ContactMode.NONE])[:count]
    face = np.array([NO_FACE, 2, 2, 2, NO_FACE, NO_FACE])[:count]
    return PushTrajectory(times=times, pusher_xy=pusher_xy, box_pose=box_pose,
                          pusher_velocity=velocity, face=face, mode=mode, forces=forces)


def _with_point(lists, index, position):
    positions = list(lists.positions)
    positions[index] = position
    return replace(lists, positions=tuple(positions))


def test_missing_virtual_joint_is_named():
    lists = sample_trajectory().to_joint_trajectory()
    short = JointTrajectoryLists(
        joint_names=lists.joint_names[:-1], times=lists.times,
        positions=tuple(row[:-1] for row in lists.positions),
        velocities=tuple(row[:-1] for row in lists.velocities))
    with pytest.raises(InputError, match='lacks joints: contact_face'):
        PushTrajectory.from_joint_trajectory(short)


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


def test_contact_modes_keep_their_wire_codes_and_names():
    assert [(int(mode), mode.label) for mode in ContactMode] == [
        (0, 'none'), (1, 'stick'), (2, 'slide_pos'), (3, 'slide_neg')]
    assert ContactMode(2) is ContactMode.SLIDE_POS and NO_FACE == -1


def test_push_trajectory_round_trip_through_virtual_joints_keeps_every_sent_field():
    trajectory = sample_trajectory(forces=np.ones((6, 2)))
    lists = trajectory.to_joint_trajectory()
    assert lists.joint_names == VIRTUAL_JOINT_NAMES
    assert len(lists.positions) == len(lists.times) == len(lists.velocities) == 6
    assert [row[5] for row in lists.positions] == [0.0, 1.0, 1.0, 2.0, 0.0, 0.0]
    np.testing.assert_array_equal(np.array(lists.velocities)[:, 2:], 0.0)
    back = PushTrajectory.from_joint_trajectory(lists)
    for name in ('times', 'pusher_xy', 'box_pose', 'pusher_velocity', 'mode', 'face'):
        np.testing.assert_array_equal(getattr(back, name), getattr(trajectory, name))
    assert back.mode.dtype.kind == 'i' and back.face.dtype.kind == 'i'
    assert back.forces is None   # forces are not part of the wire format
    order = [6, 3, 0, 5, 1, 4, 2]
    shuffled = JointTrajectoryLists(
        joint_names=tuple(lists.joint_names[i] for i in order), times=lists.times,
        positions=tuple(tuple(row[i] for i in order) for row in lists.positions),
        velocities=tuple(tuple(row[i] for i in order) for row in lists.velocities))
    np.testing.assert_array_equal(PushTrajectory.from_joint_trajectory(shuffled).box_pose,
                                  trajectory.box_pose)


@pytest.mark.parametrize(('spoil', 'reason'), [
    (lambda t: replace(t, times=(0.0, 0.2, 0.2, 0.6, 0.8, 1.0)), 'not strictly increasing'),
    (lambda t: replace(t, times=(0.0, 0.4, 0.3, 0.6, 0.8, 1.0)), 'not strictly increasing'),
    (lambda t: replace(t, times=(-0.5, 0.2, 0.4, 0.6, 0.8, 1.0)), 'point 0 is negative'),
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
    (lambda t: _with_point(t, 1, t.positions[1][:5] + (1.0, 4.0)), 'integer in -1..3'),
    (lambda t: _with_point(t, 1, t.positions[1][:5] + (1.0, -1.0)), 'exactly when in contact'),
])
def test_malformed_virtual_joints_are_refused_as_push_trajectories(spoil, reason):
    lists = spoil(sample_trajectory().to_joint_trajectory())
    with pytest.raises(InputError, match=reason):
        PushTrajectory.from_joint_trajectory(lists)


def test_push_trajectory_validates_what_it_is_made_of():
    good = sample_trajectory()
    with pytest.raises(InputError, match='box_pose has shape'):
        replace(good, box_pose=good.box_pose[:, :2])
    with pytest.raises(InputError, match='pusher_velocity has shape'):
        replace(good, pusher_velocity=good.pusher_velocity[:-1])
    with pytest.raises(InputError, match='forces has shape'):
        replace(good, forces=np.zeros((6, 3)))
    with pytest.raises(InputError, match='pusher_xy holds a NaN'):
        replace(good, pusher_xy=np.full((6, 2), np.nan))
    with pytest.raises(InputError, match='not strictly increasing at point 3'):
        replace(good, times=[0.0, 0.1, 0.3, 0.3, 0.4, 0.5])
    with pytest.raises(InputError, match="sample 0 has contact mode 'none' with face 1"):
        replace(good, face=[1, 2, 2, 2, -1, -1])
    with pytest.raises(InputError, match='at least 2 samples'):
        PushTrajectory(times=[0.0], pusher_xy=[[0.0, 0.0]], box_pose=[[0.0, 0.0, 0.0]],
                       pusher_velocity=[[0.0, 0.0]], face=[-1], mode=[0])


def test_push_trajectory_arrays_are_read_only_copies():
    times = np.linspace(0.0, 1.0, 6)
    trajectory = replace(sample_trajectory(), times=times)
    times[0] = -1.0
    assert trajectory.times[0] == 0.0
    with pytest.raises(ValueError, match='read-only'):
        trajectory.pusher_xy[0, 0] = 1.0


def phases_demo(faces, dt=0.1):
    faces = np.array(faces)
    count = len(faces)
    return PushTrajectory(times=np.arange(count) * dt, pusher_xy=np.zeros((count, 2)),
                          box_pose=np.zeros((count, 3)), pusher_velocity=np.zeros((count, 2)),
                          face=faces, mode=np.where(faces >= 0, ContactMode.STICK,
                                                    ContactMode.NONE))


def test_contact_phases_end_where_their_last_interval_ends():
    # the two former copies gave (0.1, 0.4, 1) and (0.1, 0.3, 1) on this data: the row at
    # 0.3 s is in contact over [0.3, 0.4), so the phase lasts until 0.4 s
    assert phases_demo([-1, 1, 1, 1, -1]).contact_phases() == [
        (pytest.approx(0.1), pytest.approx(0.4), 1)]
    assert phases_demo([-1, 2, 2, -1, 1, 1, 3, -1]).contact_phases() == [
        (pytest.approx(0.1), pytest.approx(0.3), 2), (pytest.approx(0.4), pytest.approx(0.6), 1),
        (pytest.approx(0.6), pytest.approx(0.7), 3)]
    # a run that reaches the last sample ends at the last sample's time
    assert phases_demo([-1, 3, 3]).contact_phases() == [
        (pytest.approx(0.1), pytest.approx(0.2), 3)]
    assert phases_demo([-1, -1]).contact_phases() == []


def test_from_intervals_closes_the_last_row():
    full = sample_trajectory(forces=np.arange(12.0).reshape(6, 2))
    closed = PushTrajectory.from_intervals(
        full.times, full.pusher_xy, full.box_pose, full.pusher_velocity[:-1], full.face[:-1],
        full.mode[:-1], forces=full.forces[:-1])
    np.testing.assert_array_equal(closed.pusher_velocity[-1], [0.0, 0.0])
    np.testing.assert_array_equal(closed.forces[-1], [0.0, 0.0])
    assert closed.face[-1] == NO_FACE and closed.mode[-1] == ContactMode.NONE
    np.testing.assert_array_equal(closed.mode[:-1], full.mode[:-1])
    np.testing.assert_array_equal(closed.forces[:-1], full.forces[:-1])


def test_resampling_keeps_dynamics_consistent_and_contacts_at_interval_middles():
    trajectory = sample_trajectory(forces=np.arange(12.0).reshape(6, 2))
    resampled = trajectory.resampled(11)
    assert len(resampled.times) == 11 and resampled.duration == pytest.approx(1.0)
    dt = np.diff(resampled.times)
    np.testing.assert_allclose(
        resampled.pusher_xy[1:], resampled.pusher_xy[:-1] + resampled.pusher_velocity[:-1]
        * dt[:, None], atol=1e-12)
    # new interval k spans [0.1 k, 0.1 (k + 1)]: its middle lies in old interval k // 2
    np.testing.assert_array_equal(resampled.mode[:-1], np.repeat(trajectory.mode[:-1], 2))
    np.testing.assert_array_equal(resampled.face[:-1], np.repeat(trajectory.face[:-1], 2))
    np.testing.assert_array_equal(resampled.forces[:-1],
                                  np.repeat(trajectory.forces[:-1], 2, axis=0))
    assert resampled.face[-1] == NO_FACE and not resampled.in_contact[-1]
    np.testing.assert_array_equal(resampled.pusher_velocity[-1], [0.0, 0.0])
    retimed = trajectory.resampled(11, duration=2.0)
    np.testing.assert_allclose(retimed.times, np.linspace(0.0, 2.0, 11))
    np.testing.assert_array_equal(retimed.pusher_xy, resampled.pusher_xy)
    np.testing.assert_allclose(retimed.pusher_velocity, resampled.pusher_velocity / 2.0)
    with pytest.raises(InputError, match='cannot resample'):
        trajectory.resampled(1)


def test_times_can_be_shifted_to_start_at_zero():
    trajectory = sample_trajectory()
    later = replace(trajectory, times=trajectory.times + 5.0)
    assert later.duration == pytest.approx(1.0)
    np.testing.assert_allclose(later.starting_at_zero().times, trajectory.times)
    np.testing.assert_array_equal(later.starting_at_zero().box_pose, trajectory.box_pose)


@pytest.mark.parametrize('with_velocities', [True, False])
def test_a_joint_trajectory_message_carries_every_point_and_reads_back_the_same(
        with_velocities):
    from shared_autonomy_planner.nodes.messages import (
        joint_trajectory_lists,
        joint_trajectory_message,
    )

    rng = np.random.default_rng(5)
    positions, velocities = rng.normal(size=(11, 7)), rng.normal(size=(11, 7))
    lists = arm_joint_trajectory([f'J{i}' for i in range(7)], 0.15 * np.arange(11) + 0.01,
                                 positions, velocities)
    if not with_velocities:
        lists = replace(lists, velocities=())
    message = joint_trajectory_message(lists, frame_id='table')
    assert message.header.frame_id == 'table' and len(message.points) == 11
    np.testing.assert_array_equal([list(point.positions) for point in message.points],
                                  positions)
    assert [len(point.velocities) for point in message.points] == [7 if with_velocities
                                                                   else 0] * 11
    back = joint_trajectory_lists(message)   # times to the nanosecond of a Duration
    assert (back.joint_names, back.positions, back.velocities) == (
        lists.joint_names, lists.positions, lists.velocities)
    np.testing.assert_allclose(back.times, lists.times, atol=1e-9, rtol=0)
    # a NaN is refused by the core's check with its place, never sent
    positions[3, 2] = np.nan
    with pytest.raises(InputError, match=r'positions holds a NaN or infinite value at '
                                         r'index \(3, 2\)'):
        arm_joint_trajectory([f'J{i}' for i in range(7)], 0.15 * np.arange(11), positions,
                             velocities)
