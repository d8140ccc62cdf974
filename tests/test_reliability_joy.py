"""Issue 14 items 1 and 5: /joy stamps that jump, and /joy floods, through heuristic_model.

A stamp far ahead of its arrival or going backwards is timed by its arrival instead (one
throttled warning); a flood is drained completely, so every update holds the latest
message due; NaN floods give one warning per period, not one per message.
"""

from pathlib import Path
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_helpers import spin_until
from test_graph_nodes import joy, parameters, Probe, SCENARIO

from shared_autonomy_planner.heuristics.joy_timeline import JoyTimeline

FLOOD_CHILD = Path(__file__).with_name('joy_flood_child.py')


def test_timeline_keeps_sane_stamps_exactly_and_survives_late_arrivals():
    timeline = JoyTimeline(tolerance_s=2.0)
    # Arrivals late and bursty (a loaded executor): the stamps are kept.
    arrivals = [50.0, 50.9, 50.9, 50.9, 52.0, 52.0]
    times = [timeline.time_of(1000.0 + 0.02 * k, arrival)
             for k, arrival in enumerate(arrivals)]
    np.testing.assert_allclose(times, [0.02 * k for k in range(6)])
    assert timeline.rejected == 0


def test_timeline_rejects_a_stamp_a_day_ahead_and_follows_the_stream_after_it():
    timeline = JoyTimeline(tolerance_s=2.0)
    times = [timeline.time_of(1000.0 + 0.02 * k, 50.0 + 0.02 * k) for k in range(5)]
    times.append(timeline.time_of(1000.1 + 86400.0, 50.1))
    times += [timeline.time_of(1000.0 + 0.02 * k, 50.0 + 0.02 * k) for k in range(6, 10)]
    assert timeline.rejected == 2          # the jump ahead, and the jump back after it
    assert max(times) < 0.2 + 1e-9
    assert all(b >= a for a, b in zip(times, times[1:], strict=False))
    np.testing.assert_allclose(np.diff(times[7:]), 0.02)   # stamps followed again


def test_timeline_rejects_a_first_stamp_of_one_second_then_follows_real_stamps():
    timeline = JoyTimeline()
    timeline.time_of(1.0, 100.0)
    later = [timeline.time_of(1.8e9 + 0.02 * k, 100.02 + 0.02 * k) for k in range(5)]
    assert timeline.rejected == 1 and 'ahead of its arrival' in timeline.last_rejection
    np.testing.assert_allclose(later, [0.02 * (k + 1) for k in range(5)], atol=1e-6)


def test_timeline_times_stamps_that_run_backwards_by_their_arrival():
    timeline = JoyTimeline()
    times = [timeline.time_of(5000.0 - 10.0 * k, 7.0 + 0.02 * k) for k in range(10)]
    assert timeline.rejected == 9 and 'went back 10.000 s' in timeline.last_rejection
    np.testing.assert_allclose(times, [0.02 * k for k in range(10)], atol=1e-9)


def stamped(axes, buttons, seconds):
    from rclpy.time import Time

    message = joy(axes, buttons)
    message.header.stamp = Time(nanoseconds=round(seconds * 1e9)).to_msg()
    return message


def push_script(t):
    if t < 0.2:
        return (0.0, 0.0, 0.0), (1, 0)
    if t < 1.0:
        return (-1.0, 0.0, 0.0), (1, 0)
    return (0.0, 0.0, 0.0), (0, 1)


