"""joy_record and joy_replay as separate processes, through DDS, with real rosbag2 files."""

import signal
import time

from joy_test_helpers import (
    joy_series,
    JoyCollector,
    run_node,
    start_node,
    stop_node,
    string_bytes,
    TYPESTORE,
    write_bag,
    write_joy_bag,
)
import pytest
from ros_helpers import spin_until
from rosbags.rosbag2 import Reader

TIMEOUT = 60.0


def make_node(ros_context, ros_executor, name):
    import rclpy

    node = rclpy.create_node(name, context=ros_context)
    ros_executor.add_node(node)
    return node


def publish_series(ros_executor, node, series):
    """Publish (gap_s, axes, buttons) on /joy with those gaps; return when each went out."""
    from rclpy.duration import Duration
    from sensor_msgs.msg import Joy

    publisher = node.create_publisher(Joy, 'joy', 100)
    assert spin_until(ros_executor, lambda: publisher.get_subscription_count() >= 1, TIMEOUT)
    spin_until(ros_executor, lambda: False, 0.5)  # let the recorder's side match too
    for gap, axes, buttons in series:
        spin_until(ros_executor, lambda: False, gap)
        message = Joy()
        message.header.stamp = node.get_clock().now().to_msg()
        message.header.frame_id = 'joy'
        message.axes = list(axes)
        message.buttons = list(buttons)
        publisher.publish(message)
    # the recorder's side may match after ours: delivered once it acknowledged them all
    assert publisher.wait_for_all_acked(Duration(seconds=TIMEOUT))
    spin_until(ros_executor, lambda: False, 0.5)
    node.destroy_publisher(publisher)


def read_bag(path):
    with Reader(path) as reader:
        topics = {name: info.msgtype for name, info in reader.topics.items()}
        rows = [(connection.topic, timestamp, TYPESTORE.deserialize_cdr(data, connection.msgtype))
                for connection, timestamp, data in reader.messages()]
    return topics, rows


def replay(ros_executor, node, bag, child_env, count, **params):
    """Run joy_replay on ``bag``; return (exit code, output, received messages)."""
    joy = JoyCollector(node)
    process = start_node('joy_replay', {'bag': str(bag), **params}, child_env)
    try:
        spin_until(ros_executor, lambda: len(joy.messages) >= count and process.poll() is not None,
                   TIMEOUT)
        spin_until(ros_executor, lambda: False, 0.2)  # nothing more arrives
        output, _ = process.communicate(timeout=TIMEOUT)
    finally:
        node.destroy_subscription(joy.subscription)
        if process.poll() is None:
            stop_node(process)
    return process.returncode, output, joy.messages


def stamps_s(messages):
    return [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in messages]


