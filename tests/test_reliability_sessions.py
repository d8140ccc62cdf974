"""Issue 14 item 7d: ``sa-plan --session`` reads a bag whose writer died, as it is given.

A real ``joy_record`` is SIGKILLed while it records a session, which leaves no
metadata.yaml and an mcap without footer or summary (or a sqlite3 file with a WAL). The
core's reader recovers the complete chunks or rows itself, as ``ros2 bag reindex`` would,
and says so in one line; ``sa-plan`` plans on it. The recovered demonstration is the one
the same messages give out of a cleanly closed bag, and the core's reader and
joystick_bridge's (joy_replay's) agree on every crashed bag. A storage file that holds
nothing usable is still one line and exit 2.
"""

import json
import os
import signal
import subprocess
import sys
import time

from joy_test_helpers import start_node
import numpy as np
import pytest
from ros_helpers import REPO_ROOT, spin_until
from test_joy_record_replay import make_node

from joystick_bridge.bag_io import BagWriter, read_joy_session
from shared_autonomy_planner.bag_recovery import recover_messages
from shared_autonomy_planner.errors import SessionError
from shared_autonomy_planner.heuristics.joystick import (
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

FIG4 = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO_ROOT / 'data' / 'sessions' / 'fig4_a'
TIMEOUT = 60.0
RECOVERED = 'as ros2 bag reindex would'


def record_and_kill(tmp_path, ros_context, ros_executor, child_env, storage):
    """fig4_a played at its own pace into a real joy_record, which is then SIGKILLed.

    Each message carries its index as a fourth axis (the model reads axes 0 to 2).
    Returns (bag directory, number of messages published).
    """
    from rclpy.duration import Duration
    from sensor_msgs.msg import Joy

    samples = read_joy_samples(SESSION)
    bag = tmp_path / f'crashed_{storage}'
    recorder = start_node('joy_record', {'output': str(bag), 'storage': storage}, child_env)
    node = make_node(ros_context, ros_executor, f'crash_{storage}')
    try:
        publisher = node.create_publisher(Joy, 'joy', 1000)
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() >= 1,
                          TIMEOUT)
        spin_until(ros_executor, lambda: False, 0.5)
        start = time.monotonic()
        for index, (t, axes, buttons) in enumerate(samples):
            while time.monotonic() < start + t:
                ros_executor.spin_once(timeout_sec=0.0005)
            message = Joy()
            message.header.stamp = node.get_clock().now().to_msg()
            message.header.frame_id = 'joy'
            message.axes = [*axes, float(index)]
            message.buttons = list(buttons)
            publisher.publish(message)
        # the recorder's side may match after ours: delivered once it acknowledged them all
        assert publisher.wait_for_all_acked(Duration(seconds=TIMEOUT))
        spin_until(ros_executor, lambda: False, 1.5)   # the last flushes run
    finally:
        recorder.send_signal(signal.SIGKILL)
        recorder.communicate(timeout=TIMEOUT)
        node.destroy_node()
    assert not (bag / 'metadata.yaml').exists()          # the writer never closed
    return bag, len(samples)


def rewritten_cleanly(crashed, target, storage):
    """The messages of ``crashed`` (its CDR bytes and bag times) in a bag closed properly."""
    storage_file, = (p for p in crashed.iterdir() if p.suffix in ('.mcap', '.db3'))
    remains = recover_messages(storage_file)
    writer = BagWriter(target, storage)
    writer.add_topic('/joy', 'sensor_msgs/msg/Joy')
    for topic, stamp, data in remains.messages:
        writer.write(topic, stamp, data)
    writer.close()
    assert (target / 'metadata.yaml').is_file()
    return target


def sa_plan(session):
    """``sa-plan fig4 --condition C4 --no-repair --session SESSION --json`` as a process."""
    return subprocess.run([sys.executable, '-m', 'shared_autonomy_planner.cli.plan', str(FIG4),
                           '--condition', 'C4', '--no-repair', '--session', str(session),
                           '--json'], capture_output=True, text=True, timeout=600)


