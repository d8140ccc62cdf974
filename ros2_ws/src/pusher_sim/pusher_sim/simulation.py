"""The simulated cell without ROS: the Nextage tracking a trajectory and the box it pushes.

At every step the arm moves towards the accepted trajectory's reference, each joint at
most its velocity limit times the step (and the simulator says when that clamps); forward
kinematics put the tool tip on the table; the box world moves the box with the planner's
pushing model.
"""

from dataclasses import dataclass

import numpy as np

from pusher_sim.arm_trajectory import TrajectoryReference
from pusher_sim.box_world import BoxWorld

IDLE, WAITING, TRACKING, DONE, ABORTED = 'idle', 'waiting', 'tracking', 'done', 'aborted'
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


class NextageSimulation:
    """Arm tracking plus box physics, stepped by the caller's clock."""

    def __init__(self, kinematics, scenario, start_positions, max_substep_s=0.002):
        self.kinematics = kinematics
        self.box = BoxWorld(scenario, max_substep_s=max_substep_s)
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
    def positions(self):
        """Joint positions (n,) in kinematics.joint_names order."""
        return self._q[self._by_name].copy()

    @property
    def tool_in_table(self):
        return self._tool.copy()

    @property
    def trajectory(self):
        return self._reference.trajectory if self._reference is not None else None

    def accept(self, trajectory):
        """Follow ``trajectory`` (an ``ArmTrajectory``) from now on, replacing any other."""
        columns = self.kinematics.joint_indices(trajectory.joint_names)
        self._reference = TrajectoryReference(trajectory, self._q[columns])
        self._columns = columns
        self._done = False
        self.aborted = None

    def step(self, now_s, dt):
        """Advance the cell by ``dt`` s, ending at clock time ``now_s``."""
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
        velocities = (self._q - previous)[self._by_name] / dt if dt > 0.0 else \
            np.zeros(len(self._by_name))
        return SimulationStep(
            positions=self.positions, velocities=velocities, tool_in_table=self._tool.copy(),
            box=box, trajectory_state=state, progress=progress, clamped_joints=clamped)

    def _state(self, now_s):
        trajectory = self._reference.trajectory
        progress = self._reference.progress(now_s)
        if now_s < trajectory.start_time:
            return WAITING, progress
        if not self._done and now_s >= trajectory.end_time:
            final = trajectory.positions[-1]
            self._done = bool(np.all(np.abs(self._q[self._columns] - final) <= _SETTLED_RAD))
        return (DONE if self._done else TRACKING), progress
