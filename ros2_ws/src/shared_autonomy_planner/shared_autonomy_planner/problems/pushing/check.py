"""Independent check of a push plan with the NumPy model and exact geometry.

Nothing here trusts the transcription: every planned interval is stepped through
``physics.push_step`` from the planned knot and compared with the planned next box pose
(contact found from the geometry, stick or slide decided by the model), the forces are
checked against the friction cone, clearances against the exact box rectangle and the
wall circles, and the pusher against the workspace and its speed limit. The open-loop
rollout of the whole pusher motion is reported too; it is not a pass criterion, because
a quasi-static push amplifies small differences over many steps (a property of the
physics, not of the plan).
"""

from dataclasses import asdict, dataclass
import math

import numpy as np

from shared_autonomy_planner.problems.pushing.physics import face_gaps, push_step
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distance


@dataclass(frozen=True)
class CheckItem:
    name: str
    value: float            # worst value found
    limit: float | None     # pass when value <= limit; None: reported only
    passed: bool


@dataclass(frozen=True)
class CheckReport:
    passed: bool
    failure: str | None     # the first failing item, in words
    items: tuple            # of CheckItem

    def to_dict(self):
        return {'passed': self.passed, 'failure': self.failure,
                'items': [asdict(item) for item in self.items]}

    def value(self, name):
        return next(item.value for item in self.items if item.name == name)


def check_plan(scenario, params, plan, settings):
    """Check ``plan`` (box_pose, pusher_xy, pusher_velocity, face, forces arrays)."""
    box, pusher = plan.box_pose, plan.pusher_xy
    velocity = plan.pusher_velocity
    knots = len(velocity)
    dt = scenario.horizon.duration / knots
    items = []

    def add(name, value, limit):
        value = float(value)
        passed = limit is None or (math.isfinite(value) and value <= limit)
        items.append(CheckItem(name, value, limit, passed))

    add('start_error', max(np.max(np.abs(box[0] - scenario.box.start)),
                           np.max(np.abs(pusher[0] - scenario.pusher.start))),
        settings.dynamics_tol)
    add('pusher_dynamics', np.max(np.abs(pusher[1:] - pusher[:-1] - dt * velocity)),
        settings.dynamics_tol)
    position_error, yaw_error, mismatches = 0.0, 0.0, 0
    for k in range(knots):
        step = push_step(box[k], pusher[k], velocity[k], dt, params)
        position_error = max(position_error, np.linalg.norm(step.box_pose[:2] - box[k + 1, :2]))
        yaw_error = max(yaw_error, abs(step.box_pose[2] - box[k + 1, 2]))
        planned = int(plan.face[k])
        if (step.face if step.in_contact else -1) != planned:
            mismatches += 1
    add('box_step_position', position_error, settings.step_position_tol)
    add('box_step_yaw', yaw_error, settings.step_yaw_tol)
    add('contact_mismatches', mismatches, None)
    gap_error, cone_error = 0.0, 0.0
    for k in range(knots):
        face = int(plan.face[k])
        if face < 0:
            continue
        gaps, coordinates = face_gaps(box[k], pusher[k], params)
        outside = abs(coordinates[face]) - params.face_half_width(face)
        gap_error = max(gap_error, abs(gaps[face]), outside)
        f_n, f_t = plan.forces[k]
        cone_error = max(cone_error, abs(f_t) - params.mu_p * f_n, -f_n)
    add('contact_gap', gap_error, settings.contact_gap_tol)
    add('friction_cone', cone_error, settings.cone_tol)
    half = scenario.box.half_size
    centers, radii = scenario.obstacle_arrays()
    box_overlap, wall_box, wall_pusher = 0.0, 0.0, 0.0
    for k in range(knots + 1):
        box_overlap = max(box_overlap, params.pusher_radius
                          - box_circle_distance(box[k], half, pusher[k]))
        for center, radius in zip(centers, radii, strict=True):
            wall_box = max(wall_box, radius - box_circle_distance(box[k], half, center))
            wall_pusher = max(wall_pusher, radius + params.pusher_radius
                              - float(np.linalg.norm(pusher[k] - center)))
    add('pusher_box_overlap', box_overlap, settings.clearance_tol)
    add('box_wall_overlap', wall_box, settings.clearance_tol)
    add('pusher_wall_overlap', wall_pusher, settings.clearance_tol)
    lower, upper = np.array(scenario.workspace.lower), np.array(scenario.workspace.upper)
    add('workspace_violation', max(np.max(lower - pusher), np.max(pusher - upper)),
        settings.bounds_tol)
    add('speed_excess', np.max(np.linalg.norm(velocity, axis=1)) - scenario.pusher.max_speed,
        settings.bounds_tol)
    goal = np.array(scenario.goal.pose)
    add('goal_position_error', np.linalg.norm(box[-1, :2] - goal[:2]),
        scenario.goal.position_tolerance)
    add('goal_yaw_error', abs(box[-1, 2] - goal[2]), scenario.goal.yaw_tolerance)
    rolled_box, rolled_pusher = box[0].copy(), pusher[0].copy()
    rollout_error = 0.0
    for k in range(knots):
        step = push_step(rolled_box, rolled_pusher, velocity[k], dt, params)
        rolled_box, rolled_pusher = step.box_pose, step.pusher_xy
        rollout_error = max(rollout_error, np.linalg.norm(rolled_box[:2] - box[k + 1, :2]))
    add('open_loop_rollout_position', rollout_error, None)
    failing = [item for item in items if not item.passed]
    failure = None
    if failing:
        first = failing[0]
        failure = f'check failed: {first.name} {first.value:.3g} > {first.limit:.3g}'
    return CheckReport(passed=not failing, failure=failure, items=tuple(items))
