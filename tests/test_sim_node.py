"""nextage_sim through real DDS: description, joint states, tracking, refusals, the box."""

import math
from pathlib import Path
import signal
import subprocess

import numpy as np
import pytest
from ros_helpers import installed_executable, REPO_ROOT, spin_until
import yaml

from shared_autonomy_planner.problems.pushing.physics import push_step, PushParams
from shared_autonomy_planner.problems.pushing.scenario import (
    box_circle_distance,
    load_push_scenario,
)
from shared_autonomy_planner.robot.arm_config import load_arm_config
from shared_autonomy_planner.robot.kinematics import RobotKinematics

ROBOT_CONFIG = REPO_ROOT / 'config' / 'robot.yaml'
URDF = REPO_ROOT / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
WAIT_S = 60.0
PUSH_HEIGHT = 0.02
SMALL_SCENE = {
    'task': 'pushing', 'name': 'one_box',
    'box': {'size': [0.09, 0.09], 'height': 0.065, 'start': [0.45, 0.0, 0.0]},
    'pusher': {'radius': 0.008, 'start': [0.35, 0.0]},
    'friction': {'pusher_box': 0.3, 'box_table': 0.35},
    'goal': {'pose': [0.52, 0.0, 0.0]},
    'workspace': {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]},
    'obstacles': [{'center': [0.55, 0.15], 'radius': 0.01}],
}


@pytest.fixture(scope='module')
def kinematics():
    return RobotKinematics.from_urdf_file(URDF, load_arm_config(ROBOT_CONFIG, 'right'))


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / 'one_box.yaml'
    path.write_text(yaml.safe_dump(SMALL_SCENE))
    return path


class Harness:
    """The node under test and a probe node on the test's executor."""

    def __init__(self, context, executor, scene_file, extra_parameters=()):
        import rclpy
        from rclpy.parameter import Parameter

        from pusher_sim.nextage_sim_node import NextageSimNode

        parameters = [Parameter('scenario', value=str(scene_file)),
                      Parameter('robot_config', value=str(ROBOT_CONFIG)), *extra_parameters]
        self.executor = executor
        self.sim = NextageSimNode(context=context, parameter_overrides=parameters)
        self.probe = rclpy.create_node('sim_probe', context=context)
        executor.add_node(self.sim)
        executor.add_node(self.probe)
        self.received = {name: [] for name in ('joint_states', 'status', 'box', 'pusher',
                                               'markers', 'warnings', 'infos')}
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rcl_interfaces.msg import Log
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory
        from visualization_msgs.msg import MarkerArray

        self.probe.create_subscription(JointState, 'joint_states',
                                       self.received['joint_states'].append, 50)
        self.probe.create_subscription(DiagnosticArray, 'task/status',
                                       self.received['status'].append, 10)
        self.probe.create_subscription(PoseStamped, 'box/pose', self.received['box'].append, 50)
        self.probe.create_subscription(PoseStamped, 'pusher/pose',
                                       self.received['pusher'].append, 50)
        self.probe.create_subscription(MarkerArray, 'nextage_sim/markers',
                                       self.received['markers'].append, 10)
        self.probe.create_subscription(Log, 'rosout', self._on_log, 100)
        self.trajectories = self.probe.create_publisher(
            JointTrajectory, 'arm_controller/joint_trajectory', 10)

    def _on_log(self, message):
        if message.name == 'nextage_sim':
            kind = 'warnings' if message.level == 30 else 'infos'
            self.received[kind].append(message.msg)

    def spin_until(self, predicate, timeout_s=WAIT_S):
        return spin_until(self.executor, predicate, timeout_s)

    def wait_connected(self):
        assert self.spin_until(lambda: self.trajectories.get_subscription_count() > 0
                               and len(self.received['status']) > 0
                               and len(self.received['joint_states']) > 0)

    def status(self):
        message = self.received['status'][-1]
        return {pair.key: pair.value for pair in message.status[0].values}

    def positions(self):
        message = self.received['joint_states'][-1]
        return dict(zip(message.name, message.position, strict=True))

    def send(self, message):
        self.trajectories.publish(message)

    def run_to_done(self, message):
        accepted = int(self.status()['accepted_trajectories']) + 1
        self.send(message)
        assert self.spin_until(lambda: self.status()['accepted_trajectories'] == str(accepted)
                               and self.status()['trajectory_state'] == 'done'), \
            f'trajectory not finished: {self.received["warnings"][-1:]}'

    def close(self):
        self.sim.destroy_node()
        self.probe.destroy_node()


@pytest.fixture
def harness(ros_context, ros_executor, scene_file):
    harness = Harness(ros_context, ros_executor, scene_file)
    harness.wait_connected()
    try:
        yield harness
    finally:
        harness.close()