class ModelUnderTest:
    def __init__(self, context, executor, **overrides):
        from rcl_interfaces.msg import Log
        from sensor_msgs.msg import Joy
        from trajectory_msgs.msg import JointTrajectory
        from visualization_msgs.msg import MarkerArray

        from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode
        from shared_autonomy_planner.nodes.messages import EVENT_QOS, JOY_QUEUE_DEPTH

        values = {'scenario': str(SCENARIO), 'output_dir': '', 'idle_timeout_s': 3.0,
                  **overrides}
        self.executor = executor
        self.node = HeuristicModelNode(context=context,
                                       parameter_overrides=parameters(**values))
        executor.add_node(self.node)
        self.probe = Probe(context, executor)
        self.demonstrations = self.probe.record(JointTrajectory, '/heuristic/demonstration',
                                                EVENT_QOS)
        self.previews = self.probe.record(MarkerArray, '/heuristic/preview')
        self.probe.record(Log, '/rosout', 1000)
        self.publisher = self.probe.node.create_publisher(Joy, '/joy', JOY_QUEUE_DEPTH)

    def warnings(self):
        return self.probe.warnings('heuristic_model')

    def connected(self):
        return spin_until(self.executor, lambda: self.publisher.get_subscription_count() > 0,
                          30)

    def play(self, stamp_of, duration_s, rate_hz=50.0, glitch=None):
        """Publish push_script at ``rate_hz`` for ``duration_s`` while spinning; message k
        is stamped ``stamp_of(k, t)``; ``glitch`` (k, stamp) replaces one message's."""
        start = time.monotonic()
        k = 0
        while (t := time.monotonic() - start) <= duration_s:
            if t >= k / rate_hz:
                stamp = glitch[1] if glitch and glitch[0] == k else stamp_of(k, t)
                self.publisher.publish(stamped(*push_script(t), stamp))
                k += 1
            self.executor.spin_once(timeout_sec=0.002)

    def close(self):
        self.probe.node.destroy_node()
        self.node.destroy_node()


def demonstration_duration(message):
    last = message.points[-1].time_from_start
    return last.sec + last.nanosec * 1e-9


@pytest.fixture
def model(ros_context, ros_executor):
    harness = ModelUnderTest(ros_context, ros_executor)
    try:
        yield harness
    finally:
        harness.close()


def test_a_joy_stamped_a_day_ahead_neither_freezes_nor_stretches_the_demonstration(model):
    assert model.connected()
    now = model.node.get_clock().now().nanoseconds * 1e-9
    model.play(lambda k, t: now + t, duration_s=1.2, glitch=(20, now + 86_400.0))
    assert spin_until(model.executor, lambda: model.demonstrations, 30)
    assert demonstration_duration(model.demonstrations[0]) < 2.0
    stamp_warnings = [w for w in model.warnings() if 'timed by its arrival' in w]
    assert stamp_warnings and 'ahead of its arrival' in stamp_warnings[0]
    assert len(stamp_warnings) == 1, stamp_warnings   # the jump back is held back
    previews = len(model.previews)                    # the preview still runs
    assert spin_until(model.executor, lambda: len(model.previews) >= previews + 3, 10)


def test_a_first_joy_stamped_one_second_then_real_stamps_still_gives_a_demonstration(model):
    assert model.connected()
    now = model.node.get_clock().now().nanoseconds * 1e-9
    model.play(lambda k, t: 1.0 if k == 0 else now + t, duration_s=1.2)
    assert spin_until(model.executor, lambda: model.demonstrations, 30)
    assert demonstration_duration(model.demonstrations[0]) < 2.0


def test_stamps_going_back_10_s_per_message_still_give_the_held_trigger_demonstration(model):
    assert model.connected()
    model.play(lambda k, t: 1e6 - 10.0 * k, duration_s=1.2)
    assert spin_until(model.executor, lambda: model.demonstrations, 30)
    assert not any('without a trigger press' in w for w in model.warnings())
    positions = np.array([p.positions for p in model.demonstrations[0].points])
    assert positions[0, 3] - positions[-1, 3] > 0.03     # the box was pushed towards -y
    assert sum('went back' in w for w in model.warnings()) == 1


