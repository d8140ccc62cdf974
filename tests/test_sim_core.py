"""pusher_sim without ROS: trajectory validation, reference, tracking, box world, URDF."""

from dataclasses import replace
import math

import numpy as np
import pytest
from ros_helpers import REPO_ROOT

from pusher_sim.arm_trajectory import TrajectoryReference, validate_arm_trajectory
from pusher_sim.box_world import BoxWorld
from pusher_sim.description import cell_description, installed_urdf_path
from pusher_sim.simulation import NextageSimulation
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.physics import push_step, PushParams
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.robot.arm_config import load_arm_config
from shared_autonomy_planner.robot.kinematics import RobotKinematics
from shared_autonomy_planner.trajectories import JointTrajectoryLists

URDF = REPO_ROOT / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
ROBOT_CONFIG = REPO_ROOT / 'config' / 'robot.yaml'
SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'
LIMITS = {'A': (-1.0, 1.0), 'B': (-2.0, 0.0)}


def lists(names=('A', 'B'), times=(0.5, 1.0), positions=((0.1, -0.1), (0.2, -0.2)),
          velocities=()):
    return JointTrajectoryLists(joint_names=tuple(names), times=tuple(times),
                                positions=tuple(positions), velocities=tuple(velocities))


def validate(content, accelerations=None, efforts=None, stamp=0.0, now=10.0):
    count = len(content.positions)
    return validate_arm_trajectory(
        content, accelerations if accelerations is not None else ((),) * count,
        efforts if efforts is not None else ((),) * count, stamp, now, LIMITS)


def test_a_valid_trajectory_starts_now_when_its_stamp_is_zero():
    trajectory = validate(lists())
    assert trajectory.start_time == 10.0 and trajectory.end_time == 11.0
    assert trajectory.joint_names == ('A', 'B')
    assert validate(lists(names=('B',), positions=((-0.1,), (-0.2,)))).joint_names == ('B',)
    assert validate(lists(), stamp=10.5).start_time == 10.5


@pytest.mark.parametrize(('content', 'extra', 'message'), [
    (lists(names=()), {}, 'no joint names'),
    (lists(names=('A', 'A')), {}, 'repeats joint names: A'),
    (lists(names=('A', 'C')), {}, 'unknown joints: C'),
    (lists(times=(), positions=()), {}, 'has 0 points'),
    (lists(positions=((0.1, -0.1), (0.2,))), {}, 'point 1 has 1 positions for 2 joints'),
    (lists(positions=((0.1, -0.1), ())), {}, 'point 1 has 0 positions'),
    (lists(velocities=((0.0, 0.0), (0.0,))), {}, 'point 1 has 1 velocities'),
    (lists(positions=((math.nan, -0.1), (0.2, -0.2))), {}, 'NaN or infinite'),
    (lists(velocities=((math.inf, 0.0), (0.0, 0.0))), {}, 'NaN or infinite'),
    (lists(times=(1.0, 1.0)), {}, 'not strictly increasing at point 1'),
    (lists(times=(-0.5, 1.0)), {}, 'negative'),
    (lists(velocities=((0.0, 0.0), (0.1, 0.0))), {}, 'last point is not at rest: joint A'),
    (lists(positions=((0.1, -0.1), (0.2, 0.3))), {},
     'point 1: joint B at 0.3000 rad is outside its limits'),
    (lists(), {'efforts': ((), (1.0, 1.0))}, 'point 1 has effort values'),
    (lists(), {'accelerations': ((0.0,), ())}, 'point 0 has 1 accelerations'),
    (lists(), {'accelerations': ((0.0, math.nan), ())}, 'NaN or infinite acceleration'),
    (lists(), {'stamp': 2.0}, 'ends at 3.000 s, before now'),
])
def test_each_invalid_kind_is_refused_with_one_line(content, extra, message):
    with pytest.raises(InputError, match=message) as caught:
        validate(content, **extra)
    assert '\n' not in str(caught.value)


