"""The planner node through real DDS: a demonstration in, plan, arm trajectory and status out.

The demonstration comes from the shipped fig4 session through the core heuristic model;
the robot description is the project's URDF text on /robot_description, as nextage_sim
publishes it. C4 is the fast condition.
"""

from dataclasses import replace

import numpy as np
import pytest
from ros_helpers import REPO_ROOT, spin_until
import yaml

from shared_autonomy_planner.trajectories import PushTrajectory, VIRTUAL_JOINT_NAMES

SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO_ROOT / 'data' / 'sessions' / 'fig4_a'
ROBOT_CONFIG = REPO_ROOT / 'config' / 'robot.yaml'
URDF = REPO_ROOT / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
STATUS_KEYS = {'condition', 'solver', 'success', 'iterations', 'solve_time_s', 'cost',
               'failure_reason', 'demonstration_stamp'}


def parameters(**values):
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in values.items()]


@pytest.fixture(scope='module')
def session_demonstration():
    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    scenario = load_push_scenario(SCENARIO)
    return demonstration_from_joy_samples(read_joy_samples(SESSION), scenario)


class PlannerHarness:
    """The planner node and a probe node that talks to it, on one executor."""

    def __init__(self, context, **overrides):
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.msg import Log
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        from shared_autonomy_planner.nodes.messages import EVENT_QOS, LATCHED_QOS
        from shared_autonomy_planner.nodes.planner_node import PlannerNode

        values = {'scenario': str(SCENARIO), 'condition': 'C4',
                  'robot_config': str(ROBOT_CONFIG), 'status_period_s': 0.2, **overrides}
        self.executor = MultiThreadedExecutor(num_threads=2, context=context)
        self.planner = PlannerNode(context=context, parameter_overrides=parameters(**values))
        self.probe = rclpy.create_node('planner_probe', context=context)
        for node in (self.planner, self.probe):
            self.executor.add_node(node)
        self.plans, self.arm, self.statuses, self.logs = [], [], [], []
        self.probe.create_subscription(JointTrajectory, '/planner/plan', self.plans.append,
                                       EVENT_QOS)
        self.probe.create_subscription(JointTrajectory, '/arm_controller/joint_trajectory',
                                       self.arm.append, 10)
        self.probe.create_subscription(DiagnosticArray, '/planner/status',
                                       self.statuses.append, 50)
        self.probe.create_subscription(Log, '/rosout', self.logs.append, 100)
        self.demonstration = self.probe.create_publisher(
            JointTrajectory, '/heuristic/demonstration', 10)
        self.description = self.probe.create_publisher(String, '/robot_description',
                                                       LATCHED_QOS)

    def spin_until(self, predicate, timeout_s=60.0):
        return spin_until(self.executor, predicate, timeout_s)

    def connected(self):
        return self.spin_until(lambda: self.demonstration.get_subscription_count() > 0)

    def publish_urdf(self, text=None):
        from std_msgs.msg import String

        self.description.publish(String(data=URDF.read_text() if text is None else text))

    def publish_demonstration(self, lists, stamp_s=0.0):
        from rclpy.time import Time

        from shared_autonomy_planner.nodes.messages import joint_trajectory_message

        stamp = Time(nanoseconds=round(stamp_s * 1e9)).to_msg()
        self.demonstration.publish(joint_trajectory_message(lists, stamp=stamp))

    def stages(self):
        from shared_autonomy_planner.nodes.messages import diagnostic_values

        return [diagnostic_values(array.status[0]) for array in self.statuses]

    def last_final_status(self):
        finals = [values for values in self.stages() if values['stage'] in ('done', 'failed')]
        return finals[-1] if finals else None

    def warnings(self):
        from rcl_interfaces.msg import Log

        return [entry.msg for entry in self.logs
                if entry.name == 'planner' and entry.level == Log.WARN]

    def close(self):
        self.probe.destroy_node()
        self.planner.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)


def durations(trajectory):
    return np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                     for p in trajectory.points])


