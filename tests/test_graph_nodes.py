"""The graph's nodes one at a time through real DDS: heuristic_model and scene_viewer.

Each test starts the node in this process on its own Context, drives every callback with
real messages from a second node and asserts on what comes back (topics, /rosout
warnings, files).
"""

import math
import time

import numpy as np
import pytest
from ros_helpers import REPO_ROOT, spin_until

from shared_autonomy_planner.heuristics.demonstration import load_demonstration
from shared_autonomy_planner.trajectories import (
    ContactMode,
    NO_FACE,
    PushTrajectory,
    VIRTUAL_JOINT_NAMES,
)

SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'


def parameters(**values):
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in values.items()]


class Probe:
    """A node that publishes and records, with the Context of the test."""

    def __init__(self, context, executor):
        import rclpy

        self.node = rclpy.create_node('probe', context=context)
        executor.add_node(self.node)
        self.received = {}

    def record(self, message_type, topic, qos=10):
        self.received[topic] = []
        self.node.create_subscription(message_type, topic, self.received[topic].append, qos)
        return self.received[topic]

    def warnings(self, node_name):
        from rcl_interfaces.msg import Log

        return [entry.msg for entry in self.received.get('/rosout', [])
                if entry.name == node_name and entry.level == Log.WARN]


def joy(axes, buttons):
    from sensor_msgs.msg import Joy

    message = Joy()
    message.header.frame_id = 'joy'
    message.axes = [float(a) for a in axes]
    message.buttons = list(buttons)
    return message


def push_left_face_script(t):
    """(axes, buttons) of a human pushing the fig4 box from its +y face towards -y."""
    if t < 0.3:
        return (0.0, 0.0, 0.0), (1, 0)       # trigger: snap onto the +y face
    if t < 1.3:
        return (-1.0, 0.0, 0.0), (1, 0)      # push towards -y at full speed
    if t < 1.5:
        return (0.0, 0.0, 0.0), (0, 0)       # let go
    return (0.0, 0.0, 0.0), (0, 1)           # end of demonstration


def play(executor, publisher, script, duration, rate_hz=50.0):
    """Publish ``script(t)`` as /joy at ``rate_hz`` for ``duration`` s while spinning."""
    start = time.monotonic()
    next_time = start
    while (now := time.monotonic()) - start <= duration:
        if now >= next_time:
            publisher.publish(joy(*script(now - start)))
            next_time += 1.0 / rate_hz
        executor.spin_once(timeout_sec=0.002)


