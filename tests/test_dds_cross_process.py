"""The middleware works where the suite runs: Joy crosses a process boundary over DDS."""

from pathlib import Path
import signal
import subprocess
import sys

from ros_helpers import spin_until


def test_joy_from_child_process_arrives_over_dds(ros_context, ros_executor, child_env):
    from sensor_msgs.msg import Joy

    child = subprocess.Popen(
        [sys.executable, str(Path(__file__).with_name('joy_publisher_child.py'))],
        env=child_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = None
    try:
        import rclpy

        node = rclpy.create_node('joy_listener', context=ros_context)
        ros_executor.add_node(node)
        received = []
        node.create_subscription(Joy, 'joy', received.append, 10)
        assert spin_until(ros_executor, lambda: len(received) >= 3, timeout_s=30.0), \
            'no Joy message crossed from the child process'
        assert received[0].header.frame_id == 'joy'
        assert list(received[0].axes[:2]) == [0.25, -0.5]
        assert list(received[0].buttons) == [1, 0]
        counters = [message.axes[2] for message in received]
        assert counters == sorted(counters)
    finally:
        if node is not None:
            node.destroy_node()
        child.send_signal(signal.SIGINT)
        try:
            output, _ = child.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            child.kill()
            output, _ = child.communicate()
    assert child.returncode == 0, output
