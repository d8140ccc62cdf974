"""Reading joystick sessions from rosbag2 files written with rosbags, and writing them."""

from pathlib import Path

from joy_test_helpers import (
    JOY,
    joy_bytes,
    joy_series,
    string_bytes,
    TYPESTORE,
    write_bag,
    write_joy_bag,
)
import pytest
from rosbags.rosbag2 import Reader
import yaml

from joystick_bridge.bag_io import BagWriter, read_joy_session, serialize_joy
from joystick_bridge.errors import BagError, ParameterError

SERIES = joy_series(25, period_ns=10_000_000)


def assert_session_matches(session, series):
    assert [s.timestamp_ns for s in session.samples] == [t for t, _, _ in series]
    recorded = [value for sample in session.samples for value in sample.axes]
    expected = [value for _, axes, _ in series for value in axes]
    assert recorded == pytest.approx(expected, abs=1e-6)  # float32 in the message
    assert [s.buttons for s in session.samples] == [b for _, _, b in series]
    assert {s.frame_id for s in session.samples} == {'joy'}


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('version', [8, 9])
def test_reads_bags_of_both_storages_and_metadata_versions(tmp_path, storage, version):
    path = write_joy_bag(tmp_path / 'bag', SERIES, storage=storage, version=version)
    session = read_joy_session(path)
    assert session.topic == '/joy'
    assert_session_matches(session, SERIES)
    assert session.duration_s == pytest.approx(0.24)


def test_reads_humble_style_metadata_version_5(tmp_path):
    # Humble's ros2 bag writes metadata version 5: no type hashes, QoS as a YAML string.
    path = write_joy_bag(tmp_path / 'bag', SERIES, storage='sqlite3', version=8)
    metadata_path = path / 'metadata.yaml'
    metadata = yaml.safe_load(metadata_path.read_text())
    info = metadata['rosbag2_bagfile_information']
    info.update(version=5, ros_distro='humble')
    for topic in info['topics_with_message_count']:
        del topic['topic_metadata']['type_description_hash']
        topic['topic_metadata']['offered_qos_profiles'] = ''
    metadata_path.write_text(yaml.safe_dump(metadata))
    assert_session_matches(read_joy_session(path), SERIES)


def test_reads_a_storage_file_without_its_directory(tmp_path):
    path = write_joy_bag(tmp_path / 'bag', SERIES, storage='mcap')
    assert_session_matches(read_joy_session(path / 'bag.mcap'), SERIES)


def test_only_the_joy_topic_is_read_among_distractors(tmp_path):
    distractor = {('/chatter', 'std_msgs/msg/String'):
                  [(t + 1, string_bytes(f'not joy {t}')) for t, _, _ in SERIES]}
    path = write_joy_bag(tmp_path / 'bag', SERIES, storage='sqlite3', extra=distractor)
    session = read_joy_session(path)
    assert session.topic == '/joy'
    assert_session_matches(session, SERIES)


def test_a_named_topic_is_chosen_among_several_joy_topics(tmp_path):
    other = {('/operator/joy', JOY): [(t, joy_bytes((9.0,), (1,), t)) for t, _, _ in SERIES]}
    path = write_joy_bag(tmp_path / 'bag', SERIES, extra=other)
    with pytest.raises(BagError, match='several sensor_msgs/msg/Joy topics'):
        read_joy_session(path)
    assert read_joy_session(path, '/operator/joy').samples[0].axes == (9.0,)
    assert_session_matches(read_joy_session(path, '/joy'), SERIES)


def test_missing_path(tmp_path):
    with pytest.raises(BagError, match=r'bag .*nowhere does not exist'):
        read_joy_session(tmp_path / 'nowhere')


def test_directory_that_is_not_a_bag(tmp_path):
    (tmp_path / 'notes.txt').write_text('hello')
    with pytest.raises(BagError, match='is not a rosbag2 directory'):
        read_joy_session(tmp_path)


def test_file_that_is_not_a_bag(tmp_path):
    path = tmp_path / 'session.yaml'
    path.write_text('a: 1')
    with pytest.raises(BagError, match='is not a rosbag2'):
        read_joy_session(path)


def test_bag_without_joy_topic_lists_its_topics(tmp_path):
    path = write_bag(tmp_path / 'bag', {('/chatter', 'std_msgs/msg/String'):
                                        [(1, string_bytes('hi'))]})
    with pytest.raises(BagError, match=r'has no sensor_msgs/msg/Joy topic; its topics: '
                                       r'/chatter \(std_msgs/msg/String\)'):
        read_joy_session(path)


def test_topic_of_the_wrong_type(tmp_path):
    path = write_joy_bag(tmp_path / 'bag', SERIES, extra={
        ('/chatter', 'std_msgs/msg/String'): [(1, string_bytes('hi'))]})
    with pytest.raises(BagError, match='/chatter in bag .* is std_msgs/msg/String, not sensor'):
        read_joy_session(path, '/chatter')
    with pytest.raises(BagError, match='has no topic /nope; its topics: /chatter'):
        read_joy_session(path, '/nope')


@pytest.mark.parametrize(('storage', 'suffix'), [('mcap', '.mcap'), ('sqlite3', '.db3')])
def test_truncated_storage_file(tmp_path, storage, suffix):
    path = write_joy_bag(tmp_path / 'bag', joy_series(300, 1_000_000), storage=storage)
    storage_file = path / f'bag{suffix}'
    data = storage_file.read_bytes()
    storage_file.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match='is truncated or corrupt') as raised:
        read_joy_session(path)
    assert '\n' not in str(raised.value)


def test_topic_without_messages(tmp_path):
    path = write_bag(tmp_path / 'bag', {('/joy', JOY): []})
    with pytest.raises(BagError, match='has no messages'):
        read_joy_session(path)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_writer_output_reads_back_with_rosbags(tmp_path, storage):
    from joystick_bridge.bag_io import JoySample

    writer = BagWriter(tmp_path / 'rec', storage)
    writer.add_topic('/joy', JOY)
    samples = [JoySample(1000 + i, 2000 + i, 'joy', (0.5, -0.25), (1, 0)) for i in range(5)]
    for sample in samples:
        writer.write('/joy', sample.timestamp_ns, serialize_joy(sample))
    writer.close()
    with Reader(tmp_path / 'rec') as reader:
        assert reader.message_count == 5
        assert reader.topics['/joy'].msgtype == JOY
        decoded = [TYPESTORE.deserialize_cdr(data, JOY) for _, _, data in reader.messages()]
    assert [list(m.axes) for m in decoded] == [[0.5, -0.25]] * 5
    assert [m.header.stamp.nanosec for m in decoded] == [2000 + i for i in range(5)]
    assert read_joy_session(tmp_path / 'rec').samples == tuple(samples)


def test_bag_writer_refuses_bad_storage_existing_output_and_unknown_types(tmp_path):
    with pytest.raises(ParameterError, match='storage must be one of'):
        BagWriter(tmp_path / 'a', 'rosbag1')
    Path(tmp_path / 'exists').mkdir()
    with pytest.raises(BagError, match='exists already'):
        BagWriter(tmp_path / 'exists')
    writer = BagWriter(tmp_path / 'b')
    with pytest.raises(BagError, match='not in the Jazzy type store'):
        writer.add_topic('/x', 'my_msgs/msg/Unknown')
    writer.close()