def test_heuristic_model_publishes_demonstration_file_and_preview(
        ros_context, ros_executor, tmp_path):
    from rcl_interfaces.msg import Log
    from sensor_msgs.msg import Joy
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode
    from shared_autonomy_planner.nodes.messages import EVENT_QOS

    node = HeuristicModelNode(context=ros_context, parameter_overrides=parameters(
        scenario=str(SCENARIO), output_dir=str(tmp_path), idle_timeout_s=2.0))
    ros_executor.add_node(node)
    probe = Probe(ros_context, ros_executor)
    demonstrations = probe.record(JointTrajectory, '/heuristic/demonstration', EVENT_QOS)
    previews = probe.record(MarkerArray, '/heuristic/preview')
    probe.record(Log, '/rosout', 100)
    publisher = probe.node.create_publisher(Joy, '/joy', 10)
    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() > 0, 30)
        # Malformed input first: each is dropped with a warning and starts nothing.
        publisher.publish(joy((float('nan'), 0.0, 0.0), (1, 0)))
        publisher.publish(joy((0.5,), (1, 0)))
        publisher.publish(joy((0.0, 0.0, 0.0), ()))
        assert spin_until(ros_executor, lambda: len(probe.warnings('heuristic_model')) >= 3, 30)
        assert 'NaN' in probe.warnings('heuristic_model')[0]
        assert '1 axes' in probe.warnings('heuristic_model')[1]
        assert '0 buttons' in probe.warnings('heuristic_model')[2]
        assert node._start is None

        play(ros_executor, publisher, push_left_face_script, duration=1.7)
        assert spin_until(ros_executor, lambda: demonstrations, 30)
        message = demonstrations[0]
        assert list(message.joint_names) == list(VIRTUAL_JOINT_NAMES)
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                 for p in message.points]
        assert times[0] == 0.0 and all(b > a for a, b in zip(times, times[1:], strict=False))
        positions = np.array([p.positions for p in message.points])
        box_y = positions[:, 3]
        assert box_y[0] == pytest.approx(0.08)
        assert 0.05 < box_y[0] - box_y[-1] < 0.11       # pushed about 0.1 m/s for 1 s
        faces = set(positions[:, 6].astype(int)) - {-1}
        assert faces == {1}                               # the +y face, and only it
        velocities = np.array([p.velocities for p in message.points])
        assert velocities[:, 1].min() == pytest.approx(-0.1, abs=1e-6)
        assert np.all(velocities[:, 2:] == 0.0)

        files = sorted(tmp_path.glob('demonstration_*.json'))
        assert len(files) == 1
        saved = load_demonstration(files[0])
        np.testing.assert_allclose(saved.box_pose[:, 1], box_y)

        def cycle_of(preview):
            marker = next(m for m in preview.markers if m.ns == 'cycle')
            return marker.id, marker.text

        # A preview published just before the end may still arrive after it: wait for the
        # first one that shows the demonstration done.
        assert spin_until(ros_executor, lambda: previews
                          and cycle_of(previews[-1]) == (1, 'waiting for input'), 30), \
            [cycle_of(preview) for preview in previews[-3:]]
        namespaces = {marker.ns for marker in previews[-1].markers}
        assert namespaces == {'box', 'pusher', 'contact', 'path', 'cycle'}
        box_marker = next(m for m in previews[-1].markers if m.ns == 'box')
        assert box_marker.pose.position.y == pytest.approx(box_y[-1], abs=1e-6)

        # The end press is still held: nothing new starts until the buttons are released.
        play(ros_executor, publisher, lambda t: ((0.0, 0.0, 0.0), (0, 1)), duration=0.3)
        assert node._start is None
        # A second demonstration that just stops: the idle timeout ends it.
        play(ros_executor, publisher, lambda t: ((0.0, 1.0, 0.0), (1, 0)), duration=0.5)
        assert spin_until(ros_executor, lambda: len(demonstrations) == 2, 30)
        assert node.demonstrations_published == 2
    finally:
        probe.node.destroy_node()
        node.destroy_node()


def test_heuristic_model_runs_its_updates_only_while_a_demonstration_is_under_way(
        ros_context, ros_executor):
    """While waiting for input the 50 Hz update timer is cancelled (nothing to update); the
    first input restarts it, so the idle timeout, which only the updates check, still
    ends the demonstration; then it is cancelled again."""
    from sensor_msgs.msg import Joy

    from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode

    node = HeuristicModelNode(context=ros_context, parameter_overrides=parameters(
        scenario=str(SCENARIO), idle_timeout_s=0.5))
    ros_executor.add_node(node)
    probe = Probe(ros_context, ros_executor)
    publisher = probe.node.create_publisher(Joy, '/joy', 10)
    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() > 0, 30)
        assert spin_until(ros_executor, node._step_timer.is_canceled, 5)
        play(ros_executor, publisher, lambda t: ((0.0, 1.0, 0.0), (1, 0)), duration=0.3)
        assert node._start is not None
        assert not node._step_timer.is_canceled()
        assert spin_until(ros_executor, lambda: node._start is None, 30)   # idle timeout
        assert spin_until(ros_executor, node._step_timer.is_canceled, 5)
    finally:
        probe.node.destroy_node()
        node.destroy_node()


def test_heuristic_model_does_the_same_on_the_executor_its_executable_spins(ros_context,
                                                                         tmp_path):
    """The executable spins on ``heuristic_model_node.EXECUTOR`` (not the graph's default
    EventsExecutor, decision 0026): the whole scripted push above (timers, /joy with its
    MessageInfo and message_lost event, the demonstration, file, preview, /rosout
    warnings) runs on it unchanged."""
    from shared_autonomy_planner.nodes.heuristic_model_node import EXECUTOR

    executor = EXECUTOR(context=ros_context)
    try:
        test_heuristic_model_publishes_demonstration_file_and_preview(ros_context, executor,
                                                                      tmp_path)
    finally:
        executor.shutdown()


