"""A node that watches the pushing graph from outside: what arrived, when, and how it ended.

The demo (scripts/demo.py), the graph benchmark and the integration tests use it to know
when the graph is connected, when each stage has spoken and where the box ended up. It
publishes nothing.
"""

from collections import deque
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from shared_autonomy_planner.nodes.messages import (
    contact_face,
    diagnostic_values,
    duration_seconds,
    JOY_QUEUE_DEPTH,
    LATCHED_QOS,
    pose_xy_yaw,
    push_trajectory_or_warn,
    stamp_text,
)
from shared_autonomy_planner.plots.scene_view import SceneState

# Who must be listening before a session is replayed: topic -> subscribing node.
REQUIRED_SUBSCRIBERS = {
    '/joy': 'heuristic_model',
    '/heuristic/demonstration': 'planner',
    '/arm_controller/joint_trajectory': 'nextage_sim',
}


class GraphWatcher(Node):

    def __init__(self, context, scenario, name='graph_watcher', executed_height_m=0.03):
        super().__init__(name, context=context)
        self._scenario = scenario
        self._executed_height = executed_height_m
        self._lock = threading.Lock()
        self.robot_description = None
        self.last_joy_time = None               # monotonic s of the latest /joy
        self.joy_count = 0
        self.demonstration = None                # PushTrajectory
        self.demonstration_time = None           # monotonic s of its arrival
        self.demonstration_message = None
        self.demonstration_stamp = None          # its header stamp, as the planner names it
        self.end_of_input_time = None            # monotonic s of the last /joy before it
        self.plan = None
        self.planner_values = {}
        self.planner_statuses = []               # every status, (time, level, values)
        self.arm_trajectory = None
        self.arm_trajectory_time = None
        self.first_arm_trajectory_time = None    # monotonic s of the first one since a reset
        self.arm_duration_s = math.nan
        self.execution_started = False          # the sim tracks the latest arm trajectory
        self.execution_done = False             # ... and has finished it
        self.task_values = {}
        self.box_poses = []                      # (time, x, y, yaw)
        self.pusher_samples = []                 # (time, x, y, z, contact face or -1)
        self.joint_state_count = 0
        self.joint_state_stamps = deque(maxlen=2000)   # (monotonic s, header stamp s)
        self.create_subscription(String, 'robot_description', self._on_description,
                                 LATCHED_QOS)
        self.create_subscription(Joy, 'joy', self._on_joy, JOY_QUEUE_DEPTH)
        self.create_subscription(JointTrajectory, 'heuristic/demonstration',
                                 self._on_demonstration, 10)
        self.create_subscription(JointTrajectory, 'planner/plan', self._on_plan, 10)
        self.create_subscription(DiagnosticArray, 'planner/status', self._on_planner_status, 10)
        self.create_subscription(JointTrajectory, 'arm_controller/joint_trajectory',
                                 self._on_arm_trajectory, 10)
        self.create_subscription(DiagnosticArray, 'task/status', self._on_task_status, 10)
        self.create_subscription(PoseStamped, 'box/pose', self._on_box_pose, 50)
        self.create_subscription(PoseStamped, 'pusher/pose', self._on_pusher_pose, 50)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, 50)

    def reset_run(self) -> None:
        """Forget the last demonstration and everything after it (for repeated runs)."""
        with self._lock:
            self.demonstration = self.demonstration_time = self.demonstration_message = None
            self.demonstration_stamp = None
            self.end_of_input_time = None
            self.plan = None
            self.planner_values = {}
            self.arm_trajectory = self.arm_trajectory_time = None
            self.first_arm_trajectory_time = None
            self.arm_duration_s = math.nan
            self.execution_started = self.execution_done = False
            self.pusher_samples = []
            self.box_poses = self.box_poses[-1:]

    # Questions the demo and the tests ask.

    def graph_connected(self) -> bool:
        """Whether each node subscribes to its topic, the URDF arrived and the planner is up."""
        for topic, node_name in REQUIRED_SUBSCRIBERS.items():
            names = {info.node_name for info in self.get_subscriptions_info_by_topic(topic)}
            if node_name not in names:
                return False
        return self.robot_description is not None and self.planner_values.get('stage') in (
            'ready', 'done', 'failed')

    def planner_result(self) -> dict | None:
        """Values of the planner's final status (done or failed) for the latest
        demonstration, or None. Statuses name their demonstration by its header stamp, so
        the repeated status of an earlier one is never taken for it."""
        with self._lock:
            for _, _, values in reversed(self.planner_statuses):
                if (values.get('stage') in ('done', 'failed') and self.demonstration_stamp
                        and values.get('demonstration_stamp') == self.demonstration_stamp):
                    return values
            return None

    def planner_finished(self) -> bool:
        """Whether the planner reported done or failed for the latest demonstration."""
        return self.planner_result() is not None

    def execution_finished(self) -> bool:
        """The sim has tracked the latest arm trajectory to its end (/task/status)."""
        return self.execution_done

    def latency_s(self) -> float:
        """Demonstration arrival to arm trajectory arrival, s."""
        if self.arm_trajectory_time is None or self.demonstration_time is None:
            return math.nan
        return self.arm_trajectory_time - self.demonstration_time

    def first_latency_s(self) -> float:
        """Demonstration arrival to the arrival of the first arm trajectory after it, s
        (in mpc the approach; the loop's horizons follow)."""
        if self.first_arm_trajectory_time is None or self.demonstration_time is None:
            return math.nan
        return self.first_arm_trajectory_time - self.demonstration_time

    def box_error_to_goal(self) -> tuple[float, float]:
        """(position error m, |yaw error| rad) of the latest box pose to the goal."""
        if not self.box_poses:
            return math.nan, math.nan
        _, x, y, yaw = self.box_poses[-1]
        goal_x, goal_y, goal_yaw = self._scenario.goal.pose
        yaw_error = math.atan2(math.sin(yaw - goal_yaw), math.cos(yaw - goal_yaw))
        return math.hypot(x - goal_x, y - goal_y), abs(yaw_error)

    def executed_scene(self, title='') -> SceneState:
        """The ``SceneState`` of what happened: plan, demonstration, executed tool path."""
        with self._lock:
            # from the first arm trajectory: in mpc the loop publishes many
            start = self.first_arm_trajectory_time or 0.0
            on_table = [s for s in self.pusher_samples
                        if s[0] >= start and s[3] <= self._executed_height]
            boxes = [pose for pose in self.box_poses if pose[0] >= start] or self.box_poses
            box_pose = tuple(self.box_poses[-1][1:]) if self.box_poses else None
        return SceneState(
            box_pose=box_pose,
            pusher_xy=tuple(on_table[-1][1:3]) if on_table else None,
            in_contact=bool(on_table[-1][4] >= 0) if on_table else False,
            demonstration=self.demonstration,
            plan=self.plan,
            executed_pusher=np.array([s[1:3] for s in on_table]).reshape(-1, 2),
            executed_box=np.array([pose[1:] for pose in boxes]).reshape(-1, 3),
            executed_face=np.array([s[4] for s in on_table], dtype=int),
            title=title)

    # Callbacks: record with the arrival time.

    def _on_description(self, message):
        self.robot_description = message.data

    def _on_joy(self, message):
        self.last_joy_time = time.monotonic()
        self.joy_count += 1

    def _on_demonstration(self, message):
        now = time.monotonic()
        motion = push_trajectory_or_warn(message, self.get_logger(),
                                         'malformed demonstration seen')
        if motion is None:
            return
        with self._lock:
            self.demonstration, self.demonstration_time = motion, now
            self.demonstration_message = message
            self.demonstration_stamp = stamp_text(message.header.stamp)
            self.end_of_input_time = self.last_joy_time

    def _on_plan(self, message):
        plan = push_trajectory_or_warn(message, self.get_logger(), 'malformed plan seen')
        if plan is not None:
            self.plan = plan

    def _on_planner_status(self, message):
        now = time.monotonic()
        for status in message.status:
            values = diagnostic_values(status)
            with self._lock:
                self.planner_values = values
                self.planner_statuses.append((now, status.level, values))

    def _on_arm_trajectory(self, message):
        now = time.monotonic()
        with self._lock:
            self.arm_trajectory, self.arm_trajectory_time = message, now
            if self.first_arm_trajectory_time is None:
                self.first_arm_trajectory_time = now
            self.execution_started = self.execution_done = False
            self.arm_duration_s = (duration_seconds(message.points[-1].time_from_start)
                                   if message.points else 0.0)

    def _on_task_status(self, message):
        for status in message.status:
            values = diagnostic_values(status)
            state = values.get('trajectory_state')
            with self._lock:
                self.task_values = values
                if self.arm_trajectory_time is None:
                    continue
                if state in ('waiting', 'tracking'):
                    self.execution_started = True
                elif state == 'done' and self.execution_started:
                    self.execution_done = True

    def _on_box_pose(self, message):
        with self._lock:
            self.box_poses.append((time.monotonic(), *pose_xy_yaw(message.pose)))

    def _on_joint_states(self, message):
        self.joint_state_count += 1
        stamp = message.header.stamp
        self.joint_state_stamps.append((time.monotonic(), stamp.sec + stamp.nanosec * 1e-9))

    def _on_pusher_pose(self, message):
        position = message.pose.position
        face = contact_face(self.task_values)
        with self._lock:
            self.pusher_samples.append(
                (time.monotonic(), position.x, position.y, position.z, face))
