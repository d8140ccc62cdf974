"""planner: the trajectory optimiser of the shared-autonomy loop, as a node.

Takes each finished demonstration (/heuristic/demonstration), plans the push under the
configured condition (C1..C5), publishes the optimised virtual-joint trajectory
(/planner/plan), turns the pusher path into a Nextage arm motion with the robot's own
kinematics (built from /robot_description) and publishes it on
/arm_controller/joint_trajectory. /planner/status says what every solve did. Solving runs
on a worker thread, so the node keeps answering while IPOPT works. Before its first
'ready' status the worker builds the problem and the solvers of the scenario's operator
demonstration (its session or demonstration file; in mpc also the receding-horizon
solvers), so that a first demonstration like it is not kept waiting by a build
(decision 0014); then, with ``warm_up``, it plans that demonstration once without
publishing it and says 'ready' again with ``warm`` true, so that the first demonstration
meets no solver's first call either (decision 0041).
"""

from dataclasses import dataclass, replace
import math
import os
import queue
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from shared_autonomy_planner.conditions import condition_from_name, Modes, Seed
from shared_autonomy_planner.errors import InputError, ScenarioError, SessionError, SolveError
from shared_autonomy_planner.nodes.entry import run_node
from shared_autonomy_planner.nodes.messages import (
    diagnostic_status,
    EVENT_QOS,
    joint_trajectory_message,
    LATCHED_QOS,
    push_trajectory_or_warn,
    require,
    stamp_text,
)
from shared_autonomy_planner.nodes.parameters import declare_parameters, SCENARIO_PARAMETER
from shared_autonomy_planner.problems.pushing.cli import load_operator_demonstration
from shared_autonomy_planner.problems.pushing.mpc import MpcSettings
from shared_autonomy_planner.problems.pushing.planner import PushPlanner, solver_name
from shared_autonomy_planner.problems.pushing.repair import plan_with_repair
from shared_autonomy_planner.problems.pushing.replan_worker import ReplanWorker
from shared_autonomy_planner.problems.pushing.scenario import (
    demonstration_start_mismatch,
    load_push_scenario,
)
from shared_autonomy_planner.problems.pushing.settings import (
    load_push_settings,
    ProblemSettings,
    PushSettings,
)
from shared_autonomy_planner.problems.pushing.tracking import (
    percentile,
    PushTracker,
    ReplanResult,
    TrackerRecord,
)
from shared_autonomy_planner.push_execution import (
    arm_motion_for_horizon,
    arm_motion_for_push,
    ArmMotionSettings,
    kinematics_for_arm,
)
from shared_autonomy_planner.robot.arm_config import load_arm_config
from shared_autonomy_planner.robot.kinematics import KinematicsError
from shared_autonomy_planner.trajectories import arm_joint_trajectory

PARAMETERS = {
    'scenario': SCENARIO_PARAMETER,
    'condition': ('C4', 'experimental condition C1..C5'),
    'solver': ('', "CasADi solver plugin; '' the condition's own (ipopt, bonmin for C5)"),
    'regularise': (False, 'add the regulariser towards the demonstration (any condition)'),
    'repair': (True, "fixed modes (C4): repair z_H when it fails (docs/repair.md); false: "
                     "the paper's C4"),
    'settings_file': ('', 'pushing settings YAML (shape of config/pushing.yaml); empty: the '
                          'built-in defaults; the weights below override it'),
    'control_weight': (ProblemSettings.control_weight,
                       'w_u of the running cost w_u ||u||^2 dt (s/m^2)'),
    'state_weight': (ProblemSettings.state_weight, 'xi_x of the regulariser (1/(m^2 s))'),
    'reference_control_weight': (ProblemSettings.reference_control_weight,
                                 'xi_u of the regulariser (s/m^2)'),
    'robot_config': ('package://shared_autonomy_planner/config/robot.yaml',
                     'robot file: tool, IK joints and home per arm'),
    'arm': ('right', 'arm that pushes (a key of arms in robot_config)'),
    'table_xyz': ([0.0, 0.0, 0.0], 'table frame origin in WAIST (m)'),
    'table_yaw': (0.0, 'table frame yaw in WAIST (rad)'),
    'approach_height_m': (0.05, 'height above the push at which the tool arrives and leaves'),
    'approach_time_s': (1.0, 'time to descend onto the table, and to rise after the push'),
    'travel_speed_fraction': (0.3, 'fraction of joint velocity limits for free moves'),
    'velocity_limit_fraction': (0.9, 'joint speeds stay below this fraction of the limits'),
    'robot_description_timeout_s': (30.0, 'how long a solve waits for /robot_description '
                                           '(s; inf: without limit)'),
    'status_period_s': (1.0, 'period at which the last status is repeated'),
    'execution': ('open_loop', 'open_loop: publish the whole plan; mpc: track it in a '
                               'receding-horizon loop from /box/pose'),
    'mpc_rate': (25.0, 'Hz of the closed loop (execution mpc)'),
    'mpc_intervals': (MpcSettings.intervals, 'intervals of the receding horizon (of the '
                                             "plan's dt each)"),
    'mpc_solver': ('rti', 'rti (a few SQP steps a cycle; decisions 0018, 0025), fatrop '
                          '(stage-wise interior point, to convergence) or ipopt'),
    'mpc_replan_process': (True, "solve the loop's re-plans in a worker process started "
                                 'with the node (decision 0040); false: on a thread of '
                                 'the node (decision 0039)'),
    'mpc_max_failed': (5, 'cycles in a row without a trajectory (failed, or solved later '
                          'than half the horizon) that stop the arm'),
    'warm_up': (True, "after the start-up build, plan the operator demonstration once "
                      "(unpublished, with its IK) so that the first demonstration meets no "
                      "solver's first call (decision 0041)"),
    'max_start_offset_m': (0.05, 'a demonstration whose box started farther than this from '
                                 'the measured box (/box/pose) is refused (m)'),
    'max_start_yaw_rad': (0.5, 'the same for the box yaw (rad)'),
}
EXECUTIONS = ('open_loop', 'mpc')
# events whose re-plan the loop tracks the reference through instead of holding the arm: a
# stalled box does not move, so the state the re-plan starts from stays (decision 0039)
TRACKED_REPLANS = ('stalled',)
STATUS_NAME = 'planner'