def assert_timing_preserved(recorded_ns, messages, rate):
    """Gaps between publications (replay stamps them) over recorded gaps / rate, within 10 %."""
    sent = stamps_s(messages)
    recorded = [t * 1e-9 for t in recorded_ns]
    total_ratio = (sent[-1] - sent[0]) / ((recorded[-1] - recorded[0]) / rate)
    assert total_ratio == pytest.approx(1.0, abs=0.1)
    gaps = [(b - a) / ((d - c) / rate) for a, b, c, d in
            zip(sent, sent[1:], recorded, recorded[1:], strict=False)]
    gaps.sort()
    assert gaps[len(gaps) // 2] == pytest.approx(1.0, abs=0.1)  # median gap ratio


def test_record_with_sigterm_then_replay_at_rate_1_and_4(
        tmp_path, ros_context, ros_executor, child_env):
    bag = tmp_path / 'session'
    recorder = start_node('joy_record', {'output': str(bag)}, child_env)
    node = make_node(ros_context, ros_executor, 'record_replay_test')
    gaps = [0.02, 0.05, 0.1, 0.03, 0.08]
    series = [(gaps[i % len(gaps)], (0.1 * (i % 10), -0.5, float(i)), (i % 2, int(i > 30)))
              for i in range(40)]
    try:
        publish_series(ros_executor, node, series)
    finally:
        code, output = stop_node(recorder, signal.SIGTERM)
    assert code == 0, output
    assert f'recorded 40 messages (/joy: 40) to {bag}' in output

    # SIGTERM finalised the bag: rosbags reads it, metadata included.
    topics, rows = read_bag(bag)
    assert topics == {'/joy': 'sensor_msgs/msg/Joy'}
    assert (bag / 'metadata.yaml').is_file() and (bag / 'session.mcap').is_file()
    assert [round(float(m.axes[2])) for _, _, m in rows] == list(range(40))
    recorded_ns = [timestamp for _, timestamp, _ in rows]

    for rate in (1.0, 4.0):
        code, output, received = replay(ros_executor, node, bag, child_env, 40, rate=rate)
        assert code == 0, output
        assert 'replay finished: sent 40 messages on /joy' in output
        assert len(received) == 40
        assert [tuple(round(v, 5) for v in m.axes) for m in received] == \
            [tuple(round(v, 5) for v in axes) for _, axes, _ in series]
        assert [tuple(m.buttons) for m in received] == [buttons for _, _, buttons in series]
        assert {m.header.frame_id for m in received} == {'joy'}
        assert_timing_preserved(recorded_ns, received, rate)
    node.destroy_node()


def test_sigint_finalises_a_sqlite3_recording_with_an_extra_topic(
        tmp_path, ros_context, ros_executor, child_env):
    from std_msgs.msg import String

    bag = tmp_path / 'with_chatter'
    recorder = start_node('joy_record', {'output': str(bag), 'storage': 'sqlite3',
                                         'topics': ['/chatter']}, child_env)
    node = make_node(ros_context, ros_executor, 'record_sqlite_test')
    chatter = node.create_publisher(String, 'chatter', 10)
    try:
        publish_series(ros_executor, node, [(0.01, (0.5,), (1,))] * 5)
        # The recorder subscribes to /chatter once it sees its type in the graph.
        deadline = time.monotonic() + TIMEOUT
        while chatter.get_subscription_count() < 1 and time.monotonic() < deadline:
            spin_until(ros_executor, lambda: False, 0.1)
        spin_until(ros_executor, lambda: False, 0.5)
        for index in range(3):
            chatter.publish(String(data=f'hello {index}'))
        spin_until(ros_executor, lambda: False, 0.5)
    finally:
        code, output = stop_node(recorder, signal.SIGINT)
        node.destroy_node()
    assert code == 0, output
    topics, rows = read_bag(bag)
    assert topics == {'/joy': 'sensor_msgs/msg/Joy', '/chatter': 'std_msgs/msg/String'}
    assert [m.data for topic, _, m in rows if topic == '/chatter'] == [f'hello {i}'
                                                                       for i in range(3)]
    assert sum(topic == '/joy' for topic, _, _ in rows) == 5
    assert (bag / 'with_chatter.db3').is_file()


def test_sqlite3_bag_with_a_distractor_replays_only_the_joy_messages(
        tmp_path, ros_context, ros_executor, child_env):
    from sensor_msgs.msg import Joy
    from std_msgs.msg import String

    series = joy_series(30, period_ns=20_000_000)
    bag = write_joy_bag(tmp_path / 'bag', series, storage='sqlite3', extra={
        ('/joy_text', 'std_msgs/msg/String'): [(t + 5, string_bytes('x')) for t, _, _ in series],
    })
    node = make_node(ros_context, ros_executor, 'replay_distractor_test')
    others = []
    node.create_subscription(String, 'joy_text', others.append, 100)
    code, output, received = replay(ros_executor, node, bag, child_env, 30, restamp=False)
    node.destroy_node()
    assert code == 0, output
    assert 'sent 30 messages' in output
    assert all(isinstance(m, Joy) for m in received)
    assert [m.axes[2] for m in received] == [float(i) for i in range(30)]
    # restamp:=false keeps the recorded header stamps.
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in received] == \
        [t for t, _, _ in series]
    assert others == []


def test_start_offset_skips_the_beginning(tmp_path, ros_context, ros_executor, child_env):
    series = joy_series(20, period_ns=10_000_000)
    bag = write_joy_bag(tmp_path / 'bag', series, storage='mcap', version=8)
    node = make_node(ros_context, ros_executor, 'replay_offset_test')
    code, output, received = replay(ros_executor, node, bag, child_env, 10, start_offset=0.1)
    node.destroy_node()
    assert code == 0, output
    assert [m.axes[2] for m in received] == [float(i) for i in range(10, 20)]


def test_replay_without_subscribers_waits_then_plays_anyway(tmp_path, child_env):
    bag = write_joy_bag(tmp_path / 'bag', joy_series(3, 1_000_000))
    code, stdout, stderr = run_node('joy_replay', {'bag': str(bag), 'subscriber_timeout': 0.3},
                                    child_env)
    assert code == 0, stdout + stderr
    assert '0 of 1 subscribers on /joy after 0.3 s; playing anyway' in stdout + stderr
    assert 'sent 3 messages' in stdout + stderr


def joy_and_text_bag(tmp_path):
    return write_joy_bag(tmp_path / 'bag', joy_series(3, 1_000_000), extra={
        ('/text', 'std_msgs/msg/String'): [(1, string_bytes('x'))]})