def test_planner_keeps_serving_while_solving_then_publishes_plan_and_arm_trajectory(
        ros_context, session_demonstration):
    from shared_autonomy_planner.nodes.messages import joint_trajectory_lists
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
    from shared_autonomy_planner.push_execution import kinematics_for_arm
    from shared_autonomy_planner.robot.arm_config import load_arm_config

    harness = PlannerHarness(ros_context)
    try:
        assert harness.connected()
        harness.publish_demonstration(session_demonstration.to_joint_trajectory(),
                                      stamp_s=1234.5)
        # The plan comes first; the arm trajectory needs /robot_description, which is only
        # published now. Its callback runs while the worker waits: the executor is free.
        assert harness.spin_until(lambda: harness.plans)
        assert harness.arm == []
        harness.publish_urdf()
        assert harness.spin_until(lambda: harness.last_final_status() is not None)
        status = harness.last_final_status()
        assert status['stage'] == 'done', status
        assert STATUS_KEYS <= set(status)
        assert status['condition'] == 'C4' and status['solver'] == 'ipopt'
        # Every status of this solve names the demonstration it is about.
        assert status['demonstration_stamp'] == '1234.500000000'
        assert {values['demonstration_stamp'] for values in harness.stages()
                if values['stage'] != 'ready'} == {'1234.500000000'}
        assert status['success'] == 'true' and status['failure_reason'] == ''
        assert int(status['iterations']) > 0 and float(status['solve_time_s']) > 0.0
        assert np.isfinite(float(status['cost']))
        assert 'solving' in [values['stage'] for values in harness.stages()]
        assert harness.spin_until(lambda: harness.arm)
    finally:
        harness.close()

    plan = PushTrajectory.from_joint_trajectory(joint_trajectory_lists(harness.plans[0]))
    assert list(harness.plans[0].joint_names) == list(VIRTUAL_JOINT_NAMES)
    scenario = load_push_scenario(SCENARIO)
    goal = np.array(scenario.goal.pose)
    assert np.linalg.norm(plan.box_pose[-1, :2] - goal[:2]) <= scenario.goal.position_tolerance
    assert plan.contact_phases(), 'a plan that never touches the box'

    arm = harness.arm[0]
    config = load_arm_config(ROBOT_CONFIG, 'right')
    kinematics = kinematics_for_arm(URDF.read_text(), config)
    assert tuple(arm.joint_names) == config.ik_joints
    times = durations(arm)
    assert times[0] > 0.0 and np.all(np.diff(times) > 0.0)
    positions = np.array([point.positions for point in arm.points])
    velocities = np.array([point.velocities for point in arm.points])
    for column, name in enumerate(arm.joint_names):
        assert np.all(positions[:, column] >= kinematics.lower_limits[name])
        assert np.all(positions[:, column] <= kinematics.upper_limits[name])
        assert np.all(np.abs(velocities[:, column]) <= kinematics.velocity_limits[name])
    assert np.all(velocities[-1] == 0.0), 'the arm must end at rest'

    # Tool tip by FK: above the first plan point, then on the table along the plan, then up.
    q = dict(kinematics.home_positions)
    tips = []
    for row in positions:
        q.update(zip(arm.joint_names, row, strict=True))
        tips.append(kinematics.tool_in_table(q)[:3, 3])
    tips = np.array(tips)
    np.testing.assert_allclose(tips[1:-1, :2], plan.pusher_xy, atol=1e-4)
    np.testing.assert_allclose(tips[1:-1, 2], config.tool_height, atol=1e-4)
    assert tips[0, 2] > config.tool_height + 0.04 and tips[-1, 2] > config.tool_height + 0.04
    np.testing.assert_allclose(tips[0, :2], plan.pusher_xy[0], atol=1e-4)


