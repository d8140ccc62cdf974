"""The simulated box: the planner's own quasi-static pushing model, driven by the tool.

No second pushing model lives here: every step calls ``problems.pushing.physics.push_step``
with the tool tip's actual position and velocity on the table, and the model finds the
contact from the geometry. What this wrapper adds is what a robot brings that a virtual
pusher does not:

- the tip has a height: it touches the box only while it is below the box's top;
- the robot is not pushed back by the box: should the tip end up inside the box (a step
  of the arm overshooting the contact), the model sees it where ``project_out_of_box``
  puts it, on the face it entered, and the overlap is reported;
- the arm steps at the controller's rate, so each step is split into substeps of at most
  ``max_substep_s`` along the tip's straight motion.
"""

from dataclasses import dataclass
import math

import numpy as np

from shared_autonomy_planner.problems.pushing.physics import (
    project_out_of_box,
    push_step,
    PushParams,
)
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distance
from shared_autonomy_planner.trajectories import ContactMode


@dataclass(frozen=True)
class BoxStep:
    """What happened to the box during one simulator step."""

    box_pose: np.ndarray        # (3,) x, y (m), yaw (rad) in the table frame after the step
    box_twist: np.ndarray       # (3,) vx, vy (m/s), omega (rad/s), last substep
    in_contact: bool            # the tool pushed the box during the step
    face: int | None            # 0:+x, 1:+y, 2:-x, 3:-y of the box frame, None if free
    mode: ContactMode           # of the last substep in contact; NONE if free
    tool_velocity: np.ndarray   # (2,) m/s of the tip on the table
    tool_overlap_m: float       # how far the tip's circle is inside the box (0: not)
    physics_problem: str = ''   # why the physics held its last valid state ('' if it did not)


@dataclass(frozen=True)
class GoalError:
    position_m: float           # distance of the box centre to the goal
    yaw_rad: float              # box yaw minus goal yaw, wrapped to [-pi, pi]
    reached: bool               # both within the scenario's tolerances


class BoxWorld:
    """The box of a pushing scenario on the table, moved by a tool tip."""

    def __init__(self, scenario, max_substep_s=0.002):
        self.scenario = scenario
        self.params = PushParams.from_scenario(scenario)
        self.max_substep_s = max_substep_s
        self.box_pose = np.array(scenario.box.start, dtype=float)
        self._centers, self._radii = scenario.obstacle_arrays()
        self._last_tool = None

    def step(self, tool_xyz, dt) -> BoxStep:
        """Advance ``dt`` s with the tool tip now at ``tool_xyz`` (table frame, m)."""
        tool_xyz = np.asarray(tool_xyz, dtype=float)
        previous = self._last_tool if self._last_tool is not None else tool_xyz
        self._last_tool = tool_xyz.copy()
        velocity = (tool_xyz[:2] - previous[:2]) / dt if dt > 0.0 else np.zeros(2)
        result = None
        contact = None
        low_enough = min(previous[2], tool_xyz[2]) <= self.scenario.box.height
        if dt > 0.0 and low_enough:
            substeps = max(1, math.ceil(dt / self.max_substep_s))
            sub_dt = dt / substeps
            for index in range(substeps):
                pusher = previous[:2] + velocity * (index * sub_dt)
                result = push_step(self.box_pose, self._touching(pusher), velocity, sub_dt,
                                   self.params)
                self.box_pose = result.box_pose
                contact = result if result.in_contact else contact
        overlap = self.tool_overlap(tool_xyz) if tool_xyz[2] <= self.scenario.box.height \
            else 0.0
        return BoxStep(
            box_pose=self.box_pose.copy(),
            box_twist=result.box_twist if result is not None else np.zeros(3),
            in_contact=contact is not None, face=contact.face if contact else None,
            mode=contact.mode if contact else ContactMode.NONE, tool_velocity=velocity,
            tool_overlap_m=overlap)

    def place(self, pose) -> None:
        """Put the box at ``pose`` (x, y, yaw) at rest: a reset or a disturbance."""
        self.box_pose = np.array(pose, dtype=float)

    def tool_overlap(self, tool_xyz) -> float:
        """Depth (m) by which the tip's circle overlaps the box footprint; 0 if it does not."""
        distance = box_circle_distance(self.box_pose, self.params.half_size, tool_xyz[:2])
        return max(0.0, self.params.pusher_radius - distance)

    def goal_error(self) -> GoalError:
        """How far the box is from the goal pose, and whether it is within tolerance."""
        goal = self.scenario.goal
        position = math.dist(self.box_pose[:2], goal.pose[:2])
        yaw = math.remainder(self.box_pose[2] - goal.pose[2], math.tau)
        reached = position <= goal.position_tolerance and abs(yaw) <= goal.yaw_tolerance
        return GoalError(position_m=position, yaw_rad=yaw, reached=reached)

    def wall_clearance(self) -> float:
        """Smallest gap (m) between the box and a wall circle; negative when they overlap."""
        if not len(self._radii):
            return math.inf
        return min(box_circle_distance(self.box_pose, self.params.half_size, center) - radius
                   for center, radius in zip(self._centers, self._radii, strict=True))

    def _touching(self, pusher_xy):
        """The tip where the model should see it: on the box surface if it is inside."""
        return project_out_of_box(self.box_pose, pusher_xy, self.params)
