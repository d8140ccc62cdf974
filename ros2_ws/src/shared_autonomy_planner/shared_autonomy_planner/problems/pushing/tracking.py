"""Closed-loop tracking of a planned push: progress, the horizon's schedule, events, re-plans.

``PushTracker`` holds a reference (a ``PushTrajectory``, e.g. a ``PushPlan.trajectory``)
and, at every control cycle, from the measured box pose and pusher position:

1. finds the *progress* ``s`` along the reference (a fractional knot index): the
   reference knot nearest to the measured state (box position, yaw scaled by the box's
   half diagonal, pusher position), searched ahead of the last progress only, so it never
   goes back and cannot run ahead of a box that lags or slides;
2. cuts the horizon's reference and contact schedule from the reference at ``s`` (not at
   the clock), the last interval repeated past the plan's end, the goal as terminal cost;
3. checks the events: *lost contact* (the schedule says the pusher is on a face now and it
   is more than ``lost_contact_m`` off it, or off the face's ends) and *tracking error*
   (the box more than ``tracking_position_m`` or ``tracking_yaw_rad`` from the reference
   at ``s``); either re-plans the rest of the push from the measured state: C4 with the
   remaining modes of the reference after a free re-approach of ``reapproach_knots``
   intervals, C2 from the same remaining motion when C4 fails;
4. solves the receding-horizon problem (mpc.PushMpc), warm-started from the previous
   solution shifted by the time elapsed since it.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError, SolveError
from shared_autonomy_planner.problems.pushing.mpc import (
    HorizonReference,
    MpcSettings,
    PushMpc,
    Schedule,
)
from shared_autonomy_planner.problems.pushing.physics import (
    face_gaps,
    FACE_NORMALS,
    PushParams,
)
from shared_autonomy_planner.problems.pushing.planner import plan_push
from shared_autonomy_planner.problems.pushing.scenario import Horizon
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory


@dataclass(frozen=True)
class TrackingSettings:
    """When the loop re-plans instead of tracking, and how progress moves."""

    lost_contact_m: float = 0.005      # m off the scheduled face: contact is lost
    tracking_position_m: float = 0.008  # m of box position from the reference at s
    tracking_yaw_rad: float = 0.15     # rad of box yaw from the reference at s
    touch_m: float = 0.002             # m: a pusher this near its scheduled face pushes now
    progress_window: float = 3.0       # knots ahead of the last progress searched
    progress_resolution: float = 0.05  # knots between the candidates of the search
    reapproach_knots: int = 8          # free intervals of a re-plan's re-approach
    max_face_shift_m: float = 0.01     # m: a pusher this far inside the model's box, on
    #                                   the scheduled face, is taken to be on the real face
    max_replans: int = 4               # per push; more: the push failed
    stop_fraction: float = 0.6         # of the goal tolerance: the push is done
    replan_conditions: tuple = ('C4', 'C2')

    def __post_init__(self):
        for name in ('lost_contact_m', 'touch_m', 'tracking_position_m', 'tracking_yaw_rad',
                     'progress_window', 'progress_resolution', 'max_face_shift_m'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise InputError(f'{name} must be a positive number, got {value}')
        if self.reapproach_knots < 1 or self.max_replans < 0:
            raise InputError('reapproach_knots must be >= 1 and max_replans >= 0')


@dataclass(frozen=True)
class TrackingEvent:
    """One event of the loop: what happened, when, and what the re-plan did."""

    time_s: float
    kind: str                  # 'lost_contact' | 'tracking_error'
    detail: str
    replan: str                # 'C4' | 'C2' | 'failed'
    replan_time_s: float


@dataclass(frozen=True)
class CycleResult:
    """What one control cycle decided."""

    ok: bool                   # a horizon was solved (or the goal is reached)
    at_goal: bool
    progress: float            # knots along the current reference
    solution: object           # mpc.MpcSolution or None
    tracking_error_m: float    # box position from the reference at the progress
    event: TrackingEvent | None
    reason: str = ''


@dataclass
class TrackerRecord:
    """Figures of a tracked push."""

    solve_times_s: list = field(default_factory=list)
    failed_cycles: int = 0
    fallback_cycles: int = 0           # cycles solved by the fallback solver
    events: list = field(default_factory=list)
    max_tracking_error_m: float = 0.0


class PushTracker:
    """Receding-horizon tracking of one reference push in a scenario."""

    def __init__(self, scenario, settings=None, mpc_settings=None, tracking=None,
                 mpc=None):
        """``settings``: the planner's PushSettings (re-plans); ``mpc``: a built
        ``PushMpc`` to reuse (its shape must be this scenario's box and pusher)."""
        from shared_autonomy_planner.problems.pushing.settings import PushSettings

        self.scenario = scenario
        self.settings = settings or PushSettings()
        self.tracking = tracking or TrackingSettings()
        self.params = PushParams.from_scenario(scenario, self.settings.check.contact_gap_tol)
        self.mpc = mpc or PushMpc(self.params, scenario, mpc_settings or MpcSettings())
        self.record = TrackerRecord()
        self._reference = None
        self._progress = 0.0
        self._previous = None          # (solution, time it was solved at)
        self._end = 0
        self._intervals, self._dt = 0, 0.0

    @property
    def reference(self):
        return self._reference

    @property
    def progress(self):
        return self._progress

    def start(self, plan, progress=0.0):
        """Track ``plan`` (a ``PushTrajectory`` on a uniform grid, e.g. a successful
        ``PushPlan.trajectory``) from knot ``progress`` (fractional)."""
        if not isinstance(plan, PushTrajectory):
            raise InputError(f'tracking needs a PushTrajectory, got {type(plan).__name__}')
        intervals = len(plan.times) - 1
        if not 0.0 <= progress <= intervals:
            raise InputError(f'progress must be in [0, {intervals}] knots, got {progress}')
        self._reference = plan
        self._intervals = intervals
        self._dt = float(plan.times[1] - plan.times[0])
        self._progress = float(progress)
        self._previous = None
        # the reference ends with its last contact: a retreat after it is not tracked, and
        # a box short of the goal there is pushed on with that contact
        contacts = np.flatnonzero(np.asarray(plan.face[:intervals]) >= 0)
        self._end = int(contacts[-1]) + 1 if len(contacts) else intervals

    def at_goal(self, box_pose):
        """Within ``stop_fraction`` of the goal tolerance, or within the tolerance once the
        reference is done."""
        goal = self.scenario.goal
        distance = math.dist(box_pose[:2], goal.pose[:2])
        yaw = abs(math.remainder(float(box_pose[2]) - goal.pose[2], math.tau))
        share = 1.0 if self._progress >= self._end - 1e-9 else self.tracking.stop_fraction
        return distance <= share * goal.position_tolerance and \
            yaw <= share * goal.yaw_tolerance

    def face_shift(self, box_pose, pusher_xy):
        """The shift (world frame, m) that puts a pusher found inside the model's box on
        the face the reference pushes now back onto that face, or zeros.

        A pusher cannot be inside the real box: when it is found up to
        ``max_face_shift_m`` inside the model's box, within the face's ends, the real face
        is nearer the centre than the model's (a smaller box, a box measured off). The
        loop then solves from the pusher moved out by that depth, onto the model's face,
        and moves the horizon's pusher path back by the same shift, so it pushes the real
        face instead of backing out of a box that is not there.
        """
        plan = self._reference
        interval = self._interval(self._progress)
        face = int(plan.face[interval])
        if face < 0 or self._progress >= self._end:
            return np.zeros(2)
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        depth = -float(gaps[face])
        if not 0.0 < depth <= self.tracking.max_face_shift_m or \
                abs(coordinates[face]) > self.params.face_half_width(face):
            return np.zeros(2)
        yaw = float(box_pose[2])
        rotation = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        return depth * (rotation @ FACE_NORMALS[face])

    def cycle(self, now_s, box_pose, pusher_xy, replan=True, before_replan=None):
        """One control cycle at clock ``now_s`` from the measured box and pusher.

        ``before_replan``: called (without arguments) when an event is about to re-plan,
        so that an executor can stop the pusher first: the re-plan starts from the state
        measured now, and a pusher that goes on meanwhile moves the box away from it.
        """
        if self._reference is None:
            raise InputError('tracking has no reference: call start(plan) first')
        box_pose, pusher_xy = np.asarray(box_pose, float), np.asarray(pusher_xy, float)
        if self.at_goal(box_pose):
            return CycleResult(ok=True, at_goal=True, progress=self._progress, solution=None,
                               tracking_error_m=0.0, event=None)
        shift = self.face_shift(box_pose, pusher_xy)
        result = self._cycle(now_s, box_pose, pusher_xy + shift, replan, before_replan)
        if result.solution is not None and np.any(shift):
            solution = result.solution
            result = replace(result, solution=replace(solution,
                                                      pusher_xy=solution.pusher_xy - shift))
        return result

    def _cycle(self, now_s, box_pose, pusher_xy, replan, before_replan):
        """A cycle from the (shifted) pusher; the solution is in the model's frame."""
        self._progress = self._advance(box_pose, pusher_xy)
        error_m, error_yaw = self._tracking_error(box_pose)
        self.record.max_tracking_error_m = max(self.record.max_tracking_error_m, error_m)
        event = None
        kind, detail = self._event(box_pose, pusher_xy, error_m, error_yaw)
        if kind is not None and replan:
            if before_replan is not None:
                before_replan()
            event = self._replan(now_s, kind, detail, box_pose, pusher_xy)
            if event.replan == 'failed':
                return CycleResult(ok=False, at_goal=False, progress=self._progress,
                                   solution=None, tracking_error_m=error_m, event=event,
                                   reason=f'{kind} ({detail}) and the re-plan failed')
            error_m = 0.0
        horizon = self.horizon_reference(box_pose, pusher_xy)
        warm = None
        if self._previous is not None:
            solution, solved_at = self._previous
            warm = solution.shifted((now_s - solved_at) / solution.dt)
        try:
            solution = self.mpc.solve(box_pose, pusher_xy, horizon, warm=warm)
        except SolveError as error:
            self.record.failed_cycles += 1
            self._previous = None
            return CycleResult(ok=False, at_goal=False, progress=self._progress,
                               solution=None, tracking_error_m=error_m, event=event,
                               reason=str(error))
        self.record.solve_times_s.append(solution.stats.solve_time_s)
        if solution.stats.solver != self.mpc.settings.solver:
            self.record.fallback_cycles += 1
        if not solution.stats.converged:
            self.record.failed_cycles += 1
            self._previous = None
            return CycleResult(ok=False, at_goal=False, progress=self._progress,
                               solution=None, tracking_error_m=error_m, event=event,
                               reason=f'mpc solve failed: {solution.stats.status}')
        self._previous = (solution, now_s)
        return CycleResult(ok=True, at_goal=False, progress=self._progress, solution=solution,
                           tracking_error_m=error_m, event=event)

    # --- progress and horizon ---------------------------------------------------------

    def _advance(self, box_pose, pusher_xy):
        """The progress that best explains the measured state, ahead of the last one."""
        tracking = self.tracking
        last = float(self._end)
        candidates = np.arange(self._progress, min(self._progress + tracking.progress_window,
                                                   last) + 1e-9,
                               tracking.progress_resolution)
        boxes, pushers = self._at(candidates)
        scale = float(np.hypot(*self.params.half_size))
        yaw = np.array([math.remainder(float(b) - float(box_pose[2]), math.tau)
                        for b in boxes[:, 2]])
        distance = (np.sum((boxes[:, :2] - box_pose[:2]) ** 2, axis=1) + (scale * yaw) ** 2
                    + np.sum((pushers - pusher_xy) ** 2, axis=1))
        return float(candidates[int(np.argmin(distance))])

    def _at(self, positions):
        """Reference boxes and pushers at fractional knot positions (held past the end)."""
        plan = self._reference
        index = np.arange(self._intervals + 1)
        at = np.clip(np.asarray(positions, float), 0.0, float(self._end))
        boxes = np.column_stack([np.interp(at, index, plan.box_pose[:, i]) for i in range(3)])
        pushers = np.column_stack([np.interp(at, index, plan.pusher_xy[:, i])
                                   for i in range(2)])
        return boxes, pushers

    def _interval(self, position):
        """The reference interval that holds the midpoint of the horizon interval starting
        at ``position``, the last one past the end."""
        return int(np.clip(math.floor(position + 0.5), 0, self._end - 1))

    def horizon_reference(self, box_pose, pusher_xy):
        """The horizon at the current progress: reference knots and contact schedule."""
        n = self.mpc.settings.intervals
        plan = self._reference
        positions = self._progress + np.arange(n + 1)
        boxes, pushers = self._at(positions)
        intervals = [self._interval(p) for p in positions[:-1]]
        past_end = positions[:-1] >= self._end
        velocity = plan.pusher_velocity[intervals].copy()
        velocity[past_end] = 0.0
        face = plan.face[intervals].astype(int)
        mode = plan.mode[intervals].astype(int)
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        if face[0] >= 0 and (abs(gaps[face[0]]) > self.tracking.touch_m
                             or abs(coordinates[face[0]])
                             > self.params.face_half_width(face[0])):
            # not on the face yet: the first interval moves
            face[0], mode[0] = NO_FACE, ContactMode.NONE
        for j in range(1, n):
            if face[j] >= 0 and face[j - 1] >= 0 and face[j] != face[j - 1]:
                face[j], mode[j] = NO_FACE, ContactMode.NONE
        return HorizonReference(dt=self._dt, box_pose=boxes, pusher_xy=pushers,
                                pusher_velocity=velocity, schedule=Schedule(face, mode),
                                goal=np.array(self.scenario.goal.pose),
                                goal_share=float(np.clip(positions[-1] - self._end + 1.0,
                                                         0.0, 1.0)))

    def _tracking_error(self, box_pose):
        boxes, _ = self._at([self._progress])
        position = math.dist(boxes[0, :2], box_pose[:2])
        yaw = abs(math.remainder(float(boxes[0, 2]) - float(box_pose[2]), math.tau))
        return position, yaw

    # --- events -----------------------------------------------------------------------

    def _event(self, box_pose, pusher_xy, error_m, error_yaw):
        tracking = self.tracking
        if error_m > tracking.tracking_position_m:
            return 'tracking_error', f'box {1000 * error_m:.0f} mm from the reference'
        if error_yaw > tracking.tracking_yaw_rad:
            return 'tracking_error', f'box yaw {error_yaw:.2f} rad from the reference'
        plan = self._reference
        interval = self._interval(self._progress)
        face = int(plan.face[interval])
        if face < 0 or self._progress >= self._end:
            return None, ''
        # only in the middle of a scheduled contact (its first interval is the approach)
        if interval == 0 or int(plan.face[interval - 1]) != face:
            return None, ''
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        off_face = abs(coordinates[face]) > self.params.face_half_width(face)
        if abs(gaps[face]) > tracking.lost_contact_m or off_face:
            where = 'off the face' if off_face else f'{1000 * gaps[face]:.0f} mm off the face'
            return 'lost_contact', f'pusher {where} {face}'
        return None, ''

    def _replan(self, now_s, kind, detail, box_pose, pusher_xy):
        """Re-plan the rest of the push from the measured state; the new plan is tracked."""
        import time

        started = time.perf_counter()
        remaining = self._remaining_motion(box_pose, pusher_xy)
        scenario = replace(
            self.scenario,
            box=replace(self.scenario.box, start=tuple(float(v) for v in box_pose)),
            pusher=replace(self.scenario.pusher, start=tuple(float(v) for v in pusher_xy)),
            horizon=Horizon(intervals=len(remaining.times) - 1,
                            duration=float(remaining.times[-1])))
        outcome = 'failed'
        if len(self.record.events) < self.tracking.max_replans:
            for name in self.tracking.replan_conditions:
                try:
                    plan = plan_push(scenario, remaining, condition_from_name(name),
                                     settings=self.settings)
                except (InputError, SolveError, RuntimeError):
                    continue   # CasADi raises RuntimeError when an evaluation fails
                if plan.success:
                    self.start(plan.trajectory)
                    outcome = name
                    break
        event = TrackingEvent(time_s=float(now_s), kind=kind, detail=detail, replan=outcome,
                              replan_time_s=time.perf_counter() - started)
        self.record.events.append(event)
        return event

    def _remaining_motion(self, box_pose, pusher_xy):
        """The reference from the progress on, moved rigidly onto the measured box, after
        a free re-approach from the measured pusher to its first point."""
        plan = self._reference
        tracking = self.tracking
        first = min(int(math.floor(self._progress)), self._end - 1)
        # start the remaining motion at the beginning of the contact we are in
        while first > 0 and plan.face[first - 1] >= 0 and plan.face[first - 1] == \
                plan.face[first]:
            first -= 1
        box = plan.box_pose[first:].copy()
        pusher = plan.pusher_xy[first:].copy()
        face, mode = plan.face[first:].copy(), plan.mode[first:].copy()
        # the rigid motion that puts the reference box at ``first`` onto the measured box
        turn = float(box_pose[2]) - float(box[0, 2])
        cos_t, sin_t = math.cos(turn), math.sin(turn)
        rotation = np.array([[cos_t, -sin_t], [sin_t, cos_t]])
        pivot = box[0, :2].copy()
        box[:, :2] = (box[:, :2] - pivot) @ rotation.T + box_pose[:2]
        box[:, 2] += turn
        pusher = (pusher - pivot) @ rotation.T + box_pose[:2]
        count = tracking.reapproach_knots
        ramp = np.linspace(0.0, 1.0, count + 1)[:-1, None]
        approach_pusher = pusher_xy + ramp * (pusher[0] - pusher_xy)
        approach_box = np.tile(box[0], (count, 1))
        boxes = np.vstack([approach_box, box])
        pushers = np.vstack([approach_pusher, pusher])
        faces = np.concatenate([np.full(count, NO_FACE), face])
        modes = np.concatenate([np.full(count, int(ContactMode.NONE)), mode])
        dt = self._dt
        times = dt * np.arange(len(boxes))
        velocity = np.zeros_like(pushers)
        velocity[:-1] = np.diff(pushers, axis=0) / dt
        return PushTrajectory(times=times, pusher_xy=pushers, box_pose=boxes,
                              pusher_velocity=velocity, face=faces, mode=modes)


def percentile(values, q):
    """The q-th percentile of ``values`` (nan when there are none)."""
    return float(np.percentile(values, q)) if len(values) else float('nan')