def truncated_bag(tmp_path):
    bag = write_joy_bag(tmp_path / 'bag', joy_series(300, 1_000_000))
    data = (bag / 'bag.mcap').read_bytes()
    (bag / 'bag.mcap').write_bytes(data[:len(data) // 2])
    return bag


def not_a_bag(tmp_path):
    (tmp_path / 'readme.txt').write_text('not a bag')
    return tmp_path


def text_only_bag(tmp_path):
    return write_bag(tmp_path / 'bag', {('/text', 'std_msgs/msg/String'):
                                        [(1, string_bytes('x'))]})


@pytest.mark.parametrize(('make_bag', 'params', 'message'), [
    (lambda tmp: tmp / 'missing', {}, 'bag {bag} does not exist'),
    (not_a_bag, {}, '{bag} is not a rosbag2 directory (it has no metadata.yaml)'),
    (text_only_bag, {}, 'bag {bag} has no sensor_msgs/msg/Joy topic; its topics: '
                        '/text (std_msgs/msg/String)'),
    (joy_and_text_bag, {'topic': '/text'},
     'topic /text in bag {bag} is std_msgs/msg/String, not sensor_msgs/msg/Joy'),
    (truncated_bag, {}, 'bag {bag} is truncated or corrupt: File end magic is invalid.'),
    (joy_and_text_bag, {'rate': 0.0}, 'rate must be in (0, 1000], got 0.0'),
    (joy_and_text_bag, {'rate': 4}, 'parameter rate must be of type float (for example '
                                    'rate:=1.0)'),
    (joy_and_text_bag, {'start_offset': 10.0},
     'start_offset 10 s is beyond the end of the recording (0.002 s)'),
], ids=['missing', 'not_a_bag', 'no_joy_topic', 'wrong_type', 'truncated', 'rate',
        'rate_type', 'start_offset'])
def test_replay_exits_2_with_one_line_for_bad_input(tmp_path, child_env, make_bag, params,
                                                    message):
    bag = make_bag(tmp_path)
    code, _, stderr = run_node('joy_replay', {'bag': str(bag), **params}, child_env)
    assert code == 2
    assert stderr.strip() == 'joy_replay: error: ' + message.format(bag=bag)


def test_replay_without_a_bag_parameter_exits_2(child_env):
    code, _, stderr = run_node('joy_replay', {}, child_env)
    assert code == 2
    assert stderr.strip() == ('joy_replay: error: parameter bag is required '
                              '(-p bag:=<rosbag2 directory>)')


@pytest.mark.parametrize(('params', 'message'), [
    ({'storage': 'rosbag1'}, "storage must be one of ['mcap', 'sqlite3'], got 'rosbag1'"),
    ({'output': '{existing}'}, 'output {existing} exists already; choose a new name'),
    ({'topics': ['bad name']}, "topics: 'bad name' is not a valid topic name"),
])
def test_record_exits_2_with_one_line_for_bad_input(tmp_path, child_env, params, message):
    existing = tmp_path / 'existing'
    existing.mkdir()
    params = {name: value.format(existing=existing) if isinstance(value, str) else value
              for name, value in params.items()}
    params.setdefault('output', str(tmp_path / 'new'))
    code, _, stderr = run_node('joy_record', params, child_env)
    assert code == 2
    assert stderr.strip() == 'joy_record: error: ' + message.format(existing=existing)
    assert not (tmp_path / 'new').exists()  # nothing half-created


def test_record_without_output_uses_a_timestamped_name(tmp_path, child_env):
    process = start_node('joy_record', {}, child_env, cwd=tmp_path)
    deadline = time.monotonic() + TIMEOUT
    while not list(tmp_path.glob('joy_*')) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    code, output = stop_node(process, signal.SIGTERM)
    assert code == 0, output
    [bag] = tmp_path.glob('joy_*')
    assert len(bag.name) == len('joy_2026_01_01-12_00_00')
    topics, rows = read_bag(bag)
    assert topics == {'/joy': 'sensor_msgs/msg/Joy'} and rows == []


def test_loop_plays_again_until_stopped(tmp_path, ros_context, ros_executor, child_env):
    bag = write_joy_bag(tmp_path / 'bag', joy_series(5, period_ns=10_000_000))
    node = make_node(ros_context, ros_executor, 'replay_loop_test')
    joy = JoyCollector(node)
    process = start_node('joy_replay', {'bag': str(bag), 'loop': True}, child_env)
    try:
        assert spin_until(ros_executor, lambda: len(joy.messages) >= 12, TIMEOUT)
    finally:
        code, output = stop_node(process, signal.SIGINT)
        node.destroy_node()
    assert code == 0, output
    counters = [int(m.axes[2]) for m in joy.messages[:12]]
    assert counters == [0, 1, 2, 3, 4, 0, 1, 2, 3, 4, 0, 1]
    assert 'joy_replay: stopped after sending' in output


def test_the_repository_params_files_start_record_and_replay(tmp_path, child_env):
    from ros_helpers import REPO_ROOT

    bag = write_joy_bag(tmp_path / 'bag', joy_series(3, 1_000_000))
    replay = start_node('joy_replay', {'bag': str(bag), 'subscriber_timeout': 0.2}, child_env,
                        params_file=REPO_ROOT / 'config' / 'joy_replay.yaml')
    output, _ = replay.communicate(timeout=TIMEOUT)
    assert replay.returncode == 0, output
    assert 'sent 3 messages' in output

    recorder = start_node('joy_record', {'output': str(tmp_path / 'rec')}, child_env,
                          params_file=REPO_ROOT / 'config' / 'joy_record.yaml')
    deadline = time.monotonic() + TIMEOUT
    while not (tmp_path / 'rec').exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    code, output = stop_node(recorder, signal.SIGTERM)
    assert code == 0, output
    assert read_bag(tmp_path / 'rec')[0] == {'/joy': 'sensor_msgs/msg/Joy'}
