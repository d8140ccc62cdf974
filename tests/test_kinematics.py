"""The Nextage description and its Pinocchio kinematics against shared/nextage/KINEMATICS.md."""

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from ros_helpers import REPO_ROOT

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.robot.arm_config import ArmConfig, load_arm_config
from shared_autonomy_planner.robot.kinematics import (
    JointVelocityLimitExceeded,
    RobotKinematics,
    UnreachableWaypoint,
)

URDF = REPO_ROOT / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
ROBOT_CONFIG = REPO_ROOT / 'config' / 'robot.yaml'

# KINEMATICS.md, joint table: (lower, upper) rad and velocity deg/s.
LIMITS = {
    'CHEST_JOINT0': (-2.84489, 2.84489, 110), 'HEAD_JOINT0': (-1.22173, 1.22173, 150),
    'HEAD_JOINT1': (-0.349066, 1.22173, 250),
    'LARM_JOINT0': (-1.53589, 1.53589, 172), 'LARM_JOINT1': (-2.44346, 1.0472, 133),
    'LARM_JOINT2': (-2.75762, 0.0, 229), 'LARM_JOINT3': (-1.8326, 2.87979, 264),
    'LARM_JOINT4': (-1.74533, 1.74533, 224), 'LARM_JOINT5': (-2.84489, 2.84489, 300),
    'RARM_JOINT0': (-1.53589, 1.53589, 172), 'RARM_JOINT1': (-2.44346, 1.0472, 133),
    'RARM_JOINT2': (-2.75762, 0.0, 215), 'RARM_JOINT3': (-2.87979, 1.8326, 264),
    'RARM_JOINT4': (-1.74533, 1.74533, 224), 'RARM_JOINT5': (-2.84489, 2.84489, 300),
}
PARSER_ORDER = ('CHEST_JOINT0', 'HEAD_JOINT0', 'HEAD_JOINT1',
                *(f'LARM_JOINT{i}' for i in range(6)), *(f'RARM_JOINT{i}' for i in range(6)))


def degrees_pose(rarm, larm, chest_head=(0.0, 0.0, 0.0)):
    pose = dict(zip(('CHEST_JOINT0', 'HEAD_JOINT0', 'HEAD_JOINT1'),
                    map(math.radians, chest_head), strict=True))
    pose.update({f'RARM_JOINT{i}': math.radians(v) for i, v in enumerate(rarm)})
    pose.update({f'LARM_JOINT{i}': math.radians(v) for i, v in enumerate(larm)})
    return pose


INIT_POSE = degrees_pose((-0.6, 0, -100, 15.2, 9.4, 3.2), (0.6, 0, -100, -15.2, 9.4, -3.2))
OFF_POSE = degrees_pose((25, -140, -150, 45, 0, 0), (-25, -140, -150, -45, 0, 0))


@pytest.fixture(scope='module')
def right_config():
    return load_arm_config(ROBOT_CONFIG, 'right')


@pytest.fixture(scope='module')
def robot(right_config):
    return RobotKinematics.from_urdf_file(URDF, right_config)


def test_description_has_fifteen_revolute_joints_in_parser_order(robot):
    assert robot.joint_names == PARSER_ORDER
    assert URDF.read_text().count('type="revolute"') == 15


@pytest.mark.parametrize(('pose', 'left', 'right'), [
    (dict.fromkeys(PARSER_ORDER, 0.0),
     (-0.077, 0.087942227, -0.209699182), (-0.077, -0.087942227, -0.209699182)),
    (INIT_POSE,
     (0.325575124, 0.182363140, 0.067624523), (0.325575124, -0.182363140, 0.067624523)),
])
def test_flange_positions_match_the_reference_values(robot, pose, left, right):
    poses = robot.fk(pose, ['LARM_JOINT5_Link', 'RARM_JOINT5_Link'])
    np.testing.assert_allclose(poses['LARM_JOINT5_Link'][:3, 3], left, atol=1e-6, rtol=0)
    np.testing.assert_allclose(poses['RARM_JOINT5_Link'][:3, 3], right, atol=1e-6, rtol=0)


def test_flange_x_axis_points_up_at_the_init_pose(robot):
    for flange in ('LARM_JOINT5_Link', 'RARM_JOINT5_Link'):
        x_axis = robot.fk(INIT_POSE, [flange])[flange][:3, 0]
        # KINEMATICS.md says "within 0.1 degree"; it is 0.102 deg (the poses are rounded).
        assert math.degrees(math.acos(x_axis[2])) < 0.105


