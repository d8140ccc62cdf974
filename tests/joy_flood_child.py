"""Child process for the /joy flood test: publishes a scripted push as fast as it can.

    python joy_flood_child.py COUNT PERIOD_S NAN_EVERY

Message k is stamped 1000 s + k * PERIOD_S and carries ``push_script(k * PERIOD_S)``;
every NAN_EVERY-th message (0: none) carries a NaN axis instead. It waits for a
subscriber on /joy, publishes every message without pausing, then waits for the
subscriber to go away (the test has what it needs) or 60 s.
"""

import math
import sys
import time

import rclpy
from rclpy.time import Time
from sensor_msgs.msg import Joy

START_S = 1000.0


def push_script(t):
    """(axes, buttons): trigger, push towards -y, turn, let go, end.

    Every change lies 15 ms after a 50 Hz update, away from where holding a message for
    half an update period (the node) or not (the offline model) could tell them apart.
    """
    if t < 0.115:
        return (0.0, 0.0, 0.0), (1, 0)
    if t < 0.655:
        return (-1.0, 0.0, 0.0), (1, 0)
    if t < 1.015:
        return (-0.6, 0.6, 0.0), (1, 0)
    if t < 1.135:
        return (0.0, 0.0, 0.0), (0, 0)
    return (0.0, 0.0, 0.0), (0, 1)


def main(argv):
    count, period, nan_every = int(argv[0]), float(argv[1]), int(argv[2])
    rclpy.init()
    node = rclpy.create_node('joy_flood_child')
    publisher = node.create_publisher(Joy, 'joy', 1000)
    deadline = time.monotonic() + 60.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    for k in range(count):
        axes, buttons = push_script(k * period)
        message = Joy()
        message.header.stamp = Time(nanoseconds=round((START_S + k * period) * 1e9)).to_msg()
        message.header.frame_id = 'joy'
        message.axes = [math.nan, 0.0, 0.0] if nan_every and k % nan_every == 1 else \
            list(axes)
        message.buttons = list(buttons)
        publisher.publish(message)
    sys.stdout.write(f'published {count}\n')
    deadline = time.monotonic() + 60.0
    while publisher.get_subscription_count() > 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