def test_heuristic_model_without_trigger_publishes_nothing(ros_context, ros_executor,
                                                           tmp_path):
    from rcl_interfaces.msg import Log
    from sensor_msgs.msg import Joy
    from trajectory_msgs.msg import JointTrajectory

    from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode

    node = HeuristicModelNode(context=ros_context, parameter_overrides=parameters(
        scenario=str(SCENARIO), output_dir=str(tmp_path), idle_timeout_s=0.5))
    ros_executor.add_node(node)
    probe = Probe(ros_context, ros_executor)
    demonstrations = probe.record(JointTrajectory, '/heuristic/demonstration')
    probe.record(Log, '/rosout', 100)
    publisher = probe.node.create_publisher(Joy, '/joy', 10)
    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() > 0, 30)
        play(ros_executor, publisher, lambda t: ((0.0, 1.0, 0.0), (0, 0)), duration=0.5)
        assert spin_until(ros_executor, lambda: probe.warnings('heuristic_model'), 30)
        assert 'without a trigger press' in probe.warnings('heuristic_model')[0]
        assert demonstrations == [] and list(tmp_path.iterdir()) == []
    finally:
        probe.node.destroy_node()
        node.destroy_node()


def push_then_turn_script(t):
    """(axes, buttons) that change within the first 0.1 s: a stale hold would show."""
    if t < 0.1:
        return (0.0, 0.0, 0.0), (1, 0)       # trigger: snap onto the +y face
    if t < 0.7:
        return (-1.0, 0.0, 0.0), (1, 0)      # push towards -y
    if t < 1.1:
        return (-0.6, 0.6, 0.0), (1, 0)      # push on, turning the box
    if t < 1.3:
        return (0.0, 0.0, 0.0), (0, 0)       # let go
    return (0.0, 0.0, 0.0), (0, 1)           # end of demonstration


def stamped_joy(axes, buttons, seconds):
    from rclpy.time import Time

    message = joy(axes, buttons)
    message.header.stamp = Time(nanoseconds=round(seconds * 1e9)).to_msg()
    return message


@pytest.mark.parametrize('burst', [1, 20])
def test_heuristic_model_builds_the_offline_demonstration_however_late_joy_arrives(
        ros_context, ros_executor, tmp_path, burst):
    """Stamped /joy held back 0.5 s (far beyond input_latency_s) and delivered in bursts
    gives exactly the demonstration the offline model builds from the same samples."""
    from sensor_msgs.msg import Joy
    from trajectory_msgs.msg import JointTrajectory

    from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
    from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode
    from shared_autonomy_planner.nodes.messages import EVENT_QOS, JOY_QUEUE_DEPTH
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    samples = [(k / 50.0, *push_then_turn_script(k / 50.0)) for k in range(80)]
    offline = demonstration_from_joy_samples(samples, load_push_scenario(SCENARIO))
    node = HeuristicModelNode(context=ros_context, parameter_overrides=parameters(
        scenario=str(SCENARIO), output_dir='', input_latency_s=0.05, idle_timeout_s=5.0))
    ros_executor.add_node(node)
    probe = Probe(ros_context, ros_executor)
    demonstrations = probe.record(JointTrajectory, '/heuristic/demonstration', EVENT_QOS)
    publisher = probe.node.create_publisher(Joy, '/joy', JOY_QUEUE_DEPTH)
    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() > 0, 30)
        publisher.publish(stamped_joy(*samples[0][1:], 1000.0))
        for first in range(1, len(samples), burst):
            # The node's updates fall 0.5 s behind the stamps before each burst arrives.
            spin_until(ros_executor, lambda: False, 0.5)
            for t, axes, buttons in samples[first:first + burst]:
                publisher.publish(stamped_joy(axes, buttons, 1000.0 + t))
        assert spin_until(ros_executor, lambda: demonstrations, 60)
    finally:
        probe.node.destroy_node()
        node.destroy_node()
    positions = np.array([point.positions for point in demonstrations[0].points])
    times = [point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
             for point in demonstrations[0].points]
    np.testing.assert_allclose(times, offline.times, atol=1e-6)
    np.testing.assert_allclose(positions[:, 0:2], offline.pusher_xy, atol=1e-9)
    np.testing.assert_allclose(positions[:, 2:5], offline.box_pose, atol=1e-9)
    np.testing.assert_array_equal(positions[:, 6].astype(int), offline.face)
    assert offline.box_pose[-1, 1] < offline.box_pose[0, 1] - 0.05   # the box was pushed