def test_joint_limits_are_those_of_the_table(robot):
    for name, (lower, upper, degrees_per_second) in LIMITS.items():
        assert robot.lower_limits[name] == pytest.approx(lower, abs=1e-12)
        assert robot.upper_limits[name] == pytest.approx(upper, abs=1e-12)
        assert robot.velocity_limits[name] == pytest.approx(
            math.radians(degrees_per_second), rel=1e-12)


def test_joints_are_mapped_by_name_not_by_position(robot):
    controller_order = dict(sorted(INIT_POSE.items(), key=lambda item: item[0][0] != 'R'))
    assert list(controller_order)[0].startswith('RARM')
    np.testing.assert_array_equal(robot.fk(controller_order, ['tool'])['tool'],
                                  robot.fk(INIT_POSE, ['tool'])['tool'])


def test_tool_hangs_below_the_flange_and_table_is_the_waist_plane(robot, right_config):
    poses = robot.fk(INIT_POSE, ['RARM_JOINT5_Link', 'tool', 'table'])
    flange, tool = poses['RARM_JOINT5_Link'], poses['tool']
    offset = np.linalg.solve(flange, tool)[:3, 3]
    np.testing.assert_allclose(offset, right_config.tool_xyz, atol=1e-12)
    # At the init pose the flange's -x points down: the tool axis (+z) does too.
    assert tool[2, 2] == pytest.approx(-1.0, abs=1e-5)
    np.testing.assert_allclose(poses['table'], np.eye(4), atol=1e-12)
    # KINEMATICS.md's pitfall: at the init pose the tool tip is inside the table.
    assert robot.tool_in_table(INIT_POSE)[2, 3] < 0.0


def test_shipped_urdf_frames_agree_with_the_default_configuration(right_config):
    # Loading checks every frame the URDF already has against the configuration.
    RobotKinematics.from_urdf_file(URDF, right_config)
    with pytest.raises(InputError, match="tool frame 'tool' that disagrees"):
        RobotKinematics.from_urdf_file(URDF, replace(right_config, tool_xyz=(-0.10, 0, 0)))
    with pytest.raises(InputError, match="table frame 'table' that disagrees"):
        RobotKinematics.from_urdf_file(URDF, replace(right_config, table_yaw=0.1))


def test_frame_jacobian_columns_are_the_derivative_of_fk(robot):
    pose = dict(INIT_POSE, CHEST_JOINT0=0.3, RARM_JOINT2=-1.2)
    jacobian = robot.frame_jacobian('tool', pose)
    step = 1e-7
    for name in ('CHEST_JOINT0', 'RARM_JOINT1', 'RARM_JOINT4', 'LARM_JOINT0'):
        moved = dict(pose, **{name: pose[name] + step})
        difference = (robot.fk(moved, ['tool'])['tool'][:3, 3]
                      - robot.fk(pose, ['tool'])['tool'][:3, 3]) / step
        np.testing.assert_allclose(jacobian.columns([name])[:3, 0], difference, atol=1e-6)
    assert np.all(jacobian.columns(['LARM_JOINT0']) == 0.0)


def test_home_is_raised_above_the_table_with_the_left_arm_parked(robot, right_config):
    home = robot.home_positions
    assert set(home) == set(PARSER_ORDER)
    tool = robot.tool_in_table(home)
    # The tool comes down onto the table from there: 0.1 m above the pushing height.
    assert tool[2, 3] >= right_config.tool_height + 0.099
    assert math.degrees(math.acos(-tool[2, 2])) < 0.1
    for index in range(6):
        name = f'LARM_JOINT{index}'
        assert home[name] == pytest.approx(OFF_POSE[name], abs=1e-3)
    for name, value in home.items():
        assert robot.lower_limits[name] <= value <= robot.upper_limits[name]
    parked = robot.fk(home, ['LARM_JOINT5_Link'])['LARM_JOINT5_Link'][2, 3]
    assert parked > 0.3


def test_left_arm_preset_mirrors_the_right(right_config):
    left = RobotKinematics.from_urdf_string(
        URDF.read_text().replace('<parent link="RARM_JOINT5_Link"/>',
                                 '<parent link="LARM_JOINT5_Link"/>'),
        load_arm_config(ROBOT_CONFIG, 'left'))
    right = RobotKinematics.from_urdf_file(URDF, right_config)
    left_tool = left.tool_in_table(left.home_positions)[:3, 3]
    right_tool = right.tool_in_table(right.home_positions)[:3, 3]
    np.testing.assert_allclose(left_tool, right_tool * [1, -1, 1], atol=2e-4)


