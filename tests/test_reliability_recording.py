"""Issue 14 item 7: a recording survives SIGKILL and a full disk.

joy_record flushes its bag every half second (sqlite3 in WAL mode commits, mcap closes
its chunk); after SIGKILL at most the last second is lost and joy_replay reads the rest,
recovering the missing metadata.yaml and the complete chunks or rows, as ros2 bag
reindex would, in one line. On a full disk (a small tmpfs) the recorder says so at once,
keeps what it flushed readable and exits 1 with one line.
"""

import os
import signal
import subprocess
import time

from joy_test_helpers import start_node
import pytest
from ros_helpers import spin_until
from test_joy_record_replay import make_node, replay

from joystick_bridge.bag_io import read_joy_session

TIMEOUT = 60.0


def publish_at(ros_executor, node, count, rate_hz):
    """Publish ``count`` /joy messages at ``rate_hz``, axes[2] = index."""
    from rclpy.duration import Duration
    from sensor_msgs.msg import Joy

    publisher = node.create_publisher(Joy, 'joy', 1000)
    assert spin_until(ros_executor, lambda: publisher.get_subscription_count() >= 1, TIMEOUT)
    spin_until(ros_executor, lambda: False, 0.5)
    start = time.monotonic()
    for index in range(count):
        while time.monotonic() < start + index / rate_hz:
            ros_executor.spin_once(timeout_sec=0.0005)
        message = Joy()
        message.header.stamp = node.get_clock().now().to_msg()
        message.header.frame_id = 'joy'
        message.axes = [0.0, 0.0, float(index)]
        message.buttons = [index % 2, 0]
        publisher.publish(message)
    # the recorder's side may match after ours: delivered once it acknowledged them all
    assert publisher.wait_for_all_acked(Duration(seconds=TIMEOUT))
    return publisher


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_loses_at_most_the_last_second_and_replay_recovers_the_rest(
        tmp_path, ros_context, ros_executor, child_env, storage):
    bag = tmp_path / 'session'
    recorder = start_node('joy_record', {'output': str(bag), 'storage': storage}, child_env)
    node = make_node(ros_context, ros_executor, 'crash_test')
    count, rate = 300, 100.0
    try:
        publish_at(ros_executor, node, count, rate)
        spin_until(ros_executor, lambda: False, 1.0)   # one second: the last flushes run
    finally:
        recorder.send_signal(signal.SIGKILL)
        recorder.communicate(timeout=TIMEOUT)
    assert not (bag / 'metadata.yaml').exists()        # the writer never closed
    session = read_joy_session(bag)
    indices = [round(sample.axes[2]) for sample in session.samples]
    assert indices == list(range(len(indices)))        # complete, in order, no gaps
    assert len(indices) >= count - rate, f'{len(indices)} of {count} recovered'
    assert 'was not closed' in session.recovered and 'ros2 bag reindex' in session.recovered

    code, output, received = replay(ros_executor, node, bag, child_env, len(indices))
    node.destroy_node()
    assert code == 0, output
    assert len(received) == len(indices)
    assert sum('as ros2 bag reindex would' in line for line in output.splitlines()) == 1


@pytest.fixture
def small_disk(tmp_path):
    mount_point = tmp_path / 'small_disk'
    mount_point.mkdir()
    done = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs',
                           str(mount_point)], capture_output=True, check=False)
    if done.returncode != 0:
        pytest.skip('a full disk needs a small tmpfs, and mounting one needs root')
    try:
        yield mount_point
    finally:
        subprocess.run(['umount', '-l', str(mount_point)], check=False)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_full_disk_is_reported_at_once_and_what_was_flushed_stays_readable(
        small_disk, ros_context, ros_executor, child_env, storage):
    bag = small_disk / 'session'
    recorder = start_node('joy_record', {'output': str(bag), 'storage': storage}, child_env,
                          stderr=subprocess.PIPE)
    node = make_node(ros_context, ros_executor, 'full_disk_test')
    try:
        publish_at(ros_executor, node, 4000, 1000.0)
        assert spin_until(ros_executor, lambda: recorder.poll() is not None, TIMEOUT), \
            'the recorder went on writing to a full disk'
    finally:
        if recorder.poll() is None:
            recorder.kill()
        _, stderr = recorder.communicate(timeout=TIMEOUT)
        node.destroy_node()
    assert recorder.returncode == 1
    errors = [line for line in stderr.splitlines() if line.startswith('joy_record: error:')]
    assert len(errors) == 1 and 'the disk is full' in errors[0], stderr
    os.sync()
    session = read_joy_session(bag)
    indices = [round(sample.axes[2]) for sample in session.samples]
    # In order and readable (a loaded recorder may have missed some at 1 kHz).
    assert len(indices) > 100 and indices == sorted(set(indices))


def test_a_remote_type_name_is_checked_against_the_type_store_before_any_import(
        tmp_path, ros_context, monkeypatch):
    from joystick_bridge.errors import BagError
    from joystick_bridge.nodes.joy_record import JoyRecord

    # A module that a type name announced by a stranger could make the recorder import.
    package = tmp_path / 'site' / 'planted_pkg' / 'msg'
    package.mkdir(parents=True)
    (package.parent / '__init__.py').write_text('')
    marker = tmp_path / 'imported'
    (package / '__init__.py').write_text(f'open({str(marker)!r}, "w").close()\nThing = 1\n')
    monkeypatch.syspath_prepend(str(tmp_path / 'site'))
    from rclpy.parameter import Parameter

    recorder = JoyRecord(context=ros_context, parameter_overrides=[
        Parameter('output', value=str(tmp_path / 'bag'))])
    try:
        with pytest.raises(BagError, match='planted_pkg/msg/Thing is not in the Jazzy'):
            recorder._subscribe('/planted', 'planted_pkg/msg/Thing')
    finally:
        recorder.destroy_node()
    assert not marker.exists(), 'the recorder imported a module named by a remote type'
