"""joy_bridge as users run it: a FIFO of js_event records in, sensor_msgs/Joy over DDS out."""

import os
import subprocess

from joy_test_helpers import FifoWriter, JoyCollector, run_node, start_node, stop_node
import pytest
from ros_helpers import spin_until

from joystick_bridge.js_event import JS_EVENT_AXIS, JS_EVENT_BUTTON, pack_js_event

TIMEOUT = 30.0


def axis(number, value, init=False):
    return pack_js_event(0, value, JS_EVENT_AXIS, number, init)


def button(number, value, init=False):
    return pack_js_event(0, value, JS_EVENT_BUTTON, number, init)


def init_events(axis_values, button_values):
    return b''.join([axis(i, v, True) for i, v in enumerate(axis_values)]
                    + [button(i, v, True) for i, v in enumerate(button_values)])


def listener(ros_context, ros_executor):
    import rclpy

    node = rclpy.create_node('joy_bridge_test_listener', context=ros_context)
    ros_executor.add_node(node)
    return node, JoyCollector(node)


def wait_for(ros_executor, joy, axes=None, buttons=None):
    return spin_until(ros_executor, lambda: joy.last_matches(axes, buttons), TIMEOUT)


def test_fifo_events_init_motion_buttons_deadzone_disconnect_reconnect(
        tmp_path, ros_context, ros_executor, child_env):
    fifo = tmp_path / 'js0'
    os.mkfifo(fifo)
    # Autorepeat republishes the state, so a message lost before discovery completes
    # is followed by another; each step waits for the state it expects.
    bridge = start_node('joy_bridge', {'dev': str(fifo), 'deadzone': 0.1,
                                       'autorepeat_rate': 20.0, 'invert_axes': [3]}, child_env)
    node, joy = listener(ros_context, ros_executor)
    try:
        writer = FifoWriter(fifo)
        writer.write(init_events([0, 0, 0, 0], [0, 1]))
        assert wait_for(ros_executor, joy, [0.0, 0.0, 0.0, 0.0], [0, 1]), joy.values()[-3:]
        message = joy.messages[-1]
        assert message.header.frame_id == 'joy'
        assert message.header.stamp.sec > 0  # stamped at publish

        # Right on axis 0 is negative, down on axis 1 is negative (left/forward positive);
        # axis 3 is inverted once more.
        writer.write(axis(0, 32767) + axis(1, 16384) + axis(3, 32767))
        expected_1 = -(16384 / 32767 - 0.1) / 0.9
        assert wait_for(ros_executor, joy, [-1.0, expected_1, 0.0, 1.0], [0, 1])

        writer.write(axis(2, -32767))
        assert wait_for(ros_executor, joy, [-1.0, expected_1, 1.0, 1.0])
        writer.write(axis(2, -3000))  # 0.09 of full scale: inside the 0.1 deadzone
        assert wait_for(ros_executor, joy, [-1.0, expected_1, 0.0, 1.0])

        writer.write(button(0, 1) + button(1, 0))
        assert wait_for(ros_executor, joy, buttons=[1, 0])

        writer.close()  # the device goes away: released state, once
        assert wait_for(ros_executor, joy, [0.0, 0.0, 0.0, 0.0], [0, 0]), joy.values()[-3:]

        writer = FifoWriter(fifo)  # it comes back (the bridge retries every second)
        writer.write(init_events([-32767, 0], [0, 0, 1]))  # sizes as the new device reports
        assert wait_for(ros_executor, joy, [1.0, 0.0], [0, 0, 1])
        writer.close()
    finally:
        node.destroy_node()
        code, output = stop_node(bridge)
    assert code == 0, output
    assert output.count('disconnected') == 2, output  # the close above and the final one
    assert output.count('opened') >= 2, output


@pytest.mark.parametrize(('default_trig_val', 'before'), [
    (True, [0.0, 0.0, 1.0, 0.0, 0.0, 1.0]),    # the released triggers read their rest value
    (False, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),   # joy_linux's default: 0.0 until first moved
])
def test_default_trig_val_sets_what_the_triggers_read_before_their_first_event(
        default_trig_val, before, tmp_path, ros_context, ros_executor, child_env):
    """A pad whose triggers (axes 2 and 5) rest at -32767, opened with joy_linux's
    ``default_trig_val``: before any real event every message holds ``before``; after the
    right trigger is pulled, the left one still reads its value from before."""
    fifo = tmp_path / 'js0'
    os.mkfifo(fifo)
    bridge = start_node('joy_bridge', {'dev': str(fifo), 'autorepeat_rate': 20.0,
                                       'default_trig_val': default_trig_val}, child_env)
    node, joy = listener(ros_context, ros_executor)
    writer = None
    try:
        writer = FifoWriter(fifo)
        # All buttons released: the initial state is published even when nothing is set.
        writer.write(init_events([0, 0, -32767, 0, 0, -32767], [0, 0]))
        assert wait_for(ros_executor, joy, before, [0, 0]), joy.values()[-3:]
        spin_until(ros_executor, lambda: False, 0.3)   # autorepeat: several of them
        initial = len(joy.messages)
        writer.write(axis(5, 32767))                   # right trigger fully pulled
        after = before[:5] + [-1.0]
        assert wait_for(ros_executor, joy, after, [0, 0]), joy.values()[-3:]
        assert initial >= 2
        assert all(joy.values()[index] == (tuple(before), (0, 0))
                   for index in range(initial)), joy.values()[:initial]
        writer.write(axis(2, -32767))                  # left trigger moved to rest
        assert wait_for(ros_executor, joy, [0.0, 0.0, 1.0, 0.0, 0.0, -1.0], [0, 0])
    finally:
        node.destroy_node()
        if writer is not None:
            writer.close()
        code, output = stop_node(bridge)
    assert code == 0, output


