"""The simulated cell without ROS: the Nextage tracking a trajectory and the box it pushes.

At every step the arm moves towards the accepted trajectory's reference, each joint at
most its velocity limit times the step (and the simulator says when that clamps); forward
kinematics put the tool tip on the table; the box world moves the box, with the planner's
pushing model (physics ``model``) or with MuJoCo's contact dynamics (physics ``mujoco``).
A ``World`` (pusher_sim.world) says where the box and its friction differ from the
planner's scenario, when the box is kicked and what a perception system would report of it.
"""

from dataclasses import dataclass
import math

import numpy as np

from pusher_sim.arm_trajectory import ArmTrajectory, TrajectoryReference
from pusher_sim.box_world import BoxWorld
from pusher_sim.mujoco_world import MujocoBoxWorld
from pusher_sim.world import PoseSensor, World
from shared_autonomy_planner.errors import InputError

IDLE, WAITING, TRACKING, DONE, ABORTED = 'idle', 'waiting', 'tracking', 'done', 'aborted'
PHYSICS = ('model', 'mujoco')
_SETTLED_RAD = 1e-6


@dataclass(frozen=True)
class SimulationStep:
    """The cell after one step."""

    positions: np.ndarray           # (n,) rad, kinematics.joint_names order
    velocities: np.ndarray          # (n,) rad/s during the step
    tool_in_table: np.ndarray       # (4, 4) tool tip pose in the table frame
    box: object                     # box_world.BoxStep
    trajectory_state: str           # idle | waiting | tracking | done | aborted
    progress: float                 # share of the trajectory's time elapsed, 0..1
    clamped_joints: tuple           # joints held to their velocity limit in this step
    box_measured: np.ndarray = None  # (3,) the box as perception reports it (noise, delay)
    disturbances: tuple = ()        # world.Disturbance applied to the box in this step