def test_heuristic_model_preview_runs_ahead_while_joy_is_quiet(ros_context, ros_executor):
    """A joystick without autorepeat sends one message for a held stick: the preview moves
    the pusher meanwhile, and the next message settles the updates held in between."""
    from sensor_msgs.msg import Joy
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode
    from shared_autonomy_planner.nodes.messages import EVENT_QOS

    node = HeuristicModelNode(context=ros_context, parameter_overrides=parameters(
        scenario=str(SCENARIO), output_dir='', input_latency_s=0.1, idle_timeout_s=5.0))
    ros_executor.add_node(node)
    probe = Probe(ros_context, ros_executor)
    previews = probe.record(MarkerArray, '/heuristic/preview')
    demonstrations = probe.record(JointTrajectory, '/heuristic/demonstration', EVENT_QOS)
    publisher = probe.node.create_publisher(Joy, '/joy', 10)

    def previewed_pusher_x():
        return next(m.pose.position.x for m in previews[-1].markers if m.ns == 'pusher')

    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() > 0, 30)
        assert spin_until(ros_executor, lambda: previews, 30)
        start_x = previewed_pusher_x()
        publisher.publish(joy((0.0, -1.0, 0.0), (0, 0)))   # stick back, held, no repeats
        assert spin_until(ros_executor, lambda: previewed_pusher_x() < start_x - 0.02, 30)
        assert node._heuristic.pusher_xy[0] == start_x      # nothing committed yet
        publisher.publish(joy((0.0, 0.0, 0.0), (1, 0)))    # released, trigger
        spin_until(ros_executor, lambda: False, 0.2)        # held for some updates
        publisher.publish(joy((0.0, 0.0, 0.0), (0, 1)))    # end
        assert spin_until(ros_executor, lambda: demonstrations, 30)
    finally:
        probe.node.destroy_node()
        node.destroy_node()
    pusher_x = np.array([point.positions[0] for point in demonstrations[0].points])
    assert pusher_x[0] == pytest.approx(start_x)
    assert pusher_x[-1] < start_x - 0.02   # the held stick moved it back


@pytest.mark.parametrize(('name', 'value', 'reason'), [
    ('idle_timeout_s', 0.0, 'idle_timeout_s must be positive'),
    ('scenario', '/nonexistent.yaml', 'no such file'),
    ('rate_hz', -1.0, 'rate_hz must be positive'),
])
def test_heuristic_model_rejects_bad_parameters(ros_context, name, value, reason):
    from shared_autonomy_planner.errors import InputError
    from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode

    overrides = {'scenario': str(SCENARIO), name: value}
    with pytest.raises(InputError, match=reason):
        HeuristicModelNode(context=ros_context, parameter_overrides=parameters(**overrides))


def scripted_motion(count=40):
    """A two-phase push in fig4: +y face towards -y, then -x face towards +x."""
    times = np.linspace(0.0, 8.0, count)
    half = count // 2
    pusher = np.column_stack([
        np.r_[np.full(half, 0.38), np.linspace(0.325, 0.46, count - half)],
        np.r_[np.linspace(0.133, -0.07, half), np.full(count - half, -0.07)]])
    box = np.column_stack([
        np.r_[np.full(half, 0.38), np.linspace(0.38, 0.51, count - half)],
        np.r_[np.linspace(0.08, -0.07, half), np.full(count - half, -0.07)],
        np.zeros(count)])
    stick, free = [ContactMode.STICK], [ContactMode.NONE]
    mode = np.r_[stick * (half - 1), free, stick * (count - half - 1), free]
    face = np.where(mode != ContactMode.NONE,
                    np.r_[np.full(half, 1), np.full(count - half, 2)], NO_FACE)
    return PushTrajectory(times=times, pusher_xy=pusher, box_pose=box,
                          pusher_velocity=np.zeros((count, 2)), face=face, mode=mode)


