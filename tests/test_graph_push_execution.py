"""From a planned pusher path to the Nextage arm motion (core, no ROS)."""

import numpy as np
import pytest
from ros_helpers import REPO_ROOT

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.push_execution import (
    arm_motion_for_horizon,
    arm_motion_for_push,
    ArmMotionSettings,
    kinematics_for_arm,
)
from shared_autonomy_planner.robot.arm_config import load_arm_config
from shared_autonomy_planner.robot.kinematics import UnreachableWaypoint
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory

URDF = REPO_ROOT / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
ROBOT_CONFIG = REPO_ROOT / 'config' / 'robot.yaml'


@pytest.fixture(scope='module')
def kinematics():
    return kinematics_for_arm(URDF.read_text(), load_arm_config(ROBOT_CONFIG, 'right'))


def straight_push(duration, start=(0.38, 0.15), end=(0.46, -0.07), count=31):
    times = np.linspace(0.0, duration, count)
    pusher = np.linspace(start, end, count)
    velocity = np.gradient(pusher, times, axis=0)
    return PushTrajectory(times=times, pusher_xy=pusher, box_pose=np.zeros((count, 3)),
                          pusher_velocity=velocity, face=np.full(count, NO_FACE),
                          mode=np.full(count, ContactMode.NONE))


def tool_tips(kinematics, motion):
    q = dict(kinematics.home_positions)
    tips = []
    for row in motion.positions:
        q.update(zip(motion.joint_names, row, strict=True))
        tips.append(kinematics.tool_in_table(q)[:3, 3])
    return np.array(tips)


def test_arm_arrives_above_pushes_on_the_table_and_rises(kinematics):
    push = straight_push(8.0)
    settings = ArmMotionSettings()
    motion = arm_motion_for_push(kinematics, push, {}, settings)
    tips = tool_tips(kinematics, motion)
    height = kinematics.config.tool_height
    np.testing.assert_allclose(tips[1:-1, :2], push.pusher_xy, atol=1e-5)
    np.testing.assert_allclose(tips[1:-1, 2], height, atol=1e-5)
    np.testing.assert_allclose(tips[[0, -1], 2], height + settings.approach_height_m, atol=1e-5)
    np.testing.assert_allclose(tips[0, :2], push.pusher_xy[0], atol=1e-5)
    np.testing.assert_allclose(tips[-1, :2], push.pusher_xy[-1], atol=1e-5)
    assert motion.time_scale == 1.0
    assert motion.push_start_s == pytest.approx(motion.times[1])
    assert motion.times[1] - motion.times[0] == pytest.approx(settings.approach_time_s)
    np.testing.assert_allclose(np.diff(motion.times[1:-1]), np.diff(push.times))
    assert np.all(motion.velocities[[0, 1, -2, -1]] == 0.0)


def test_a_path_too_fast_for_a_joint_is_slowed_down_as_a_whole(kinematics):
    settings = ArmMotionSettings(velocity_limit_fraction=0.5)
    motion = arm_motion_for_push(kinematics, straight_push(0.3), {}, settings)
    limits = np.array([kinematics.velocity_limits[name] for name in motion.joint_names])
    assert motion.time_scale > 1.0
    assert np.all(np.abs(motion.velocities) <= settings.velocity_limit_fraction * limits + 1e-9)
    path_times = motion.times[1:-1] - motion.times[1]
    np.testing.assert_allclose(path_times, straight_push(0.3).times * motion.time_scale)


def test_the_move_to_the_path_takes_longer_from_further_away(kinematics):
    settings = ArmMotionSettings()
    near = arm_motion_for_push(kinematics, straight_push(8.0), {}, settings)
    far_start = {'CHEST_JOINT0': 0.8, 'UNKNOWN_JOINT': 1.0}   # unknown names are ignored
    far = arm_motion_for_push(kinematics, straight_push(8.0), far_start, settings)
    assert far.times[0] > near.times[0] >= settings.min_travel_time_s
    start = dict(kinematics.home_positions, CHEST_JOINT0=0.8)
    moves = [abs(target - start[name]) / (settings.travel_speed_fraction
                                          * kinematics.velocity_limits[name])
             for name, target in zip(far.joint_names, far.positions[0], strict=True)]
    assert far.times[0] == pytest.approx(max(moves))


def test_an_unreachable_point_is_reported_not_clipped(kinematics):
    with pytest.raises(UnreachableWaypoint, match='out of reach'):
        arm_motion_for_push(kinematics, straight_push(8.0, end=(0.95, -0.07)), {},
                            ArmMotionSettings())


@pytest.mark.parametrize(('field', 'value'), [
    ('approach_height_m', 0.0), ('approach_time_s', -1.0), ('travel_speed_fraction', 1.5),
    ('velocity_limit_fraction', 0.0), ('min_travel_time_s', float('nan'))])
def test_settings_are_validated(field, value):
    with pytest.raises(InputError, match=field):
        ArmMotionSettings(**{field: value})


def test_a_horizon_moves_the_arm_and_ends_at_rest(kinematics):
    # one receding horizon in the middle of a push: the arm follows its pusher path and
    # stops at its end (a controller refuses a trajectory that ends moving; the next
    # horizon replaces this one before then)
    push = straight_push(8.0)
    start = arm_motion_for_push(kinematics, push, {}, ArmMotionSettings())
    current = dict(zip(start.joint_names, start.positions[1], strict=True))
    times = 0.15 * np.arange(11)
    path = np.linspace(push.pusher_xy[0], push.pusher_xy[0] + [0.015, -0.01], 11)
    motion = arm_motion_for_horizon(kinematics, times, path, current)
    np.testing.assert_allclose(tool_tips(kinematics, motion)[:, :2], path, atol=1e-5)
    assert np.all(motion.velocities[-1] == 0.0)
    assert np.max(np.abs(motion.velocities[1:-1])) > 1e-3


def test_a_late_horizon_starts_where_its_path_is_now(kinematics):
    # a solve that took 0.2 s: the motion is its path from 0.2 s on, times from now
    push = straight_push(8.0)
    start = arm_motion_for_push(kinematics, push, {}, ArmMotionSettings())
    current = dict(zip(start.joint_names, start.positions[1], strict=True))
    times = 0.15 * np.arange(11)
    path = np.linspace(push.pusher_xy[0], push.pusher_xy[0] + [0.015, -0.01], 11)
    motion = arm_motion_for_horizon(kinematics, times, path, current, start_s=0.2)
    tips = tool_tips(kinematics, motion)[:, :2]
    expected = np.column_stack([np.interp(motion.times + 0.2, times, path[:, i])
                                for i in range(2)])
    np.testing.assert_allclose(tips, expected, atol=1e-5)
    assert motion.times[0] == 0.0 and len(motion.times) == 10   # knots 0 and 1 are past
    np.testing.assert_allclose(motion.times[-1], times[-1] - 0.2)
    assert np.all(motion.velocities[-1] == 0.0)
    # a knot less than MIN_POINT_GAP_S after the start is left out (no tiny interval)
    assert len(arm_motion_for_horizon(kinematics, times, path, current,
                                      start_s=0.145).times) == 10
    with pytest.raises(InputError, match='ends before'):
        arm_motion_for_horizon(kinematics, times, path, current, start_s=1.6)
    with pytest.raises(InputError, match='horizon start'):
        arm_motion_for_horizon(kinematics, times, path, current, start_s=-0.1)
