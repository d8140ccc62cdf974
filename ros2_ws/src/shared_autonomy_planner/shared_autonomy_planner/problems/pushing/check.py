"""Independent check of a push plan with the NumPy model and exact geometry.

Nothing here trusts the transcription. The box is integrated finely, as the simulator
does: each planned interval in ``substeps`` steps of ``physics.push_step`` (its float
form, ``step_floats``) with the pusher moving on the straight line between its knots
(projected out of the box, as the simulator's box world does), and a substep in which the
pusher enters a face's contact band is split where it enters (``band_entry_floats``), so
the push begins where it would for an infinitely fine step. Every interval is integrated
from its planned knot and compared with the planned next box pose (the transcription's
own error), and the whole planned pusher path is rolled out open loop from the start
(what the simulator executes): the rollout's final box must be inside the goal
tolerance, and so must the planned final box. Forces are checked against the friction
cone, clearances against the exact box rectangle and the wall circles (a wall overlap
beyond the start's own: a re-plan may start from a measured box that touches a wall; the
pusher in the box after the start only: the start's is the measurement's), the pusher
against the workspace and its speed limit.
"""

from dataclasses import asdict, dataclass
import math

import numpy as np

from shared_autonomy_planner.problems.pushing.physics import (
    as_floats,
    band_entry_floats,
    face_gaps,
    project_out_of_box_floats,
    step_floats,
)
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distance
from shared_autonomy_planner.trajectories import NO_FACE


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

    def to_dict(self) -> dict:
        """The report as a JSON-ready mapping."""
        return {'passed': self.passed, 'failure': self.failure,
                'items': [asdict(item) for item in self.items]}

    def value(self, name) -> float:
        """The value of the check item called name."""
        return next(item.value for item in self.items if item.name == name)


def check_plan(scenario, params, plan, settings) -> CheckReport:
    """Check ``plan``, a ``PushTrajectory`` of K intervals with forces (its last row, the
    final knot, carries no control or contact)."""
    box, pusher = plan.box_pose, plan.pusher_xy
    velocity = plan.pusher_velocity[:-1]
    faces, forces = plan.face[:-1], plan.forces[:-1]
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
    boxes, pushers = box.tolist(), pusher.tolist()   # plain floats: the loops step them
    substeps = settings.integration_substeps
    for k in range(knots):
        end, pushed = _integrate(boxes[k], pushers[k], pushers[k + 1], dt, substeps, params)
        position_error = max(position_error, math.dist(end[:2], boxes[k + 1][:2]))
        yaw_error = max(yaw_error, abs(end[2] - boxes[k + 1][2]))
        if int(faces[k]) not in pushed:
            mismatches += 1
    add('box_step_position', position_error, settings.step_position_tol)
    add('box_step_yaw', yaw_error, settings.step_yaw_tol)
    add('contact_mismatches', mismatches, None)
    gap_error, cone_error = 0.0, 0.0
    for k in range(knots):
        face = int(faces[k])
        if face == NO_FACE:
            continue
        gaps, coordinates = face_gaps(box[k], pusher[k], params)
        outside = abs(coordinates[face]) - params.face_half_width(face)
        gap_error = max(gap_error, abs(gaps[face]), outside)
        f_n, f_t = forces[k]
        cone_error = max(cone_error, abs(f_t) - params.mu_p * f_n, -f_n)
    add('contact_gap', gap_error, settings.contact_gap_tol)
    add('friction_cone', cone_error, settings.cone_tol)
    half = scenario.box.half_size.tolist()
    centers, radii = scenario.obstacle_arrays()
    walls = list(zip(centers.tolist(), radii.tolist(), strict=True))
    box_overlap, wall_box, wall_pusher = 0.0, 0.0, 0.0
    # a start that already overlaps a wall (a re-plan from a measured box the world left
    # touching one) counts only the overlap beyond the start's own (docs/decisions/0044)
    start_box, start_pusher = box[0].tolist(), pusher[0].tolist()
    overlaps = [(max(0.0, radius - box_circle_distance(start_box, half, center)),
                 max(0.0, radius + params.pusher_radius - math.dist(start_pusher, center)))
                for center, radius in walls]
    # the start is given, not planned (the NLP has no pusher-box row at knot 0): a re-plan
    # from a noisy measured box can find the pusher measured inside it, which no plan can
    # change, so only the knots after the start count (docs/decisions/0052)
    for k, (box_k, pusher_k) in enumerate(zip(box.tolist(), pusher.tolist(), strict=True)):
        if k > 0:
            box_overlap = max(box_overlap, params.pusher_radius
                              - box_circle_distance(box_k, half, pusher_k))
        for (center, radius), (box_start, pusher_start) in zip(walls, overlaps, strict=True):
            wall_box = max(wall_box, radius - box_circle_distance(box_k, half, center)
                           - box_start)
            wall_pusher = max(wall_pusher, radius + params.pusher_radius
                              - math.dist(pusher_k, center) - pusher_start)
    add('pusher_box_overlap', box_overlap, settings.clearance_tol)
    add('box_wall_overlap', wall_box, settings.clearance_tol)
    add('pusher_wall_overlap', wall_pusher, settings.clearance_tol)
    lower, upper = np.array(scenario.workspace.lower), np.array(scenario.workspace.upper)
    add('workspace_violation', max(np.max(lower - pusher), np.max(pusher - upper)),
        settings.bounds_tol)
    add('speed_excess', np.max(np.linalg.norm(velocity, axis=1)) - scenario.pusher.max_speed,
        settings.bounds_tol)
    goal = np.array(scenario.goal.pose)
    add('goal_position_error', math.dist(box[-1, :2], goal[:2]),
        scenario.goal.position_tolerance)
    add('goal_yaw_error', abs(box[-1, 2] - goal[2]), scenario.goal.yaw_tolerance)
    rolled = boxes[0]
    rollout_error = 0.0
    for k in range(knots):
        rolled, _ = _integrate(rolled, pushers[k], pushers[k + 1], dt, substeps, params)
        rollout_error = max(rollout_error, math.dist(rolled[:2], boxes[k + 1][:2]))
    add('open_loop_rollout_position', rollout_error, None)
    add('rollout_goal_position_error', math.dist(rolled[:2], goal[:2]),
        scenario.goal.position_tolerance)
    add('rollout_goal_yaw_error', abs(math.remainder(rolled[2] - goal[2], math.tau)),
        scenario.goal.yaw_tolerance)
    failing = [item for item in items if not item.passed]
    failure = None
    if failing:
        first = failing[0]
        failure = f'check failed: {first.name} {first.value:.3g} > {first.limit:.3g}'
    return CheckReport(passed=not failing, failure=failure, items=tuple(items))