@pytest.mark.parametrize('nan_every', [0, 10])
def test_a_10_khz_flood_gives_the_offline_demonstration_and_few_warnings(
        ros_context, ros_executor, child_env, nan_every):
    sys.path.insert(0, str(FLOOD_CHILD.parent))
    from joy_flood_child import push_script as flood_script

    from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    count, period = 12_000, 1e-4
    samples = [(k * period, *flood_script(k * period)) for k in range(count)
               if not (nan_every and k % nan_every == 1)]
    offline = demonstration_from_joy_samples(samples, load_push_scenario(SCENARIO))
    model = ModelUnderTest(ros_context, ros_executor, idle_timeout_s=5.0)
    child = subprocess.Popen([sys.executable, str(FLOOD_CHILD), str(count), str(period),
                              str(nan_every)], env=child_env, stdout=subprocess.PIPE,
                             text=True)
    started = time.monotonic()
    try:
        assert spin_until(ros_executor, lambda: model.demonstrations, 90)
        flooded_s = time.monotonic() - started
        spin_until(ros_executor, lambda: False, 0.5)
    finally:
        model.close()
        child.wait(timeout=60)
    message = model.demonstrations[0]
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in message.points]
    positions = np.array([p.positions for p in message.points])
    velocities = np.array([p.velocities for p in message.points])[:, 0:2]
    np.testing.assert_allclose(times, offline.times, atol=1e-6)
    lost_warnings = [w for w in model.warnings() if 'were lost before they reached' in w]
    if model.node.joy_messages_lost == 0:
        # Nothing lost in transport: every update held exactly the message due.
        assert lost_warnings == []
        np.testing.assert_allclose(positions[:, 0:2], offline.pusher_xy, atol=1e-9)
        np.testing.assert_allclose(positions[:, 2:5], offline.box_pose, atol=1e-9)
    else:
        # The publisher (keep_last) dropped messages this starved node had not taken yet:
        # an update that could not hold its due message is never silent. Each update
        # whose velocity is not the offline one is counted and said in a warning.
        stale = int(np.sum(np.any(np.abs(velocities - offline.pusher_velocity) > 1e-9,
                                  axis=1)))
        assert lost_warnings, model.warnings()
        assert stale <= model.node.updates_maybe_stale, (stale, lost_warnings)
    nan_warnings = [w for w in model.warnings() if 'NaN' in w]
    if nan_every:
        # one per 5 s throttle period (the flood lasts longer on a starved machine)
        assert 1 <= len(nan_warnings) <= 2 + flooded_s / 5.0, nan_warnings
    else:
        assert nan_warnings == []


def test_save_demonstration_leaves_the_whole_file_or_none(tmp_path):
    from shared_autonomy_planner.heuristics.demonstration import (
        load_demonstration,
        save_demonstration,
    )
    from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    samples = [(k / 50.0, *push_script(k / 50.0)) for k in range(60)]
    demonstration = demonstration_from_joy_samples(samples, load_push_scenario(SCENARIO))
    path = tmp_path / 'demo.json'
    save_demonstration(demonstration, path)
    np.testing.assert_allclose(load_demonstration(path).times, demonstration.times)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['demo.json']
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    with pytest.raises(OSError):
        save_demonstration(demonstration, blocker / 'demo.json')


def test_an_unwritable_output_dir_costs_the_file_not_the_demonstration(
        ros_context, ros_executor, tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    model = ModelUnderTest(ros_context, ros_executor, output_dir=str(blocker / 'out'))
    try:
        assert model.connected()
        model.play(lambda k, t: 0.0, duration_s=1.2)
        assert spin_until(ros_executor, lambda: model.demonstrations, 30)
        assert spin_until(ros_executor, lambda: any('not written' in w
                                                    for w in model.warnings()), 10)
        # Still running: a second demonstration is published too.
        spin_until(ros_executor, lambda: False, 0.3)
        model.play(lambda k, t: 0.0, duration_s=1.2)
        assert spin_until(ros_executor, lambda: len(model.demonstrations) == 2, 30)
    finally:
        model.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a_file']
    assert blocker.read_text() == ''


SESSION = SCENARIO.parents[2] / 'data' / 'sessions' / 'fig4_a'


def test_a_restamped_replay_under_load_gives_the_offline_demonstration(
        ros_context, ros_executor, child_env):
    """Default restamp: true, with two CPU burners beside it: the replay's stamps keep the
    recording's timing, so heuristic_model builds exactly the session's offline
    demonstration (as the README says)."""
    from joy_test_helpers import start_node

    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    offline = demonstration_from_joy_samples(read_joy_samples(SESSION),
                                             load_push_scenario(SCENARIO))
    burners = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
               for _ in range(2)]
    model = ModelUnderTest(ros_context, ros_executor, idle_timeout_s=5.0)
    replay = None
    try:
        assert model.connected()
        replay = start_node('joy_replay', {'bag': str(SESSION), 'wait_for_subscribers': 1},
                            child_env)
        assert spin_until(ros_executor, lambda: model.demonstrations, 120)
    finally:
        for burner in burners:
            burner.kill()
            burner.wait()
        if replay is not None:
            replay.communicate(timeout=60)
        model.close()
    message = model.demonstrations[0]
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in message.points]
    positions = np.array([p.positions for p in message.points])
    np.testing.assert_allclose(times, offline.times, atol=1e-6)
    np.testing.assert_allclose(positions[:, 0:2], offline.pusher_xy, atol=1e-9)
    np.testing.assert_allclose(positions[:, 2:5], offline.box_pose, atol=1e-9)
    np.testing.assert_array_equal(positions[:, 6].astype(int), offline.face)


