"""The one place a live /joy message is built: joy-node conventions, stamped at publish."""

from sensor_msgs.msg import Joy


def stamped_joy(node, axes, buttons, frame_id) -> Joy:
    """A Joy message of ``axes`` and ``buttons``, stamped now by ``node``'s clock."""
    message = Joy()
    message.header.stamp = node.get_clock().now().to_msg()
    message.header.frame_id = frame_id
    message.axes = list(axes)
    message.buttons = list(buttons)
    return message