def test_whole_pushing_area_is_reachable_from_home(robot):
    """Every shipped scene keeps the pusher in x [0.31, 0.59], y [-0.21, 0.17]: a 2 cm grid."""
    home = dict(robot.home_positions)
    names = robot.config.ik_joints
    lowest_link = np.inf
    margin = np.inf
    for x in np.linspace(0.31, 0.59, 15):
        for y in np.linspace(-0.21, 0.17, 20):
            solution = robot.solve_tool_path([[x, y]], [0.0], home)
            pose = dict(home, **dict(zip(names, solution.positions[0], strict=True)))
            tool = robot.tool_in_table(pose)
            np.testing.assert_allclose(tool[:3, 3], [x, y, robot.config.tool_height],
                                       atol=1e-5)
            assert tool[2, 2] < math.cos(math.radians(179.9))
            margin = min(margin, *(min(pose[n] - robot.lower_limits[n],
                                       robot.upper_limits[n] - pose[n]) for n in names))
            frames = robot.fk(pose, [f'RARM_JOINT{i}_Link' for i in range(2, 6)])
            lowest_link = min(lowest_link, *(frame[2, 3] for frame in frames.values()))
    assert math.degrees(margin) > 20.0
    # No collision model: the arm's links stay well clear of the table plane.
    assert lowest_link > 0.06


def pushing_path():
    """A pushing path of the fig4 scene's kind: along -y, round a corner, along +x."""
    corners = np.array([[0.38, 0.15], [0.38, -0.03], [0.32, -0.07], [0.55, -0.07]])
    lengths = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(lengths)])
    duration = arc[-1] / 0.05
    times = np.linspace(0.0, duration, int(duration * 25) + 1)
    phase = times / duration
    progress = arc[-1] * (10 * phase ** 3 - 15 * phase ** 4 + 6 * phase ** 5)
    points = np.column_stack([np.interp(progress, arc, corners[:, axis]) for axis in (0, 1)])
    return points, times


def test_ik_round_trip_along_a_pushing_path(robot):
    points, times = pushing_path()
    home = dict(robot.home_positions)
    solution = robot.solve_tool_path(points, times, home)
    assert solution.joint_names == robot.config.ik_joints
    assert solution.positions.shape == (len(times), len(solution.joint_names))
    assert solution.max_position_error_m < 1e-3
    for row, point in zip(solution.positions, points, strict=True):
        pose = dict(home, **dict(zip(solution.joint_names, row, strict=True)))
        tool = robot.tool_in_table(pose)
        assert np.linalg.norm(tool[:3, 3] - [*point, robot.config.tool_height]) < 1e-3
        assert tool[2, 2] < math.cos(math.radians(179.9))
    for column, name in enumerate(solution.joint_names):
        assert np.all(solution.positions[:, column] >= robot.lower_limits[name])
        assert np.all(solution.positions[:, column] <= robot.upper_limits[name])
        assert np.all(np.abs(solution.velocities[:, column]) <= robot.velocity_limits[name])
    np.testing.assert_allclose(solution.velocities,
                               np.gradient(solution.positions, times, axis=0))
    # Warm-started: one IK branch, no jumps between neighbouring waypoints.
    assert np.max(np.abs(np.diff(solution.positions, axis=0))) < 0.05


def test_unreachable_waypoint_is_reported_not_clipped(robot):
    points = np.array([[0.40, 0.0], [0.50, 0.0], [0.90, 0.0], [0.50, 0.0]])
    with pytest.raises(UnreachableWaypoint) as caught:
        robot.solve_tool_path(points, [0.0, 1.0, 2.0, 3.0], dict(robot.home_positions))
    assert caught.value.index == 2
    assert caught.value.point[:2] == (0.90, 0.0)
    assert caught.value.residual > 0.05
    assert 'waypoint 2 at (0.9000, 0.0000)' in str(caught.value)


def test_a_path_too_fast_for_a_joint_names_it(robot):
    points = np.array([[0.35, -0.15], [0.55, 0.15]])
    with pytest.raises(JointVelocityLimitExceeded) as caught:
        robot.solve_tool_path(points, [0.0, 0.01], dict(robot.home_positions))
    assert caught.value.joint in robot.config.ik_joints
    assert abs(caught.value.velocity) > caught.value.limit