def test_planner_drops_malformed_demonstrations_and_descriptions(ros_context,
                                                                 session_demonstration):
    harness = PlannerHarness(ros_context)
    good = session_demonstration.to_joint_trajectory()
    repeated = list(good.times)
    repeated[5] = repeated[4]
    nan_positions = list(good.positions)
    nan_positions[3] = (float('nan'),) + nan_positions[3][1:]
    malformed = [
        (replace(good, times=tuple(repeated)), 'not strictly increasing'),
        (replace(good, joint_names=good.joint_names[:-1] + ('elbow',)), 'unknown joints'),
        (replace(good, positions=tuple(nan_positions)), 'NaN'),
        (replace(good, positions=good.positions[:1], times=good.times[:1],
                 velocities=good.velocities[:1]), 'at least 2'),
    ]
    try:
        assert harness.connected()
        harness.publish_urdf('<robot name="broken"><link name="a"/>')
        assert harness.spin_until(lambda: harness.warnings())
        assert 'dropped /robot_description' in harness.warnings()[0]
        for index, (lists, _) in enumerate(malformed):
            harness.publish_demonstration(lists)
            assert harness.spin_until(lambda i=index: len(harness.warnings()) >= i + 2)
        for (_, reason), warning in zip(malformed, harness.warnings()[1:], strict=True):
            assert warning.startswith('dropped demonstration') and reason in warning
        assert {values['stage'] for values in harness.stages()} <= {'ready'}, 'nothing solved'
        # Still alive and planning: a good description and demonstration after the bad ones.
        harness.publish_urdf()
        harness.publish_demonstration(good)
        assert harness.spin_until(lambda: harness.last_final_status() is not None)
        assert harness.last_final_status()['stage'] == 'done'
        assert harness.spin_until(lambda: harness.arm)
    finally:
        harness.close()


@pytest.mark.timeout(1200)
def test_planner_reports_an_unreachable_goal_and_publishes_no_trajectory(
        ros_context, session_demonstration, tmp_path):
    document = yaml.safe_load(SCENARIO.read_text())
    # Inside the workspace (a goal outside it is refused at load), but a quarter turn away
    # in the far corner: the demonstration's contact modes cannot get the box there.
    document['goal']['pose'] = [0.54, 0.12, 1.5]
    document['operator'] = None
    scenario = tmp_path / 'unreachable_goal.yaml'
    scenario.write_text(yaml.safe_dump(document))
    harness = PlannerHarness(ros_context, scenario=str(scenario))
    try:
        assert harness.connected()
        harness.publish_urdf()
        harness.publish_demonstration(session_demonstration.to_joint_trajectory())
        # C4 with repair: every step of the ladder is tried before the planner gives up.
        assert harness.spin_until(lambda: harness.last_final_status() is not None, 900.0)
        status = harness.last_final_status()
        assert status['stage'] == 'failed' and status['success'] == 'false'
        assert status['failure_reason'], 'a failure must say why'
        assert STATUS_KEYS <= set(status)
        # It says what it tried and what is wrong with the demonstration for this goal.
        assert 'no plan; tried as demonstrated' in status['repair']
        assert 'from the goal' in status['repair']
        assert 'C2 from the demonstration' in status['failure_reason']
        harness.spin_until(lambda: False, 0.5)
        assert harness.arm == [] and harness.plans == []
        assert any(status['failure_reason'] in warning for warning in harness.warnings())
    finally:
        harness.close()


def test_planner_refuses_a_demonstration_made_from_elsewhere_than_the_measured_box(
        ros_context, session_demonstration):
    """A box measured at the goal (pushed there, the model not reset) and a demonstration
    from the scenario's start: the planner fails at once saying so, solves nothing, and
    plans the same demonstration once the box is back where it began."""
    from geometry_msgs.msg import PoseStamped

    harness = PlannerHarness(ros_context)
    box = harness.probe.create_publisher(PoseStamped, '/box/pose', 10)

    def publish_box(x, y):
        message = PoseStamped()
        message.header.frame_id = 'table'
        message.pose.position.x, message.pose.position.y = x, y
        message.pose.orientation.w = 1.0
        box.publish(message)

    try:
        assert harness.connected()
        assert harness.spin_until(lambda: box.get_subscription_count() > 0)
        harness.publish_urdf()
        start = session_demonstration.box_pose[0]
        for _ in range(5):
            publish_box(start[0] + 0.12, start[1] - 0.14)
            harness.spin_until(lambda: False, 0.1)
        harness.publish_demonstration(session_demonstration.to_joint_trajectory(), 1.0)
        assert harness.spin_until(lambda: harness.last_final_status() is not None, 120.0)
        status = harness.last_final_status()
        assert status['stage'] == 'failed' and status['iterations'] == '', status
        assert 'reset the heuristic model' in status['failure_reason']
        assert '0.184 m' in status['failure_reason']   # hypot(0.12, 0.14)
        assert harness.arm == [] and harness.plans == []
        for _ in range(5):
            publish_box(start[0], start[1])
            harness.spin_until(lambda: False, 0.1)
        harness.publish_demonstration(session_demonstration.to_joint_trajectory(), 2.0)
        assert harness.spin_until(
            lambda: harness.last_final_status()['demonstration_stamp'] != status[
                'demonstration_stamp'], 900.0)
        assert harness.last_final_status()['stage'] == 'done'
    finally:
        harness.close()


