"""Child process for the cross-process DDS test: publishes sensor_msgs/Joy until killed."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import Joy


def main():
    rclpy.init()
    node = rclpy.create_node('joy_publisher_child')
    publisher = node.create_publisher(Joy, 'joy', 10)
    count = [0]

    def publish():
        message = Joy()
        message.header.stamp = node.get_clock().now().to_msg()
        message.header.frame_id = 'joy'
        message.axes = [0.25, -0.5, float(count[0])]
        message.buttons = [1, 0]
        publisher.publish(message)
        count[0] += 1

    node.create_timer(0.05, publish)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
