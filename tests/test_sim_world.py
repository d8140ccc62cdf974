"""The simulated world without ROS: the world file, perception's view, kicks, reset, MuJoCo."""

from pathlib import Path

import numpy as np
import pytest

from pusher_sim.box_world import BoxWorld
from pusher_sim.execution import cell_kinematics
from pusher_sim.mujoco_world import MujocoBoxWorld, MujocoSettings
from pusher_sim.simulation import NextageSimulation
from pusher_sim.world import Disturbance, load_world, PoseSensor, World, world_from_mapping
from pusher_sim.world_grid import robustness_worlds
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.physics import push_step, PushParams
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.trajectories import ContactMode

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
ROBOT_CONFIG = REPO / 'config' / 'robot.yaml'
ISSUE_EXAMPLE = """
friction: {pusher_box: 0.15, box_table: 0.35}
box: {size: [0.10, 0.10], start: [0.39, 0.07, 0.0], mass: 1.2, com_offset: [0.01, 0.0]}
pose_noise: {position_m: 0.001, yaw_rad: 0.01}
pose_delay_s: 0.03
disturbances:
  - {t: 4.0, dx: 0.01, dy: -0.005, dyaw: 0.05}
seed: 7
"""


@pytest.fixture(scope='module')
def scenario():
    return load_push_scenario(SCENARIO)


def test_the_issue_example_world_file_reads_and_changes_only_the_physics(tmp_path,
                                                                         scenario):
    path = tmp_path / 'world.yaml'
    path.write_text(ISSUE_EXAMPLE)
    world = load_world(path)
    assert world.pusher_box_friction == 0.15 and world.box_table_friction == 0.35
    assert world.box_size == (0.10, 0.10) and world.box_start == (0.39, 0.07, 0.0)
    assert world.box_mass == 1.2 and world.com_offset == (0.01, 0.0)
    assert (world.position_noise_m, world.yaw_noise_rad, world.pose_delay_s) == \
        (0.001, 0.01, 0.03)
    assert world.disturbances == (Disturbance(t=4.0, dx=0.01, dy=-0.005, dyaw=0.05),)
    assert world.seed == 7
    physical = world.scenario_for(scenario)
    assert physical.friction.pusher_box == 0.15 and physical.box.size == (0.10, 0.10)
    assert physical.box.start == (0.39, 0.07, 0.0) and physical.box.mass == 1.2
    assert physical.goal == scenario.goal and physical.obstacles == scenario.obstacles
    assert 'pusher_box friction 0.15' in world.describe()


def test_an_empty_world_file_is_the_scenario(tmp_path, scenario):
    path = tmp_path / 'empty.yaml'
    path.write_text('')
    world = load_world(path)
    assert world == World()
    assert world.scenario_for(scenario) == scenario
    assert world.describe() == ''


@pytest.mark.parametrize(('text', 'message'), [
    ('frictions: {pusher_box: 0.1}', "unknown key 'frictions'"),
    ('friction: {pusher: 0.1}', 'unknown key friction.pusher'),
    ('friction: {pusher_box: -0.1}', 'friction.pusher_box: expected a non-negative number'),
    ('friction: {pusher_box: fast}', 'friction.pusher_box: expected a non-negative number'),
    ('friction: 0.3', 'friction must be a mapping'),
    ('box: {size: [0.1]}', 'box.size must be two positive lengths'),
    ('box: {size: [0.1, 0.0]}', 'box.size must be two positive lengths'),
    ('box: {start: [0.4, 0.1]}', 'box.start must be [x, y, yaw]'),
    ('box: {mass: 0}', 'box.mass must be positive'),
    ('box: {size: [0.1, 0.1], com_offset: [0.06, 0.0]}', 'box.com_offset [0.06, 0.0] is not'),
    ('box: {com_offset: [0.01]}', 'box.com_offset must be [x, y]'),
    ('pose_noise: {position_m: .nan}', 'pose_noise.position_m: expected a non-negative'),
    ('pose_delay_s: -1', 'pose_delay_s must be a number of seconds'),
    ('pose_delay_s: [1]', 'pose_delay_s must be a number of seconds'),
    ('seed: 1.5', 'seed must be a non-negative integer'),
    ('disturbances: {t: 1}', 'disturbances must be a list'),
    ('disturbances: [{dx: 0.01}]', 'disturbances[0]: t (s after the first accepted'),
    ('disturbances: [{t: 1, dz: 0.01}]', "disturbances[0]: unknown key 'dz'"),
    ('disturbances: [{t: -1}]', 'disturbances[0].t: expected a non-negative time'),
    ('disturbances: [{t: 1, dx: .inf}]', 'disturbances[0].dx: expected a finite number'),
    ('[1, 2]', 'expected a mapping at the top level'),
    ('friction: {pusher_box: [', 'not valid YAML at line'),
])
def test_a_bad_world_file_is_refused_with_one_line(tmp_path, text, message):
    path = tmp_path / 'world.yaml'
    path.write_text(text)
    with pytest.raises(InputError) as error:
        load_world(path)
    assert message in str(error.value)
    assert str(error.value).startswith(str(path))
    assert '\n' not in str(error.value)