def assert_demonstrations_equal(actual, expected):
    np.testing.assert_array_equal(actual.times, expected.times)
    np.testing.assert_array_equal(actual.pusher_xy, expected.pusher_xy)
    np.testing.assert_array_equal(actual.box_pose, expected.box_pose)
    np.testing.assert_array_equal(actual.mode, expected.mode)
    np.testing.assert_array_equal(actual.face, expected.face)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sa_plan_plans_on_a_bag_whose_recorder_was_killed_and_says_so_once(
        tmp_path, ros_context, ros_executor, child_env, storage):
    crashed, published = record_and_kill(tmp_path, ros_context, ros_executor, child_env,
                                         storage)
    storage_file, = (p for p in crashed.iterdir() if p.suffix in ('.mcap', '.db3'))
    if storage == 'sqlite3':
        assert storage_file.with_name(storage_file.name + '-wal').exists()

    # The core's reader, as sa-plan calls it: the complete messages, in order, one line.
    lines = []
    samples = read_joy_samples(crashed, report=lines.append)
    assert len(lines) == 1 and 'was not closed (it has no metadata.yaml)' in lines[0]
    assert RECOVERED in lines[0] and f'recovered {len(samples)} complete' in lines[0]
    indices = [round(axes[3]) for _, axes, _ in samples]
    assert indices == list(range(len(indices)))           # a prefix: none lost, no gaps
    assert len(indices) >= published - 50, f'{len(indices)} of {published} recovered'

    # joy_replay's reader gives the same messages at the same times.
    session = read_joy_session(crashed)
    assert RECOVERED in session.recovered
    first = session.samples[0].timestamp_ns
    assert [((s.timestamp_ns - first) * 1e-9, s.axes, s.buttons) for s in session.samples] \
        == samples

    # The same messages out of a cleanly closed bag give the same demonstration.
    clean = rewritten_cleanly(crashed, tmp_path / f'clean_{storage}', storage)
    clean_lines = []
    clean_samples = read_joy_samples(clean, report=clean_lines.append)
    assert clean_lines == [] and clean_samples == samples
    scenario = load_push_scenario(FIG4)
    recovered = demonstration_from_joy_samples(samples, scenario)
    assert_demonstrations_equal(recovered, demonstration_from_joy_samples(clean_samples,
                                                                          scenario))

    # sa-plan as a process: a plan, and the recovery said in one line on stderr.
    done = sa_plan(crashed)
    assert done.returncode in (0, 1), done.stderr[-2000:]
    said = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(said) == 1 and said[0].startswith('sa-plan: bag ') and RECOVERED in said[0], \
        done.stderr[-2000:]
    plan = json.loads(done.stdout)
    assert plan['task'] == 'pushing' and plan['states']
    done_clean = sa_plan(clean)
    assert done_clean.returncode in (0, 1) and done_clean.stderr.strip() == '', \
        done_clean.stderr[-2000:]
    plan_clean = json.loads(done_clean.stdout)
    # C4 without repair fixes the contact modes and faces from the demonstration.
    assert plan['modes'] == plan_clean['modes'] and plan['faces'] == plan_clean['faces']
    assert plan['knots'] == plan_clean['knots']


def killed_sqlite3_writer(tmp_path):
    """A bag written as rosbags writes sqlite3 (rollback journal, no WAL), its writer
    SIGKILLed after committing 40 messages and while 40 more are uncommitted."""
    bag = tmp_path / 'journal'
    script = f"""
import os, signal
from pathlib import Path
from joystick_bridge.bag_io import JoySample, serialize_joy, TYPESTORE
from rosbags.rosbag2 import StoragePlugin, Writer
writer = Writer(Path({str(bag)!r}), version=9, storage_plugin=StoragePlugin.SQLITE3)
writer.open()
connection = writer.add_connection('/joy', 'sensor_msgs/msg/Joy', typestore=TYPESTORE)
def write(k):
    stamp = 1_700_000_000_000_000_000 + k * 20_000_000
    sample = JoySample(stamp, stamp, 'joy', (0.0, -0.5, 0.0, float(k)), (1, 0))
    writer.write(connection, stamp, serialize_joy(sample))
for k in range(40):
    write(k)
writer.storage.conn.commit()
for k in range(40, 80):
    write(k)
os.kill(os.getpid(), signal.SIGKILL)
"""
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert done.returncode == -signal.SIGKILL, done.stderr[-2000:]
    assert not (bag / 'metadata.yaml').exists()
    return bag


def test_a_sqlite3_bag_killed_inside_a_transaction_gives_its_committed_rows(tmp_path):
    bag = killed_sqlite3_writer(tmp_path)
    assert any(p.name.endswith('-journal') for p in bag.iterdir()), sorted(bag.iterdir())
    lines = []
    samples = read_joy_samples(bag, report=lines.append)
    assert [round(axes[3]) for _, axes, _ in samples] == list(range(40))
    assert len(lines) == 1 and 'recovered 40 complete messages' in lines[0]
    session = read_joy_session(bag)
    assert [s.axes for s in session.samples] == [axes for _, axes, _ in samples]


def damaged_storage(tmp_path, kind):
    """A bag directory without metadata.yaml whose one storage file holds nothing usable."""
    bag = tmp_path / kind
    bag.mkdir()
    if kind == 'garbage_mcap':
        (bag / f'{kind}_0.mcap').write_bytes(os.urandom(4096))
    elif kind == 'garbage_db3':
        (bag / f'{kind}_0.db3').write_bytes(b'SQLite format 3\x00' + os.urandom(4096))
    elif kind == 'truncated_mcap':
        source = SESSION / 'fig4_a.mcap'
        (bag / f'{kind}_0.mcap').write_bytes(source.read_bytes()[:40])
    else:
        (bag / f'{kind}_0.mcap').write_bytes(b'')
    return bag


@pytest.mark.parametrize(('kind', 'reason'), [
    ('garbage_mcap', 'not an mcap file'),
    ('garbage_db3', 'not a readable rosbag2 sqlite3 file'),
    ('truncated_mcap', 'holds no complete message'),
    ('empty_mcap', 'the mcap file is empty'),
])
def test_sa_plan_on_a_storage_file_with_nothing_usable_is_one_line_and_exit_2(
        tmp_path, kind, reason):
    bag = damaged_storage(tmp_path, kind)
    with pytest.raises(SessionError, match=reason):
        read_joy_samples(bag, report=pytest.fail)
    done = subprocess.run([sys.executable, '-m', 'shared_autonomy_planner.cli.plan', str(FIG4),
                           '--condition', 'C4', '--session', str(bag)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('sa-plan: ') and reason in lines[0], \
        done.stderr[-2000:]