def pose_stamped(x, y, z=0.0, yaw=0.0):
    from geometry_msgs.msg import PoseStamped

    message = PoseStamped()
    message.header.frame_id = 'table'
    message.pose.position.x, message.pose.position.y, message.pose.position.z = x, y, z
    message.pose.orientation.z, message.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return message


def preview_markers(box_xy, pusher_xy, contact, cycle, stage):
    """A /heuristic/preview MarkerArray as heuristic_model publishes it."""
    from visualization_msgs.msg import Marker, MarkerArray

    preview = MarkerArray()
    for namespace, kind, (x, y), text, marker_id in (
            ('box', Marker.CUBE, box_xy, '', 0),
            ('pusher', Marker.CYLINDER, pusher_xy, '', 0),
            ('contact', Marker.TEXT_VIEW_FACING, pusher_xy, contact, 0),
            ('cycle', Marker.TEXT_VIEW_FACING, box_xy, stage, cycle)):
        marker = Marker(ns=namespace, type=kind, text=text, id=marker_id)
        marker.pose.position.x, marker.pose.position.y = x, y
        marker.pose.orientation.w = 1.0
        preview.markers.append(marker)
    return preview


def test_scene_viewer_draws_every_topic_to_png_snapshots(ros_context, ros_executor, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rcl_interfaces.msg import Log
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    from shared_autonomy_planner.nodes.messages import (
        diagnostic_status,
        EVENT_QOS,
        joint_trajectory_message,
    )
    from shared_autonomy_planner.nodes.scene_viewer_node import SceneViewerNode

    snapshot = tmp_path / 'scene.png'
    node = SceneViewerNode(context=ros_context, parameter_overrides=parameters(
        scenario=str(SCENARIO), snapshot_path=str(snapshot), refresh_rate_hz=20.0))
    ros_executor.add_node(node)
    probe = Probe(ros_context, ros_executor)
    probe.record(Log, '/rosout', 100)
    publish = {topic: probe.node.create_publisher(kind, topic, qos) for topic, kind, qos in (
        ('/heuristic/preview', MarkerArray, 10),
        ('/heuristic/demonstration', JointTrajectory, EVENT_QOS),
        ('/planner/plan', JointTrajectory, EVENT_QOS),
        ('/planner/status', DiagnosticArray, 10),
        ('/box/pose', PoseStamped, 10),
        ('/pusher/pose', PoseStamped, 10),
        ('/task/status', DiagnosticArray, 10))}
    try:
        assert spin_until(ros_executor, lambda: snapshot.exists(), 30)
        assert spin_until(ros_executor, lambda: all(
            p.get_subscription_count() > 0 for p in publish.values()), 30)
        assert node._state.stage == 'waiting for input'
        publish['/heuristic/preview'].publish(preview_markers((0.38, 0.06), (0.38, 0.113),
                                                              'in contact', 1, 'demonstrating'))
        assert spin_until(ros_executor, lambda: node._state.in_contact, 30)
        assert node._state.box_pose == pytest.approx((0.38, 0.06, 0.0))
        assert node._state.stage == 'demonstrating'
        # The executed world is its own layer: it never moves the virtual scene.
        publish['/box/pose'].publish(pose_stamped(0.30, 0.0))
        assert spin_until(ros_executor, lambda: node._state.world_box_pose is not None, 30)
        assert node._state.box_pose == pytest.approx((0.38, 0.06, 0.0))

        motion = scripted_motion()
        trajectory = joint_trajectory_message(motion.to_joint_trajectory())
        publish['/heuristic/demonstration'].publish(trajectory)
        assert spin_until(ros_executor, lambda: node._state.demonstration is not None, 30)
        assert spin_until(ros_executor, lambda: node._state.stage == 'planning', 30)
        publish['/planner/plan'].publish(trajectory)
        assert spin_until(ros_executor, lambda: node._state.plan is not None, 30)
        status = DiagnosticArray(status=[diagnostic_status(
            'planner', True, 'trajectory published',
            {'condition': 'C4', 'iterations': 12, 'solve_time_s': 0.25, 'stage': 'done',
             'repair': ''})])
        publish['/planner/status'].publish(status)
        assert spin_until(ros_executor, lambda: node._state.title.startswith('C4'), 30)
        assert node._state.title == 'C4: trajectory published (12 iterations, 0.25 s)'
        assert node._state.stage == 'executing'

        # The executed push: the tool on the table (z = 0.02 is above executed_height_m
        # and is left out), contact from the sim's /task/status.
        contact = DiagnosticArray(status=[diagnostic_status(
            'task', True, 'pushing', {'in_contact': True, 'contact_face': 1})])
        publish['/task/status'].publish(contact)
        assert spin_until(ros_executor, lambda: node._face == 1, 30)
        for x, y, box_y in ((0.38, 0.133, 0.08), (0.38, 0.10, 0.047), (0.38, 0.07, 0.017)):
            publish['/box/pose'].publish(pose_stamped(0.38, box_y, yaw=0.05))
            publish['/pusher/pose'].publish(pose_stamped(x, y, z=0.0))
            publish['/pusher/pose'].publish(pose_stamped(x + 0.05, y, z=0.2))
            ros_executor.spin_once(timeout_sec=0.05)
        assert spin_until(ros_executor, lambda: len(node._state.executed_pusher) == 3, 30)
        assert np.all(node._state.executed_face == 1)
        assert spin_until(ros_executor, lambda: node._state.world_pusher_xy == pytest.approx(
            (0.43, 0.07)), 30)   # the raised tool is drawn but not part of the push
        assert node._state.pusher_xy == pytest.approx((0.38, 0.113))   # virtual one stays

        # A malformed plan is dropped with a warning; the drawing keeps the last good one.
        broken = joint_trajectory_message(motion.to_joint_trajectory())
        broken.points[3].time_from_start = broken.points[2].time_from_start
        publish['/planner/plan'].publish(broken)
        assert spin_until(ros_executor, lambda: probe.warnings('scene_viewer'), 30)
        assert 'not strictly increasing' in probe.warnings('scene_viewer')[0]
        assert node._state.plan is not None

        # Every change is drawn: a new box pose gives a new snapshot.
        written = node.snapshots_written
        publish['/box/pose'].publish(pose_stamped(0.39, 0.017, yaw=0.06))
        assert spin_until(ros_executor, lambda: node.snapshots_written > written, 30)
        assert snapshot.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
        assert not list(tmp_path.glob('*.partial.png'))

        # The arm tracks and finishes short of the goal: the banner says failed, and what next.
        for state in ('tracking', 'done'):
            publish['/task/status'].publish(DiagnosticArray(status=[diagnostic_status(
                'task', True, state, {'trajectory_state': state, 'goal_reached': False,
                                      'goal_position_error_m': 0.0421})]))
            ros_executor.spin_once(timeout_sec=0.05)
        assert spin_until(ros_executor, lambda: node._state.stage == 'failed', 30)
        assert '0.0421 m from the goal (not reached)' in node._state.detail
        assert 'press r in key_joy' in node._state.detail

        # A planner failure names its reason; a reset (a new cycle number) starts afresh.
        publish['/planner/status'].publish(DiagnosticArray(status=[diagnostic_status(
            'planner', False, 'failed', {'condition': 'C4', 'stage': 'failed',
                                         'iterations': '', 'solve_time_s': '',
                                         'failure_reason': 'solver did not converge'})]))
        assert spin_until(ros_executor, lambda: node._state.title == 'C4: failed', 30)
        publish['/heuristic/preview'].publish(preview_markers((0.38, 0.06), (0.30, 0.0),
                                                              'free', 2, 'waiting for input'))
        assert spin_until(ros_executor, lambda: node._state.plan is None, 30)
        assert node._state.stage == 'waiting for input'
        assert node._state.demonstration is None and len(node._state.executed_pusher) == 0
    finally:
        probe.node.destroy_node()
        node.destroy_node()


def test_scene_viewer_without_a_display_asks_for_snapshot_mode(ros_context):
    from shared_autonomy_planner.errors import InputError
    from shared_autonomy_planner.nodes.scene_viewer_node import SceneViewerNode

    # The suite runs with MPLBACKEND=Agg (conftest): no window can open.
    with pytest.raises(InputError, match='set snapshot_path'):
        SceneViewerNode(context=ros_context, parameter_overrides=parameters(
            scenario=str(SCENARIO), snapshot_path=''))