def test_a_stopped_model_that_loses_joy_says_so_and_counts_every_stale_update(
        ros_context, ros_executor, child_env):
    """A starved node, made certain: the real heuristic_model is SIGSTOPped while a
    keep_last (depth 10) reliable publisher sends 7,000 messages, so the publisher drops
    what the node never acknowledged. The updates that could not hold their due message
    are counted and said; every one that differs from the offline model is among them."""
    import re
    import signal

    from rclpy.qos import QoSProfile
    from rclpy.time import Time
    from ros_helpers import installed_executable
    from sensor_msgs.msg import Joy
    from trajectory_msgs.msg import JointTrajectory

    from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
    from shared_autonomy_planner.nodes.messages import EVENT_QOS
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    sys.path.insert(0, str(FLOOD_CHILD.parent))
    from joy_flood_child import push_script

    period, count = 1e-4, 12_000
    node = subprocess.Popen(
        [str(installed_executable('shared_autonomy_planner', 'heuristic_model')),
         '--ros-args', '-p', f'scenario:={SCENARIO}', '-p', "output_dir:=''",
         '-p', 'idle_timeout_s:=30.0'],
        env=child_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe = Probe(ros_context, ros_executor)
    demonstrations = probe.record(JointTrajectory, '/heuristic/demonstration', EVENT_QOS)
    publisher = probe.node.create_publisher(Joy, '/joy', QoSProfile(depth=10))

    def send(k):
        axes, buttons = push_script(k * period)
        message = Joy()
        message.header.stamp = Time(nanoseconds=round((1000.0 + k * period) * 1e9)).to_msg()
        message.axes, message.buttons = list(axes), list(buttons)
        publisher.publish(message)

    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() >= 1, 60)
        spin_until(ros_executor, lambda: False, 1.0)
        for k in range(2000):
            send(k)
        spin_until(ros_executor, lambda: False, 1.0)
        node.send_signal(signal.SIGSTOP)
        for k in range(2000, 9000):
            send(k)
        spin_until(ros_executor, lambda: False, 1.0)
        node.send_signal(signal.SIGCONT)
        spin_until(ros_executor, lambda: False, 1.0)
        for k in range(9000, count):
            send(k)
        assert spin_until(ros_executor, lambda: demonstrations, 90)
        spin_until(ros_executor, lambda: False, 2.0)   # a late loss report is said too
    finally:
        node.send_signal(signal.SIGCONT)
        node.send_signal(signal.SIGINT)
        output, _ = node.communicate(timeout=30)
    samples = [(k * period, *push_script(k * period)) for k in range(count)]
    offline = demonstration_from_joy_samples(samples, load_push_scenario(SCENARIO))
    points = demonstrations[0].points
    same = len(offline.times)
    velocities = np.array([p.velocities for p in points[:same]])[:, 0:2]
    # The last 3,000 are sent as fast as the first 2,000 and can lose some too; losing
    # the first end presses ends the demonstration later, never earlier. Each update
    # past the offline end holds an older /joy than the one due, so it is stale too.
    assert len(points) >= same, output[-3000:]
    stale = len(points) - same + int(np.sum(np.any(
        np.abs(velocities - offline.pusher_velocity[:len(velocities)]) > 1e-9, axis=1)))
    counted = [int(n) for n in re.findall(r'(\d+) updates may hold an older /joy', output)]
    counted += [int(n) for n in re.findall(r'\((\d+) in all\)', output)]
    assert 'were lost before they reached this node' in output, output[-3000:]
    assert stale <= max(counted, default=0), (stale, output[-3000:])
    assert stale > 0 or max(counted) > 0, output[-3000:]