class NextageSimulation:
    """Arm tracking plus box physics, stepped by the caller's clock."""

    def __init__(self, kinematics, scenario, start_positions, max_substep_s=0.002,
                 world=None, physics='model'):
        """``scenario`` is the planner's; ``world`` (a ``World``, None: the scenario) says
        where the simulated cell differs from it; ``physics`` is one of ``PHYSICS``."""
        self.kinematics = kinematics
        self.world = world if world is not None else World()
        self.physics = physics
        self.world_scenario = self.world.scenario_for(scenario)
        self.box = make_box_world(physics, self.world_scenario, self.world.com_offset,
                                  max_substep_s)
        self._sensor = PoseSensor(self.world)
        self._start = dict(start_positions)
        self._disturbance_origin = None   # clock time of the first accepted trajectory
        self._pending = list(self.world.disturbances)
        self._q = kinematics.joint_vector(start_positions)
        self._by_name = kinematics.joint_indices(kinematics.joint_names)
        # rad/s, in configuration-vector order like self._q
        self._velocity_limits = np.empty(len(self._q))
        self._velocity_limits[self._by_name] = [kinematics.velocity_limits[name]
                                                for name in kinematics.joint_names]
        self._reference = None
        self._columns = None
        self._done = False
        self.aborted = None         # why the last trajectory was abandoned, or None
        self._tool = kinematics.tool_in_table_from_vector(self._q)
        self.box.step(self._tool[:3, 3], 0.0)

    @property
    def positions(self) -> np.ndarray:
        """Joint positions (n,) in kinematics.joint_names order."""
        return self._q[self._by_name].copy()

    @property
    def tool_in_table(self) -> np.ndarray:
        """Pose (4x4) of the tool tip in the table frame."""
        return self._tool.copy()

    @property
    def trajectory(self) -> ArmTrajectory | None:
        """The accepted arm trajectory being tracked, or None."""
        return self._reference.trajectory if self._reference is not None else None

    def accept(self, trajectory, now_s=None) -> None:
        """Follow ``trajectory`` (an ``ArmTrajectory``) from now on, replacing any other.

        The first accepted trajectory starts the disturbance clock, at ``now_s`` (default:
        the trajectory's start time).
        """
        if self._disturbance_origin is None:
            self._disturbance_origin = trajectory.start_time if now_s is None else now_s
        columns = self.kinematics.joint_indices(trajectory.joint_names)
        self._reference = TrajectoryReference(trajectory, self._q[columns])
        self._columns = columns
        self._done = False
        self.aborted = None

    def reset(self) -> str:
        """Box to its start, arm to its start positions, no trajectory, disturbance clock
        restarted; a sentence saying what was done."""
        stopped = self._reference is not None and not self._done
        self._reference, self._columns, self._done = None, None, False
        self._q = self.kinematics.joint_vector(self._start)
        self._tool = self.kinematics.tool_in_table_from_vector(self._q)
        start = self.world_scenario.box.start
        self.box.place(start)
        self.box.step(self._tool[:3, 3], 0.0)
        self._disturbance_origin = None
        self._pending = list(self.world.disturbances)
        self._sensor.clear()
        return (f'{"stopped the running trajectory, " if stopped else ""}'
                f'box back at its start ({start[0]:.3f}, {start[1]:.3f}, {start[2]:.3f}), '
                f'arm at home, trajectory cleared, disturbance clock restarted'
                f'{f" ({len(self._pending)} pending)" if self._pending else ""}')

    def step(self, now_s, dt) -> SimulationStep:
        """Advance the cell by ``dt`` s, ending at clock time ``now_s``."""
        kicks = self._due_disturbances(now_s)
        previous = self._q.copy()
        clamped = ()
        state, progress = IDLE, 0.0
        if self._reference is not None and dt > 0.0:
            with np.errstate(over='ignore', invalid='ignore'):
                wanted = self._reference.sample(now_s)
            if not np.all(np.isfinite(wanted)):
                # Nothing non-finite may reach the state: hold where the arm is.
                self.aborted = (f'its reference at t = {now_s:.3f} s is not finite; '
                                'holding position')
                self._reference = None
                wanted = self._q[self._columns]
            limit = self._velocity_limits[self._columns] * dt
            move = wanted - self._q[self._columns]
            over = np.abs(move) > limit * (1.0 + 1e-9)
            if np.any(over):
                names = self._reference.trajectory.joint_names
                clamped = tuple(name for name, flag in zip(names, over, strict=True) if flag)
            self._q[self._columns] += np.clip(move, -limit, limit)
        if self._reference is not None:
            state, progress = self._state(now_s)
        elif self.aborted is not None:
            state = ABORTED
        self._tool = self.kinematics.tool_in_table_from_vector(self._q)
        box = self.box.step(self._tool[:3, 3], dt)
        self._sensor.record(now_s, box.box_pose)
        velocities = (self._q - previous)[self._by_name] / dt if dt > 0.0 else \
            np.zeros(len(self._by_name))
        return SimulationStep(
            positions=self.positions, velocities=velocities, tool_in_table=self._tool.copy(),
            box=box, trajectory_state=state, progress=progress, clamped_joints=clamped,
            box_measured=self._sensor.measure(now_s), disturbances=kicks)

    def _due_disturbances(self, now_s):
        """Apply the world's disturbances whose time has come; the ones applied."""
        if self._disturbance_origin is None or not self._pending:
            return ()
        elapsed = now_s - self._disturbance_origin
        due = tuple(item for item in self._pending if item.t <= elapsed)
        for item in due:
            pose = self.box.box_pose
            self.box.place((pose[0] + item.dx, pose[1] + item.dy,
                            math.remainder(pose[2] + item.dyaw, math.tau)))
        self._pending = self._pending[len(due):]
        return due

    def _state(self, now_s):
        trajectory = self._reference.trajectory
        progress = self._reference.progress(now_s)
        if now_s < trajectory.start_time:
            return WAITING, progress
        if not self._done and now_s >= trajectory.end_time:
            final = trajectory.positions[-1]
            self._done = bool(np.all(np.abs(self._q[self._columns] - final) <= _SETTLED_RAD))
        return (DONE if self._done else TRACKING), progress


def make_box_world(physics, world_scenario, com_offset=(0.0, 0.0),
                   max_substep_s=0.002) -> BoxWorld:
    """The box world of ``physics``: ``BoxWorld`` (model) or ``MujocoBoxWorld`` (mujoco).

    The quasi-static model has no centre of mass: under ``model`` ``com_offset`` has no
    effect (docs/world.md).
    """
    if physics == 'model':
        return BoxWorld(world_scenario, max_substep_s=max_substep_s)
    if physics == 'mujoco':
        return MujocoBoxWorld(world_scenario, com_offset=com_offset,
                              max_substep_s=max_substep_s)
    raise InputError(f'physics must be one of {", ".join(PHYSICS)}, got {physics!r}')
