"""The kinematics know nothing of the Nextage: FK and IK on robots of example-robot-data.

FK is checked against the robots' published Denavit-Hartenberg parameters (Universal
Robots' UR5 table, standard convention; Franka Emika's Panda table, Craig's modified
convention), so the check does not go through the URDF or Pinocchio twice.
"""

from collections.abc import Callable
from dataclasses import dataclass
import importlib.metadata
import math

import numpy as np
import pytest

from shared_autonomy_planner.robot.arm_config import ArmConfig
from shared_autonomy_planner.robot.kinematics import RobotKinematics, UnreachableWaypoint


def example_robot_urdf(suffix):
    """Path of a URDF shipped by the pinned example-robot-data package."""
    distribution = importlib.metadata.distribution('example-robot-data')
    matches = [distribution.locate_file(f) for f in distribution.files
               if str(f).endswith(suffix)]
    assert len(matches) == 1, f'example-robot-data ships {len(matches)} files *{suffix}'
    return matches[0]


def rot_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def shift(x, y, z):
    transform = np.eye(4)
    transform[:3, 3] = (x, y, z)
    return transform


def ur5_flange(q):
    """UR5 DH (d, a, alpha); the ROS URDF's base_link is the DH base turned by pi about z."""
    d = (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823)
    a = (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0)
    alpha = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
    transform = rot_z(math.pi)
    for i in range(6):
        transform = transform @ rot_z(q[i]) @ shift(0, 0, d[i]) @ shift(a[i], 0, 0) \
            @ rot_x(alpha[i])
    return transform[:3, 3]


def panda_flange(q):
    """Panda modified DH (a_{i-1}, d_i, alpha_{i-1}) and the 0.107 m flange."""
    a = (0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088)
    d = (0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0)
    alpha = (0.0, -math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2,
             math.pi / 2)
    transform = np.eye(4)
    for i in range(7):
        transform = transform @ rot_x(alpha[i]) @ shift(a[i], 0, 0) @ rot_z(q[i]) \
            @ shift(0, 0, d[i])
    return (transform @ shift(0, 0, 0.107))[:3, 3]


UR5_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint')
PANDA_JOINTS = tuple(f'panda_joint{i}' for i in range(1, 8))

@dataclass(frozen=True)
class RobotSpec:
    urdf: str                 # path inside example-robot-data's robots/
    flange: str
    joints: tuple
    dh: Callable              # published DH model of the flange position
    root: str
    tool_xyz: tuple           # m, in the flange frame
    tool_rpy: tuple           # rad; the tool's +z points out of its tip
    table_xyz: tuple          # m, in the root frame
    start: tuple              # rad, a start posture of the arm joints
    path: list                # corners of a tool path on the table, m


# The tool: 5 cm along the flange's approach axis (ee_link +x on the UR5, link8 +z on the
# Panda), pointing down onto a table near the robot's base plane.
ROBOTS = {
    'ur5': RobotSpec(
        urdf='ur_description/urdf/ur5_robot.urdf', flange='ee_link', joints=UR5_JOINTS,
        dh=ur5_flange, root='base_link', tool_xyz=(0.05, 0.0, 0.0),
        tool_rpy=(0.0, math.pi / 2, 0.0), table_xyz=(0.0, 0.0, -0.05),
        start=(0.0, -1.2, 1.5, -1.9, -1.57, 0.0),
        path=[(0.35, -0.15), (0.45, 0.0), (0.35, 0.15), (0.30, 0.05)]),
    'panda': RobotSpec(
        urdf='panda_description/urdf/panda.urdf', flange='panda_link8', joints=PANDA_JOINTS,
        dh=panda_flange, root='panda_link0', tool_xyz=(0.0, 0.0, 0.05),
        tool_rpy=(0.0, 0.0, 0.0), table_xyz=(0.0, 0.0, 0.0),
        start=(0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8),
        path=[(0.40, -0.15), (0.55, 0.0), (0.40, 0.15), (0.35, 0.0)]),
}


def robot_kinematics(name):
    spec = ROBOTS[name]
    config = ArmConfig(tool_parent_frame=spec.flange, ik_joints=spec.joints,
                       root_frame=spec.root, tool_xyz=spec.tool_xyz,
                       tool_rpy=spec.tool_rpy, table_xyz=spec.table_xyz,
                       tool_height=0.10)
    return RobotKinematics.from_urdf_file(example_robot_urdf(spec.urdf), config)


def start_positions(robot, name):
    start = dict.fromkeys(robot.joint_names, 0.0)
    start.update(zip(ROBOTS[name].joints, ROBOTS[name].start, strict=True))
    return start


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_fk_matches_the_published_dh_parameters(name):
    robot = robot_kinematics(name)
    spec = ROBOTS[name]
    rng = np.random.default_rng(7)
    for _ in range(20):
        angles = rng.uniform(-1.5, 1.5, len(spec.joints))
        positions = dict.fromkeys(robot.joint_names, 0.0)
        # Shuffled on purpose: joints travel by name.
        order = rng.permutation(len(angles))
        positions.update({spec.joints[i]: angles[i] for i in order})
        flange = robot.fk(positions, [spec.flange])[spec.flange]
        np.testing.assert_allclose(flange[:3, 3], spec.dh(angles), atol=1e-9)


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_ik_round_trip_on_a_table_path(name):
    robot = robot_kinematics(name)
    corners = np.array(ROBOTS[name].path)
    points = np.vstack([np.linspace(a, b, 20, endpoint=False)
                        for a, b in zip(corners[:-1], corners[1:], strict=True)])
    times = np.arange(len(points)) * 0.1
    start = start_positions(robot, name)
    solution = robot.solve_tool_path(points, times, start)
    assert solution.joint_names == ROBOTS[name].joints
    for row, point in zip(solution.positions, points, strict=True):
        pose = dict(start, **dict(zip(solution.joint_names, row, strict=True)))
        tool = robot.tool_in_table(pose)
        assert np.linalg.norm(tool[:3, 3] - [*point, 0.10]) < 1e-3
        assert tool[2, 2] < math.cos(math.radians(179.9))
    for column, joint in enumerate(solution.joint_names):
        assert np.all(solution.positions[:, column] >= robot.lower_limits[joint])
        assert np.all(solution.positions[:, column] <= robot.upper_limits[joint])
        assert np.all(np.abs(solution.velocities[:, column]) <= robot.velocity_limits[joint])


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_point_beyond_the_arm_is_unreachable(name):
    robot = robot_kinematics(name)
    with pytest.raises(UnreachableWaypoint) as caught:
        robot.solve_tool_path([[0.4, 0.0], [1.5, 0.0]], [0.0, 5.0],
                              start_positions(robot, name))
    assert caught.value.index == 1
