"""joy_record's metadata.yaml against the rosbag2 format of Jazzy (version 9), field by field.

The reference is rosbag2_storage's YAML encoding on Jazzy: BagMetadata (version,
storage_identifier, duration, starting_time, message_count, topics_with_message_count,
compression_format, compression_mode, relative_file_paths, files, custom_data,
ros_distro), TopicMetadata (name, type, serialization_format, offered_qos_profiles as a
sequence, type_description_hash) and each offered profile (history, depth, reliability,
durability, deadline, lifespan, liveliness, liveliness_lease_duration,
avoid_ros_namespace_conventions; policies by rmw name, durations as {sec, nsec}).
"""

import signal

from joy_test_helpers import start_node, stop_node
import pytest
from ros_helpers import spin_until
from rosbags.rosbag2 import Reader
import yaml

BAG_KEYS = ['version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
            'topics_with_message_count', 'compression_format', 'compression_mode',
            'relative_file_paths', 'files', 'custom_data', 'ros_distro']
TOPIC_KEYS = ['name', 'type', 'serialization_format', 'offered_qos_profiles',
              'type_description_hash']
QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions']
FILE_KEYS = ['path', 'starting_time', 'duration', 'message_count']
INFINITE = {'sec': 9223372036, 'nsec': 854775807}   # RMW_DURATION_INFINITE
TIMEOUT = 60.0


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_joy_record_writes_the_metadata_rosbag2_writes_on_jazzy(
        storage, tmp_path, ros_context, ros_executor, child_env):
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Joy

    bag = tmp_path / 'session'
    recorder = start_node('joy_record', {'output': str(bag), 'storage': storage}, child_env)
    import rclpy.node

    node = rclpy.node.Node('bag_metadata_test', context=ros_context)
    ros_executor.add_node(node)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publisher = node.create_publisher(Joy, 'joy', qos)
    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() >= 1,
                          TIMEOUT)
        spin_until(ros_executor, lambda: False, 0.5)
        for index in range(5):
            publisher.publish(Joy(axes=[0.1 * index], buttons=[index % 2]))
            spin_until(ros_executor, lambda: False, 0.05)
        # the recorder's side may match after ours (seen at CI load: 0 of 5 recorded);
        # reliable delivery is done when the recorder has acknowledged all five
        assert publisher.wait_for_all_acked(Duration(seconds=TIMEOUT))
        spin_until(ros_executor, lambda: False, 0.5)
    finally:
        code, output = stop_node(recorder, signal.SIGINT)
        node.destroy_node()
    assert code == 0, output

    document = yaml.safe_load((bag / 'metadata.yaml').read_text())
    assert list(document) == ['rosbag2_bagfile_information']
    info = document['rosbag2_bagfile_information']
    assert sorted(info) == sorted(BAG_KEYS)
    assert info['version'] == 9
    assert info['ros_distro'] == 'jazzy'
    assert info['storage_identifier'] == storage
    assert info['custom_data'] == {}
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['message_count'] == 5
    assert set(info['duration']) == {'nanoseconds'}
    assert set(info['starting_time']) == {'nanoseconds_since_epoch'}
    assert [sorted(entry) for entry in info['files']] == [sorted(FILE_KEYS)]
    assert info['relative_file_paths'] == [info['files'][0]['path']]
    [topic] = info['topics_with_message_count']
    assert sorted(topic) == ['message_count', 'topic_metadata'] and topic['message_count'] == 5
    metadata = topic['topic_metadata']
    assert sorted(metadata) == sorted(TOPIC_KEYS)
    assert (metadata['name'], metadata['type'], metadata['serialization_format']) == (
        '/joy', 'sensor_msgs/msg/Joy', 'cdr')
    assert metadata['type_description_hash'].startswith('RIHS01_')
    [offered] = metadata['offered_qos_profiles']
    assert list(offered) == QOS_KEYS
    # What the graph reports of the publisher, as rosbag2 records it: discovery carries
    # no history or depth (unknown, 0); reliability and durability are the publisher's.
    assert offered == {
        'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
        'durability': 'transient_local', 'deadline': INFINITE, 'lifespan': INFINITE,
        'liveliness': 'automatic', 'liveliness_lease_duration': INFINITE,
        'avoid_ros_namespace_conventions': False}
    # Readers of rosbag2 files still read it all.
    with Reader(bag) as reader:
        assert reader.message_count == 5
        assert reader.topics['/joy'].msgtype == 'sensor_msgs/msg/Joy'