def trajectory_message(names, times, positions, velocities=None, stamp=None):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    message = JointTrajectory()
    message.joint_names = list(names)
    if stamp is not None:
        message.header.stamp.sec, message.header.stamp.nanosec = stamp
    for index, (time, row) in enumerate(zip(times, positions, strict=True)):
        point = JointTrajectoryPoint()
        point.positions = [float(value) for value in row]
        if velocities is not None:
            point.velocities = [float(value) for value in velocities[index]]
        nanoseconds = int(round(time * 1e9))
        point.time_from_start = Duration(sec=nanoseconds // 10 ** 9,
                                         nanosec=nanoseconds % 10 ** 9)
        message.points.append(point)
    return message


def tool_path_message(kinematics, start, corners_xyz, speed=0.05, lead_s=1.5):
    """A trajectory of the IK joints whose tool tip runs along the corners (table frame)."""
    corners = np.asarray(corners_xyz, dtype=float)
    points = [corners[0]]
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        count = max(1, int(math.ceil(np.linalg.norm(b - a) / 0.004)))
        points += [a + (b - a) * (i / count) for i in range(1, count + 1)]
    points = np.array(points)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    times = lead_s + np.concatenate([[0.0], np.cumsum(steps) / speed])
    solution = kinematics.solve_tool_path(points[:, :2], times, start, heights=points[:, 2])
    return trajectory_message(solution.joint_names, times, solution.positions), solution


def test_description_and_joint_states_flow(harness, ros_context, kinematics):
    import rclpy
    from std_msgs.msg import String

    from shared_autonomy_planner.nodes.messages import LATCHED_QOS as DESCRIPTION_QOS

    late = rclpy.create_node('late_joiner', context=ros_context)
    harness.executor.add_node(late)
    descriptions = []
    late.create_subscription(String, 'robot_description', descriptions.append, DESCRIPTION_QOS)
    try:
        assert harness.spin_until(lambda: descriptions)
    finally:
        late.destroy_node()
    published = RobotKinematics.from_urdf_string(descriptions[0].data, kinematics.config)
    assert published.joint_names == kinematics.joint_names
    assert harness.spin_until(lambda: len(harness.received['joint_states']) >= 20)
    states = harness.received['joint_states']
    assert list(states[-1].name) == list(kinematics.joint_names)
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states]
    assert all(b > a for a, b in zip(stamps[:-1], stamps[1:], strict=True))
    for name, value in harness.positions().items():
        assert value == pytest.approx(kinematics.home_positions[name], abs=1e-12)
    tool = harness.received['pusher'][-1]
    assert tool.header.frame_id == 'table'
    home_tool = kinematics.tool_in_table(kinematics.home_positions)
    assert tool.pose.position.z == pytest.approx(home_tool[2, 3], abs=1e-9)
    # Tool pointing down: the quaternion turns +z onto -z.
    q = tool.pose.orientation
    assert 1.0 - 2.0 * (q.x ** 2 + q.y ** 2) == pytest.approx(-1.0, abs=1e-4)
    assert harness.spin_until(lambda: harness.received['markers'])
    namespaces = {marker.ns for marker in harness.received['markers'][-1].markers}
    assert namespaces == {'table', 'box', 'goal', 'walls', 'tool'}
    status = harness.status()
    assert status['trajectory_state'] == 'idle'
    assert float(status['goal_position_error_m']) == pytest.approx(0.07)
    assert status['in_contact'] == 'false'


def test_trajectory_is_tracked_to_its_final_positions(harness, kinematics):
    start = dict(kinematics.home_positions)
    message, solution = tool_path_message(
        kinematics, start, [(0.45, -0.02, 0.12), (0.40, -0.12, 0.10), (0.50, -0.12, 0.10)],
        speed=0.1)
    harness.run_to_done(message)
    final = harness.positions()
    for name, value in zip(solution.joint_names, solution.positions[-1], strict=True):
        assert final[name] == pytest.approx(value, abs=1e-6)
    assert final['LARM_JOINT1'] == pytest.approx(start['LARM_JOINT1'], abs=1e-12)
    assert harness.spin_until(lambda: harness.received['pusher'][-1].pose.position.x
                              == pytest.approx(0.50, abs=1e-5))
    tip = harness.received['pusher'][-1].pose.position
    assert (tip.x, tip.y, tip.z) == pytest.approx((0.50, -0.12, 0.10), abs=1e-5)
    assert harness.status()['trajectory_progress'] == '1'


