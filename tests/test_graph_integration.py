"""The whole node graph end to end, without launch.

In one process: nextage_sim, heuristic_model, planner and joy_replay of the shipped fig4
session on one MultiThreadedExecutor (the test's own Context), with a watcher node that
asserts on what arrives. Across processes: scripts/demo.py, as `make demo` runs it.
Bad input across the graph (Joy with NaN or too few axes, a demonstration with
non-increasing times, a trajectory with unknown joints, an unreachable goal): each gives a
warning, nothing crashes, /joint_states keeps flowing, the planner's status says why.
C3 and C4 are the conditions used (the fast ones).
"""

import json
import math
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from ros_helpers import REPO_ROOT
import yaml

SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO_ROOT / 'data' / 'sessions' / 'fig4_a'
ROBOT_CONFIG = REPO_ROOT / 'config' / 'robot.yaml'
DEMO = REPO_ROOT / 'scripts' / 'demo.py'
STATUS_KEYS = {'condition', 'solver', 'success', 'iterations', 'solve_time_s', 'cost',
               'failure_reason', 'demonstration_stamp'}


def parameters(**values):
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in values.items()]


class Graph:
    """The graph's nodes in this process, on one MultiThreadedExecutor."""

    def __init__(self, context, tmp_path, condition='C4', planner_scenario=SCENARIO,
                 **heuristic_overrides):
        from rclpy.executors import MultiThreadedExecutor

        from pusher_sim.nextage_sim_node import NextageSimNode
        from shared_autonomy_planner.harness.graph_watcher import GraphWatcher
        from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode
        from shared_autonomy_planner.nodes.planner_node import PlannerNode
        from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

        self.context = context
        self.scenario = load_push_scenario(SCENARIO)
        self.executor = MultiThreadedExecutor(num_threads=4, context=context)
        shared = {'scenario': str(SCENARIO)}
        self.nodes = [
            NextageSimNode(context=context, parameter_overrides=parameters(
                robot_config=str(ROBOT_CONFIG), **shared)),
            HeuristicModelNode(context=context, parameter_overrides=parameters(
                output_dir=str(tmp_path / 'demonstrations'), **shared,
                **heuristic_overrides)),
            PlannerNode(context=context, parameter_overrides=parameters(
                robot_config=str(ROBOT_CONFIG), condition=condition,
                scenario=str(planner_scenario))),
        ]
        self.watcher = GraphWatcher(context, self.scenario)
        self.nodes.append(self.watcher)
        for node in self.nodes:
            self.executor.add_node(node)
        self._spinner = None
        self._stop_spinning = threading.Event()

    def spin_until(self, predicate, timeout_s=60.0):
        # The executor spins in its own thread for the life of the graph: driving a
        # MultiThreadedExecutor one spin_once at a time from here dispatches a single
        # callback per call, which at the graph's callback rate starves the /joy
        # subscribers (a probe saw 126 of 459 replayed messages arrive).
        if self._spinner is None:
            self._spinner = threading.Thread(target=self._spin, daemon=True)
            self._spinner.start()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.02)
        return predicate()

    def _spin(self):
        from rclpy.executors import ExternalShutdownException

        try:
            while not self._stop_spinning.is_set():
                self.executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass

    def replay(self, bag=SESSION):
        """joy_replay of ``bag`` as a node here, once heuristic_model and the watcher listen."""
        from joystick_bridge.nodes.joy_replay import JoyReplay

        replay = JoyReplay(context=self.context, parameter_overrides=parameters(
            bag=str(bag), wait_for_subscribers=2, restamp=False))
        self.nodes.append(replay)
        self.executor.add_node(replay)
        return replay

    def close(self):
        # The spinner stops before the executor is shut down: rclpy's shutdown destroys
        # its guard condition at once, and a callback still dispatched by spin() then
        # raised InvalidHandle in the spinner's thread (seen in a CI run).
        self._stop_spinning.set()
        if self._spinner is not None:
            self._spinner.join(timeout=30.0)
        self.executor.shutdown(timeout_sec=2.0)
        for node in reversed(self.nodes):
            node.destroy_node()


def seconds(duration):
    return duration.sec + duration.nanosec * 1e-9


@pytest.fixture
def udp_transport_only(monkeypatch):
    """Fast DDS without its shared-memory transport, for the participants made after this.

    With every node of the graph in one process, Fast DDS's shared-memory transport lost
    most of a replayed 50 Hz /joy session (a probe: 126 to 240 of 459 messages arrived,
    never repaired); over UDP on the loopback all 459 arrive. Requested before
    ``ros_context`` so that the test's participant is created without it.
    """
    monkeypatch.setenv('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')