def test_a_missing_world_file_and_an_offset_outside_the_scenario_box(tmp_path, scenario):
    with pytest.raises(InputError, match='no such world file'):
        load_world(tmp_path / 'missing.yaml')
    with pytest.raises(InputError, match='is not inside the box'):
        world_from_mapping({'box': {'com_offset': [0.05, 0.0]}}).scenario_for(scenario)


def test_the_sensor_reports_the_pose_of_delay_ago_with_the_configured_noise():
    quiet = PoseSensor(World(pose_delay_s=0.05))
    for tick in range(20):
        quiet.record(tick * 0.01, (tick * 0.001, 0.0, 0.0))
    np.testing.assert_allclose(quiet.measure(0.19), (0.014, 0.0, 0.0), atol=1e-12)
    noisy = PoseSensor(World(position_noise_m=0.002, yaw_noise_rad=0.02, seed=3))
    samples = []
    for tick in range(4000):
        noisy.record(tick * 0.01, (0.4, 0.1, 0.2))
        samples.append(noisy.measure(tick * 0.01))
    spread = np.std(np.array(samples), axis=0)
    np.testing.assert_allclose(spread, (0.002, 0.002, 0.02), rtol=0.1)
    np.testing.assert_allclose(np.mean(samples, axis=0), (0.4, 0.1, 0.2), atol=2e-3)


@pytest.fixture(scope='module')
def kinematics():
    return cell_kinematics(ROBOT_CONFIG)


@pytest.mark.parametrize('physics', ['model', 'mujoco'])
def test_kicks_come_at_their_time_after_the_first_trajectory_and_reset_restores(
        kinematics, scenario, physics):
    from pusher_sim.arm_trajectory import ArmTrajectory
    world = World(box_start=(0.40, 0.05, 0.1),
                  disturbances=(Disturbance(t=0.5, dx=0.01, dy=-0.02, dyaw=0.05),))
    simulation = NextageSimulation(kinematics, scenario, kinematics.home_positions,
                                   world=world, physics=physics)
    names = tuple(kinematics.joint_names[:1])
    home = simulation.positions[:1]
    hold = ArmTrajectory(joint_names=names, start_time=1.0, times=np.array([2.0]),
                         positions=home[None, :], velocities=None)
    for tick in range(1, 51):          # no trajectory yet: no clock, no kick
        step = simulation.step(tick * 0.01, 0.01)
        assert not step.disturbances
    simulation.accept(hold, now_s=0.5)
    kicked_at = None
    for tick in range(51, 151):
        step = simulation.step(tick * 0.01, 0.01)
        if step.disturbances:
            kicked_at = tick * 0.01
    assert kicked_at == pytest.approx(1.0)
    np.testing.assert_allclose(simulation.box.box_pose, (0.41, 0.03, 0.15), atol=1e-4)
    message = simulation.reset()
    assert 'box back at its start (0.400, 0.050, 0.100)' in message
    assert 'disturbance clock restarted' in message
    assert simulation.trajectory is None
    np.testing.assert_allclose(simulation.box.box_pose, (0.40, 0.05, 0.1), atol=1e-4)


def test_the_grid_differs_from_the_scenario_one_way_at_a_time(scenario):
    grid = robustness_worlds(scenario)
    names = [item.name for item in grid]
    assert names[0] == 'nominal' and len(set(names)) == len(names)
    assert {'friction_x0.5', 'friction_x0.75', 'friction_x1.5', 'start_0.5cm', 'start_1cm',
            'start_1.5cm', 'start_yaw_0.05', 'start_yaw_0.1', 'size_x0.9', 'size_x1.1',
            'com_1cm', 'pose_noise', 'kicks'} <= set(names)
    by_name = {item.name: item.world for item in grid}
    assert by_name['friction_x0.5'].scenario_for(scenario).friction.pusher_box == \
        pytest.approx(0.5 * scenario.friction.pusher_box)
    assert len(by_name['kicks'].disturbances) == 2