def invalid_trajectories(kinematics):
    """(message, what the warning says) for every kind the simulator refuses."""
    home = kinematics.home_positions
    names = ['CHEST_JOINT0', 'RARM_JOINT0']
    ok = [[home['CHEST_JOINT0'] + 0.1, home['RARM_JOINT0']]]
    with_effort = trajectory_message(names, [1.0], ok)
    with_effort.points[0].effort = [1.0, 1.0]
    return [
        (with_effort, 'effort values'),
        (trajectory_message(['CHEST_JOINT0', 'ELBOW'], [1.0], ok), 'unknown joints: ELBOW'),
        (trajectory_message(['CHEST_JOINT0', 'CHEST_JOINT0'], [1.0], ok),
         'repeats joint names: CHEST_JOINT0'),
        (trajectory_message([], [1.0], [[]]), 'no joint names'),
        (trajectory_message(names, [], []), 'has 0 points'),
        (trajectory_message(names, [1.0], [[0.1]]), 'point 0 has 1 positions for 2 joints'),
        (trajectory_message(names, [1.0], [[math.nan, 0.0]]), 'NaN or infinite'),
        (trajectory_message(names, [1.0, 2.0], ok * 2, velocities=[[math.inf, 0], [0, 0]]),
         'NaN or infinite'),
        (trajectory_message(names, [1.0, 1.0], ok * 2), 'not strictly increasing'),
        (trajectory_message(names, [1.0], ok, velocities=[[0.2, 0.0]]),
         'last point is not at rest'),
        (trajectory_message(names, [1.0], [[3.0, 0.0]]),
         'joint CHEST_JOINT0 at 3.0000 rad is outside its limits'),
        (trajectory_message(names, [1.0], ok, stamp=(5, 0)), 'before now'),
    ]


def test_each_invalid_trajectory_is_refused_while_joint_states_keep_flowing(harness,
                                                                           kinematics):
    cases = invalid_trajectories(kinematics)
    home = dict(kinematics.home_positions)
    for index, (message, reason) in enumerate(cases, start=1):
        warnings = len(harness.received['warnings'])
        harness.send(message)
        assert harness.spin_until(lambda w=warnings: len(harness.received['warnings']) > w), \
            f'no warning for {reason!r}'
        warning = harness.received['warnings'][-1]
        assert warning.startswith('rejected trajectory: ') and reason in warning, warning
        assert '\n' not in warning
        flowing = len(harness.received['joint_states'])
        assert harness.spin_until(lambda f=flowing: len(harness.received['joint_states'])
                                  >= f + 5)
        assert harness.positions() == pytest.approx(home, abs=1e-12)
        assert harness.spin_until(
            lambda i=index: harness.status()['rejected_trajectories'] == str(i))
    assert harness.status()['trajectory_state'] == 'idle'


def test_new_trajectory_replaces_the_current_one_and_clamping_is_reported(harness,
                                                                         kinematics):
    chest = kinematics.home_positions['CHEST_JOINT0']
    harness.send(trajectory_message(['CHEST_JOINT0'], [10.0], [[chest + 1.0]]))
    assert harness.spin_until(lambda: harness.positions()['CHEST_JOINT0'] > chest + 0.01
                              and harness.status()['trajectory_state'] == 'tracking')
    # Far too fast for the chest's 1.92 rad/s: tracked at the limit, and said so.
    harness.run_to_done(trajectory_message(['CHEST_JOINT0'], [0.05], [[chest - 0.5]]))
    assert any('replacing the current trajectory' in info for info in harness.received['infos'])
    assert harness.positions()['CHEST_JOINT0'] == pytest.approx(chest - 0.5, abs=1e-9)
    assert any('CHEST_JOINT0 to move faster than the velocity limit' in warning
               for warning in harness.received['warnings'])
    assert harness.status()['velocity_clamped'] == 'true'
    speeds = [abs(m.velocity[0]) for m in harness.received['joint_states']]
    assert max(speeds) <= kinematics.velocity_limits['CHEST_JOINT0'] * (1 + 1e-6)


def stamp_of(message):
    return (message.header.stamp.sec, message.header.stamp.nanosec)


def box_xy_yaw(message):
    q = message.pose.orientation
    return (message.pose.position.x, message.pose.position.y,
            2.0 * math.atan2(q.z, q.w))


