"""nextage_sim: the simulated Nextage arm and the box it pushes, as a ROS 2 node.

Publishes /robot_description (transient local), /joint_states at ``rate``, /pusher/pose
and /box/pose (table frame) at ``rate``, /task/status and ~/markers at ``status_rate``;
follows trajectories from /arm_controller/joint_trajectory; ``~/reset`` (std_srvs/Trigger)
puts box and arm back. ``physics`` picks the box physics (``model``: the planner's, or
``mujoco``), ``world`` a world file (pusher_sim.world) where the cell differs from the
scenario: /task/status reports the true box, /box/pose what perception would (noise,
delay). The node converts messages and calls the ROS-free simulation
(pusher_sim.simulation); nothing else.
"""

import math
from pathlib import Path
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from pusher_sim.arm_trajectory import validate_arm_trajectory
from pusher_sim.description import cell_description, installed_urdf_path
from pusher_sim.simulation import NextageSimulation, PHYSICS
from pusher_sim.world import load_world, World
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.nodes.entry import run_node
from shared_autonomy_planner.nodes.messages import (
    diagnostic_status,
    joint_trajectory_lists,
    LATCHED_QOS,
    pose_stamped,
    stamp_seconds,
    yaw_quaternion,
)
from shared_autonomy_planner.nodes.parameters import declare_parameters, DEFAULT_SCENARIO
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.robot.arm_config import load_arm_config
from shared_autonomy_planner.robot.kinematics import RobotKinematics
from shared_autonomy_planner.robot.rotations import quaternion_from_matrix

LONGEST_STEP_S = 0.1      # a stalled timer does not turn into one huge physics step
FACE_NAMES = ('+x', '+y', '-x', '-y')

PARAMETERS = {
    'scenario': (DEFAULT_SCENARIO, 'pushing scenario file (box start, goal, walls); a '
                 'relative path is relative to the current directory'),
    'robot_config': ('package://shared_autonomy_planner/config/robot.yaml',
                     'arm file (tool, IK joints, home pose per arm)'),
    'arm': ('right', 'which arm of robot_config pushes'),
    'urdf_path': ('package://pusher_sim/urdf/nextage.urdf',
                  "robot description (URDF); '' is the installed one too"),
    'table_xyz': ([0.0, 0.0, 0.0], 'm, table frame origin in the root frame (WAIST)'),
    'table_yaw': (0.0, 'rad, table frame about the root z axis'),
    'rate': (100.0, 'Hz: arm tracking, box physics, /joint_states and poses'),
    'status_rate': (10.0, 'Hz: /task/status and ~/markers'),
    'max_substep': (0.002, 's, longest physics substep within one step'),
    'physics': ('model', "box physics: 'model' (the planner's quasi-static model) or "
                "'mujoco' (MuJoCo contact dynamics)"),
    'world': ('', "world file (YAML) where the cell differs from the scenario; '' is the "
              'scenario itself'),
}