def test_ik_moves_only_the_configured_joints(right_config):
    arm_only = replace(right_config, ik_joints=tuple(f'RARM_JOINT{i}' for i in range(6)))
    robot = RobotKinematics.from_urdf_file(URDF, arm_only)
    solution = robot.solve_tool_path([[0.40, -0.10]], [0.0], dict(robot.home_positions))
    assert solution.joint_names == arm_only.ik_joints
    # With the chest held at 0 the far corner of the pushing area is out of reach (the
    # elbow would have to straighten past its limit); with the chest free it is not.
    with pytest.raises(UnreachableWaypoint):
        robot.solve_tool_path([[0.59, 0.17]], [0.0], dict(robot.home_positions))


@pytest.mark.parametrize(('change', 'message'), [
    (lambda q: {k: v for k, v in q.items() if k != 'HEAD_JOINT1'}, 'missing for: HEAD_JOINT1'),
    (lambda q: dict(q, ELBOW=0.0), 'unknown joints: ELBOW'),
    (lambda q: dict(q, RARM_JOINT0=math.nan), 'RARM_JOINT0: position nan is not finite'),
])
def test_bad_joint_positions_are_input_errors(robot, change, message):
    with pytest.raises(InputError, match=message):
        robot.fk(change(dict(robot.home_positions)))


@pytest.mark.parametrize(('points', 'times', 'message'), [
    ([[0.4, 0.0], [0.4, 0.01]], [0.0, 0.0], 'strictly increasing'),
    ([[0.4, 0.0], [0.4, math.inf]], [0.0, 1.0], 'NaN or infinite'),
    ([[0.4, 0.0, 0.0]], [0.0], r'\(N, 2\)'),
    ([[0.4, 0.0]], [0.0, 1.0], '1 points but times'),
])
def test_bad_tool_paths_are_input_errors(robot, points, times, message):
    with pytest.raises(InputError, match=message):
        robot.solve_tool_path(points, times, dict(robot.home_positions))


def test_start_outside_the_limits_is_an_input_error(robot):
    start = dict(robot.home_positions, RARM_JOINT2=0.5)
    with pytest.raises(InputError, match='outside the joint limits: RARM_JOINT2'):
        robot.solve_tool_path([[0.4, 0.0]], [0.0], start)


def test_bad_descriptions_and_configurations_are_input_errors(right_config, tmp_path):
    with pytest.raises(InputError, match='no such URDF file'):
        RobotKinematics.from_urdf_file(tmp_path / 'missing.urdf', right_config)
    with pytest.raises(InputError, match='not a URDF document'):
        RobotKinematics.from_urdf_string('<html/>', right_config)
    with pytest.raises(InputError, match='Pinocchio cannot parse it'):
        RobotKinematics.from_urdf_string('<robot name="x"><link name="a"></robot>',
                                         right_config)
    with pytest.raises(InputError, match='IK joints not in the robot description: ELBOW'):
        RobotKinematics.from_urdf_file(URDF, replace(right_config, ik_joints=('ELBOW',)))
    with pytest.raises(InputError, match="tool parent 'HAND' is not a frame"):
        RobotKinematics.from_urdf_file(URDF, replace(right_config, tool_parent_frame='HAND'))
    with pytest.raises(InputError, match="root frame 'RARM_JOINT0_Link' moves"):
        RobotKinematics.from_urdf_file(URDF, replace(right_config,
                                                     root_frame='RARM_JOINT0_Link'))
    with pytest.raises(InputError, match='names a joint twice'):
        ArmConfig('flange', ('a', 'a'), 'base')
    with pytest.raises(InputError, match='tool_height must be >= 0'):
        replace(right_config, tool_height=-0.01)


def test_robot_file_errors_say_what_is_wrong(tmp_path):
    with pytest.raises(InputError, match="no arm 'middle'"):
        load_arm_config(ROBOT_CONFIG, 'middle')
    path = Path(tmp_path / 'robot.yaml')
    path.write_text('root_frame: WAIST\narms: {right: {ik_joints: [A]}}\n')
    with pytest.raises(InputError, match='arms.right needs `tool_parent`'):
        load_arm_config(path, 'right')
    path.write_text('root_frame: WAIST\narms: {right: {tool_parent: F, ik_joints: [A]}}\n'
                    'tool: {xyz: [0, 0]}\n')
    with pytest.raises(InputError, match=r'tool_xyz must be a list of 3 numbers'):
        load_arm_config(path, 'right')