def test_box_moves_only_when_the_tool_touches_it_as_the_model_says(harness, kinematics,
                                                                  scene_file):
    scenario = load_push_scenario(scene_file)
    start = np.array(scenario.box.start)
    home = dict(kinematics.home_positions)
    # Down beside the box, along it, and up again: never touching.
    beside, solution = tool_path_message(kinematics, home, [
        (0.36, -0.07, 0.10), (0.36, -0.07, PUSH_HEIGHT), (0.54, -0.07, PUSH_HEIGHT),
        (0.54, -0.07, 0.10), (0.36, 0.02, 0.10)], speed=0.1)
    harness.run_to_done(beside)
    poses = [box_xy_yaw(m) for m in harness.received['box']]
    assert poses and all(pose == tuple(start) for pose in poses)
    assert all(float(m.pose.position.z) >= PUSH_HEIGHT - 1e-4
               for m in harness.received['pusher'])
    # Down behind the -x face at y = +0.02, push along +x, then lift off.
    after_beside = dict(home, **dict(zip(solution.joint_names, solution.positions[-1],
                                         strict=True)))
    first_box = len(harness.received['box'])
    first_tool = len(harness.received['pusher'])
    push, _ = tool_path_message(kinematics, after_beside, [
        (0.36, 0.02, 0.10), (0.36, 0.02, PUSH_HEIGHT), (0.44, 0.02, PUSH_HEIGHT),
        (0.44, 0.02, 0.10)], speed=0.05)
    harness.run_to_done(push)
    boxes = [box_xy_yaw(m) for m in harness.received['box'][first_box:]]
    stamps = [stamp_of(m) for m in harness.received['box'][first_box:]]
    tools = {stamp_of(m): (m.pose.position.x, m.pose.position.y)
             for m in harness.received['pusher'][first_tool:]}
    moved = np.array(boxes[-1]) - start
    params = PushParams.from_scenario(scenario)
    touching = (start[0] - params.half_size[0] - params.pusher_radius, 0.02)
    model = push_step(start, touching, (0.05, 0.0), 0.01, params)
    assert model.in_contact and model.face == 2
    # The model pushes +x and turns the box clockwise; so does the simulator.
    assert moved[0] > 0.02
    assert np.sign(moved[2]) == np.sign(model.box_twist[2]) == -1.0
    assert abs(moved[1]) < moved[0]
    # Before the tool reached the face the box had not moved at all; it started to move
    # in the step in which the tool touched it.
    first_motion = next(i for i, pose in enumerate(boxes) if pose != tuple(start))
    assert first_motion > 0
    gaps = [box_circle_distance(start, params.half_size, tools[stamp]) - params.pusher_radius
            for stamp in stamps[:first_motion + 1] if stamp in tools]
    assert len(gaps) > first_motion // 2
    assert min(gaps[:-1]) > 0.0
    assert gaps[-1] <= params.contact_tolerance
    final = boxes[-1]
    assert all(pose == final for pose in boxes[-20:])   # still once the tool lifted
    status = harness.status()
    assert float(status['box_x']) == pytest.approx(final[0], abs=1e-6)
    assert status['in_contact'] == 'false'


def run_executable(arguments, env, cwd=REPO_ROOT):
    executable = installed_executable('pusher_sim', 'nextage_sim')
    return subprocess.Popen([str(executable), *arguments], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize('stop', [signal.SIGINT, signal.SIGTERM])
def test_executable_with_the_params_file_runs_and_stops_cleanly(ros_context, ros_executor,
                                                                child_env, stop):
    import rclpy
    from sensor_msgs.msg import JointState

    child = run_executable(['--ros-args', '--params-file', 'config/nextage_sim.yaml'],
                           child_env)
    node = rclpy.create_node('sim_listener', context=ros_context)
    ros_executor.add_node(node)
    states = []
    node.create_subscription(JointState, 'joint_states', states.append, 10)
    try:
        assert spin_until(ros_executor, lambda: len(states) >= 5 or child.poll() is not None,
                          WAIT_S)
        assert len(states) >= 5, child.communicate(timeout=10)
    finally:
        node.destroy_node()
        child.send_signal(stop)
        try:
            _, errors = child.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            child.kill()
            _, errors = child.communicate()
    assert child.returncode == 0, errors
    assert 'Traceback' not in errors


@pytest.mark.parametrize(('arguments', 'message'), [
    (['-p', 'scenario:=config/scenarios/missing.yaml'], 'missing.yaml: no such file'),
    (['-p', 'arm:=middle'], "no arm 'middle'"),
    (['-p', 'rate:=0.0'], 'rate must be a positive number'),
    (['-p', 'rate:=100'], 'rate must be of type float like its default 100.0'),
])
def test_bad_parameters_exit_2_with_one_line(child_env, arguments, message):
    child = run_executable(['--ros-args', '--params-file', 'config/nextage_sim.yaml',
                            *arguments], child_env)
    _, errors = child.communicate(timeout=WAIT_S)
    assert child.returncode == 2, errors
    assert message in errors
    assert len(errors.strip().splitlines()) == 1, errors


def test_default_scenario_is_resolved_from_the_current_directory(child_env, tmp_path):
    child = run_executable(['--ros-args', '-p', f'robot_config:={ROBOT_CONFIG}'], child_env,
                           cwd=tmp_path)
    _, errors = child.communicate(timeout=WAIT_S)
    assert child.returncode == 2
    assert 'config/scenarios/fig4_channel.yaml: no such file' in errors
    assert Path(REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml').is_file()