def test_absent_device_is_reported_once_and_picked_up_when_it_appears(
        tmp_path, ros_context, ros_executor, child_env):
    fifo = tmp_path / 'js0'
    bridge = start_node('joy_bridge', {'dev': str(fifo), 'autorepeat_rate': 20.0}, child_env)
    node, joy = listener(ros_context, ros_executor)
    writer = None
    try:
        # Several retries go by with the device absent, counted from when the bridge is up
        # (its start-up alone can take longer than that on a loaded machine).
        assert spin_until(ros_executor, lambda: node.count_publishers('joy') >= 1, TIMEOUT)
        spin_until(ros_executor, lambda: False, 2.5)
        assert bridge.poll() is None
        os.mkfifo(fifo)
        writer = FifoWriter(fifo)
        writer.write(init_events([0, -32767], [1]))
        assert wait_for(ros_executor, joy, [0.0, 1.0], [1])
        # Stopped while the trigger is held: its last message releases everything.
        code, output = stop_node(bridge)
        assert wait_for(ros_executor, joy, [0.0, 0.0], [0])
    finally:
        node.destroy_node()
        if writer is not None:
            writer.close()
        if bridge.poll() is None:
            code, output = stop_node(bridge)
    assert code == 0, output
    assert output.count('does not exist') == 1, output


def test_exits_2_for_a_device_that_is_not_a_joystick(tmp_path, child_env):
    regular = tmp_path / 'js0'
    regular.write_bytes(b'\0' * 64)
    for dev, reason in ((regular, 'is a regular file, not a joystick device'),
                        ('/dev/null', 'does not answer the joystick API')):
        code, stdout, stderr = run_node('joy_bridge', {'dev': str(dev)}, child_env)
        assert code == 2, stdout + stderr
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f'joy_bridge: error: {dev} '), stderr
        assert reason in lines[0]


def test_exits_2_for_a_deadzone_outside_zero_to_one(tmp_path, child_env):
    code, _, stderr = run_node('joy_bridge', {'dev': str(tmp_path / 'js0'), 'deadzone': 1.5},
                               child_env)
    assert code == 2
    assert stderr.strip() == 'joy_bridge: error: deadzone must be in [0, 1), got 1.5'


def test_sigterm_stops_the_bridge_cleanly(tmp_path, child_env):
    import signal

    fifo = tmp_path / 'js0'
    os.mkfifo(fifo)
    bridge = start_node('joy_bridge', {'dev': str(fifo)}, child_env)
    writer = FifoWriter(fifo)  # the bridge has the device open
    writer.write(init_events([0], [0]))
    try:
        code, output = stop_node(bridge, signal.SIGTERM)
    finally:
        writer.close()
    assert code == 0, output
    assert 'Traceback' not in output


def test_params_file_of_the_repository_is_accepted(tmp_path, ros_context, ros_executor,
                                                  child_env):
    from ros_helpers import installed_executable, REPO_ROOT

    fifo = tmp_path / 'js0'
    os.mkfifo(fifo)
    process = subprocess.Popen(
        [str(installed_executable('joystick_bridge', 'joy_bridge')), '--ros-args',
         '--params-file', str(REPO_ROOT / 'config' / 'joy_bridge.yaml'), '-p', f'dev:={fifo}'],
        env=child_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node, joy = listener(ros_context, ros_executor)
    try:
        writer = FifoWriter(fifo)
        writer.write(init_events([-32767], [1]))
        # The file's autorepeat (20 Hz) keeps republishing the state.
        assert spin_until(ros_executor, lambda: len(joy.messages) >= 3
                          and joy.last_matches([1.0], [1]), TIMEOUT)
        writer.close()
    finally:
        node.destroy_node()
        code, output = stop_node(process)
    assert code == 0, output
    assert f'reading {fifo}' in output