def integrate_interval(box_pose, start_xy, end_xy, dt, substeps,
                       params) -> tuple[np.ndarray, set[int]]:
    """The box after ``dt`` s of the pusher moving straight from ``start_xy`` to ``end_xy``.

    ``substeps`` steps of ``push_step``, the pusher where the simulator's box world puts
    it (on the line, projected out of the box). A free substep whose end lies in a face's
    contact band is split where the pusher enters the band. Returns the box pose and the
    set of faces pushed (-1 for substeps without contact).
    """
    box, faces = _integrate(as_floats(box_pose), as_floats(start_xy), as_floats(end_xy), dt,
                            substeps, params)
    return np.array(box), faces


def _integrate(box, start_xy, end_xy, dt, substeps, params):
    """``integrate_interval`` on plain floats (lists in, a list and a set out): the same
    operations in the same order as ``push_step`` substep by substep, without its arrays."""
    start_x, start_y = start_xy
    velocity = ((end_xy[0] - start_x) / dt, (end_xy[1] - start_y) / dt)
    step = dt / substeps
    reach = params.contact_tolerance + params.pusher_radius + math.hypot(*velocity) * step
    half = params.half_size
    faces = set()
    for index in range(substeps):
        # the pusher at the start of the substep: the line does not depend on the box
        moved = index * step
        pusher = (start_x + moved * velocity[0], start_y + moved * velocity[1])
        if box_circle_distance(box, half, pusher) > reach:
            faces.add(-1)    # cannot reach the contact band in this substep: box at rest
            continue
        pusher = project_out_of_box_floats(box, pusher, params)
        pushed, _, face, _, force, _ = step_floats(box, pusher, velocity, step, params)
        if force is None:
            entry = band_entry_floats(box, pusher, velocity, step, params)
            if entry is None:
                faces.add(-1)
                continue
            pushed, _, face, _, force, _ = step_floats(
                box, (pusher[0] + velocity[0] * entry, pusher[1] + velocity[1] * entry),
                velocity, step - entry, params)
        box = pushed
        faces.add(face if force is not None else -1)
    return box, faces