def test_graph_in_one_process_replays_the_session_and_pushes_the_box(udp_transport_only,
                                                                     ros_context, tmp_path):
    # C3 (human seed and regulariser) is as fast here as C4 and its plan, executed, ends
    # within the goal's tolerance; C4's executed yaw used to miss it (README, graph section).
    from trajectory_msgs.msg import JointTrajectory

    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.trajectories import VIRTUAL_JOINT_NAMES

    graph = Graph(ros_context, tmp_path, condition='C3')
    watcher = graph.watcher
    try:
        # the planner says ready only after its start-up build (seconds to minutes here)
        assert graph.spin_until(watcher.graph_connected, 600), 'the graph did not connect'
        replay = graph.replay()
        assert graph.spin_until(lambda: replay.done.done(), 60), 'the replay did not finish'
        assert replay.sent > 100
        assert graph.spin_until(lambda: watcher.joy_count == replay.sent), \
            f'the watcher got {watcher.joy_count} of {replay.sent} /joy messages'
        assert graph.spin_until(lambda: watcher.demonstration is not None)
        assert graph.spin_until(watcher.planner_finished, 120)
        status = watcher.planner_result()
        assert status['stage'] == 'done', status
        assert graph.spin_until(lambda: watcher.arm_trajectory is not None)
        assert graph.spin_until(watcher.execution_finished, 120), watcher.task_values
        joint_names = set(graph.nodes[0]._joint_names)
        task = dict(watcher.task_values)
        box_errors = watcher.box_error_to_goal()
    finally:
        graph.close()

    # What arrived, in which order, of which type.
    demonstration = watcher.demonstration_message
    assert isinstance(demonstration, JointTrajectory)
    assert list(demonstration.joint_names) == list(VIRTUAL_JOINT_NAMES)
    assert watcher.end_of_input_time <= watcher.demonstration_time
    assert watcher.demonstration_time <= watcher.arm_trajectory_time
    assert watcher.plan is not None
    assert {face for _, _, face in watcher.demonstration.contact_phases()} == {1, 2}
    # Live, from the recorded stamps, the heuristic model gives exactly what it gives
    # offline from the same bag, however late the executor ran its updates.
    offline = demonstration_from_joy_samples(read_joy_samples(SESSION), graph.scenario)
    live = watcher.demonstration
    assert len(live.times) == len(offline.times)
    np.testing.assert_array_equal(live.face, offline.face)
    np.testing.assert_allclose(live.box_pose, offline.box_pose, atol=1e-9)
    np.testing.assert_allclose(live.pusher_xy, offline.pusher_xy, atol=1e-9)
    assert STATUS_KEYS <= set(status)
    assert status['condition'] == 'C3' and status['success'] == 'true'
    assert int(status['iterations']) > 0 and float(status['solve_time_s']) > 0.0

    arm = watcher.arm_trajectory
    assert isinstance(arm, JointTrajectory)
    assert set(arm.joint_names) <= joint_names
    times = np.array([seconds(point.time_from_start) for point in arm.points])
    assert times[0] > 0.0 and np.all(np.diff(times) > 0.0)
    assert task['rejected_trajectories'] == '0', 'nextage_sim refused the planned trajectory'
    assert task['velocity_clamped'] == 'false', 'the trajectory exceeded a velocity limit'
    assert watcher.joint_state_count > 100

    # The box: where the sim says it is, pushed from its start into the goal's gap.
    final = watcher.box_poses[-1][1:]
    assert float(task['box_x']) == pytest.approx(final[0], abs=2e-3)
    assert float(task['box_y']) == pytest.approx(final[1], abs=2e-3)
    start_error = math.dist(graph.scenario.box.start[:2], graph.scenario.goal.pose[:2])
    assert box_errors[0] < 0.1 * start_error
    assert final[0] > 0.48, "the box must end past the walls' corner, in the gap"
    assert box_errors[0] <= graph.scenario.goal.position_tolerance
    assert box_errors[1] <= graph.scenario.goal.yaw_tolerance