def push_along(world, start_xy, velocity, seconds, dt=0.01, height=0.02):
    """Drive the tool in a straight line; the box pose after each step."""
    poses = []
    for tick in range(int(round(seconds / dt)) + 1):
        xy = np.asarray(start_xy) + np.asarray(velocity) * tick * dt
        step = world.step((xy[0], xy[1], height), dt)
        poses.append(step.box_pose)
    return np.array(poses), step


def test_mujoco_centred_push_at_constant_speed_moves_the_box_straight(scenario):
    world = MujocoBoxWorld(scenario)
    x, y, _ = scenario.box.start
    behind = y + scenario.box.size[1] / 2 + scenario.pusher.radius + 0.005
    poses, step = push_along(world, (x, behind), (0.0, -0.05), 3.0)
    moved = poses[-1] - poses[0]
    assert moved[1] < -0.10                       # pushed along -y most of the tool's way
    assert abs(moved[0]) < 0.002 and abs(moved[2]) < 0.01
    assert step.in_contact and step.face == 1 and step.mode == ContactMode.STICK
    assert world.problems == 0


@pytest.mark.parametrize('offset', [0.02, -0.02])
def test_mujoco_off_centre_push_turns_the_box_as_the_quasi_static_model_says(scenario,
                                                                            offset):
    x, y, _ = scenario.box.start
    behind = y + scenario.box.size[1] / 2 + scenario.pusher.radius + 0.005
    mujoco_poses, _ = push_along(MujocoBoxWorld(scenario), (x + offset, behind),
                                 (0.0, -0.05), 1.0)
    model_poses, _ = push_along(BoxWorld(scenario), (x + offset, behind), (0.0, -0.05), 1.0)
    turn_mujoco = mujoco_poses[-1, 2] - mujoco_poses[0, 2]
    turn_model = model_poses[-1, 2] - model_poses[0, 2]
    assert np.sign(turn_mujoco) == np.sign(turn_model) != 0
    assert 0.3 < turn_mujoco / turn_model < 3.0   # same order of magnitude


@pytest.mark.parametrize('quarter_turns', [0, 1, 2, 3])
def test_mujoco_pushes_a_sticking_contact_near_the_cone_edge_as_the_model(scenario,
                                                                        quarter_turns):
    # the first push of the fig4_a C4 plan (decision 0036): the tool 11.5 mm off the +y
    # face's centre moving along -y with a +x share; sticking needs 0.263 of the friction
    # coefficient's 0.3 (the model's ellipsoidal limit surface and a rigid box on the
    # cell's 16 feet agree). Turned by quarter turns about the box, so that both layouts
    # of MuJoCo's contact frame (first tangent horizontal on the x faces, vertical on the
    # y faces) are covered
    x, y, _ = scenario.box.start
    angle = quarter_turns * np.pi / 2
    turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    contact = turn @ (-0.0115, scenario.box.size[1] / 2 + scenario.pusher.radius + 0.0002)
    velocity = turn @ (0.0125, -0.0433)
    start = np.array((x, y)) + contact
    model_poses, _ = push_along(BoxWorld(scenario), start, velocity, 1.0)
    planar = MujocoBoxWorld(scenario)
    mujoco_poses, step = push_along(planar, start, velocity, 1.0)
    model_move, mujoco_move = model_poses[-1] - model_poses[0], mujoco_poses[-1] - \
        mujoco_poses[0]
    assert model_move[2] < -0.02                  # the model turns it clockwise
    assert mujoco_move[2] == pytest.approx(model_move[2], rel=0.3)
    np.testing.assert_allclose(mujoco_move[:2], model_move[:2], atol=0.001)
    assert step.in_contact and planar.problems == 0
    # with the friction spread over both tangents (the cell before 0036) the box's
    # vertical jitter takes the friction: the tool slides and the box turns the other way
    isotropic = MujocoBoxWorld(scenario, settings=MujocoSettings(planar_tool_friction=False))
    isotropic_poses, _ = push_along(isotropic, start, velocity, 1.0)
    assert isotropic_poses[-1, 2] - isotropic_poses[0, 2] > 0.02


def test_model_box_world_is_push_step_of_the_world_scenario(scenario):
    world = World(pusher_box_friction=0.1, box_size=(0.1, 0.08))
    physical = world.scenario_for(scenario)
    box = BoxWorld(physical)
    assert box.params == PushParams.from_scenario(physical)
    x, y, _ = physical.box.start
    start = (x + 0.01, y + 0.04 + physical.pusher.radius)
    box.step((*start, 0.02), 0.0)
    box.step((start[0], start[1] - 0.001, 0.02), 0.01)
    direct = np.array(physical.box.start, dtype=float)
    for index in range(5):
        pusher = np.array(start) + np.array((0.0, -0.1)) * (index * 0.002)
        direct = push_step(direct, pusher, (0.0, -0.1), 0.002, box.params).box_pose
    np.testing.assert_allclose(box.box_pose, direct, atol=1e-12)


