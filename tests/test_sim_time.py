"""Replayed sessions drive simulated time: joy_replay ``clock: true`` and ``use_sim_time``.

joy_replay publishes /clock from the recorded time (as ``ros2 bag play --clock`` does);
heuristic_model, started with ``use_sim_time: true``, then builds the same demonstration
from the session whether it is played at rate 1 or rate 4, and it is the one the session
gives offline (the plan is a deterministic function of it).
"""

import signal
import subprocess

import numpy as np
import pytest
from ros_helpers import INSTALL_DIR, installed_executable, spin_until

from joystick_bridge.bag_io import read_joy_session

SHARE = INSTALL_DIR / 'shared_autonomy_planner' / 'share' / 'shared_autonomy_planner'
SESSION = SHARE / 'data' / 'sessions' / 'fig4_a'
SCENARIO = SHARE / 'config' / 'scenarios' / 'fig4_channel.yaml'
TIMEOUT = 120.0


def replay(rate, env, subscribers=1, **extra):
    arguments = [str(installed_executable('joystick_bridge', 'joy_replay')), '--ros-args',
                 '-p', f'bag:={SESSION}', '-p', f'rate:={float(rate)}', '-p', 'clock:=true',
                 '-p', f'wait_for_subscribers:={subscribers}']
    for name, value in extra.items():
        arguments += ['-p', f'{name}:={value}']
    return subprocess.Popen(arguments, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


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
        if process.poll() is None:
            process.kill()
        node.destroy_node()
    assert process.returncode == 0, output
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in joys]
    assert stamps == recorded          # restamped with the simulated time of each message
    assert clocks == sorted(clocks)    # never backwards
    assert clocks[0] >= recorded[0]
    assert clocks[-1] == recorded[-1] + 1_000_000_000   # clock_tail: 1 s after the last
    assert len(clocks) > 1


def demonstration_on_sim_time(rate, env, tmp_path):
    """The demonstration heuristic_model (use_sim_time) publishes for the session at rate."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from trajectory_msgs.msg import JointTrajectory

    from shared_autonomy_planner.nodes.messages import EVENT_QOS, joint_trajectory_lists

    model = subprocess.Popen(
        [str(installed_executable('shared_autonomy_planner', 'heuristic_model')), '--ros-args',
         '-p', 'use_sim_time:=true', '-p', f'output_dir:={tmp_path / f"rate_{rate}"}'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    node = rclpy.create_node('demonstration_probe', context=context)
    executor.add_node(node)
    received = []
    node.create_subscription(JointTrajectory, 'heuristic/demonstration', received.append,
                             EVENT_QOS)
    process = None
    try:
        process = replay(rate, env, subscribers=1)
        assert spin_until(executor, lambda: received, TIMEOUT), 'no demonstration'
        assert spin_until(executor, lambda: process.poll() is not None, TIMEOUT)
        assert process.returncode == 0, process.stdout.read()
    finally:
        for child in (process, model):
            if child is not None and child.poll() is None:
                child.send_signal(signal.SIGINT)
                try:
                    child.communicate(timeout=30)
                except subprocess.TimeoutExpired:   # never leave a node on the domain
                    child.kill()
                    child.communicate()
        node.destroy_node()
        context.try_shutdown()
    assert model.returncode == 0
    return joint_trajectory_lists(received[0]), received[0].header.stamp


@pytest.mark.xfail(strict=False, reason=(
    'known defect, issue 15 open: since the stamp-sanity filter and the start at the first '
    'non-idle input, heuristic_model on sim time at rate 4 ends the demonstration early'))
def test_a_session_at_rate_4_on_sim_time_gives_the_demonstration_of_rate_1(tmp_path,
                                                                          child_env):
    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    at_rate_1, stamp_1 = demonstration_on_sim_time(1.0, child_env, tmp_path)
    at_rate_4, stamp_4 = demonstration_on_sim_time(4.0, child_env, tmp_path)
    assert at_rate_4.times == at_rate_1.times
    np.testing.assert_array_equal(at_rate_4.positions, at_rate_1.positions)
    np.testing.assert_array_equal(at_rate_4.velocities, at_rate_1.velocities)
    # Stamped on simulated time: within the recording, not the wall clock's now.
    samples = read_joy_session(SESSION).samples
    for stamp in (stamp_1, stamp_4):
        nanoseconds = stamp.sec * 1_000_000_000 + stamp.nanosec
        assert samples[0].timestamp_ns <= nanoseconds <= samples[-1].timestamp_ns + 10**9
    offline = demonstration_from_joy_samples(
        read_joy_samples(SESSION), load_push_scenario(SCENARIO)).to_joint_trajectory()
    np.testing.assert_allclose(at_rate_1.positions, offline.positions, atol=1e-12)