@pytest.mark.timeout(1200)
def test_bad_input_across_the_graph_is_dropped_while_joint_states_flow(ros_context, tmp_path):
    from rcl_interfaces.msg import Log
    import rclpy
    from sensor_msgs.msg import Joy
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.nodes.messages import (
        duration_from_seconds,
        joint_trajectory_message,
    )

    # The planner is told of a goal it cannot reach with the human's contact modes (inside
    # the workspace: a goal outside it is refused at load): it must fail, and say so.
    document = yaml.safe_load(SCENARIO.read_text())
    document['goal']['pose'] = [0.54, 0.12, 1.5]
    document['operator'] = None
    unreachable = tmp_path / 'unreachable_goal.yaml'
    unreachable.write_text(yaml.safe_dump(document))
    graph = Graph(ros_context, tmp_path, planner_scenario=unreachable)
    probe = rclpy.create_node('bad_input_probe', context=ros_context)
    graph.nodes.append(probe)
    graph.executor.add_node(probe)
    logs = []
    probe.create_subscription(Log, '/rosout', logs.append, 200)
    joy = probe.create_publisher(Joy, '/joy', 10)
    demonstration = probe.create_publisher(JointTrajectory, '/heuristic/demonstration', 10)
    arm = probe.create_publisher(JointTrajectory, '/arm_controller/joint_trajectory', 10)

    def warnings(node_name):
        return [entry.msg for entry in logs if entry.name == node_name and
                entry.level == Log.WARN]

    def joint_states_keep_flowing():
        count = graph.watcher.joint_state_count
        return graph.spin_until(lambda: graph.watcher.joint_state_count >= count + 20, 30)

    def trajectory(names, times, rows):
        message = JointTrajectory(joint_names=names)
        message.points = [JointTrajectoryPoint(positions=row,
                                               time_from_start=duration_from_seconds(t))
                          for t, row in zip(times, rows, strict=True)]
        return message

    try:
        assert graph.spin_until(graph.watcher.graph_connected)
        assert graph.spin_until(lambda: all(p.get_subscription_count() >= 2
                                            for p in (joy, demonstration, arm)))
        # Joy with a NaN axis and with too few axes.
        joy.publish(Joy(axes=[float('nan'), 0.0, 0.0], buttons=[1, 0]))
        joy.publish(Joy(axes=[0.3], buttons=[1, 0]))
        assert graph.spin_until(lambda: len(warnings('heuristic_model')) >= 2)
        assert joint_states_keep_flowing()
        # A demonstration whose times do not increase.
        virtual = ['pusher_x', 'pusher_y', 'box_x', 'box_y', 'box_yaw', 'contact_mode',
                   'contact_face']
        row = [0.38, 0.15, 0.38, 0.08, 0.0, 0.0, -1.0]
        demonstration.publish(trajectory(virtual, [0.0, 0.5, 0.5], [row] * 3))
        assert graph.spin_until(lambda: warnings('planner'))
        assert 'not strictly increasing' in warnings('planner')[0]
        assert joint_states_keep_flowing()
        # An arm trajectory with a joint the robot does not have.
        arm.publish(trajectory(['CHEST_JOINT0', 'RARM_JOINT9'], [1.0], [[0.0, 0.0]]))
        assert graph.spin_until(lambda: warnings('nextage_sim'))
        assert 'RARM_JOINT9' in warnings('nextage_sim')[0]
        assert joint_states_keep_flowing()
        assert graph.watcher.planner_values.get('stage') == 'ready'
        assert graph.watcher.arm_trajectory is not None   # the bad one, seen by the watcher
        assert graph.spin_until(lambda: graph.watcher.task_values.get(
            'rejected_trajectories') == '1', 30)
        # A good demonstration of a goal the planner cannot reach: status says why, no
        # trajectory follows, the sim keeps publishing.
        graph.watcher.reset_run()
        good = demonstration_from_joy_samples(read_joy_samples(SESSION), graph.scenario)
        demonstration.publish(joint_trajectory_message(good.to_joint_trajectory()))
        # the repair ladder tries every step before it gives up on an unreachable goal
        assert graph.spin_until(graph.watcher.planner_finished, 900)
        status = graph.watcher.planner_result()
        assert status['stage'] == 'failed' and status['success'] == 'false'
        assert status['failure_reason'] and status['failure_reason'] in warnings('planner')[-1]
        assert joint_states_keep_flowing()
        assert graph.watcher.arm_trajectory is None and graph.watcher.plan is None
    finally:
        graph.close()


def test_demo_runs_the_graph_as_separate_processes(child_env, tmp_path):
    started = time.monotonic()
    result = subprocess.run(
        [sys.executable, str(DEMO), '--condition', 'C4', '--out', str(tmp_path),
         '--timeout', '120'],
        cwd=REPO_ROOT, env=child_env, capture_output=True, text=True, timeout=600)
    output = result.stdout + result.stderr
    assert 'demo summary' in result.stdout, output
    for field in ('condition', 'iterations', 'solve time (s)', 'final box error to goal (mm)',
                  'total time (s)'):
        assert field in result.stdout, output
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['condition'] == 'C4'
    assert summary['total_time_s'] <= time.monotonic() - started
    assert (tmp_path / 'executed_push.png').read_bytes()[:4] == b'\x89PNG'
    assert list((tmp_path / 'demonstrations').glob('demonstration_*.json'))
    # Every process the demo started is gone, each stopped cleanly.
    assert set(summary['exit_codes']) == {'nextage_sim', 'heuristic_model', 'planner',
                                          'joy_replay'}
    assert all(code == 0 for code in summary['exit_codes'].values()), summary['exit_codes']
    # The exit code says whether the box ended within the scenario's tolerance.
    assert result.returncode == (0 if summary['reached_goal'] else 1), output
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    goal = load_push_scenario(SCENARIO).goal
    tolerance = (summary['box_position_error_m'] <= goal.position_tolerance and
                 summary['box_yaw_error_rad'] <= goal.yaw_tolerance)
    assert summary['reached_goal'] == tolerance
    assert summary['planner_status']['stage'] == 'done', output


def test_demo_rejects_bad_input_with_exit_code_2(child_env, tmp_path):
    for arguments, reason in ((['--condition', 'C7'], 'unknown condition'),
                              (['--session', str(tmp_path / 'missing')], 'no such bag')):
        result = subprocess.run([sys.executable, str(DEMO), *arguments, '--out',
                                 str(tmp_path)], cwd=REPO_ROOT, env=child_env,
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, result.stderr
        assert reason in result.stderr and len(result.stderr.strip().splitlines()) == 1
