"""Message conversions and parameter declaration shared by the graph's nodes."""

import math

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.trajectories import JointTrajectoryLists

# /robot_description as robot_state_publisher offers it: late joiners still get the URDF.
LATCHED_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
# One message per demonstration or plan, kept for late joiners that ask for it (transient
# local); the graph's own subscribers stay volatile, so any publisher's QoS reaches them.
# /joy subscribers keep this many unread messages: a demonstration must not lose operator
# input while the executor is busy (a 50-deep queue lost most of a 50 Hz session when a
# whole graph shared one process); reliable publishers (joy_replay) keep as many.
JOY_QUEUE_DEPTH = 1000
EVENT_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       reliability=ReliabilityPolicy.RELIABLE)


def declare_parameters(node, defaults):
    """Declare ``{name: (default, description)}`` with typed defaults; return the values."""
    values = {}
    for name, (default, description) in defaults.items():
        node.declare_parameter(name, default, ParameterDescriptor(description=description))
        values[name] = node.get_parameter(name).value
    return values


def duration_from_seconds(seconds):
    nanoseconds = int(round(float(seconds) * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def stamp_text(stamp):
    """A header stamp as 'sec.nanosec' (exact; what /planner/status names a demonstration by)."""
    return f'{stamp.sec}.{stamp.nanosec:09d}'


def duration_seconds(duration):
    return duration.sec + duration.nanosec * 1e-9


def joint_trajectory_message(lists, stamp=None, frame_id=''):
    """A JointTrajectory from ``JointTrajectoryLists``; a zero stamp means start now."""
    message = JointTrajectory()
    if stamp is not None:
        message.header.stamp = stamp
    message.header.frame_id = frame_id
    message.joint_names = list(lists.joint_names)
    for index, (time, positions) in enumerate(zip(lists.times, lists.positions, strict=True)):
        point = JointTrajectoryPoint()
        point.positions = [float(value) for value in positions]
        if lists.velocities:
            point.velocities = [float(value) for value in lists.velocities[index]]
        point.time_from_start = duration_from_seconds(time)
        message.points.append(point)
    return message


def joint_trajectory_lists(message):
    """The ``JointTrajectoryLists`` of a JointTrajectory (unvalidated: the core checks it).

    Velocities are kept only when every point has them; a point with velocities of the
    wrong size is left for the core to reject.
    """
    points = message.points
    with_velocities = bool(points) and all(len(point.velocities) for point in points)
    return JointTrajectoryLists(
        joint_names=tuple(message.joint_names),
        times=tuple(duration_seconds(point.time_from_start) for point in points),
        positions=tuple(tuple(point.positions) for point in points),
        velocities=tuple(tuple(point.velocities) for point in points) if with_velocities
        else ())


def diagnostic_values(status):
    """``{key: value}`` of a DiagnosticStatus."""
    return {pair.key: pair.value for pair in status.values}


def diagnostic_status(name, ok, message, values, hardware_id=''):
    """A DiagnosticStatus with ``values`` (a mapping) as string key-values."""
    status = DiagnosticStatus()
    status.name = name
    status.hardware_id = hardware_id
    status.level = DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR
    status.message = message
    status.values = [KeyValue(key=str(key), value=_text(value)) for key, value in values.items()]
    return status


def pose_xy_yaw(pose):
    """(x, y, yaw) of a geometry_msgs/Pose in its plane; yaw from the quaternion."""
    q = pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return pose.position.x, pose.position.y, yaw


def yaw_quaternion(yaw):
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def require(condition, message):
    """Raise ``InputError(message)`` unless ``condition``: parameter checks read as rules."""
    if not condition:
        raise InputError(message)


def _text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:.6g}'
    return '' if value is None else str(value)
