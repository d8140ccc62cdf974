"""Replayed sessions drive simulated time: joy_replay ``clock: true`` and ``use_sim_time``.

joy_replay publishes /clock from the recorded time (as ``ros2 bag play --clock`` does);
heuristic_model, started with ``use_sim_time: true``, then builds the same demonstration
from the session whether it is played at rate 1 or rate 4, and it is the one the session
gives offline (the plan is a deterministic function of it).
"""

import signal
import subprocess

import numpy as np
from ros_helpers import INSTALL_DIR, installed_executable, spin_until

from joystick_bridge.bag_io import read_joy_session

SHARE = INSTALL_DIR / 'shared_autonomy_planner' / 'share' / 'shared_autonomy_planner'
SESSION = SHARE / 'data' / 'sessions' / 'fig4_a'
SCENARIO = SHARE / 'config' / 'scenarios' / 'fig4_channel.yaml'
TIMEOUT = 120.0


def replay(rate, env, subscribers=1, bag=SESSION, **extra):
    """joy_replay playing ``bag`` at ``rate`` with ``clock: true``."""
    arguments = [str(installed_executable('joystick_bridge', 'joy_replay')), '--ros-args',
                 '-p', f'bag:={bag}', '-p', f'rate:={float(rate)}', '-p', 'clock:=true',
                 '-p', f'wait_for_subscribers:={subscribers}']
    for name, value in extra.items():
        arguments += ['-p', f'{name}:={value}']
    return subprocess.Popen(arguments, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def stop(*children):
    """SIGINT each child still running, kill one that has not ended 30 s later, and reap
    them all, so that no node of the test outlives it on its domain; return their output."""
    for child in children:
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    outputs = []
    for child in children:
        try:
            output, _ = child.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            child.kill()
            output, _ = child.communicate()
        outputs.append(output or '')
    return outputs


def test_joy_replay_publishes_the_recorded_time_on_clock_and_stamps_with_it(
        ros_context, ros_executor, child_env):
    import rclpy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Joy

    recorded = [sample.timestamp_ns for sample in read_joy_session(SESSION).samples]
    node = rclpy.create_node('clock_probe', context=ros_context)
    ros_executor.add_node(node)
    clocks, joys = [], []
    node.create_subscription(Clock, 'clock', lambda m: clocks.append(
        m.clock.sec * 1_000_000_000 + m.clock.nanosec), 100)
    node.create_subscription(Joy, 'joy', joys.append, 1000)
    process = replay(4.0, child_env)
    try:
        assert spin_until(ros_executor, lambda: process.poll() is not None, TIMEOUT)
        spin_until(ros_executor, lambda: len(joys) == len(recorded), 10.0)
        output = process.stdout.read()
    finally:
        stop(process)
        node.destroy_node()
    assert process.returncode == 0, output
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in joys]
    assert stamps == recorded          # restamped with the simulated time of each message
    assert clocks == sorted(clocks)    # never backwards
    assert clocks[0] >= recorded[0]
    assert clocks[-1] == recorded[-1] + 1_000_000_000   # clock_tail: 1 s after the last
    assert len(clocks) > 1