@dataclass(frozen=True)
class PlanOutputs:
    """A solved plan's messages and arm motion (``PlannerNode._plan_outputs``); the arm's
    fields are None when there was no robot description."""

    plan_message: JointTrajectory
    kinematics: object        # the arm's kinematics the motion was solved with
    arm_motion: object        # push_execution.ArmMotion
    arm_message: JointTrajectory
    arm_time_s: float         # wall seconds of the IK and the arm message
    arm_cpu_s: float          # and the worker thread's CPU seconds of them


class PlannerNode(Node):

    def __init__(self, **node_options):
        super().__init__('planner', **node_options)
        parameters = declare_parameters(self, PARAMETERS)
        self._scenario = load_push_scenario(parameters['scenario'])
        self._condition = condition_from_name(
            parameters['condition'], regularise=True if parameters['regularise'] else None)
        self._solver = str(parameters['solver'])
        self._repair = bool(parameters['repair']) and self._condition.modes == Modes.FIXED
        self._settings = _push_settings(parameters)
        solver_name(self._condition, self._solver or None, self._settings)  # refuse it now
        self._planner = PushPlanner(self._settings)   # keeps its built problems
        require(len(parameters['table_xyz']) == 3, 'table_xyz needs 3 values (m)')
        self._arm_config = load_arm_config(parameters['robot_config'], parameters['arm'],
                                           tuple(parameters['table_xyz']),
                                           parameters['table_yaw'])
        require(parameters['robot_description_timeout_s'] > 0.0,
                'robot_description_timeout_s must be positive')
        require(parameters['status_period_s'] > 0.0, 'status_period_s must be positive')
        self._motion_settings = ArmMotionSettings(
            approach_height_m=parameters['approach_height_m'],
            approach_time_s=parameters['approach_time_s'],
            travel_speed_fraction=parameters['travel_speed_fraction'],
            velocity_limit_fraction=parameters['velocity_limit_fraction'])
        self._description_timeout = parameters['robot_description_timeout_s']
        self._execution = str(parameters['execution'])
        require(self._execution in EXECUTIONS,
                f'execution must be open_loop or mpc, got {self._execution!r}')
        rate = float(parameters['mpc_rate'])
        require(math.isfinite(rate) and 0.0 < rate <= 200.0,
                f'mpc_rate must be in (0, 200] Hz, got {rate}')
        require(parameters['mpc_max_failed'] >= 1, 'mpc_max_failed must be >= 1')
        self._mpc_rate = rate
        self._max_start_offset = (float(parameters['max_start_offset_m']),
                                  float(parameters['max_start_yaw_rad']))
        require(all(math.isfinite(value) and value > 0.0 for value in self._max_start_offset),
                'max_start_offset_m and max_start_yaw_rad must be positive')
        self._mpc_max_failed = int(parameters['mpc_max_failed'])
        self._warm_up = bool(parameters['warm_up'])
        mpc_settings = MpcSettings(intervals=int(parameters['mpc_intervals']),
                                   solver=str(parameters['mpc_solver']))
        # the receding-horizon shapes are built now, not at the first demonstration
        self._tracker = PushTracker(self._scenario, self._settings, mpc_settings) \
            if self._execution == 'mpc' else None
        # re-plans in their own process, started now (its imports take seconds), so that
        # they share neither the loop's interpreter lock nor its CasADi (decision 0040)
        self._replan_worker = ReplanWorker(self._settings, self._tracker.tracking) \
            if self._tracker is not None and parameters['mpc_replan_process'] else None
        self._box_pose = None
        self._loop = None
        self._loop_plan_stats = None   # SolverStats of the plan the loop tracks
        self._loop_stop = threading.Event()
        self._replan_lock = threading.Lock()   # one re-plan at a time (the tracker's planner)
        self._replan_waiting = threading.Event()   # a re-plan is asked for and not solved

        self._kinematics = None
        self._kinematics_ready = threading.Condition()
        self._joint_positions = {}
        self._pending = queue.Queue(maxsize=1)
        self._last_status = None
        self._demonstration_stamp = ''   # header stamp of the demonstration being planned
        self._repair_text = ''           # what the repair of z_H did, '' for none
        self._stopping = False
        self._prebuilt = (0, '')          # built at start-up: how many, and what
        self._builds_before_plan = None   # the planner's build count when this plan began
        self._first_solves_before_plan = None   # and its count of solvers' first calls
        self._warm = ('false', '')        # warmed up at start-up, and how (decision 0041)

        self._plan_publisher = self.create_publisher(JointTrajectory, 'planner/plan', EVENT_QOS)
        self._arm_publisher = self.create_publisher(
            JointTrajectory, 'arm_controller/joint_trajectory', 10)
        self._status_publisher = self.create_publisher(DiagnosticArray, 'planner/status', 10)
        self.create_subscription(JointTrajectory, 'heuristic/demonstration',
                                 self._on_demonstration, 10)
        self.create_subscription(String, 'robot_description', self._on_robot_description,
                                 LATCHED_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, 10)
        self.create_subscription(PoseStamped, 'box/pose', self._on_box_pose, 10)
        self.create_timer(parameters['status_period_s'], self._repeat_status)
        self._worker = threading.Thread(target=self._work, name='planner-solve', daemon=True)
        self._worker.start()
        self.get_logger().info(f'planning under {self._condition.name} with '
                               f'{self._solver or "its default solver"}')

    # Executor callbacks: validate, convert, hand over; never block.

    def _on_demonstration(self, message):
        received = time.monotonic()
        motion = push_trajectory_or_warn(message, self.get_logger(), 'dropped demonstration')
        if motion is None:
            return
        try:
            self._pending.get_nowait()
            self.get_logger().warning('a newer demonstration replaces one not yet planned')
        except queue.Empty:
            pass
        self._pending.put((motion, received, stamp_text(message.header.stamp)))

    def _on_robot_description(self, message):
        try:
            kinematics = kinematics_for_arm(message.data, self._arm_config)
        except InputError as error:
            self.get_logger().warning(f'dropped /robot_description: {error}')
            return
        with self._kinematics_ready:
            self._kinematics = kinematics
            self._kinematics_ready.notify_all()
        self.get_logger().info('robot description received')

    def _on_joint_states(self, message):
        if len(message.name) != len(message.position):
            self.get_logger().warning('dropped /joint_states: names and positions differ in '
                                      'length', throttle_duration_sec=5.0)
            return
        self._joint_positions = dict(zip(message.name, message.position, strict=True))

    def _on_box_pose(self, message):
        position, turn = message.pose.position, message.pose.orientation
        yaw = math.atan2(2.0 * (turn.w * turn.z + turn.x * turn.y),
                         1.0 - 2.0 * (turn.y ** 2 + turn.z ** 2))
        pose = (position.x, position.y, yaw)
        if not all(math.isfinite(value) for value in pose):
            self.get_logger().warning('dropped /box/pose: not finite',
                                      throttle_duration_sec=5.0)
            return
        self._box_pose = pose

    def _scenario_now(self):
        """The scenario with the box where /box/pose last saw it (the file's otherwise)."""
        if self._box_pose is None:
            return self._scenario
        return replace(self._scenario,
                        box=replace(self._scenario.box, start=tuple(self._box_pose)))

    def _repeat_status(self):
        if self._last_status is not None:
            self._status_publisher.publish(self._last_status)

    # Worker thread: one solve at a time.

    def _work(self):
        self._prebuild()
        while not self._stopping:
            try:
                motion, received, stamp = self._pending.get(timeout=0.2)
            except queue.Empty:
                continue
            self._stop_loop()   # before the stamp changes: its statuses are the old push's
            self._demonstration_stamp = stamp
            try:
                self._plan_and_publish(motion, received)
            except Exception as error:  # noqa: BLE001 - the worker must outlive any solve
                self._fail(f'planning raised {type(error).__name__}: {error}', None)

    def _prebuild(self):
        """Build the problem and solvers of the scenario's operator demonstration (and, in
        mpc, the receding-horizon solvers), then say 'ready'.

        The fixed modes of C4 are part of a problem's shape, so only a demonstration with
        the operator's contact pattern finds its problem built; any other is built when
        it arrives (its status says so in ``built_for_plan``). With ``warm_up`` the
        built problem is then solved once (``_warm_up_plan``) and 'ready' is said again
        with ``warm`` true; the executor serves every topic meanwhile.
        """
        started = time.monotonic()
        parts = []
        prepared = None   # (the demonstration,) whose problem was built
        try:
            if self._tracker is not None:
                self._tracker.mpc.prepare()
                parts.append('the receding-horizon solvers')
            demonstration = load_operator_demonstration(self._scenario)
            condition = self._condition
            uses_human = (condition.seed == Seed.HUMAN or condition.regularise
                          or condition.modes == Modes.FIXED)
            if demonstration is None and uses_human:
                parts.append('no plan problem: the scenario names no operator demonstration')
            else:
                if demonstration is not None:
                    demonstration = demonstration.starting_at_zero()
                self._planner.prepare(self._scenario_now(), demonstration, condition,
                                      self._solver or None)
                prepared = (demonstration,)
                source = 'the straight seed' if demonstration is None else \
                    'the operator demonstration'
                parts.append(f'the {condition.name} problem of {source}')
        except (InputError, ScenarioError, SessionError, SolveError, RuntimeError) as error:
            parts.append(f'no plan problem: {error}')
            self.get_logger().warning(f'built no plan problem at start-up: {error}')
        text = f'{", ".join(parts)} in {time.monotonic() - started:.1f} s'
        self._prebuilt = (self._planner.builds, text)
        self.get_logger().info(f'built at start-up: {text}')
        self._publish_status(True, 'ready', stage='ready')
        if self._warm_up and prepared is not None and self._pending.empty():
            self._warm_up_plan(prepared[0])
            self._publish_status(True, 'ready', stage='ready')

    def _plan(self, scenario, demonstration):
        """``demonstration`` planned for ``scenario`` under the node's condition and
        solver: through the repair ladder with ``repair`` (the plan and the ladder's
        result), else the one plan (and None)."""
        if self._repair:
            repaired = plan_with_repair(scenario, demonstration, solver=self._solver or None,
                                        condition=self._condition, planner=self._planner)
            return repaired.plan, repaired
        return self._planner.plan(scenario, demonstration, self._condition,
                                  solver=self._solver or None), None

    def _warm_up_plan(self, demonstration):
        """Plan ``demonstration`` (the operator's, or None for a straight seed) as a
        demonstration would be, and build its messages and arm motion (``_plan_outputs``,
        the arm when the robot description is there) without publishing: the solvers'
        first calls, the IK's and the messages' first uses happen now, not at the first
        demonstration (decision 0041)."""
        started = time.monotonic()
        try:
            plan, _ = self._plan(self._scenario_now(), demonstration)
            parts = [f'plan {"solved" if plan.success else "not solved"} '
                     f'({plan.stats.iterations} iterations)']
            if plan.success and self._plan_outputs(plan, publish=False).arm_motion is not None:
                parts.append('arm motion')
            self._warm = ('true', f'{" and ".join(parts)} in '
                                  f'{time.monotonic() - started:.2f} s')
        except (InputError, SolveError, KinematicsError, RuntimeError) as error:
            self._warm = ('false', f'warm-up failed: {error}')
            self.get_logger().warning(f'no warm-up plan at start-up: {error}')
            return
        self.get_logger().info(f'warmed up: {self._warm[1]}')

    def _plan_outputs(self, plan, publish):
        """What a solved ``plan`` becomes (``PlanOutputs``): its /planner/plan message,
        then its arm motion (``arm_motion_for_push`` from the arm's last joint states; in
        mpc the approach only, the loop tracks the rest) and that motion's
        /arm_controller/joint_trajectory message. With ``publish`` each message is
        published once built and the arm waits for /robot_description (up to
        ``robot_description_timeout_s``); without it (the warm-up) nothing is published
        and the arm is left out when there is no description yet. The arm is also left
        out (None) when the wait ends without one. Raises the IK's ``KinematicsError``
        and ``InputError``."""
        plan_message = joint_trajectory_message(plan.trajectory.to_joint_trajectory(),
                                                frame_id='table')
        if publish:
            self._plan_publisher.publish(plan_message)
            kinematics = self._wait_for_kinematics()
        else:
            with self._kinematics_ready:
                kinematics = self._kinematics
        if kinematics is None:
            return PlanOutputs(plan_message, None, None, None, 0.0, 0.0)
        started, started_cpu = time.monotonic(), time.thread_time()
        arm_motion = arm_motion_for_push(kinematics, plan.trajectory, self._joint_positions,
                                         self._motion_settings)
        if self._execution == 'mpc':
            # the approach from above, then the loop tracks the plan from the table
            arrive = int(np.searchsorted(arm_motion.times, arm_motion.push_start_s)) + 1
            arm_motion = replace(arm_motion, times=arm_motion.times[:arrive],
                                  positions=arm_motion.positions[:arrive],
                                  velocities=np.vstack([arm_motion.velocities[:arrive - 1],
                                                        np.zeros((1, len(
                                                            arm_motion.joint_names)))]))
        arm_message = joint_trajectory_message(arm_joint_trajectory(
            arm_motion.joint_names, arm_motion.times, arm_motion.positions,
            arm_motion.velocities))
        outputs = PlanOutputs(plan_message, kinematics, arm_motion, arm_message,
                              time.monotonic() - started, time.thread_time() - started_cpu)
        if publish:
            self._arm_publisher.publish(arm_message)
        return outputs

    def _plan_and_publish(self, motion, received):
        self._publish_status(True, 'solving', stage='solving')
        started, started_cpu = time.monotonic(), time.thread_time()
        self._builds_before_plan = self._planner.builds
        self._first_solves_before_plan = self._planner.first_solves
        self._stop_loop()
        self._repair_text = ''
        try:
            demonstration = motion.starting_at_zero()
            scenario = self._scenario_now()
            mismatch = demonstration_start_mismatch(
                demonstration.box_pose[0], scenario.box.start, *self._max_start_offset)
            if mismatch:
                self._fail(mismatch, None)
                return
            plan, repaired = self._plan(scenario, demonstration)
            if repaired is not None and (repaired.to_dict() is not None or repaired.problems):
                # what changed, or what is wrong with the demonstration
                self._repair_text = repaired.summary()
            plan_time, plan_cpu = time.monotonic() - started, time.thread_time() - started_cpu
        except (InputError, SolveError) as error:
            stats = getattr(error, 'stats', None)
            self._fail(f'solve failed: {error}', stats)
            return
        if not plan.success:
            reason = plan.failure_reason or 'plan did not pass the check'
            self._fail(f'{reason}; {self._repair_text}' if self._repair_text else reason,
                       plan.stats)
            return
        try:
            outputs = self._plan_outputs(plan, publish=True)
        except KinematicsError as error:
            self._fail(f'arm cannot reach the plan: {error}', plan.stats)
            return
        except InputError as error:
            self._fail(f'arm motion rejected: {error}', plan.stats)
            return
        if outputs.arm_motion is None:
            self._fail('no /robot_description received: cannot map the plan to the arm',
                       plan.stats)
            return
        arm_motion = outputs.arm_motion
        latency = time.monotonic() - received
        if self._execution == 'mpc':
            self._start_loop(plan, outputs.kinematics,
                             time.monotonic() + arm_motion.push_start_s)
        # in mpc the push is done when the loop says so; this is its approach
        self._publish_status(True, 'trajectory published', plan.stats,
                             stage='tracking' if self._execution == 'mpc' else 'done',
                             execution=self._execution,
                             arm_duration_s=float(arm_motion.times[-1]),
                             push_start_s=arm_motion.push_start_s,
                             ik_max_error_m=arm_motion.max_position_error_m,
                             time_scale=arm_motion.time_scale,
                             plan_time_s=plan_time,
                             # this thread's CPU: what the machine's load leaves out
                             plan_cpu_s=plan_cpu,
                             # the IK and the arm message
                             arm_time_s=outputs.arm_time_s,
                             arm_cpu_s=outputs.arm_cpu_s,
                             latency_s=latency)
        self.get_logger().info(
            f'{self._condition.name}: {plan.stats.iterations} iterations, '
            f'{plan.stats.solve_time_s:.3f} s; arm trajectory of {len(arm_motion.times)} '
            f'points ({arm_motion.times[-1]:.1f} s) published')

    # Closed loop: its own thread at mpc_rate.

    def _start_loop(self, plan, kinematics, start_at):
        self._loop_stop.clear()
        # the loop's statuses keep the solver figures of the plan it tracks
        self._loop_plan_stats = plan.stats
        self._tracker.start(plan.trajectory)
        # the status's loop figures (solve times, re-plans, events) are this push's only
        self._tracker.record = TrackerRecord()
        # the re-plan of the reference's first contact is built meanwhile, on the re-plan
        # thread (decision 0039): its lost contact comes in the push's first seconds, and
        # a build of a later contact's would hold up a re-plan asked for meanwhile
        threading.Thread(target=self._prepare_replans,
                         args=(self._tracker.replan_shapes()[:1],),
                         name='planner-replan', daemon=True).start()
        self._loop = threading.Thread(target=self._run_loop, args=(kinematics, start_at),
                                      name='planner-mpc', daemon=True)
        self._loop.start()

    def _prepare_replans(self, requests):
        """Build the problems of ``requests`` (``PushTracker.replan_shapes``) one by one,
        each under the re-plan lock; until the loop stops."""
        built = 0
        for request in requests:
            # a re-plan asked for goes first: the next shape waits until it is solved
            while self._replan_waiting.is_set() and not self._loop_stop.is_set():
                time.sleep(0.05)
            if self._loop_stop.is_set() or self._stopping:
                return
            with self._replan_lock:
                try:
                    built += self._replan_worker.prepare(request) \
                        if self._replan_worker is not None else \
                        self._tracker.prepare_replan(request)
                except Exception as error:  # noqa: BLE001 - the loop goes on without it
                    self.get_logger().warning(f're-plan problem not built ahead: {error}')
                    return
        self.get_logger().info(f'{built} re-plan problems and solvers built ahead for '
                               f'{len(requests)} contacts')

    def _stop_loop(self):
        if self._loop is not None:
            self._loop_stop.set()
            self._loop.join(timeout=2.0)
            self._loop = None

    def _run_loop(self, kinematics, start_at):
        """Measure, solve a horizon, publish its arm trajectory; until the goal or a stop.

        An event's re-plan (a full solve of the rest of the push, up to seconds) runs on
        its own thread (``_Replan``) while this loop keeps its period: the arm holds where
        it was when the event fired (the re-plan starts from that state), the loop's
        cycles meanwhile only check the goal and report; the first cycle after the
        re-plan ends tracks its plan, or, when it failed, goes on with the reference or
        stops the push as the event says (decision 0039).
        """
        period = 1.0 / self._mpc_rate
        tracker = self._tracker
        # the first horizon is solved during the approach: the first cycle is a warm one
        if not tracker.prime():   # the first cycle then starts from the reference
            self.get_logger().warning(
                'first horizon not solved ahead: the first cycle starts from the reference')
        if self._loop_stop.wait(max(0.0, start_at - time.monotonic())):
            return
        figures = _LoopFigures(time.monotonic())
        in_row, reason = 0, ''
        published = True   # the last cycle's trajectory went out (the stall clock needs it)
        replanning = None  # the _Replan being solved
        next_cycle = figures.started
        while not self._loop_stop.is_set():
            now = time.monotonic()
            figures.cycles += 1
            box = self._box_pose or self._scenario.box.start
            if replanning is not None and replanning.hold and not replanning.done.is_set():
                # the arm holds for the re-plan; a box at the goal meanwhile ends the push
                figures.hold_cycles += 1
                if tracker.at_goal(np.asarray(box, float)):
                    self._loop_status(True, 'goal reached', 'done', figures, '')
                    return
                if figures.cycles % max(1, int(self._mpc_rate)) == 0:
                    self._loop_status(True, 'tracking', 'tracking', figures, '',
                                      replanning=replanning.request.kind)
                next_cycle = _next_cycle(next_cycle, period, figures)
                self._loop_stop.wait(max(0.0, next_cycle - time.monotonic()))
                continue
            if replanning is not None and replanning.done.is_set():
                figures.release(now)
                # a re-plan tracked through is checked against the box measured now
                event = tracker.finish_replan(replanning.result,
                                              None if replanning.hold else box)
                replanning = None
                if event.replan == 'failed':
                    # the rest of the push could not be planned again: tracking cannot go on
                    self._hold(kinematics)
                    self._loop_status(False, 'failed', 'failed', figures,
                                      f'{event.kind} ({event.detail}) and the re-plan '
                                      'failed')
                    return
            tool = kinematics.tool_in_table(self._joint_positions)[:2, 3]
            try:
                # one re-plan at a time: while one is solved, events are not acted on
                # nor are faces learned: a stall's re-plan tracked through (decision 0040)
                cycle = tracker.cycle(now - figures.started, box, tool, executed=published,
                                      replan=replanning is None, defer_replan=True,
                                      learn_faces=replanning is None)
            except (InputError, SolveError) as error:
                cycle, reason = None, f'mpc cycle failed: {error}'
            if cycle is not None and cycle.at_goal:
                self._hold(kinematics)
                self._loop_status(True, 'goal reached', 'done', figures, '')
                return
            if cycle is not None and cycle.replan is not None:
                hold = cycle.replan.kind not in TRACKED_REPLANS
                if hold:
                    # stop the arm first: the re-plan starts from the state measured now,
                    # and a pusher that goes on meanwhile moves the box away from it
                    self._hold(kinematics)
                    figures.hold(now)
                    published = False
                # otherwise the previous horizon runs on, and the next cycles track the
                # reference until the re-plan is handed over
                solve = self._replan_worker.solve if self._replan_worker is not None \
                    else tracker.solve_replan
                replanning = _Replan(solve, cycle.replan, self._replan_lock, hold,
                                     self._replan_waiting)
                next_cycle = _next_cycle(next_cycle, period, figures)
                self._loop_stop.wait(max(0.0, next_cycle - time.monotonic()))
                continue
            elapsed = time.monotonic() - now
            published = False
            if cycle is not None and cycle.ok and elapsed > period:
                figures.late += 1
                reason = f'solve took {elapsed:.3f} s, over the {period:.3f} s period'
            solution = cycle.solution if cycle is not None and cycle.ok else None
            usable = solution is not None and elapsed <= 0.5 * solution.dt * (
                len(solution.pusher_xy) - 1)
            if solution is not None and not usable:
                reason = f'solve took {elapsed:.3f} s, more than half the horizon'
            if usable:
                # the horizon from now on (a late one too: it still covers half of its
                # time ahead, and it is newer than the trajectory running; decision 0027)
                try:
                    motion = arm_motion_for_horizon(
                        kinematics, solution.dt * np.arange(len(solution.pusher_xy)),
                        solution.pusher_xy, self._joint_positions,
                        start_s=time.monotonic() - now)
                    self._arm_publisher.publish(joint_trajectory_message(arm_joint_trajectory(
                        motion.joint_names, motion.times, motion.positions,
                        motion.velocities)))
                    published = True
                    figures.horizons += 1
                except (KinematicsError, InputError) as error:
                    reason = f'arm cannot reach the horizon: {error}'
            elif cycle is not None and not cycle.ok:
                reason = cycle.reason
            figures.cycle_times_s.append(time.monotonic() - now)
            in_row = 0 if published else in_row + 1
            if in_row >= self._mpc_max_failed:
                self._hold(kinematics)
                self._loop_status(False, 'failed', 'failed', figures,
                                  f'{in_row} cycles in a row without a trajectory: {reason}')
                return
            if figures.cycles % max(1, int(self._mpc_rate)) == 0:
                self._loop_status(True, 'tracking', 'tracking', figures, '', cycle=cycle,
                                  replanning=replanning.request.kind
                                  if replanning is not None else '')
            next_cycle = _next_cycle(next_cycle, period, figures)
            self._loop_stop.wait(max(0.0, next_cycle - time.monotonic()))

    def _hold(self, kinematics):
        """Stop the arm where it is: a one-point trajectory at the current positions."""
        names = kinematics.config.ik_joints
        current = np.array([self._joint_positions.get(name, kinematics.home_positions[name])
                            for name in names])
        self._arm_publisher.publish(joint_trajectory_message(arm_joint_trajectory(
            names, np.array([0.1]), current[None, :], np.zeros((1, len(names))))))

    def _loop_status(self, ok, message, stage, figures, reason, cycle=None, replanning=''):
        record = self._tracker.record
        times = record.solve_times_s
        if stage == 'failed':
            self.get_logger().warning(f'closed loop stopped: {reason}')
        elif stage == 'done':
            self.get_logger().info(f'closed loop: {message} after {figures.cycles} cycles, '
                                   f'{record.replans} re-plans, {len(record.events)} events')
        self._publish_status(
            ok, message, self._loop_plan_stats, stage=stage, execution=self._execution,
            # every period, a re-plan's holds included; arm trajectories per second (the
            # holds publish none); the tracking periods over the time not held
            **figures.rates(time.monotonic()),
            solve_p50_s=percentile(times, 50), solve_p95_s=percentile(times, 95),
            # measurement to published trajectory, per tracking cycle
            cycle_p95_s=percentile(figures.cycle_times_s, 95),
            cycle_max_s=max(figures.cycle_times_s, default=float('nan')),
            late_cycles=figures.late, failed_cycles=record.failed_cycles,
            skipped_cycles=figures.skipped, hold_cycles=figures.hold_cycles,
            fallback_cycles=record.fallback_cycles,
            replan_events=record.replans,
            replan_time_s=sum(event.replan_time_s for event in record.events),
            # the re-plans' solving thread's CPU s, and each condition each one tried
            replan_cpu_s=sum(event.replan_cpu_s for event in record.events),
            replan_attempts='; '.join(
                f'{e.kind} at {e.time_s:.1f} s: '
                + ', '.join(attempt.summary() for attempt in e.replan_attempts)
                for e in record.events if e.replan_attempts),
            replanning=replanning,
            # each with its re-plan's duration
            events='; '.join(f'{e.kind} at {e.time_s:.1f} s ({e.detail}), '
                             f'{e.replan_time_s:.2f} s: {e.replan}' for e in record.events),
            tracking_error_m=cycle.tracking_error_m if cycle is not None else
            record.max_tracking_error_m,
            failure_reason=reason)

    def _wait_for_kinematics(self):
        with self._kinematics_ready:
            timeout = self._description_timeout
            self._kinematics_ready.wait_for(lambda: self._kinematics is not None,
                                            timeout=timeout if math.isfinite(timeout) else None)
            return self._kinematics

    def _fail(self, reason, stats):
        self.get_logger().warning(reason)
        self._publish_status(False, 'failed', stats, stage='failed', failure_reason=reason)

    def _publish_status(self, ok, message, stats=None, stage='', **extra):
        values = {
            'stage': stage,
            'condition': self._condition.name,
            'solver': stats.solver if stats is not None else (self._solver or 'default'),
            'success': ok and stage == 'done',
            'iterations': stats.iterations if stats is not None else '',
            'solve_time_s': stats.solve_time_s if stats is not None else '',
            'cost': stats.cost if stats is not None else '',
            'solver_status': stats.status if stats is not None else '',
            'failure_reason': extra.pop('failure_reason', ''),
            'demonstration_stamp': self._demonstration_stamp,
            'repair': self._repair_text if stage in ('done', 'failed') else '',
            # plan problems and solvers built before 'ready', and what they were
            'built_at_start': self._prebuilt[0],
            'prebuilt': self._prebuilt[1],
            # plan problems and solvers this plan had to build (0: it found them built)
            'built_for_plan': '' if self._builds_before_plan is None or stage == 'ready'
            else self._planner.builds - self._builds_before_plan,
            # the start-up warm-up plan ('true' once it solved) and what it did
            'warm': self._warm[0],
            'warm_up': self._warm[1],
            # solvers this plan called for the first time (0: the warm-up had called them)
            'first_solves_for_plan': '' if self._first_solves_before_plan is None
            or stage == 'ready' else self._planner.first_solves - self._first_solves_before_plan,
            **extra,
        }
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [diagnostic_status(STATUS_NAME, ok, message, values)]
        self._last_status = array
        self._status_publisher.publish(array)

    def destroy_node(self) -> None:
        self._stopping = True
        self._stop_loop()
        self._worker.join(timeout=2.0)
        if self._replan_worker is not None:
            self._replan_worker.close()
        return super().destroy_node()