def test_reference_runs_from_the_start_state_then_through_the_points():
    trajectory = validate(lists(times=(1.0, 2.0), positions=((0.4, -0.4), (0.2, -0.2))))
    reference = TrajectoryReference(trajectory, [0.0, 0.0])
    np.testing.assert_allclose(reference.sample(9.0), [0.0, 0.0])    # before its start
    np.testing.assert_allclose(reference.sample(10.5), [0.2, -0.2])  # linear, no velocities
    np.testing.assert_allclose(reference.sample(11.0), [0.4, -0.4])
    np.testing.assert_allclose(reference.sample(11.5), [0.3, -0.3])
    np.testing.assert_allclose(reference.sample(20.0), [0.2, -0.2])
    assert reference.progress(10.5) == pytest.approx(0.25)


def test_reference_with_velocities_is_a_cubic_through_them():
    content = lists(times=(1.0, 2.0), positions=((0.5, -0.5), (0.5, -0.5)),
                    velocities=((1.0, 0.0), (0.0, 0.0)))
    reference = TrajectoryReference(validate(content), [0.0, 0.0])
    # From rest at 0 to 0.5 with velocity 1 in 1 s: Hermite at s = 0.5.
    assert reference.sample(10.5)[0] == pytest.approx(0.5 * 0.5 + 0.125 * 0 - 0.125 * 1.0)
    step = 1e-6
    slope = (reference.sample(11.0) - reference.sample(11.0 - step))[0] / step
    assert slope == pytest.approx(1.0, abs=1e-4)


@pytest.fixture(scope='module')
def kinematics():
    config = load_arm_config(ROBOT_CONFIG, 'right')
    return RobotKinematics.from_urdf_file(URDF, config)


@pytest.fixture(scope='module')
def scenario():
    return load_push_scenario(SCENARIO)


def arm_limits(kinematics):
    return {name: (kinematics.lower_limits[name], kinematics.upper_limits[name])
            for name in kinematics.joint_names}


def test_tracking_reaches_the_final_positions_and_clamps_to_velocity_limits(kinematics,
                                                                           scenario):
    sim = NextageSimulation(kinematics, scenario, kinematics.home_positions)
    home = sim.positions
    target = dict(kinematics.home_positions, RARM_JOINT0=0.0, CHEST_JOINT0=0.5)
    content = lists(names=('RARM_JOINT0', 'CHEST_JOINT0'), times=(0.05,),
                    positions=((target['RARM_JOINT0'], target['CHEST_JOINT0']),))
    trajectory = validate_arm_trajectory(content, ((),), ((),), 0.0, 0.0, arm_limits(kinematics))
    sim.accept(trajectory)
    dt, now, clamped, states = 0.01, 0.0, set(), []
    for _ in range(100):
        now += dt
        step = sim.step(now, dt)
        clamped.update(step.clamped_joints)
        states.append(step.trajectory_state)
        for name, velocity in zip(kinematics.joint_names, step.velocities, strict=True):
            assert abs(velocity) <= kinematics.velocity_limits[name] * (1 + 1e-9)
    # 0.5 rad in 0.05 s is beyond the chest's 1.92 rad/s: it lags, then arrives.
    assert clamped == {'CHEST_JOINT0', 'RARM_JOINT0'}
    assert states[0] == 'tracking' and states[-1] == 'done'
    final = dict(zip(kinematics.joint_names, step.positions, strict=True))
    assert final['CHEST_JOINT0'] == pytest.approx(0.5, abs=1e-9)
    assert final['RARM_JOINT0'] == pytest.approx(0.0, abs=1e-9)
    untouched = [i for i, name in enumerate(kinematics.joint_names)
                 if name not in ('CHEST_JOINT0', 'RARM_JOINT0')]
    np.testing.assert_array_equal(step.positions[untouched], home[untouched])


