"""The ROS-free core of joystick_bridge: js_event parsing, deadzone, timing, device reader."""

import ast
import os
from pathlib import Path
import time

from joy_test_helpers import FifoWriter
import pytest
from ros_helpers import REPO_ROOT

from joystick_bridge.errors import DeviceError, ParameterError
from joystick_bridge.joy_state import JoyMappingSettings, JoyState, rescale_axis
from joystick_bridge.js_event import (
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_SIZE,
    JsEventDecoder,
    pack_js_event,
)
from joystick_bridge.keyboard import decode_keys, KeyJoySettings, KeyJoyState
from joystick_bridge.publish_timing import PublishSchedule, PublishTimingSettings
from joystick_bridge.reader import JoystickReader
from joystick_bridge.replay_timing import playback_schedule, ReplaySettings

PACKAGE_DIR = REPO_ROOT / 'ros2_ws' / 'src' / 'joystick_bridge' / 'joystick_bridge'


def axis(number, value, init=False, time_ms=0):
    return pack_js_event(time_ms, value, JS_EVENT_AXIS, number, init)


def button(number, value, init=False, time_ms=0):
    return pack_js_event(time_ms, value, JS_EVENT_BUTTON, number, init)


def test_core_modules_import_no_ros_and_no_other_package_of_ours():
    forbidden = ('rclpy', 'sensor_msgs', 'std_msgs', 'rcl_interfaces', 'builtin_interfaces',
                 'shared_autonomy_planner', 'pusher_sim')
    offenders = []
    for path in PACKAGE_DIR.rglob('*.py'):
        parts = path.relative_to(PACKAGE_DIR).parts
        for node in ast.walk(ast.parse(path.read_text())):
            names = [alias.name for alias in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            for name in names:
                root = name.split('.')[0]
                if root in forbidden[5:] or (root in forbidden[:5] and parts[0] != 'nodes'):
                    offenders.append(f'{"/".join(parts)}: {name}')
    assert offenders == []


def test_js_event_records_are_8_bytes_and_round_trip():
    assert JS_EVENT_SIZE == 8
    decoder = JsEventDecoder()
    events = decoder.feed(axis(3, -1234, time_ms=77) + button(5, 1, init=True))
    assert [(e.time_ms, e.value, e.kind, e.number, e.is_init) for e in events] == [
        (77, -1234, JS_EVENT_AXIS, 3, False), (0, 1, JS_EVENT_BUTTON, 5, True)]


def test_decoder_keeps_a_partial_record_for_the_next_read():
    decoder = JsEventDecoder()
    record = axis(1, 500)
    assert decoder.feed(record[:3]) == []
    events = decoder.feed(record[3:] + record[:5])
    assert [(e.number, e.value) for e in events] == [(1, 500)]
    assert [(e.number, e.value) for e in decoder.feed(record[5:])] == [(1, 500)]


def test_decoder_drops_and_counts_records_of_unknown_type():
    decoder = JsEventDecoder()
    bad = pack_js_event(0, 1, 0x04, 0)
    events = decoder.feed(bad + button(0, 1) + bad)
    assert [(e.kind, e.value) for e in events] == [(JS_EVENT_BUTTON, 1)]
    assert decoder.rejected == 2


@pytest.mark.parametrize(('raw', 'deadzone', 'expected'), [
    (0, 0.05, 0.0),
    (32767, 0.0, -1.0),  # driver: right/down positive; joy: left/forward positive
    (-32767, 0.0, 1.0),
    (-32768, 0.0, 1.0),  # clipped
    (32767, 0.2, -1.0),  # full deflection still reaches 1 with a deadzone
    (int(0.2 * 32767), 0.2, 0.0),  # at the edge of the deadzone
    (-int(0.6 * 32767), 0.2, 0.5),  # (0.6 - 0.2) / (1 - 0.2)
    (16384, 0.1, -(16384 / 32767 - 0.1) / 0.9),
])
def test_rescale_axis_removes_the_deadzone_smoothly(raw, deadzone, expected):
    assert rescale_axis(raw, deadzone) == pytest.approx(expected, abs=1e-4)


def test_rescaled_axis_is_continuous_and_monotonic_across_the_deadzone_edge():
    values = [rescale_axis(-raw, 0.1) for raw in range(0, 32768, 37)]
    assert all(b >= a for a, b in zip(values, values[1:], strict=False))
    edge = int(0.1 * 32767)
    assert rescale_axis(-(edge + 40), 0.1) < 0.002


@pytest.mark.parametrize('deadzone', [-0.1, 1.0, 1.5])
def test_deadzone_outside_zero_to_one_is_rejected(deadzone):
    with pytest.raises(ParameterError, match='deadzone'):
        JoyMappingSettings(deadzone=deadzone)


def test_joy_state_grows_to_the_highest_index_and_applies_init_events():
    state = JoyState(JoyMappingSettings(deadzone=0.0))
    for event in JsEventDecoder().feed(axis(2, 0, init=True) + button(1, 1, init=True)):
        state.apply(event)
    assert state.snapshot() == ((0.0, 0.0, 0.0), (0, 1))


def test_initial_axes_false_keeps_each_axis_at_zero_until_its_first_real_event():
    """joy_linux's default_trig_val false: the positions reported on open are dropped for
    axes only (a released trigger at -32767 reads 0.0, not 1.0); buttons still take them."""
    for initial_axes, before in ((True, (0.0, 1.0, 1.0)), (False, (0.0, 0.0, 0.0))):
        state = JoyState(JoyMappingSettings(deadzone=0.0, initial_axes=initial_axes))
        decoder = JsEventDecoder()
        for event in decoder.feed(axis(0, 0, init=True) + axis(1, -32767, init=True)
                                  + axis(2, -32767, init=True) + button(0, 1, init=True)):
            state.apply(event)
        assert state.snapshot() == (before, (1,))
        (pressed,) = decoder.feed(axis(2, 32767))
        assert state.apply(pressed) is True
        assert state.snapshot() == ((before[0], before[1], -1.0), (1,))


def test_joy_state_reports_only_changes():
    state = JoyState(JoyMappingSettings(deadzone=0.1))
    decoder = JsEventDecoder()
    first, same, inside_deadzone = decoder.feed(axis(0, 20000) + axis(0, 20000) + axis(0, 100))
    assert state.apply(first) is True
    assert state.apply(same) is False
    assert state.apply(inside_deadzone) is True
    assert state.axes == [0.0]


def test_sticky_buttons_toggle_on_press_and_ignore_releases_and_init():
    state = JoyState(JoyMappingSettings(sticky_buttons=True))
    decoder = JsEventDecoder()
    presses = []
    for event in decoder.feed(button(0, 1, init=True) + button(0, 1) + button(0, 0)
                              + button(0, 1) + button(0, 0)):
        state.apply(event)
        presses.append(state.buttons[0])
    assert presses == [0, 1, 1, 0, 0]


def test_invert_axes_negates_the_listed_axes_only():
    state = JoyState(JoyMappingSettings(deadzone=0.0, invert_axes=(1,)))
    for event in JsEventDecoder().feed(axis(0, 32767) + axis(1, 32767)):
        state.apply(event)
    assert state.axes == pytest.approx([-1.0, 1.0])
    with pytest.raises(ParameterError, match='invert_axes'):
        JoyMappingSettings(invert_axes=(300,))


def test_coalesce_window_starts_at_the_first_unpublished_change():
    schedule = PublishSchedule(PublishTimingSettings(coalesce_interval=0.01,
                                                     autorepeat_rate=0.0))
    assert schedule.next_deadline() is None
    schedule.note_change(1.000)
    schedule.note_change(1.008)  # does not extend the window
    assert schedule.next_deadline() == pytest.approx(1.010)
    assert not schedule.is_due(1.009)
    assert schedule.is_due(1.010)
    schedule.mark_published(1.010)
    assert schedule.next_deadline() is None


def test_autorepeat_republishes_after_its_period_and_stops_on_reset():
    schedule = PublishSchedule(PublishTimingSettings(coalesce_interval=0.0,
                                                     autorepeat_rate=20.0))
    schedule.note_change(5.0)
    assert schedule.is_due(5.0)
    schedule.mark_published(5.0)
    assert schedule.next_deadline() == pytest.approx(5.05)
    schedule.reset()
    assert schedule.next_deadline() is None


@pytest.mark.parametrize(('settings', 'match'), [
    ({'coalesce_interval': -0.001}, 'coalesce_interval_ms'),
    ({'autorepeat_rate': -1.0}, 'autorepeat_rate'),
])
def test_timing_settings_are_validated(settings, match):
    with pytest.raises(ParameterError, match=match):
        PublishTimingSettings(**settings)


def test_playback_schedule_keeps_gaps_divided_by_rate_and_skips_the_offset():
    stamps = [1_000_000_000, 1_100_000_000, 1_400_000_000, 2_000_000_000]

    def flat(settings):
        return [value for pair in playback_schedule(stamps, settings) for value in pair]

    assert flat(ReplaySettings()) == pytest.approx([0, 0.0, 1, 0.1, 2, 0.4, 3, 1.0])
    assert flat(ReplaySettings(rate=4.0)) == pytest.approx([0, 0.0, 1, 0.025, 2, 0.1, 3, 0.25])
    assert flat(ReplaySettings(start_offset=0.2)) == pytest.approx([2, 0.0, 3, 0.6])
    with pytest.raises(ParameterError, match='beyond the end'):
        playback_schedule(stamps, ReplaySettings(start_offset=1.5))
    with pytest.raises(ParameterError, match='rate'):
        ReplaySettings(rate=0.0)


def test_keyboard_layout_matches_the_pushing_interface():
    state = KeyJoyState(KeyJoySettings(key_timeout=0.5, end_hold=0.3))
    for key in decode_keys(b'w'):
        state.press(key, 0.0)
    assert state.snapshot(0.1) == ((0.0, 1.0, 0.0), (0, 0))
    for key in decode_keys(b'a\x1b[Cq '):  # left, then the right arrow overrides, rotate
        state.press(key, 0.2)
    assert state.snapshot(0.3) == ((-1.0, 1.0, 1.0), (1, 0))
    assert state.snapshot(0.65) == ((-1.0, 0.0, 1.0), (1, 0))  # w not repeated: released
    state.press('\r', 0.7)
    assert state.snapshot(0.8) == ((0.0, 0.0, 0.0), (0, 1))  # end: trigger released
    assert state.snapshot(1.01) == ((0.0, 0.0, 0.0), (0, 0))
    assert state.press('z', 1.1) is False


def test_a_repeating_key_stops_within_repeat_timeout_of_its_last_repeat():
    settings = KeyJoySettings(key_timeout=0.6, repeat_timeout=0.1)
    state = KeyJoyState(settings)
    state.press('w', 0.0)                     # the press; the terminal's repeat delay follows
    assert state.snapshot(0.55)[0] == (0.0, 1.0, 0.0)
    for repeat in (0.5, 0.54, 0.58, 0.62):    # repeats at 25 Hz
        state.press('w', repeat)
    assert state.snapshot(0.7)[0] == (0.0, 1.0, 0.0)
    assert state.snapshot(0.73)[0] == (0.0, 0.0, 0.0)   # let go after 0.62: 0.1 s later
    state.press('s', 1.0)                     # the other direction is a first press again
    assert state.snapshot(1.5)[0] == (0.0, -1.0, 0.0)
    state.press('x', 1.52)
    assert state.snapshot(1.53)[0] == (0.0, 0.0, 0.0)
    with pytest.raises(ParameterError, match='repeat_timeout'):
        KeyJoySettings(key_timeout=0.3, repeat_timeout=0.5)


def make_fifo(tmp_path):
    path = tmp_path / 'js0'
    os.mkfifo(path)
    return path


def poll_until(reader, predicate, timeout=10.0):
    """Poll the reader, collecting results, until ``predicate(snapshots, notices)``."""
    snapshots, notices = [], []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not predicate(snapshots, notices):
        result = reader.poll(0.05)
        snapshots += result.snapshots
        notices += [notice.text for notice in result.notices]
    return snapshots, notices


def test_reader_on_a_fifo_follows_init_motion_buttons_disconnect_and_reconnect(tmp_path):
    path = make_fifo(tmp_path)
    reader = JoystickReader(str(path), JoyMappingSettings(deadzone=0.1),
                            PublishTimingSettings(coalesce_interval=0.0, autorepeat_rate=0.0),
                            reconnect_interval=0.2)
    try:
        poll_until(reader, lambda s, n: reader.connected)
        writer = FifoWriter(path)
        writer.write(axis(0, 0, init=True) + axis(1, 0, init=True) + button(0, 0, init=True))
        snapshots, _ = poll_until(reader, lambda s, n: s)
        assert snapshots[-1] == ((0.0, 0.0), (0,))
        writer.write(axis(0, -32767) + axis(1, 1000) + button(0, 1))  # axis 1 in deadzone
        snapshots, _ = poll_until(reader, lambda s, n: s and s[-1][1] == (1,))
        assert snapshots[-1] == ((1.0, 0.0), (1,))
        writer.close()
        snapshots, notices = poll_until(reader, lambda s, n: n)
        assert snapshots == [((0.0, 0.0), (0,))]  # released on disconnect
        assert len(notices) == 1 and 'disconnected' in notices[0]
        _, notices = poll_until(reader, lambda s, n: reader.connected)  # after the interval
        assert any('opened' in text for text in notices)
        writer = FifoWriter(path)
        writer.write(axis(0, 32767, init=True) + axis(1, 0, init=True) + button(0, 0, init=True))
        snapshots, _ = poll_until(reader, lambda s, n: s)
        assert snapshots[-1] == ((-1.0, 0.0), (0,))
        writer.close()
    finally:
        reader.close()


def test_reader_reports_an_absent_device_once_and_resumes_when_it_appears(tmp_path):
    path = tmp_path / 'js0'
    reader = JoystickReader(str(path), JoyMappingSettings(),
                            PublishTimingSettings(autorepeat_rate=0.0), reconnect_interval=0.1)
    try:
        _, notices = poll_until(reader, lambda s, n: False, timeout=0.5)  # several retries
        assert len(notices) == 1 and 'does not exist' in notices[0]
        os.mkfifo(path)
        poll_until(reader, lambda s, n: reader.connected)
        writer = FifoWriter(path)
        writer.write(button(2, 1, init=True))
        snapshots, _ = poll_until(reader, lambda s, n: s)
        assert snapshots[-1] == ((), (0, 0, 1))
        writer.close()
    finally:
        reader.close()


def test_reader_warns_once_about_records_of_unknown_type(tmp_path):
    path = make_fifo(tmp_path)
    reader = JoystickReader(str(path), JoyMappingSettings(),
                            PublishTimingSettings(coalesce_interval=0.0, autorepeat_rate=0.0))
    try:
        poll_until(reader, lambda s, n: reader.connected)
        writer = FifoWriter(path)
        writer.write(pack_js_event(0, 1, 0x08, 0) + button(0, 1) + pack_js_event(0, 1, 0x08, 1))
        snapshots, notices = poll_until(reader, lambda s, n: s)
        assert snapshots[-1] == ((), (1,))
        assert len(notices) == 1 and 'unknown type' in notices[0]
        writer.close()
    finally:
        reader.close()


@pytest.mark.parametrize('kind', ['regular file', 'directory', 'character device'])
def test_a_path_that_is_not_a_joystick_is_rejected(tmp_path, kind):
    from joystick_bridge.device import check_joystick_path

    if kind == 'regular file':
        path = tmp_path / 'js0'
        path.write_bytes(b'\0' * 16)
    elif kind == 'directory':
        path = tmp_path
    else:
        path = Path('/dev/null')
    with pytest.raises(DeviceError, match='not a joystick|does not answer the joystick API'):
        check_joystick_path(str(path))
