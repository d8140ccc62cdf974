"""Message conversions and QoS profiles shared by the graph's nodes (nextage_sim too)."""

import math

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.trajectories import JointTrajectoryLists, PushTrajectory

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


def duration_from_seconds(seconds: float) -> Duration:
    """A builtin_interfaces/Duration of ``seconds`` (rounded to the nanosecond)."""
    nanoseconds = int(round(float(seconds) * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def stamp_text(stamp) -> str:
    """A header stamp as 'sec.nanosec' (exact; what /planner/status names a demonstration by)."""
    return f'{stamp.sec}.{stamp.nanosec:09d}'


def duration_seconds(duration) -> float:
    """Seconds of a builtin_interfaces/Duration."""
    return duration.sec + duration.nanosec * 1e-9


def stamp_seconds(stamp) -> float:
    """Seconds of a builtin_interfaces/Time (a header stamp)."""
    return stamp.sec + stamp.nanosec * 1e-9


def joint_trajectory_message(lists: JointTrajectoryLists, stamp=None,
                             frame_id: str = '') -> JointTrajectory:
    """A JointTrajectory from ``JointTrajectoryLists``; a zero stamp means start now."""
    message = JointTrajectory()
    if stamp is not None:
        message.header.stamp = stamp
    message.header.frame_id = frame_id
    message.joint_names = list(lists.joint_names)
    velocities = lists.velocities or ((),) * len(lists.positions)
    # the values given to the constructor become array('d') fields, which the message's
    # setters take without checking each element again (a list they check one by one)
    message.points = [
        JointTrajectoryPoint(positions=positions, velocities=point_velocities,
                             time_from_start=duration_from_seconds(time))
        for time, positions, point_velocities in zip(lists.times, lists.positions,
                                                     velocities, strict=True)]
    return message


def joint_trajectory_lists(message: JointTrajectory) -> JointTrajectoryLists:
    """The ``JointTrajectoryLists`` of a JointTrajectory (unvalidated: the core checks it).

    Velocities are kept when any point has them, so that a point without them (or with
    the wrong number) reaches the core's check and is rejected there, as ros2_control's
    joint_trajectory_controller rejects it; none at all gives ``velocities=()``.
    """
    points = message.points
    with_velocities = any(len(point.velocities) for point in points)
    return JointTrajectoryLists(
        joint_names=tuple(message.joint_names),
        times=tuple(duration_seconds(point.time_from_start) for point in points),
        positions=tuple(tuple(point.positions) for point in points),
        velocities=tuple(tuple(point.velocities) for point in points) if with_velocities
        else ())


def push_trajectory_or_warn(message: JointTrajectory, logger,
                            dropped: str) -> PushTrajectory | None:
    """The PushTrajectory a JointTrajectory message carries, or None after one warning.

    A message the core's check refuses is logged as ``'<dropped>: <reason>'`` on
    ``logger`` (a node's ``get_logger()``), so a node survives it.
    """
    try:
        return PushTrajectory.from_joint_trajectory(joint_trajectory_lists(message))
    except InputError as error:
        logger.warning(f'{dropped}: {error}')
        return None


def diagnostic_values(status) -> dict:
    """``{key: value}`` of a DiagnosticStatus."""
    return {pair.key: pair.value for pair in status.values}


def diagnostic_status(name: str, ok: bool, message: str, values: dict,
                      hardware_id: str = '', level: bytes | None = None) -> DiagnosticStatus:
    """A DiagnosticStatus with ``values`` (a mapping) as string key-values.

    Its level is OK or ERROR as ``ok`` says, unless ``level`` gives another (WARN).
    """
    status = DiagnosticStatus()
    status.name = name
    status.hardware_id = hardware_id
    status.level = level if level is not None else (
        DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR)
    status.message = message
    status.values = [KeyValue(key=str(key), value=_text(value)) for key, value in values.items()]
    return status


def pose_xy_yaw(pose) -> tuple[float, float, float]:
    """(x, y, yaw) of a geometry_msgs/Pose in its plane; yaw from the quaternion."""
    q = pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return pose.position.x, pose.position.y, yaw


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def pose_stamped(stamp, frame_id: str, xyz, quaternion) -> PoseStamped:
    """A PoseStamped at ``xyz`` with orientation ``quaternion`` (x, y, z, w)."""
    message = PoseStamped()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    position, orientation = message.pose.position, message.pose.orientation
    position.x, position.y, position.z = (float(value) for value in xyz)
    orientation.x, orientation.y, orientation.z, orientation.w = (
        float(value) for value in quaternion)
    return message


def contact_face(task_values: dict) -> int:
    """The face nextage_sim's /task/status values say the tool pushes (0..3), or -1."""
    if task_values.get('in_contact', 'false').lower() != 'true':
        return -1
    try:
        return int(task_values.get('contact_face', -1))
    except ValueError:
        return -1


def require(condition: bool, message: str) -> None:
    """Raise ``InputError(message)`` unless ``condition``: parameter checks read as rules."""
    if not condition:
        raise InputError(message)


def _text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:.6g}'
    return '' if value is None else str(value)