def test_a_new_trajectory_replaces_the_current_one(kinematics, scenario):
    sim = NextageSimulation(kinematics, scenario, kinematics.home_positions)
    limits = arm_limits(kinematics)
    slow = lists(names=('CHEST_JOINT0',), times=(5.0,), positions=((1.0,),))
    sim.accept(validate_arm_trajectory(slow, ((),), ((),), 0.0, 0.0, limits))
    for index in range(1, 51):
        sim.step(index * 0.01, 0.01)
    assert 0.0 < sim.positions[0] < 0.2
    back = lists(names=('CHEST_JOINT0',), times=(0.5,), positions=((-0.1,),))
    sim.accept(validate_arm_trajectory(back, ((),), ((),), 0.0, 0.5, limits))
    for index in range(51, 200):
        step = sim.step(index * 0.01, 0.01)
    assert step.trajectory_state == 'done'
    assert sim.positions[0] == pytest.approx(-0.1, abs=1e-9)


def small_scene():
    """A box alone on the table, well inside the reach, no walls."""
    return load_push_scenario({
        'task': 'pushing', 'box': {'size': [0.09, 0.09], 'start': [0.45, 0.0, 0.0]},
        'pusher': {'radius': 0.008, 'start': [0.35, 0.0]},
        'friction': {'pusher_box': 0.3, 'box_table': 0.35},
        'goal': {'pose': [0.52, 0.0, 0.0]},
        'workspace': {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]}})


def drive(world, points_xyz, dt=0.01):
    steps = [world.step(point, dt) for point in points_xyz]
    return steps


def test_box_stays_while_the_tool_passes_beside_or_above_it():
    world = BoxWorld(small_scene())
    start = world.box_pose.copy()
    beside = [(x, -0.06, 0.02) for x in np.linspace(0.35, 0.55, 100)]
    rise = [(0.55, y, z) for y, z in zip(np.linspace(-0.06, 0.0, 20),
                                          np.linspace(0.02, 0.08, 20), strict=True)]
    above = [(x, 0.0, 0.08) for x in np.linspace(0.55, 0.35, 100)]   # over the 6.5 cm box
    assert not any(step.in_contact for step in drive(world, beside + rise + above))
    np.testing.assert_array_equal(world.box_pose, start)


def test_box_moves_as_the_model_says_when_the_tool_pushes_it():
    scene = small_scene()
    world = BoxWorld(scene)
    params = PushParams.from_scenario(scene)
    # Off-centre push on the -x face (at y = +0.02): the model turns the box clockwise.
    path = [(x, 0.02, 0.02) for x in np.arange(0.38, 0.46, 0.0005)]
    steps = drive(world, path)
    first = next(i for i, step in enumerate(steps) if step.in_contact)
    touching = np.array(path[first - 1][:2])
    expected = push_step(np.array(scene.box.start), touching, (0.05, 0.0), 0.01, params)
    assert expected.in_contact and expected.face == 2
    assert steps[first].face == 2 and steps[first].mode == expected.mode
    moved = world.box_pose - np.array(scene.box.start)
    assert moved[0] > 0.02
    assert np.sign(moved[2]) == np.sign(expected.box_twist[2]) == -1.0
    assert all(step.box_pose[0] == scene.box.start[0] for step in steps[:first])
    assert max(step.tool_overlap_m for step in steps) < params.contact_tolerance


def test_the_same_path_gives_the_same_box_as_stepping_push_step_directly():
    scene = small_scene()
    world = BoxWorld(scene, max_substep_s=0.01)
    params = PushParams.from_scenario(scene)
    path = np.array([(x, 0.0) for x in np.arange(0.38, 0.46, 0.0005)])
    drive(world, [(x, y, 0.02) for x, y in path])
    box = np.array(scene.box.start)
    for previous, current in zip(path[:-1], path[1:], strict=True):
        box = push_step(box, previous, (current - previous) / 0.01, 0.01, params).box_pose
    np.testing.assert_allclose(world.box_pose, box, atol=5e-4)
    assert world.box_pose[0] > scene.box.start[0] + 0.04


def test_goal_error_and_wall_clearance(scenario):
    world = BoxWorld(scenario)
    error = world.goal_error()
    assert error.position_m == pytest.approx(math.dist(scenario.box.start[:2],
                                                       scenario.goal.pose[:2]))
    assert not error.reached
    assert 0.0 < world.wall_clearance() < 0.2
    world.box_pose = np.array(scenario.goal.pose, dtype=float)
    assert world.goal_error().reached


