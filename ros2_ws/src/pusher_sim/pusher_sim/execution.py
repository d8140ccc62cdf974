"""Executing a planned push in a world, without ROS: the simulation loop of nextage_sim.

``execute_plan_in_world`` does what the node graph does with a plan, in one process and on
a simulated clock: the plan's pusher path becomes an arm trajectory (the planner's
``arm_motion_for_push``), the simulated Nextage (``NextageSimulation``) accepts it at t = 0
and is stepped at ``rate_hz`` until the trajectory is done and the box has come to rest.
The world (``pusher_sim.world.World``) and the physics (``model`` or ``mujoco``) are what
the node's ``world`` and ``physics`` parameters give. A ``controller`` callback sees every
step and may hand the arm a new trajectory: the hook a closed-loop executor uses.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from pusher_sim.arm_trajectory import ArmTrajectory
from pusher_sim.description import cell_description, installed_urdf_path
from pusher_sim.simulation import DONE, NextageSimulation
from shared_autonomy_planner.push_execution import (
    arm_motion_for_push,
    ArmMotion,
    ArmMotionSettings,
)
from shared_autonomy_planner.robot.arm_config import load_arm_config
from shared_autonomy_planner.robot.kinematics import RobotKinematics
from shared_autonomy_planner.trajectories import PushTrajectory

REST_SPEED = 1e-4        # m/s and rad/s: the box counts as at rest below this
SETTLE_S = 0.5           # s simulated after the trajectory ends (the box may still slide)
DEFAULT_MOTION = ArmMotionSettings()   # the planner node's defaults
OVERTIME_S = 5.0         # s past the trajectory's end before the loop gives up waiting


@dataclass(frozen=True)
class ExecutionResult:
    """How a push ended in a world."""

    physics: str                  # 'model' | 'mujoco'
    final_box: np.ndarray         # (3,) true x, y (m), yaw (rad) at the end
    position_error_m: float       # distance of the box centre to the goal
    yaw_error_rad: float          # box yaw minus goal yaw, wrapped
    reached: bool                 # both within the scenario's tolerances
    duration_s: float             # simulated time from accepting the trajectory to the end
    contact_steps: int            # steps in which the tool pushed the box
    max_tool_overlap_m: float     # deepest the tip's circle went into the box
    physics_problems: int         # steps the physics did not keep (mujoco instability)
    disturbances: int             # world disturbances applied
    times: np.ndarray             # (T,) s, every step when recorded, else empty
    box_poses: np.ndarray         # (T, 3) true box poses when recorded, else empty
    measured_poses: np.ndarray    # (T, 3) what perception reported when recorded, else empty

    def summary(self) -> dict:
        """The result as JSON-ready values (no per-step arrays)."""
        return {
            'physics': self.physics, 'reached': self.reached,
            'position_error_m': round(self.position_error_m, 6),
            'yaw_error_rad': round(self.yaw_error_rad, 6),
            'final_box': [round(float(value), 6) for value in self.final_box],
            'duration_s': round(self.duration_s, 3), 'contact_steps': self.contact_steps,
            'max_tool_overlap_m': round(self.max_tool_overlap_m, 6),
            'physics_problems': self.physics_problems, 'disturbances': self.disturbances,
        }


def cell_kinematics(robot_config, arm='right', urdf_path=None, table_xyz=(0.0, 0.0, 0.0),
                    table_yaw=0.0) -> RobotKinematics:
    """The kinematics nextage_sim builds: the URDF with the configured table and tool."""
    config = load_arm_config(Path(robot_config), arm, tuple(table_xyz), table_yaw)
    urdf_path = Path(urdf_path or installed_urdf_path())
    description = cell_description(urdf_path.read_text(), config)
    return RobotKinematics.from_urdf_string(description, config, source=str(urdf_path))


def arm_trajectory_of(motion, start_time=0.0) -> ArmTrajectory:
    """The ``ArmTrajectory`` the simulated controller follows for an ``ArmMotion``."""
    return ArmTrajectory(joint_names=tuple(motion.joint_names), start_time=float(start_time),
                         times=np.asarray(motion.times, dtype=float),
                         positions=np.asarray(motion.positions, dtype=float),
                         velocities=None if motion.velocities is None
                         else np.asarray(motion.velocities, dtype=float))


def arm_motion_of_plan(kinematics, plan, current_positions=None,
                       settings=DEFAULT_MOTION) -> ArmMotion:
    """The planner's ``ArmMotion`` for a ``PushPlan`` (or a ``PushTrajectory``), from
    ``current_positions`` (default: home)."""
    push = plan if isinstance(plan, PushTrajectory) else plan.trajectory
    return arm_motion_for_push(kinematics, push,
                               dict(current_positions or kinematics.home_positions), settings)


def execute_plan_in_world(kinematics, scenario, plan, world=None, physics='model',
                          rate_hz=100.0, max_substep_s=0.002, record=False,
                          controller=None,
                          motion_settings=DEFAULT_MOTION) -> ExecutionResult:
    """Execute ``plan`` (a ``PushPlan``) open loop in ``world`` from the arm's home.

    ``scenario`` is the planner's; see ``execute_arm_motion`` for the rest.
    """
    motion = arm_motion_of_plan(kinematics, plan, settings=motion_settings)
    return execute_arm_motion(kinematics, scenario, motion, world=world, physics=physics,
                              rate_hz=rate_hz, max_substep_s=max_substep_s, record=record,
                              controller=controller)


def execute_arm_motion(kinematics, scenario, motion, world=None, physics='model',
                       rate_hz=100.0, max_substep_s=0.002, record=False,
                       controller=None) -> ExecutionResult:
    """Step the simulated cell through ``motion`` (an ``ArmMotion``) and say how it ended.

    The arm starts at home, the trajectory is accepted at t = 0 (which starts the world's
    disturbance clock), and the cell is stepped every ``1 / rate_hz`` s with physics
    substeps of at most ``max_substep_s``, until the last accepted trajectory is done and
    the box has been at rest for ``SETTLE_S`` (at most ``OVERTIME_S`` past its end).
    ``controller(now_s, step, simulation)``, if given, is called after every step and may
    return an ``ArmTrajectory`` (start_time on the same clock) that replaces the current
    one. ``record`` keeps the true and the measured box pose of every step.
    """
    simulation = NextageSimulation(kinematics, scenario, kinematics.home_positions,
                                   max_substep_s=max_substep_s, world=world,
                                   physics=physics)
    dt = 1.0 / rate_hz
    simulation.accept(arm_trajectory_of(motion, 0.0), now_s=0.0)
    end_time = simulation.trajectory.end_time
    times, poses, measured = [], [], []
    contact_steps, overlap, problems, kicks = 0, 0.0, 0, 0
    rest_since = None
    tick = 0
    now = 0.0
    while True:
        tick += 1
        now = tick * dt
        step = simulation.step(now, dt)
        contact_steps += step.box.in_contact
        overlap = max(overlap, step.box.tool_overlap_m)
        problems += bool(step.box.physics_problem)
        kicks += len(step.disturbances)
        if record:
            times.append(now)
            poses.append(step.box.box_pose)
            measured.append(step.box_measured)
        if controller is not None:
            replacement = controller(now, step, simulation)
            if replacement is not None:
                simulation.accept(replacement, now_s=now)
                end_time = simulation.trajectory.end_time
        moving = max(float(np.linalg.norm(step.box.box_twist[:2])),
                     abs(float(step.box.box_twist[2])))
        if step.trajectory_state == DONE and moving < REST_SPEED:
            rest_since = now if rest_since is None else rest_since
            if now - rest_since >= SETTLE_S:
                break
        else:
            rest_since = None
        if now >= end_time + OVERTIME_S:
            break
    error = simulation.box.goal_error()
    return ExecutionResult(
        physics=physics, final_box=simulation.box.box_pose.copy(),
        position_error_m=error.position_m, yaw_error_rad=error.yaw_rad,
        reached=error.reached, duration_s=now, contact_steps=int(contact_steps),
        max_tool_overlap_m=float(overlap), physics_problems=int(problems),
        disturbances=int(kicks), times=np.array(times),
        box_poses=np.array(poses).reshape(-1, 3),
        measured_poses=np.array(measured).reshape(-1, 3))


def final_error_text(result) -> str:
    """'4.3 mm, 4.2 deg: reached' for a result."""
    return (f'{1000.0 * result.position_error_m:.1f} mm, '
            f'{math.degrees(result.yaw_error_rad):+.1f} deg: '
            f'{"reached" if result.reached else "missed"}')