def _svd_step(task, error, pull, damping):
    """The IK step in its SVD form (the form before the one-solve step)."""
    left, singular, right_t = np.linalg.svd(task, full_matrices=False)
    step = right_t.T @ (singular / (singular ** 2 + damping) * (left.T @ error))
    rows = right_t[singular > 1e-9 * singular[0]]
    return step + pull - rows.T @ (rows @ pull)


def test_ik_step_equals_its_svd_form_on_full_and_deficient_rank(robot):
    from shared_autonomy_planner.robot.kinematics import _task_step

    rng = np.random.default_rng(3)
    for _ in range(50):
        task = rng.normal(size=(5, 7))
        error, pull = rng.normal(size=5), rng.normal(size=7)
        np.testing.assert_allclose(_task_step(task, error, pull, 1e-6),
                                   _svd_step(task, error, pull, 1e-6), atol=1e-9)
    # an exactly singular task (two equal rows) takes the SVD's form
    task = rng.normal(size=(5, 7))
    task[4] = task[3]
    error, pull = rng.normal(size=5), rng.normal(size=7)
    step = _task_step(task, error, pull, 1e-6)
    assert np.all(np.isfinite(step))
    np.testing.assert_allclose(step, _svd_step(task, error, pull, 1e-6), atol=1e-6)


def _reference_tool_path(robot, points_xy, times, start):
    """The tool-path IK in its form before the iteration was written with fewer array
    operations: (positions, iterations) per waypoint."""
    from shared_autonomy_planner.robot.kinematics import (
        _orthonormal_basis_perpendicular_to,
        _task_step,
    )

    settings = robot.settings
    model, data, tool_id = robot._model, robot._data, robot._tool_id
    ik_q, ik_v = robot._ik_q, robot._ik_v
    q = robot.joint_vector(start)
    posture = np.clip([robot.config.home.get(name, q[i]) for name, i
                       in zip(robot.config.ik_joints, ik_q, strict=True)],
                      robot._ik_lower, robot._ik_upper)
    down = -robot._world_table[:3, 2]
    tilt_basis = _orthonormal_basis_perpendicular_to(down)
    positions, iterations = [], []
    for xy in points_xy:
        target = (robot._world_table @ np.array([xy[0], xy[1], robot.config.tool_height,
                                                 1.0]))[:3]
        iteration = 0
        while True:
            jacobian = pin.computeFrameJacobian(model, data, q, tool_id,
                                                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, ik_v]
            tool = pin.updateFramePlacement(model, data, tool_id)
            axis = tool.rotation[:, 2]
            position_error = target - tool.translation
            off_axis = np.cross(axis, down)
            tilt = math.atan2(np.linalg.norm(off_axis), float(axis @ down))
            if (np.linalg.norm(position_error) <= settings.position_tolerance_m
                    and tilt <= settings.tilt_tolerance_rad) or \
                    iteration == settings.max_iterations:
                break
            task = np.vstack((jacobian[:3], tilt_basis @ jacobian[3:]))
            error = np.concatenate((position_error, tilt_basis @ off_axis))
            pull = settings.posture_gain * (posture - q[ik_q])
            step = _task_step(task, error, pull, settings.damping ** 2)
            largest = float(np.max(np.abs(step)))
            if largest > settings.max_step_rad:
                step *= settings.max_step_rad / largest
            q[ik_q] = np.clip(q[ik_q] + step, robot._ik_lower, robot._ik_upper)
            iteration += 1
        positions.append(q[ik_q].copy())
        iterations.append(iteration)
    return np.array(positions), np.array(iterations)


def test_tool_path_ik_equals_its_former_form_on_recorded_loop_cycles(robot):
    # tests/data/loop_horizons.npz: the 120 horizons of `python bench/loop_profile.py
    # --record-horizons` (fig4_a C4, rti, 20 Hz), recorded with the former IK
    recorded = np.load(REPO_ROOT / 'tests' / 'data' / 'loop_horizons.npz')
    assert tuple(recorded['joint_names']) == robot.joint_names
    ends = [*recorded['starts'][1:], len(recorded['times'])]
    for start, end, joints in zip(recorded['starts'], ends, recorded['joints'], strict=True):
        points, times = recorded['pusher_xy'][start:end], recorded['times'][start:end]
        begin = dict(zip(robot.joint_names, joints, strict=True))
        expected, iterations = _reference_tool_path(robot, points, times, begin)
        solution = robot.solve_tool_path(points, times, begin)
        np.testing.assert_allclose(solution.positions, expected, atol=1e-10, rtol=0)
        np.testing.assert_array_equal(solution.iterations, iterations)
        assert iterations.sum() > len(iterations)   # the path moves: the IK iterates