class NextageSimNode(Node):
    """Publishes the simulated cell and tracks arm trajectories."""

    def __init__(self, **node_options):
        super().__init__('nextage_sim', **node_options)
        values = declare_parameters(self, PARAMETERS)
        _check_parameters(values)
        self._config = load_arm_config(Path(values['robot_config']), values['arm'],
                                       tuple(values['table_xyz']), values['table_yaw'])
        urdf_path = Path(values['urdf_path'] or installed_urdf_path())
        if not urdf_path.is_file():
            raise InputError(f'urdf_path: {urdf_path}: no such file')
        self._description = cell_description(urdf_path.read_text(), self._config)
        kinematics = RobotKinematics.from_urdf_string(self._description, self._config,
                                                      source=str(urdf_path))
        self._scenario = load_push_scenario(Path(values['scenario']))
        world = load_world(Path(values['world'])) if values['world'] else World()
        self._sim = NextageSimulation(kinematics, self._scenario, kinematics.home_positions,
                                      max_substep_s=values['max_substep'], world=world,
                                      physics=values['physics'])
        self._physics_problems = 0
        self._joint_names = list(kinematics.joint_names)
        self._limits = {name: (kinematics.lower_limits[name], kinematics.upper_limits[name])
                        for name in self._joint_names}
        self._velocity_limits = dict(kinematics.velocity_limits)
        self._frame = self._config.table_frame
        self._last_step = None
        self._step = None
        self._clamp_reported = False
        self._rejected = 0
        self._accepted = 0

        description = self.create_publisher(String, 'robot_description', LATCHED_QOS)
        description.publish(String(data=self._description))
        self._description_publisher = description
        self._joint_states = self.create_publisher(JointState, 'joint_states', 10)
        self._pusher_pose = self.create_publisher(PoseStamped, 'pusher/pose', 10)
        self._box_pose = self.create_publisher(PoseStamped, 'box/pose', 10)
        self._status = self.create_publisher(DiagnosticArray, 'task/status', 10)
        self._markers = self.create_publisher(MarkerArray, '~/markers', 10)
        self.create_subscription(JointTrajectory, 'arm_controller/joint_trajectory',
                                 self._on_trajectory, 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_timer(1.0 / values['rate'], self._on_step)
        self.create_timer(1.0 / values['status_rate'], self._on_status)
        self.get_logger().info(
            f'{values["arm"]} arm at home, scenario {self._scenario.name} '
            f'({len(self._scenario.obstacles)} wall circles), stepping at {values["rate"]} '
            f'Hz, physics {values["physics"]}, world {world.summary()}')

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_trajectory(self, message):
        now = self._now()
        try:
            trajectory = validate_arm_trajectory(
                joint_trajectory_lists(message),
                accelerations=tuple(tuple(p.accelerations) for p in message.points),
                efforts=tuple(tuple(p.effort) for p in message.points),
                stamp_s=stamp_seconds(message.header.stamp),
                now_s=now, limits=self._limits, velocity_limits=self._velocity_limits)
        except InputError as error:
            self._rejected += 1
            self.get_logger().warning(f'rejected trajectory: {error}')
            return
        replacing = self._sim.trajectory is not None and self._step is not None and \
            self._step.trajectory_state in ('waiting', 'tracking')
        self._sim.accept(trajectory, now_s=now)
        self._accepted += 1
        self._clamp_reported = False
        self.get_logger().info(
            f'{"replacing the current trajectory with" if replacing else "following"} '
            f'{len(trajectory.times)} points over {trajectory.times[-1]:.2f} s '
            f'for {len(trajectory.joint_names)} joints')

    def _on_step(self):
        now = self._now()
        dt = 0.0 if self._last_step is None else min(max(now - self._last_step, 0.0),
                                                       LONGEST_STEP_S)
        self._last_step = now
        step = self._sim.step(now, dt)
        if step.trajectory_state == 'aborted' and (self._step is None or
                                                    self._step.trajectory_state != 'aborted'):
            self._rejected += 1
            self.get_logger().warning(f'abandoned the trajectory: {self._sim.aborted}')
        self._step = step
        for kick in step.disturbances:
            self.get_logger().info(f'world disturbance at {kick.t:g} s: box moved by '
                                   f'({kick.dx:g}, {kick.dy:g}) m, {kick.dyaw:g} rad')
        if step.box.physics_problem:
            self._physics_problems += 1
            if self._physics_problems == 1 or self._physics_problems % 100 == 0:
                self.get_logger().error(
                    f'{step.box.physics_problem}: holding the last valid box state '
                    f'({self._physics_problems} step(s) so far)')
        if step.clamped_joints and not self._clamp_reported:
            self._clamp_reported = True
            self.get_logger().warning(
                f'trajectory asks {", ".join(step.clamped_joints)} to move faster than the '
                'velocity limit: clamping to the limit (the arm lags the trajectory)')
        stamp = self.get_clock().now().to_msg()
        state = JointState()
        state.header.stamp = stamp
        state.name = self._joint_names
        state.position = [float(value) for value in step.positions]
        state.velocity = [float(value) for value in step.velocities]
        self._joint_states.publish(state)
        self._pusher_pose.publish(pose_stamped(stamp, self._frame, step.tool_in_table[:3, 3],
                                               quaternion_from_matrix(step.tool_in_table[:3, :3])))
        box = step.box_measured
        self._box_pose.publish(pose_stamped(stamp, self._frame, (box[0], box[1], 0.0),
                                            yaw_quaternion(box[2])))

    def _on_reset(self, request, response):
        """~/reset: box to its start, arm home, trajectory stopped and cleared."""
        message = self._sim.reset()
        self._last_step = None
        self._step = None
        self._clamp_reported = False
        response.success = True
        response.message = message
        self.get_logger().info(f'reset: {message}')
        return response

    def _on_status(self):
        if self._step is None:
            return
        stamp = self.get_clock().now().to_msg()
        array = DiagnosticArray()
        array.header.stamp = stamp
        array.status = [self._task_status()]
        self._status.publish(array)
        self._markers.publish(self._marker_array(stamp))

    def _task_status(self):
        step, world = self._step, self._sim.box
        error = world.goal_error()
        clearance = world.wall_clearance()
        tool = step.tool_in_table[:3, 3]
        face = step.box.face
        problems = []
        if clearance < 0.0:
            problems.append(f'box overlaps a wall by {-clearance:.3f} m')
        if tool[2] < 0.0:
            problems.append(f'tool tip {-tool[2]:.3f} m below the table surface')
        if step.box.tool_overlap_m > self._sim.box.params.contact_tolerance:
            problems.append(f'tool {step.box.tool_overlap_m:.3f} m inside the box')
        if step.box.physics_problem:
            problems.append(f'physics held its last valid state: {step.box.physics_problem}')
        contact = (f'pushing face {FACE_NAMES[face]} ({step.box.mode.label})'
                   if step.box.in_contact else 'no contact')
        summary = (f'{step.trajectory_state} {100.0 * step.progress:.0f} %; box '
                   f'{error.position_m:.3f} m, {error.yaw_rad:+.3f} rad from goal'
                   f'{" (reached)" if error.reached else ""}; {contact}')
        values = {
            'box_x': step.box.box_pose[0], 'box_y': step.box.box_pose[1],
            'box_yaw': step.box.box_pose[2],
            'goal_position_error_m': error.position_m, 'goal_yaw_error_rad': error.yaw_rad,
            'goal_reached': error.reached,
            'in_contact': step.box.in_contact, 'contact_face': -1 if face is None else face,
            'contact_mode': step.box.mode.label,
            'tool_x': tool[0], 'tool_y': tool[1], 'tool_height_m': tool[2],
            'tool_in_box_m': step.box.tool_overlap_m, 'wall_clearance_m': clearance,
            'trajectory_state': step.trajectory_state,
            'trajectory_progress': step.progress,
            'velocity_clamped': self._clamp_reported,
            'accepted_trajectories': self._accepted,
            'rejected_trajectories': self._rejected,
            'physics': self._sim.physics,
            'physics_problems': self._physics_problems,
        }
        return diagnostic_status('nextage_sim: task', True, '; '.join([summary, *problems]),
                                 values, hardware_id='nextage_sim',
                                 level=DiagnosticStatus.WARN if problems else None)

    def _marker_array(self, stamp):
        scenario, step = self._scenario, self._step
        box_height = scenario.box.height
        markers = []

        def marker(namespace, kind, xyz, quaternion, scale, rgba, marker_id=0):
            item = Marker()
            item.header.frame_id = self._frame
            item.header.stamp = stamp
            item.ns, item.id, item.type, item.action = namespace, marker_id, kind, Marker.ADD
            item.pose.position.x, item.pose.position.y, item.pose.position.z = map(float, xyz)
            (item.pose.orientation.x, item.pose.orientation.y, item.pose.orientation.z,
             item.pose.orientation.w) = map(float, quaternion)
            item.scale.x, item.scale.y, item.scale.z = map(float, scale)
            item.color.r, item.color.g, item.color.b, item.color.a = map(float, rgba)
            markers.append(item)

        lower, upper = np.array(scenario.workspace.lower), np.array(scenario.workspace.upper)
        middle, size = (lower + upper) / 2.0, upper - lower + 0.2
        marker('table', Marker.CUBE, (middle[0], middle[1], -0.01), (0, 0, 0, 1),
               (size[0], size[1], 0.02), (0.76, 0.60, 0.42, 1.0))
        box = step.box.box_pose
        marker('box', Marker.CUBE, (box[0], box[1], box_height / 2.0), yaw_quaternion(box[2]),
               (*self._sim.world_scenario.box.size, box_height), (0.20, 0.45, 0.85, 1.0))
        goal = scenario.goal.pose
        marker('goal', Marker.CUBE, (goal[0], goal[1], box_height / 2.0),
               yaw_quaternion(goal[2]), (*scenario.box.size, box_height),
               (0.20, 0.80, 0.30, 0.35))
        for index, circle in enumerate(scenario.obstacles):
            marker('walls', Marker.CYLINDER, (*circle.center, box_height / 2.0), (0, 0, 0, 1),
                   (2 * circle.radius, 2 * circle.radius, box_height), (0.4, 0.4, 0.4, 1.0),
                   marker_id=index)
        tool = step.tool_in_table[:3, 3]
        radius = scenario.pusher.radius
        marker('tool', Marker.SPHERE, tool, (0, 0, 0, 1), (2 * radius,) * 3,
               (0.85, 0.15, 0.10, 1.0))
        array = MarkerArray()
        array.markers = markers
        return array


def _check_parameters(values):
    for name in ('rate', 'status_rate', 'max_substep'):
        if not math.isfinite(values[name]) or values[name] <= 0.0:
            raise InputError(f'parameter {name} must be a positive number, got {values[name]}')
    if values['rate'] > 1000.0:
        raise InputError(f'parameter rate must be at most 1000 Hz, got {values["rate"]}')
    if len(values['table_xyz']) != 3:
        raise InputError(f'parameter table_xyz must hold 3 numbers, got '
                         f'{list(values["table_xyz"])}')
    for name in ('scenario', 'robot_config', 'arm'):
        if not values[name]:
            raise InputError(f'parameter {name} must not be empty')
    if values['physics'] not in PHYSICS:
        raise InputError(f'parameter physics must be one of {", ".join(PHYSICS)}, got '
                         f'{values["physics"]!r}')


def main(args=None) -> int:
    """The nextage_sim executable: run the node; return the exit code."""
    return run_node('nextage_sim', NextageSimNode, args)


if __name__ == '__main__':
    sys.exit(main())