def test_an_unstable_mujoco_step_holds_the_last_valid_state(scenario):
    world = MujocoBoxWorld(scenario)
    x, y, _ = scenario.box.start
    far = (x, y + 0.2, 0.02)
    world.step(far, 0.0)
    before = world.step(far, 0.01).box_pose
    step = world.step((x, y, 0.02), 0.01)     # the tool jumps into the middle of the box
    assert 'penetrates' in step.physics_problem
    np.testing.assert_allclose(step.box_pose, before, atol=1e-9)
    assert world.problems == 1
    assert np.all(np.isfinite(world.data.qpos))


def test_every_grid_world_survives_a_round_trip_through_its_world_file(tmp_path, scenario):
    import yaml

    from pusher_sim.world import world_document

    for item in robustness_worlds(scenario):
        path = tmp_path / f'{item.name}.yaml'
        path.write_text(yaml.safe_dump(world_document(item.world)))
        assert load_world(path) == item.world, item.name


ONE_BOX = {
    'task': 'pushing', 'name': 'one_box',
    'box': {'size': [0.09, 0.09], 'height': 0.065, 'start': [0.45, 0.0, 0.0]},
    'pusher': {'radius': 0.008, 'start': [0.35, 0.0]},
    'friction': {'pusher_box': 0.3, 'box_table': 0.35},
    'goal': {'pose': [0.51, 0.0, 0.0], 'tolerance': {'position': 0.01, 'yaw': 0.1}},
    'workspace': {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]},
    'obstacles': [],
}


def straight_push_motion(kinematics, height=0.02):
    """Down behind the -x face, 9 cm along +x at 5 cm/s, up: an ArmMotion-shaped record."""
    from types import SimpleNamespace

    corners = np.array([(0.37, 0.0, 0.10), (0.37, 0.0, height), (0.46, 0.0, height),
                        (0.46, 0.0, 0.10)])
    points = [corners[0]]
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        count = int(np.ceil(np.linalg.norm(b - a) / 0.004))
        points += [a + (b - a) * (i / count) for i in range(1, count + 1)]
    points = np.array(points)
    times = 1.0 + np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0),
                                                                  axis=1)) / 0.05])
    path = kinematics.solve_tool_path(points[:, :2], times, dict(kinematics.home_positions),
                                      heights=points[:, 2])
    return SimpleNamespace(joint_names=path.joint_names, times=times,
                           positions=path.positions, velocities=None)


@pytest.mark.parametrize('physics', ['model', 'mujoco'])
def test_the_ros_free_loop_executes_a_push_in_a_world(kinematics, physics):
    from pusher_sim.execution import execute_arm_motion

    scenario = load_push_scenario(ONE_BOX)
    motion = straight_push_motion(kinematics)
    nominal = execute_arm_motion(kinematics, scenario, motion, physics=physics)
    assert nominal.reached and nominal.contact_steps > 50 and nominal.physics_problems == 0
    assert nominal.final_box[0] > 0.50
    world = World(disturbances=(Disturbance(t=6.0, dy=0.03),), position_noise_m=0.002,
                  seed=4)
    kicked = execute_arm_motion(kinematics, scenario, motion, world=world, physics=physics,
                                record=True)
    assert kicked.disturbances == 1 and not kicked.reached
    assert kicked.final_box[1] == pytest.approx(0.03, abs=0.005)
    noise = kicked.measured_poses[:, :2] - kicked.box_poses[:, :2]
    assert np.std(noise) == pytest.approx(0.002, rel=0.15)


def test_the_loop_controller_can_replace_the_trajectory(kinematics):
    from pusher_sim.arm_trajectory import ArmTrajectory
    from pusher_sim.execution import execute_arm_motion

    scenario = load_push_scenario(ONE_BOX)
    motion = straight_push_motion(kinematics)

    def stop_at_one_second(now_s, step, simulation):
        if now_s == pytest.approx(1.0):
            current = simulation.positions[kinematics.joint_indices(motion.joint_names)]
            return ArmTrajectory(joint_names=tuple(motion.joint_names), start_time=now_s,
                                 times=np.array([0.5]), positions=current[None, :],
                                 velocities=None)
        return None

    result = execute_arm_motion(kinematics, scenario, motion, controller=stop_at_one_second)
    assert result.contact_steps == 0
    np.testing.assert_allclose(result.final_box, scenario.box.start, atol=1e-12)