def node_on_sim_time(package, executable, env, *parameters):
    """An installed node started with ``use_sim_time: true`` and ``-p`` parameters."""
    arguments = [str(installed_executable(package, executable)), '--ros-args',
                 '-p', 'use_sim_time:=true']
    for parameter in parameters:
        arguments += ['-p', parameter]
    return subprocess.Popen(arguments, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def graph_on_sim_time(rate, env, tmp_path, bag=SESSION, with_planner=True, **replay_extra):
    """heuristic_model (and the planner), every node on use_sim_time, fed by joy_replay
    playing ``bag`` at ``rate`` with ``clock: true``; returns the first demonstration (as
    lists), its header stamp, the first plan (as lists, or None without the planner) and
    the model's log."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from trajectory_msgs.msg import JointTrajectory

    from shared_autonomy_planner.nodes.messages import EVENT_QOS, joint_trajectory_lists

    children, outputs = [], []
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = None
    try:
        executor = SingleThreadedExecutor(context=context)
        node = rclpy.create_node('demonstration_probe', context=context)
        executor.add_node(node)
        demonstrations, plans = [], []
        node.create_subscription(JointTrajectory, 'heuristic/demonstration',
                                 demonstrations.append, EVENT_QOS)
        node.create_subscription(JointTrajectory, 'planner/plan', plans.append, EVENT_QOS)
        model = node_on_sim_time('shared_autonomy_planner', 'heuristic_model', env,
                                 f'output_dir:={tmp_path / f"rate_{rate}"}')
        children.append(model)
        if with_planner:
            # no arm here: the plan is published before the planner waits for the robot
            children.append(node_on_sim_time('shared_autonomy_planner', 'planner', env,
                                             'condition:=C4', 'robot_description_timeout_s:=1.0'))
            assert spin_until(executor, lambda: node.count_publishers('planner/plan') > 0
                              and node.count_subscribers('heuristic/demonstration') > 1,
                              TIMEOUT), 'the planner did not come up'
        process = replay(rate, env, subscribers=1, bag=bag, **replay_extra)
        children.append(process)
        assert spin_until(executor, lambda: demonstrations, TIMEOUT), 'no demonstration'
        assert spin_until(executor, lambda: process.poll() is not None, TIMEOUT)
        assert process.returncode == 0, process.stdout.read()
        if with_planner:
            assert spin_until(executor, lambda: plans, TIMEOUT), 'no plan'
    finally:
        outputs = stop(*reversed(children))   # the replay first, then the model, the planner
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
    assert all(child.returncode == 0 for child in children), [c.returncode for c in children]
    plan = joint_trajectory_lists(plans[0]) if with_planner else None
    return (joint_trajectory_lists(demonstrations[0]), demonstrations[0].header.stamp, plan,
            dict(zip(reversed(children), outputs, strict=True))[model])


def test_a_session_at_rate_4_on_sim_time_gives_the_demonstration_and_plan_of_rate_1(
        tmp_path, child_env):
    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    at_rate_1, stamp_1, plan_1, log_1 = graph_on_sim_time(1.0, child_env, tmp_path)
    at_rate_4, stamp_4, plan_4, log_4 = graph_on_sim_time(4.0, child_env, tmp_path)
    # At rate 4 the stamps (simulated time) run four times as fast as the system clock;
    # checked against the simulated clock, not one is refused.
    assert 'timed by its arrival' not in log_1 + log_4, log_4
    assert at_rate_4.times == at_rate_1.times
    np.testing.assert_array_equal(at_rate_4.positions, at_rate_1.positions)
    np.testing.assert_array_equal(at_rate_4.velocities, at_rate_1.velocities)
    # the plan is the planner's (a deterministic function of the demonstration)
    assert plan_4.times == plan_1.times
    np.testing.assert_array_equal(plan_4.positions, plan_1.positions)
    # Stamped on simulated time: within the recording, not the wall clock's now.
    samples = read_joy_session(SESSION).samples
    for stamp in (stamp_1, stamp_4):
        nanoseconds = stamp.sec * 1_000_000_000 + stamp.nanosec
        assert samples[0].timestamp_ns <= nanoseconds <= samples[-1].timestamp_ns + 10**9
    offline = demonstration_from_joy_samples(
        read_joy_samples(SESSION), load_push_scenario(SCENARIO)).to_joint_trajectory()
    np.testing.assert_allclose(at_rate_1.times, offline.times, atol=1e-12)
    np.testing.assert_allclose(at_rate_1.positions, offline.positions, atol=1e-12)


def test_the_idle_timeout_runs_on_simulated_time(tmp_path, child_env):
    """A session without the end press ends by the idle timeout, measured on /clock: at
    rate 4 the 3 s of recorded silence (in ``clock_tail``) pass in 0.75 s of wall time,
    and once /clock stops nothing else would end it."""
    from joy_test_helpers import write_joy_bag

    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    samples = read_joy_session(SESSION).samples[:-1]   # the end press left out
    assert not any(sample.buttons[1] for sample in samples)
    bag = write_joy_bag(tmp_path / 'no_end_press', [
        (sample.timestamp_ns, sample.axes, sample.buttons) for sample in samples])
    demonstration, _, _, log = graph_on_sim_time(4.0, child_env, tmp_path, bag=bag,
                                                 with_planner=False, clock_tail=5.0)
    assert 'demonstration ended (no /joy for 3 s)' in log, log
    offline = demonstration_from_joy_samples(
        read_joy_samples(bag), load_push_scenario(SCENARIO)).to_joint_trajectory()
    np.testing.assert_allclose(demonstration.times, offline.times, atol=1e-12)
    np.testing.assert_allclose(demonstration.positions, offline.positions, atol=1e-12)