class _LoopFigures:
    """Counts of one closed-loop push, for its statuses."""

    def __init__(self, started):
        self.started = started
        self.cycles = 0          # every period of the loop, holds included
        self.horizons = 0        # arm trajectories published
        self.hold_cycles = 0     # periods the arm held for a re-plan
        self.late = 0            # tracking cycles longer than the period
        self.skipped = 0         # periods that passed without a cycle (a cycle overran)
        self.cycle_times_s = []  # measurement to published trajectory, per tracking cycle
        self.held_s = 0.0        # s the arm held for re-plans (ended holds)
        self.holding_since = None   # clock of the hold under way, or None

    def hold(self, now):
        """A hold for a re-plan starts at ``now``."""
        self.holding_since = now

    def release(self, now):
        """The hold under way (if any) ends at ``now``."""
        if self.holding_since is not None:
            self.held_s += now - self.holding_since
            self.holding_since = None

    def rates(self, now) -> dict:
        """The status's rates at ``now``: ``loop_rate_hz`` (every period run, holds
        included, over the push's time), ``horizon_rate_hz`` (arm trajectories over the
        same time) and ``tracking_rate_hz`` (the periods that tracked, holds left out,
        over the time the arm did not hold for a re-plan: what the loop ran at when it
        ran)."""
        duration = max(now - self.started, 1e-9)
        held = self.held_s + (now - self.holding_since if self.holding_since is not None
                              else 0.0)
        return {'loop_rate_hz': self.cycles / duration,
                'horizon_rate_hz': self.horizons / duration,
                'tracking_rate_hz': (self.cycles - self.hold_cycles)
                / max(duration - held, 1e-9)}