def test_cell_description_places_the_configured_table_and_tool():
    config = load_arm_config(ROBOT_CONFIG, 'right', table_xyz=(0.1, 0.0, -0.05),
                             table_yaw=0.2)
    config = replace(config, tool_xyz=(-0.15, 0.0, 0.0))
    text = cell_description(URDF.read_text(), config)
    robot = RobotKinematics.from_urdf_string(text, config)   # refuses disagreeing frames
    home = robot.home_positions
    poses = robot.fk(home, ['table', 'tool', 'RARM_JOINT5_Link'])
    np.testing.assert_allclose(poses['table'][:3, 3], (0.1, 0.0, -0.05), atol=1e-12)
    assert math.atan2(poses['table'][1, 0], poses['table'][0, 0]) == pytest.approx(0.2)
    offset = np.linalg.solve(poses['RARM_JOINT5_Link'], poses['tool'])[:3, 3]
    np.testing.assert_allclose(offset, (-0.15, 0.0, 0.0), atol=1e-12)
    assert 'length="0.15"' in text
    left = load_arm_config(ROBOT_CONFIG, 'left')
    text = cell_description(URDF.read_text(), left)
    assert '<parent link="LARM_JOINT5_Link" />' in text
    RobotKinematics.from_urdf_string(text, left)


def test_installed_urdf_is_the_shipped_one():
    assert installed_urdf_path().read_text() == URDF.read_text()


def test_cell_description_refuses_what_it_cannot_place():
    config = load_arm_config(ROBOT_CONFIG, 'right')
    with pytest.raises(InputError, match='not valid XML'):
        cell_description('<robot', config)
    with pytest.raises(InputError, match="no link 'RARM_JOINT5_Link'"):
        cell_description('<robot name="r"><link name="WAIST"/></robot>', config)


def test_a_trajectory_stamped_in_the_future_waits_for_its_start(kinematics, scenario):
    sim = NextageSimulation(kinematics, scenario, kinematics.home_positions)
    chest = kinematics.home_positions['CHEST_JOINT0']
    content = lists(names=('CHEST_JOINT0',), times=(0.5,), positions=((chest + 0.2,),))
    sim.accept(validate_arm_trajectory(content, ((),), ((),), 2.0, 1.0, arm_limits(kinematics)))
    steps = [sim.step(1.0 + index * 0.01, 0.01) for index in range(1, 100)]
    assert {step.trajectory_state for step in steps[:95]} == {'waiting'}
    assert all(step.positions[0] == chest for step in steps[:95])
    steps += [sim.step(2.0 + index * 0.01, 0.01) for index in range(1, 60)]
    assert steps[-1].trajectory_state == 'done'
    assert steps[-1].positions[0] == pytest.approx(chest + 0.2, abs=1e-9)


def test_cell_description_adds_the_frames_to_a_urdf_without_them():
    import importlib.metadata

    from shared_autonomy_planner.robot.arm_config import ArmConfig

    distribution = importlib.metadata.distribution('example-robot-data')
    urdf = next(distribution.locate_file(f) for f in distribution.files
                if str(f).endswith('ur_description/urdf/ur5_robot.urdf'))
    config = ArmConfig(tool_parent_frame='ee_link', ik_joints=('shoulder_pan_joint',),
                       root_frame='base_link', tool_xyz=(0.05, 0.0, 0.0),
                       table_xyz=(0.0, 0.0, -0.05))
    text = cell_description(urdf.read_text(), config)
    assert 'name="table_joint"' in text and 'name="tool_joint"' in text
    robot = RobotKinematics.from_urdf_string(text, config)
    table = robot.fk(dict.fromkeys(robot.joint_names, 0.0), ['table'])['table']
    np.testing.assert_allclose(table[:3, 3], (0.0, 0.0, -0.05), atol=1e-12)