@pytest.mark.parametrize(('name', 'value', 'reason'), [
    ('condition', 'C9', 'unknown condition'),
    ('arm', 'middle', "no arm 'middle'"),
    ('table_xyz', [0.0, 0.0], 'table_xyz needs 3 values'),
    ('state_weight', -1.0, 'state_weight must not be negative'),
    ('approach_height_m', 0.0, 'approach_height_m must be a positive number'),
    ('max_start_offset_m', 0.0, 'max_start_offset_m and max_start_yaw_rad must be positive'),
    ('max_start_yaw_rad', float('nan'), 'max_start_offset_m and max_start_yaw_rad must be'),
])
def test_planner_rejects_bad_parameters(ros_context, name, value, reason):
    from shared_autonomy_planner.errors import InputError
    from shared_autonomy_planner.nodes.planner_node import PlannerNode

    overrides = {'scenario': str(SCENARIO), 'robot_config': str(ROBOT_CONFIG), name: value}
    with pytest.raises(InputError, match=reason):
        PlannerNode(context=ros_context, parameter_overrides=parameters(**overrides))


@pytest.mark.timeout(5400)
def test_planner_says_what_is_wrong_with_bad_demonstrations_and_keeps_running(
        ros_context, session_demonstration):
    """Issue 11's bad input through the node: a demonstration that never touches the box,
    one that is in contact all the time, one that ends with the box inside a wall. Each
    gets a final status that names its problem and what the repair ladder tried; a good
    demonstration afterwards is planned as usual."""
    from shared_autonomy_planner.trajectories import ContactMode

    good = session_demonstration
    in_wall = good.box_pose.copy()
    in_wall[-1] = (0.48, 0.05, 0.0)   # on the wall of the upper L
    bad = [
        (replace(good, face=-np.ones_like(good.face), mode=np.zeros_like(good.mode)),
         'never touches the box'),
        (replace(good, face=np.ones_like(good.face),
                 mode=np.full_like(good.mode, int(ContactMode.STICK))),
         'in contact all the time'),
        (replace(good, box_pose=in_wall), 'inside a wall'),
    ]
    harness = PlannerHarness(ros_context)

    def finals():
        """The final status of each demonstration planned, in order (the node repeats
        its status; one per demonstration stamp)."""
        by_stamp = {}
        for values in harness.stages():
            if values['stage'] in ('done', 'failed'):
                by_stamp.setdefault(values['demonstration_stamp'], values)
        return list(by_stamp.values())

    try:
        assert harness.connected()
        harness.publish_urdf()
        for index, (demonstration, problem) in enumerate(bad):
            harness.publish_demonstration(demonstration.to_joint_trajectory(),
                                          stamp_s=1.0 + index)
            # the whole ladder (up to seven solves) on a loaded machine: minutes
            assert harness.spin_until(lambda i=index: len(finals()) > i, 1500.0), problem
            status = finals()[index]
            assert problem in status['repair'], status
            if status['stage'] == 'failed':
                # what was tried, in the status and the failure reason
                assert 'no plan; tried as demonstrated' in status['repair'] or \
                    'no plan; tried C2' in status['repair'], status
                assert status['repair'] in status['failure_reason']
            else:
                assert status['stage'] == 'done' and status['success'] == 'true'
                # the step that gave the plan (or z_H as demonstrated) is named
                assert status['repair'].split(':')[0].split(' (')[0] in (
                    'z_H as demonstrated', 'stick/slide free', 'contacts shifted',
                    'short contacts merged or dropped', 'final push added',
                    'free moves re-planned', 'C2 from the demonstration'), status
        # never touching the box: only C2 can plan it
        assert 'C2 from the demonstration' in finals()[0]['repair']
        harness.publish_demonstration(good.to_joint_trajectory(), stamp_s=10.0)
        assert harness.spin_until(lambda: len(finals()) > 3, 900.0)
        assert finals()[3]['stage'] == 'done'
    finally:
        harness.close()