def _next_cycle(scheduled, period, figures):
    """The clock of the next cycle: a period after ``scheduled``; when the loop has
    fallen more than a period behind, the next period from now (the missed periods are
    counted in ``figures.skipped``), so that an overrun is not caught up in a burst."""
    following = scheduled + period
    behind = time.monotonic() - following
    if behind <= period:
        return following
    missed = int(behind // period)
    figures.skipped += missed
    return following + missed * period


class _Replan:
    """One deferred re-plan of the loop, solved on its own thread by ``solve``
    (``ReplanWorker.solve``, which waits for the worker process, or
    ``PushTracker.solve_replan``; re-plans one at a time: ``lock``); ``done`` is set
    with ``result`` (a tracking.ReplanResult) when it ends."""

    def __init__(self, solve, request, lock, hold, waiting):
        self.request = request
        self.hold = hold   # the arm holds meanwhile (else the loop tracks the reference)
        self.result = None
        self.done = threading.Event()
        self._solve_request, self._lock, self._waiting = solve, lock, waiting
        self._asked = time.monotonic()
        waiting.set()   # the problems built ahead wait (one being built is finished)
        threading.Thread(target=self._solve, name='planner-replan', daemon=True).start()

    def _solve(self):
        try:
            with self._lock:
                result = self._solve_request(self.request)
            # its time as the loop saw it: from the request, a build ahead finished first
            self.result = replace(result, time_s=time.monotonic() - self._asked)
        except Exception as error:  # noqa: BLE001 - a re-plan must not end the loop
            self.result = ReplanResult(request=self.request, outcome='failed', plan=None,
                                       time_s=0.0, built=0)
            sys.stderr.write(f'planner: re-plan raised {type(error).__name__}: {error}\n')
        self._waiting.clear()
        self.done.set()


def _push_settings(parameters):
    """The planner's PushSettings: the settings file, with the node's weights on top."""
    settings = (load_push_settings(parameters['settings_file'])
                if parameters['settings_file'] else PushSettings())
    weights = {name: parameters[name] for name in
               ('control_weight', 'state_weight', 'reference_control_weight')}
    for name, value in weights.items():
        require(value >= 0.0, f'{name} must not be negative, got {value}')
    return replace(settings, problem=replace(settings.problem, **weights))


def main(args=None) -> int:
    code = run_node('planner', PlannerNode, args)
    busy = [thread.name for thread in threading.enumerate()
            if thread.name in ('planner-solve', 'planner-mpc', 'planner-replan')
            and thread.is_alive()]
    if busy:
        # A build or a solve inside CasADi cannot be interrupted, and a daemon thread
        # still in native code when the interpreter finalises aborts the process: leave
        # without finalising (the node and ROS are already shut down).
        sys.stderr.write(f'planner: stopped while {", ".join(busy)} was still working\n')
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == '__main__':
    sys.exit(main())
