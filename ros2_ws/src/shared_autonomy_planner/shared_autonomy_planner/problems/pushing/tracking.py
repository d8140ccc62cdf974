"""Closed-loop tracking of a planned push: progress, the horizon's schedule, events, re-plans.

``PushTracker`` holds a reference (a ``PushTrajectory``, e.g. a ``PushPlan.trajectory``)
and, at every control cycle, from the measured box pose and pusher position:

1. finds the *progress* ``s`` along the reference (a fractional knot index): the
   reference knot nearest to the measured state (box position, yaw scaled by the box's
   half diagonal, pusher position), searched ahead of the last progress only, so it never
   goes back and cannot run ahead of a box that lags or slides; in a free part a pusher
   already on the next contact's face at its contact point (``approach_done_m``), or
   where the last horizon holds it until that contact starts (``waiting_m``), has
   approached, and the progress moves on to that contact's first interval;
2. cuts the horizon's reference and contact schedule from the reference at ``s`` (not at
   the clock), the last interval repeated past the plan's end, the goal as terminal cost;
3. checks the events: *lost contact* (the schedule says the pusher is on a face now and it
   is more than ``lost_contact_m`` off it, or off the face's ends), *tracking error*
   (the box more than ``tracking_position_m`` or ``tracking_yaw_rad`` from the reference
   at ``s``), *drift* (in the reference's last contact, the box more than ``drift_m``
   sideways off the reference's path) and *stalled* (in a scheduled contact, the pusher
   on the face and the
   progress not advancing ``stall_knots`` in ``stall_s``); a condition must hold in
   ``event_cycles`` cycles in a row (one noisy measurement is not an event); and
   *solve_failed* (``failed_solves`` cycles in a row whose horizon was not solved). Lost
   contact, tracking error, a drift and a failed solve re-plan the rest of the push from the
   measured state: C4 with the remaining modes of the reference after a free re-approach
   of ``reapproach_knots`` intervals (near the reference's end, the last contact pushes
   the measured box to the reference's end instead of its whole length again), C2 from
   the same remaining motion when C4 fails. A
   stall first moves the model's face inwards by ``stall_shift_step_m`` (a real face
   nearer the centre than the model's, up to ``max_stall_shift_m``), then re-plans. A
   pusher that moves into the scheduled face while its gap to the model's face stays the
   same (``face_outside``: it pushes a real face outside the model's) moves the model's
   face outwards by that gap, and every face not found yet by the same scale (a box
   larger all round; a stall on such an assumed face drops it); a pusher found inside
   the model's face in ``inside_cycles`` cycles (``face_inside``: a smaller box) moves
   it inwards by that depth, the faces not found yet by the same scale. A stall in the
   middle of a contact re-plans from the progress (``stall_replan_from_progress``), not
   from the contact's start; a stall in a contact whose rest moves the reference's box
   less than ``stall_done_m`` re-plans from that contact's end. These face offsets are
   the box's, kept for the rest of the push; in a free part the pusher is shifted by the
   offset of the next contact's face, and the horizon's free knots keep the pusher
   outside every face found outside the model's (``free_outline``, with
   ``found_face_clearance_m``; the reference's free pushers moved out of it). A pusher
   that slides along a face the reference sticks on (``slip_m`` in ``slip_s``) shows the
   real friction: the re-plans plan with it (``friction``), and its first lowering
   re-plans at once (*slip*, ``slip_replan``);
4. solves the receding-horizon problem (mpc.PushMpc), warm-started from the previous
   solution shifted by the time elapsed since it.
"""

from dataclasses import dataclass, field, replace
import math
import time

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
    force_of_twist,
    project_out_of_box,
    PushParams,
    rotation,
    slip_velocity,
)
from shared_autonomy_planner.problems.pushing.planner import PushPlanner
from shared_autonomy_planner.problems.pushing.scenario import Horizon
from shared_autonomy_planner.problems.pushing.settings import PushSettings
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory


@dataclass(frozen=True)
class TrackingSettings:
    """When the loop re-plans instead of tracking, and how progress moves."""

    lost_contact_m: float = 0.005      # m off the scheduled face: contact is lost
    tracking_position_m: float = 0.008  # m of box position from the reference at s
    tracking_yaw_rad: float = 0.15     # rad of box yaw from the reference at s
    drift_m: float = 0.004             # m of box off the reference's path sideways in its
    #                                   last contact: a drift, re-planned (0: off;
    #                                   docs/decisions/0042)
    touch_m: float = 0.002             # m: a pusher this near its scheduled face pushes now
    approach_done_m: float = 0.004     # m along the next contact's face from its contact
    #                                   point: a pusher on the face there has approached
    waiting_m: float = 0.004           # m from where the last horizon starts the next
    #                                   contact: a pusher on its face this near has
    #                                   approached (that horizon waits; 0: off)
    progress_window: float = 3.0       # knots ahead of the last progress searched
    progress_resolution: float = 0.05  # knots between the candidates of the search
    reapproach_knots: int = 8          # free intervals of a re-plan's re-approach
    end_push_knots: int = 4            # contact intervals at least of a re-plan's push
    #                                   from the measured box to the reference's end
    end_push_speed: float = 0.5        # of the pusher's max_speed: that push's pusher
    end_goal_fraction: float = 1.0     # of the goal's position tolerance a re-plan made in
    #                                   (or past) the reference's last contact plans
    #                                   within, the whole tolerance tried next when it
    #                                   fails: its end box nearer the goal's centre, room
    #                                   for the world's error in the last push (1: off, the
    #                                   default; 0.6 gains MuJoCo and model worlds and loses
    #                                   held-out human_fig4_c friction_x0.5;
    #                                   docs/decisions/0053)
    correction_knots: int = 0          # contact intervals of each push of a correction
    #                                   re-plan: when a re-plan in the reference's last
    #                                   contact fails, a push on the face that points to the
    #                                   goal, then the last contact's face (0: off, the
    #                                   default: on merged main it lost three MuJoCo worlds
    #                                   and gained none; 5 is decision 0047's)
    correction_room_m: float = 0.002   # m of room to the walls, beyond the NLP's margin, a
    #                                   correction push's contact point needs
    correction_second: bool = False    # the corrections are tried right after the first
    #                                   re-plan condition (C4), before C2 (off: it gains
    #                                   fig4_b C2 friction_x0.5 and loses fig4_a C4
    #                                   friction_x0.5; docs/decisions/0047)
    max_face_shift_m: float = 0.01     # m: a pusher this far inside the model's box, on
    #                                   the scheduled face, is taken to be on the real face
    max_replans: int = 6               # per push; more: the push failed
    stall_replan_from_progress: bool = True   # a stall in the middle of a contact
    #                                   re-plans from the progress, not the contact's start
    stall_done_m: float = 0.001        # m: a stall in a contact whose rest moves the
    #                                   reference's box less than this (position, and yaw
    #                                   times the half diagonal) before a later contact
    #                                   re-plans from that contact's end (0: off;
    #                                   docs/decisions/0047)
    free_clear_of_found_faces: bool = True   # the horizon's free knots keep the pusher
    #                                   outside every face found outside the model's
    #                                   (face offsets), not the model's box only (False:
    #                                   the model's box; docs/decisions/0048)
    found_face_clearance_m: float = 0.002   # m those free knots keep off such a face
    #                                   beyond it (its place is learned to within a gap's
    #                                   spread; a pusher touching a real face drags it)
    event_cycles: int = 3              # cycles in a row a condition holds: an event
    failed_solves: int = 2             # horizons in a row not solved: re-plan (0: never)
    stall_s: float = 1.0               # s in a scheduled contact without progress: stalled
    stall_knots: float = 0.5           # knots of progress that count as advancing
    stall_shift_step_m: float = 0.002  # m the model's face moves inwards at a stall
    stall_end_m: float = 0.001         # m nearer the goal in stall_s past the reference's end
    max_stall_shift_m: float = 0.0     # m inwards at most; a stall beyond re-plans (0: a
    #                                   stall re-plans at once, docs/decisions/0019)
    outside_cycles: int = 3            # cycles of a pusher pushing at a constant gap
    outside_min_m: float = 0.003       # m: a gap at least this large, and
    outside_spread_m: float = 0.0015   # m: spread at most this much over those cycles,
    outside_travel_m: float = 0.002    # m: while the pusher moved this far into the face
    inside_cycles: int = 3             # cycles of a pusher inside the model's face: the
    #                                   real face is inside (a smaller box; 0: never)
    inside_min_m: float = 0.002        # m inside the model's face at least (plus 3 noise)
    # the pusher-box friction the re-plans plan with (docs/decisions/0051): a pusher that
    # slides ``slip_m`` (plus 3 noise) along a face within ``slip_s`` of a contact the
    # reference sticks on, while the box moves, is on the real cone's edge;
    # the force that explains the box's motion then gives the real coefficient, and the
    # re-plans use it once it is lower than the model's (never below ``friction_floor``
    # of it: the estimate reads the model's limit surface, and MuJoCo's box read 0.11 at
    # 0.15 and 0.085 at 0.3 with its centre of mass 1 cm off; 0.25 lost a MuJoCo world;
    # ``slip_m`` 0: off, every re-plan plans with the model's)
    slip_m: float = 0.002
    slip_s: float = 0.2
    friction_floor: float = 0.5
    slip_replan: bool = True           # the push's first lowering (by a tenth of the
    #                                   model's or more) re-plans at once, a 'slip' event
    #                                   (False: the next event's re-plan uses it)
    noise_window: int = 10             # measured box positions the noise is estimated from
    noise_factor: float = 1.0          # of the noise added to the lost and tracking bounds
    stop_fraction: float = 0.6         # of the goal tolerance: the push is done
    goal_noise_factor: float = 1.0     # of the measured noise (noise_m) the box position
    #                                   must be inside the goal tolerance for the push to
    #                                   be done (0: the tolerance itself; a box 0.3 mm
    #                                   outside was judged done from one noisy pose,
    #                                   docs/decisions/0052)
    replan_conditions: tuple = ('C4', 'C2')
    replan_max_iter: int = 1000        # IPOPT iterations at most per solver call of a
    #                                   re-plan (0: the planner's own ipopt_max_iter); a
    #                                   capped C4 goes on to C2 (docs/decisions/0049)

    def __post_init__(self):
        for name in ('lost_contact_m', 'touch_m', 'approach_done_m', 'tracking_position_m',
                     'tracking_yaw_rad', 'progress_window', 'progress_resolution',
                     'max_face_shift_m', 'stall_s',
                     'stall_knots', 'stall_shift_step_m', 'stall_end_m',
                     'outside_min_m', 'outside_spread_m', 'outside_travel_m',
                     'inside_min_m', 'slip_s'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise InputError(f'{name} must be a positive number, got {value}')
        if self.reapproach_knots < 1 or self.max_replans < 0:
            raise InputError('reapproach_knots must be >= 1 and max_replans >= 0')
        if self.correction_knots < 0 or not math.isfinite(self.correction_room_m) or \
                self.correction_room_m < 0.0:
            raise InputError('correction_knots must be >= 0 and correction_room_m >= 0, got '
                             f'{self.correction_knots} and {self.correction_room_m}')
        if not 0.0 < self.end_goal_fraction <= 1.0:
            raise InputError(f'end_goal_fraction must be in (0, 1], got {self.end_goal_fraction}')
        if self.end_push_knots < 1 or not 0.0 < self.end_push_speed <= 1.0:
            raise InputError('end_push_knots must be >= 1 and end_push_speed in (0, 1], got '
                             f'{self.end_push_knots} and {self.end_push_speed}')
        for name in ('noise_factor', 'max_stall_shift_m', 'waiting_m', 'drift_m',
                     'stall_done_m', 'found_face_clearance_m', 'goal_noise_factor',
                     'slip_m'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise InputError(f'{name} must be a number >= 0, got {value}')
        if not 0.0 < self.friction_floor <= 1.0:
            raise InputError(f'friction_floor must be in (0, 1], got {self.friction_floor}')
        if self.replan_max_iter < 0:
            raise InputError(f'replan_max_iter must be >= 0, got {self.replan_max_iter}')
        if self.event_cycles < 1 or self.outside_cycles < 2 or self.noise_window < 3 or \
                self.failed_solves < 0 or self.inside_cycles < 0:
            raise InputError('event_cycles must be >= 1, outside_cycles >= 2, '
                             'noise_window >= 3, failed_solves >= 0 and inside_cycles >= 0')


@dataclass(frozen=True)
class TrackingEvent:
    """One event of the loop: what happened, when, and what the re-plan did."""

    time_s: float
    kind: str                  # 'lost_contact' | 'tracking_error' | 'drift' |
    #                            'stalled' | 'solve_failed' | 'slip' |
    #                            'face_outside' | 'face_inside'
    detail: str
    replan: str                # 'C4' | 'C2' | 'failed' | 'face_shift' (no re-plan) |
    #                            'kept' (a stall's, a drift's, a slip's or a failed
    #                            solve's re-plan failed: the reference is kept) |
    #                            'stale' (a deferred re-plan while the box moved on:
    #                            dropped, the reference kept)
    replan_time_s: float
    built: int = 0             # problem shapes and solvers the re-plan had to build
    replan_cpu_s: float = 0.0  # CPU s of the thread that solved the re-plan
    replan_attempts: tuple = ()   # ReplanAttempt per condition tried, in order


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
    replan: 'ReplanRequest | None' = None   # a deferred re-plan to solve (no horizon)


@dataclass(frozen=True)
class ReplanRequest:
    """A re-plan of the rest of the push, asked for by a cycle with ``defer_replan``:
    ``PushTracker.solve_replan`` solves it (on any thread), ``finish_replan`` hands its
    plan over to the tracking (on the loop's)."""

    time_s: float
    kind: str
    detail: str
    scenario: object           # the scenario from the measured state, the remaining horizon
    remaining: PushTrajectory  # the reference's rest after a free re-approach
    allowed: bool              # fewer than max_replans so far: a plan may be solved
    corrections: tuple = ()    # (scenario, remaining) pairs solved under C4 in turn when
    #                            every condition failed (a correction on another face)
    whole_goal: object = None  # ``scenario`` with the goal's whole tolerance, solved under
    #                            every condition again when they failed on the tighter
    #                            goal of the last contact (end_goal_fraction; None: the
    #                            scenario's goal is the whole one)


@dataclass(frozen=True)
class ReplanAttempt:
    """One condition's plan of a re-plan (``solve_replan`` tries them in turn)."""

    condition: str             # 'C4' | 'C2'
    outcome: str               # 'ok', the plan's failure reason or the error's line
    iterations: int            # solver iterations (-1: the solver returned nothing)
    solve_s: float             # wall s inside the solver calls
    wall_s: float              # wall s of the attempt: build, seed, solve and check
    built: int                 # problem shapes and solvers it had to build

    def summary(self) -> str:
        """One line: 'C4 1000 it 14.02 s (solver 13.01 s, 2 built) failed: <reason>'."""
        text = f'{self.condition} {self.iterations} it {self.wall_s:.2f} s (solver ' \
               f'{self.solve_s:.2f} s'
        text += f', {self.built} built)' if self.built else ')'
        return text if self.outcome == 'ok' else f'{text} failed: {self.outcome}'


@dataclass(frozen=True)
class ReplanResult:
    """What ``PushTracker.solve_replan`` found for a request."""

    request: ReplanRequest
    outcome: str               # 'C4' | 'C2' | 'correction' | 'failed'
    plan: object               # the successful PushPlan, or None
    time_s: float              # s the solves took
    built: int                 # problem shapes and solvers it had to build
    cpu_s: float = 0.0         # CPU s of the solving thread (time.thread_time)
    attempts: tuple = ()       # ReplanAttempt per condition tried, in order


@dataclass
class TrackerRecord:
    """Figures of a tracked push."""

    solve_times_s: list = field(default_factory=list)
    failed_cycles: int = 0
    fallback_cycles: int = 0           # cycles solved by the fallback solver
    events: list = field(default_factory=list)
    max_tracking_error_m: float = 0.0

    @property
    def replans(self) -> int:
        """Events that planned the rest of the push again (a face shift does not)."""
        return sum(event.replan != 'face_shift' for event in self.events)


class PushTracker:
    """Receding-horizon tracking of one reference push in a scenario."""

    def __init__(self, scenario, settings=None, mpc_settings=None, tracking=None,
                 mpc=None):
        """``settings``: the planner's PushSettings (re-plans); ``mpc``: a built
        ``PushMpc`` to reuse (its shape must be this scenario's box and pusher)."""
        self.scenario = scenario
        self.settings = settings or PushSettings()
        self.tracking = tracking or TrackingSettings()
        self.params = PushParams.from_scenario(scenario, self.settings.check.contact_gap_tol)
        self.mpc = mpc or PushMpc(self.params, scenario, mpc_settings or MpcSettings())
        self.record = TrackerRecord()
        # re-plans keep their problems: a re-plan from the same contact has the same shape
        # (the re-approach and the rest of the reference from the contact's start)
        self.planner = PushPlanner(replan_settings(self.settings, self.tracking))
        self._reference = None
        self._progress = 0.0
        self._previous = None          # (solution, time it was solved at, the progress
        #                                its horizon started at)
        self._end = 0
        self._intervals, self._dt = 0, 0.0
        self._offsets = np.zeros(4)    # m the real faces lie outside the model's (box frame)
        self._found = np.zeros(4, bool)  # offsets found on the face itself (not assumed)
        self._streak = (None, 0)       # the event condition of the last cycles, how many
        self._cycles_on_reference = 0  # cycles since the reference was started
        self._failed_in_row = 0        # cycles in a row whose solve failed
        self._last_cycle_s = None      # clock of the last cycle
        self._stall_anchor = None      # (time, progress) the stall clock runs from
        self._executed = True          # the executor carried out the last horizon
        self._contact_history = []     # (face, gap, coordinate, pusher) of the last cycles
        self._inside_history = []      # (face, depth inside the model's face) of the last
        #                                cycles in a scheduled contact
        self._measured = []            # the last measured box positions (noise estimate)
        self._drift_kept = False       # a drift's re-plan failed on this reference
        self._free_path = None         # (reference, outline, pushers, velocities) of
        #                                _free_pushers
        self._friction = self.params.mu_p   # the pusher-box friction the re-plans use
        self._slipped = False
        self._slip_history = []        # (face, clock, coordinate, box pose, pusher) of
        #                                the last cycles on a face the reference sticks on

    @property
    def reference(self) -> PushTrajectory | None:
        return self._reference

    @property
    def progress(self) -> float:
        return self._progress

    @property
    def face_offsets(self) -> np.ndarray:
        """Per face, the m the real face lies outside the model's (negative: inside),
        learned in this push: found on the face, or assumed from another face's
        (``assumed_faces``)."""
        return self._offsets.copy()

    @property
    def assumed_faces(self) -> np.ndarray:
        """Per face, whether its offset is assumed from a face found outside the model's
        (a box larger all round) rather than found on the face itself."""
        return ~self._found & (self._offsets != 0.0)

    def start(self, plan, progress=0.0) -> None:
        """Track ``plan`` (a ``PushTrajectory`` on a uniform grid, e.g. a successful
        ``PushPlan.trajectory``) from knot ``progress`` (fractional): a new push, whose
        face offsets are learned anew."""
        self._follow(plan, progress)
        self._offsets = np.zeros(4)
        self._found = np.zeros(4, bool)
        self._measured = []
        self._friction = self.params.mu_p

    @property
    def friction(self) -> float:
        """The pusher-box friction coefficient the re-plans plan with: the model's, or
        lower once a pusher was seen sliding on a face the reference sticks on
        (``_learn_friction``); learned anew for each push."""
        return self._friction

    def prime(self) -> bool:
        """Solve the horizon at the reference's first knot now, before the loop's first
        cycle (the node: during the approach), and keep it as that cycle's warm start at
        clock 0: the first cycle then takes a warm cycle's few steps instead of a cold
        one's (docs/decisions/0027). Whether it was solved; the record is not touched."""
        if self._reference is None:
            raise InputError('tracking has no reference: call start(plan) first')
        box, pusher = self._reference.box_pose[0], self._reference.pusher_xy[0]
        try:
            solution = self.mpc.solve(box, pusher, self.horizon_reference(box, pusher))
        except SolveError:
            return False
        if not solution.stats.converged:
            return False
        self._previous = (solution, 0.0, self._progress)
        return True

    @property
    def noise_m(self) -> float:
        """The measured box position's noise (m, standard deviation per axis) estimated
        from the last ``noise_window`` measurements: the median of the absolute second
        differences (both axes) over 0.6745 sqrt(6). White noise of standard deviation
        sigma gives sigma, a box moving smoothly near zero, and the median is not moved
        by one kick."""
        if len(self._measured) < 3:
            return 0.0
        second = np.diff(np.asarray(self._measured), n=2, axis=0)
        return float(np.median(np.abs(second)) / (0.6745 * math.sqrt(6.0)))

    def _follow(self, plan, progress=0.0):
        """Track ``plan`` from ``progress``; the face offsets learned so far are kept."""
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
        self._streak = (None, 0)
        self._cycles_on_reference = 0
        self._failed_in_row = 0
        self._stall_anchor = None
        self._contact_history = []
        self._inside_history = []
        self._slip_history = []
        self._drift_kept = False
        # the reference ends with its last contact: a retreat after it is not tracked, and
        # a box short of the goal there is pushed on with that contact
        contacts = np.flatnonzero(np.asarray(plan.face[:intervals]) >= 0)
        self._end = int(contacts[-1]) + 1 if len(contacts) else intervals

    def at_goal(self, box_pose) -> bool:
        """Within ``stop_fraction`` of the goal tolerance, or within the tolerance once the
        reference is done; the position also ``goal_noise_factor`` times the measured noise
        (``noise_m``) inside the tolerance: one noisy pose of a box just outside it is not
        the goal."""
        goal = self.scenario.goal
        distance = math.dist(box_pose[:2], goal.pose[:2])
        yaw = abs(math.remainder(float(box_pose[2]) - goal.pose[2], math.tau))
        share = 1.0 if self._progress >= self._end - 1e-9 else self.tracking.stop_fraction
        reach = min(share * goal.position_tolerance,
                    goal.position_tolerance - self.tracking.goal_noise_factor * self.noise_m)
        return distance <= reach and yaw <= share * goal.yaw_tolerance

    def _contact_face(self):
        """The face the reference pushes at the progress, or -1 (free, or done)."""
        face = int(self._reference.face[self._interval(self._progress)])
        return -1 if self._progress >= self._end else face

    def _next_face(self):
        """In a free part of the reference, the face its next contact pushes, or -1."""
        if self._progress >= self._end:
            return -1
        faces = np.asarray(self._reference.face[self._interval(self._progress):self._end])
        ahead = faces[faces >= 0]
        return int(ahead[0]) if len(ahead) else -1

    def face_shift(self, box_pose, pusher_xy, shifted_face=None) -> np.ndarray:
        """The shift (world frame, m) from the measured pusher to the pusher the model
        sees on the face the reference pushes now, or zeros.

        A pusher cannot be inside the real box: when it is found up to
        ``max_face_shift_m`` inside the model's box, within the face's ends, the real face
        is nearer the centre than the model's (a smaller box, a box measured off). The
        loop then solves from the pusher moved out by that depth, onto the model's face,
        and moves the horizon's pusher path back by the same shift, so it pushes the real
        face instead of backing out of a box that is not there. The face offsets learned
        in this push (a stall: inwards; ``face_outside``: outwards, a larger box) shift
        the pusher the same way, the deeper of the two inwards. In a free part of the
        reference the offset of the face its next contact pushes shifts the pusher, so
        that the approach ends on that real face. ``shifted_face``: ``_shifted_face`` of this
        state when the caller has it (the cycle computes it once for this and
        ``free_outline``).
        """
        face, offset = shifted_face or self._shifted_face(box_pose, pusher_xy)
        if offset == 0.0:
            return np.zeros(2)
        return -offset * (rotation(float(box_pose[2])) @ FACE_NORMALS[face])

    def _shifted_face(self, box_pose, pusher_xy):
        """(face, offset m outward) by which ``face_shift`` moves the pusher: the face the
        reference pushes now or, in a free part, the face of its next contact (-1 and 0:
        none)."""
        face = self._contact_face()
        if face < 0:
            # a free part: the approach ends on the real face of the next contact, not
            # inside a box found larger than the model's (its offset only)
            face = self._next_face()
            return face, float(self._offsets[face]) if face >= 0 else 0.0
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        if abs(coordinates[face]) > self.params.face_half_width(face):
            return -1, 0.0
        offset = float(self._offsets[face])
        depth = -float(gaps[face])
        if 0.0 < depth <= self.tracking.max_face_shift_m:
            offset = min(offset, -depth)
        return face, offset

    def free_outline(self, box_pose, pusher_xy, shifted_face=None) -> np.ndarray | None:
        """The outline of the box the horizon's free knots keep the pusher outside, as the
        MPC sees it (from the pusher ``face_shift`` moves): (centre x, y, half sizes x, y)
        in the box frame, m; None for the model's box. Each face lies where this push
        has found it (``face_offsets``, learned or assumed) when that is outside the
        model's, ``found_face_clearance_m`` beyond it (a pusher that touches the real
        face moving along it drags the box), the model's face otherwise (the reference's
        free moves are planned round the model's box). The face the shift puts on the
        model's face is the model's, in a free part without the clearance (the approach
        ends on the next contact's face), in a contact with it (the retreat after it).
        Without it the free moves of a box found larger (a re-plan's re-approach, the
        retreat after a contact) keep clear of the model's faces only, and graze a real
        face that lies outside (docs/decisions/0048). ``shifted_face``: as ``face_shift``'s."""
        if not self.tracking.free_clear_of_found_faces or not np.any(self._offsets > 0.0):
            return None
        shifted, offset = shifted_face or self._shifted_face(box_pose, pusher_xy)
        offsets = self._offsets.copy()
        moved = np.zeros(2) if shifted < 0 else -offset * FACE_NORMALS[shifted]
        if shifted >= 0:
            offsets[shifted] = offset
        depths = np.array([self.params.face_depth(face) for face in range(4)])
        margins = np.where(offsets > 0.0, self.tracking.found_face_clearance_m, 0.0)
        if shifted >= 0 and self._contact_face() < 0:
            margins[shifted] = 0.0   # the approach ends on the next contact's face
        # a face f seen from the moved pusher: its depth plus its offset plus the move
        # along its normal; never inside the model's face
        extents = np.maximum(depths + offsets + margins + FACE_NORMALS @ moved, depths)
        if np.allclose(extents, depths, rtol=0.0, atol=1e-9):
            return None
        return np.array([(extents[0] - extents[2]) / 2.0, (extents[1] - extents[3]) / 2.0,
                         (extents[0] + extents[2]) / 2.0, (extents[1] + extents[3]) / 2.0])

    def cycle(self, now_s, box_pose, pusher_xy, replan=True, executed=True,
              defer_replan=False, learn_faces=True) -> CycleResult:
        """One control cycle at clock ``now_s`` from the measured box and pusher.

        ``executed``: the executor carried out the last horizon (the node: it published
        its trajectory). A pusher that was not commanded is not pushing, so a box that
        did not move is no stall: the stall clock starts again.

        ``defer_replan``: an event's re-plan is not solved in this cycle; the result
        carries its ``ReplanRequest`` (``replan``) and no horizon, the executor solves it
        with ``solve_replan`` off its loop and hands the plan over with ``finish_replan``
        (docs/decisions/0039). Cycles meanwhile are the executor's (the pusher holds).

        ``learn_faces``: a ``face_outside`` or ``face_inside`` may be found (and its offset
        learned). The node passes False while a stall's re-plan is solved and the loop
        tracks the reference meanwhile: a pusher catching up on a stalled box then looks
        like one pushing a face outside the model's, and the offset it would learn keeps
        the real pusher off the real face for the rest of the push (docs/decisions/0040).
        """
        if self._reference is None:
            raise InputError('tracking has no reference: call start(plan) first')
        box_pose, pusher_xy = np.asarray(box_pose, float), np.asarray(pusher_xy, float)
        self._executed = bool(executed)
        if self.at_goal(box_pose):
            return CycleResult(ok=True, at_goal=True, progress=self._progress, solution=None,
                               tracking_error_m=0.0, event=None)
        self._measured = (self._measured + [box_pose[:2].copy()])[-self.tracking.noise_window:]
        learned = inside = None
        if learn_faces:
            learned = self._learn_outside_face(now_s, box_pose, pusher_xy)
            inside = self._learn_inside_face(now_s, box_pose, pusher_xy)
        self._learn_friction(now_s, box_pose, pusher_xy)
        learned = learned if learned is not None else inside
        shifted_face = self._shifted_face(box_pose, pusher_xy)   # once for both
        shift = self.face_shift(box_pose, pusher_xy, shifted_face)
        outline = self.free_outline(box_pose, pusher_xy, shifted_face)
        result = self._cycle(now_s, box_pose, pusher_xy + shift, replan, defer_replan,
                             outline)
        if learned is not None and result.event is None:
            result = replace(result, event=learned)
        if result.solution is not None and np.any(shift):
            solution = result.solution
            result = replace(result, solution=replace(solution,
                                                      pusher_xy=solution.pusher_xy - shift))
        return result

    def _cycle(self, now_s, box_pose, pusher_xy, replan, defer_replan=False, outline=None):
        """A cycle from the (shifted) pusher; the solution is in the model's frame;
        ``outline``: the free knots' box (``free_outline``)."""
        self._progress = self._advance(box_pose, pusher_xy, outline)
        error_m, error_yaw = self._tracking_error(box_pose)
        self.record.max_tracking_error_m = max(self.record.max_tracking_error_m, error_m)
        event = None
        kind, detail = self._event(box_pose, pusher_xy, error_m, error_yaw)
        if kind is None:
            kind, detail = self._drift(box_pose)
        kind, detail = self._persistent(kind, detail, now_s)
        if kind is None:
            kind, detail = self._stall(now_s, box_pose, pusher_xy)
        if kind is None and self._slipped and self.tracking.slip_replan:
            kind, detail = 'slip', f'friction {self._friction:.3f} learned'
        self._slipped = False
        if kind is None and 0 < self.tracking.failed_solves <= self._failed_in_row:
            # the reference cannot be tracked from here (a kicked box whose pusher is back
            # on the face, no other condition holding): plan the rest again
            kind, detail = 'solve_failed', f'{self._failed_in_row} horizons in a row not solved'
        if kind == 'stalled' and self._drop_assumed():
            face = self._contact_face()
            event = TrackingEvent(time_s=float(now_s), kind=kind,
                                  detail=f'{detail}; the offset assumed for face {face} '
                                         'dropped', replan='face_shift', replan_time_s=0.0)
            self.record.events.append(event)
            kind = None   # the model's face is used from the next cycle on
        if kind == 'stalled' and self._contact_face() >= 0 and self._shift_inwards():
            event = TrackingEvent(time_s=float(now_s), kind=kind,
                                  detail=f'{detail}; face moved inwards to '
                                         f'{-1000 * self._offsets[self._contact_face()]:.0f}'
                                         ' mm', replan='face_shift', replan_time_s=0.0)
            self.record.events.append(event)
            kind = None   # the shifted face is used from the next cycle on
        if kind is not None and replan:
            request = self._replan_request(now_s, kind, detail, box_pose, pusher_xy)
            if defer_replan:
                return CycleResult(ok=False, at_goal=False, progress=self._progress,
                                   solution=None, tracking_error_m=error_m, event=event,
                                   reason=f'{kind} ({detail}): re-planning', replan=request)
            event = self._adopt(self.solve_replan(request))
            if event.replan == 'failed':
                return CycleResult(ok=False, at_goal=False, progress=self._progress,
                                   solution=None, tracking_error_m=error_m, event=event,
                                   reason=f'{kind} ({detail}) and the re-plan failed')
            error_m = 0.0
        horizon = self.horizon_reference(box_pose, pusher_xy, outline)
        warm = None
        if self._previous is not None:
            solution, solved_at, _ = self._previous
            warm = solution.shifted((now_s - solved_at) / solution.dt)
        try:
            solution = self.mpc.solve(box_pose, pusher_xy, horizon, warm=warm)
        except SolveError as error:
            self.record.failed_cycles += 1
            self._previous = None
            self._failed_in_row += 1
            return CycleResult(ok=False, at_goal=False, progress=self._progress,
                               solution=None, tracking_error_m=error_m, event=event,
                               reason=str(error))
        self.record.solve_times_s.append(solution.stats.solve_time_s)
        if solution.stats.solver != self.mpc.settings.solver:
            self.record.fallback_cycles += 1
        if not solution.stats.converged:
            self.record.failed_cycles += 1
            self._previous = None
            self._failed_in_row += 1
            return CycleResult(ok=False, at_goal=False, progress=self._progress,
                               solution=None, tracking_error_m=error_m, event=event,
                               reason=f'mpc solve failed: {solution.stats.status}')
        self._previous = (solution, now_s, self._progress)
        self._failed_in_row = 0
        return CycleResult(ok=True, at_goal=False, progress=self._progress, solution=solution,
                           tracking_error_m=error_m, event=event)

    # --- progress and horizon ---------------------------------------------------------

    def _advance(self, box_pose, pusher_xy, outline=None):
        """The progress that best explains the measured state, ahead of the last one
        (the reference's free pushers outside ``outline``, ``_free_pushers``)."""
        tracking = self.tracking
        last = float(self._end)
        candidates = np.arange(self._progress, min(self._progress + tracking.progress_window,
                                                   last) + 1e-9,
                               tracking.progress_resolution)
        boxes, pushers = self._at(candidates, outline)
        scale = float(np.hypot(*self.params.half_size))
        yaw = np.array([math.remainder(float(b) - float(box_pose[2]), math.tau)
                        for b in boxes[:, 2]])
        distance = (np.sum((boxes[:, :2] - box_pose[:2]) ** 2, axis=1) + (scale * yaw) ** 2
                    + np.sum((pushers - pusher_xy) ** 2, axis=1))
        return self._approached(box_pose, pusher_xy, float(candidates[int(np.argmin(distance))]))

    def _approached(self, box_pose, pusher_xy, progress):
        """``progress``, or the first interval of the next contact when the approach is
        done: in a free part, that contact starts within ``progress_window`` knots, the
        reference's pusher slides along its face to it from the next knot on, and the
        pusher is already on its face (in the contact's gap band, ``touch_m`` inside)
        within ``approach_done_m`` of the reference's contact point. The nearest knot
        alone can stay in the free part (a box lagging the reference moves the
        world-frame pusher reference, not the contact point on the box), and a horizon
        whose first interval is free then holds a pusher that is where the contact needs
        it, cycle after cycle (docs/decisions/0030). A pusher on that face where the last
        horizon starts the contact (within ``waiting_m`` of that horizon's pusher at the
        contact's first knot) has approached too: that horizon waits in the free
        part for a contact the progress never reaches (docs/decisions/0035)."""
        plan, interval = self._reference, self._interval(progress)
        if progress >= self._end or plan.face[interval] >= 0:
            return progress
        ahead = np.flatnonzero(np.asarray(plan.face[interval:self._end]) >= 0)
        if not len(ahead) or interval + ahead[0] - progress > self.tracking.progress_window:
            return progress
        start = interval + int(ahead[0])
        face = int(plan.face[start])
        # only an approach along the face is skipped: the reference's pusher is on the
        # face at every knot passed over (it slides to the contact point)
        for knot in range(int(math.floor(progress)) + 1, start + 1):
            if abs(face_gaps(plan.box_pose[knot], plan.pusher_xy[knot],
                             self.params)[0][face]) > self.tracking.touch_m:
                return progress
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        _, planned = face_gaps(plan.box_pose[start], plan.pusher_xy[start], self.params)
        # on the face where the horizon's contact rows allow it (its gap band): a pusher
        # farther out cannot start that contact in the first interval
        if not -self.tracking.touch_m <= gaps[face] <= self.mpc.settings.contact_gap_max or \
                abs(coordinates[face]) > self.params.face_half_width(face):
            return progress
        if abs(coordinates[face] - planned[face]) > self.tracking.approach_done_m and \
                not self._horizon_waits(pusher_xy, start):
            return progress
        return max(progress, start - 0.5)

    def _horizon_waits(self, pusher_xy, start):
        """Whether the last solved horizon of this reference has the pusher at the first
        knot of the contact that starts at reference interval ``start`` within
        ``waiting_m`` of ``pusher_xy``: that horizon only holds the pusher where it
        is until the contact. Its first intervals are free, and only they are executed
        before the next cycle, which finds the same progress and the same horizon
        (fig4_a C4 in the grid's start_1.5cm: the box turned 0.1 rad from the re-planned
        reference, the horizon pushes face 2 13 mm from the reference's contact point and
        holds the pusher that is already there; docs/decisions/0035)."""
        if self._previous is None or self.tracking.waiting_m <= 0.0:
            return False
        solution, _, started_at = self._previous
        positions = started_at + np.arange(len(solution.pusher_xy) - 1)
        ahead = np.flatnonzero(self._intervals_at(positions) >= start)
        if not len(ahead) or ahead[0] == 0:
            return False
        waiting = solution.pusher_xy[int(ahead[0])]
        return math.dist(waiting, pusher_xy) <= self.tracking.waiting_m

    def _at(self, positions, outline=None):
        """Reference boxes and pushers at fractional knot positions (held past the end);
        the pushers of free knots outside ``outline`` (``_free_pushers``)."""
        plan = self._reference
        index = np.arange(self._intervals + 1)
        at = np.clip(np.asarray(positions, float), 0.0, float(self._end))
        boxes = np.column_stack([np.interp(at, index, plan.box_pose[:, i]) for i in range(3)])
        path = self._free_pushers(outline)[0]
        pushers = np.column_stack([np.interp(at, index, path[:, i]) for i in range(2)])
        return boxes, pushers

    def _free_pushers(self, outline):
        """The reference's pushers and pusher velocities with the pusher of every free knot
        (one that neither ends nor starts a contact interval) moved out of the box
        ``outline`` (``free_outline``; None: the reference's own) at that knot's box, to
        the nearest place outside it: the path the horizon's free knots may take, which
        the progress is measured along (a pusher kept off a path that runs inside a face
        found outside the model's would not look as if it moved on)."""
        plan = self._reference
        if outline is None:
            return plan.pusher_xy, plan.pusher_velocity
        key = np.asarray(outline, float).tobytes()
        if self._free_path is not None and self._free_path[0] is plan and \
                self._free_path[1] == key:
            return self._free_path[2:]
        faces = np.asarray(plan.face, int)
        touching = faces >= 0
        touching[1:] |= faces[:-1] >= 0
        known = replace(self.params, half_size=(float(outline[2]), float(outline[3])))
        pushers = plan.pusher_xy.copy()
        for knot in np.flatnonzero(~touching):
            box = plan.box_pose[knot]
            centre = box[:2] + rotation(float(box[2])) @ np.asarray(outline[:2], float)
            pushers[knot] = project_out_of_box((*centre, float(box[2])), pushers[knot], known)
        velocity = plan.pusher_velocity.copy()
        moved = np.flatnonzero(np.any(pushers != plan.pusher_xy, axis=1))
        changed = np.unique(np.concatenate([moved, moved - 1]))
        changed = changed[(changed >= 0) & (changed < len(velocity) - 1)]
        velocity[changed] = (pushers[changed + 1] - pushers[changed]) / self._dt
        self._free_path = (plan, key, pushers, velocity)
        return pushers, velocity

    def _intervals_at(self, positions):
        """The reference intervals that hold the midpoints of the horizon intervals
        starting at ``positions`` (fractional knots), the last one past the end."""
        return np.clip(np.floor(np.asarray(positions, float) + 0.5).astype(int), 0,
                       self._end - 1)

    def _interval(self, position):
        """``_intervals_at`` of one position, as an int."""
        return int(self._intervals_at(position))

    def horizon_reference(self, box_pose, pusher_xy, outline=None) -> HorizonReference:
        """The horizon at the current progress: reference knots and contact schedule;
        ``outline``: the box its free knots keep the pusher outside (``free_outline``;
        None: the model's)."""
        n = self.mpc.settings.intervals
        plan = self._reference
        positions = self._progress + np.arange(n + 1)
        boxes, pushers = self._at(positions, outline)
        intervals = self._intervals_at(positions[:-1])
        past_end = positions[:-1] >= self._end
        velocity = self._free_pushers(outline)[1][intervals].copy()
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
                                                         0.0, 1.0)),
                                outline=outline)

    def _tracking_error(self, box_pose):
        boxes, _ = self._at([self._progress])
        position = math.dist(boxes[0, :2], box_pose[:2])
        yaw = abs(math.remainder(float(boxes[0, 2]) - float(box_pose[2]), math.tau))
        return position, yaw

    # --- events -----------------------------------------------------------------------

    def _event(self, box_pose, pusher_xy, error_m, error_yaw):
        """The event condition of this cycle, (kind, detail) or (None, ''); the position
        bounds are widened by ``noise_factor`` times the measured noise."""
        tracking = self.tracking
        noise = tracking.noise_factor * self.noise_m
        if error_m > tracking.tracking_position_m + noise:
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
        if abs(gaps[face]) > tracking.lost_contact_m + noise or off_face:
            where = 'off the face' if off_face else f'{1000 * gaps[face]:.0f} mm off the face'
            return 'lost_contact', f'pusher {where} {face}'
        return None, ''

    def lateral_drift_m(self, box_pose) -> float:
        """The measured box's distance (m) sideways from the reference's path at the
        progress: across the reference box's motion over the next knot, in the last
        contact of the reference only (a push whose end is the goal's approach); 0
        elsewhere, past the end, with no reference, or where the reference box does not
        move."""
        if self._reference is None:
            return 0.0
        face = self._contact_face()
        if face < 0 or np.any(np.asarray(
                self._reference.face[self._interval(self._progress):self._end]) != face):
            return 0.0
        boxes, _ = self._at([self._progress, self._progress + 1.0])
        along = boxes[1, :2] - boxes[0, :2]
        length = float(np.hypot(*along))
        if length < 1e-6:
            return 0.0
        offset = np.asarray(box_pose[:2], float) - boxes[0, :2]
        return abs(float(along[0] * offset[1] - along[1] * offset[0])) / length

    def _drift(self, box_pose):
        """('drift', detail) when the box is more than ``drift_m`` (widened by the
        measured noise) off the reference's path sideways in its last contact: a push on
        the cone's edge that slides (less friction, a pose measured off) drifts across
        while its face still has room beside the channel's wall, and by the time the
        tracking bound fires no push reaches the goal (docs/decisions/0042). Once per
        reference when its re-plan failed (the reference kept)."""
        tracking = self.tracking
        if tracking.drift_m <= 0.0 or self._drift_kept:
            return None, ''
        drift = self.lateral_drift_m(box_pose)
        if drift <= tracking.drift_m + tracking.noise_factor * self.noise_m:
            return None, ''
        return 'drift', f"box {1000 * drift:.1f} mm off the reference's path sideways"

    def _persistent(self, kind, detail, now_s):
        """``kind`` once an event condition held in ``event_cycles`` cycles in a row; at
        once a tracking error on the first cycle of a reference, or any condition after a
        cycle whose solve failed."""
        # any event condition counts: after a kick the box is off the reference and the
        # pusher off the face, either may be the one checked first
        last, count, since = (*self._streak, float(now_s))[:3]
        if kind is not None and last is not None:
            count = count + 1
        else:
            count, since = int(kind is not None), float(now_s)
        self._streak = (kind, count, since)
        # a box that is not where the reference starts re-plans at once (before the pusher
        # moves); later conditions wait (noise; a larger box's face is learned meanwhile)
        first = self._cycles_on_reference == 0
        self._cycles_on_reference += 1
        # and a condition under which the last horizon could not be solved fires at once
        at_once = (first and kind == 'tracking_error') or self._failed_in_row > 0
        needed = 1 if at_once else self.tracking.event_cycles
        # the cycles wait at most a tenth of a second each: a loop slower than 10 Hz (the
        # node's tests run at 2 Hz) fires at once, as a second cycle comes too late
        slow = self._last_cycle_s is not None and now_s - self._last_cycle_s > 0.1 + 1e-9
        self._last_cycle_s = float(now_s)
        held = count >= needed or slow
        if kind is None or not held:
            return None, ''
        self._streak = (None, 0)
        return kind, detail

    def _stall(self, now_s, box_pose, pusher_xy):
        """('stalled', detail) when, in a scheduled contact with the pusher on the face or
        in a free part before a contact (an approach the box blocks), the progress has not
        advanced ``stall_knots`` for ``stall_s``."""
        tracking = self.tracking
        face = self._contact_face()
        anchor = self._stall_anchor
        if self._progress >= self._end - 1e-9:
            return self._stall_at_end(now_s, box_pose, pusher_xy)
        # a free part before a contact is watched too: a box off the reference's start
        # can stand where the reference's approach ends, and the horizon then holds the
        # pusher at its face for good (docs/decisions/0036)
        on_face = face < 0 and self._next_face() >= 0
        if face >= 0:
            gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
            on_face = abs(gaps[face]) <= tracking.lost_contact_m and \
                abs(coordinates[face]) <= self.params.face_half_width(face)
        if not on_face or not self._executed or anchor is None or \
                len(anchor) != 2 or self._progress - anchor[1] >= tracking.stall_knots:
            self._stall_anchor = (float(now_s), self._progress) if on_face else None
            return None, ''
        if now_s - anchor[0] < tracking.stall_s:
            return None, ''
        self._stall_anchor = (float(now_s), self._progress)
        where = f'on face {face}' if face >= 0 else 'approaching'
        return 'stalled', (f'progress {self._progress - anchor[1]:.2f} knots in '
                           f'{now_s - anchor[0]:.1f} s {where}')

    def _stall_at_end(self, now_s, box_pose, pusher_xy):
        """('stalled', detail) when, past the reference's end (its last contact pushed on
        towards the goal), the box has not come ``stall_end_m`` nearer the goal in
        ``stall_s``."""
        distance = math.dist(box_pose[:2], self.scenario.goal.pose[:2])
        anchor = self._stall_anchor
        if anchor is None or len(anchor) != 3 or not self._executed or \
                anchor[2] - distance >= self.tracking.stall_end_m:
            self._stall_anchor = (float(now_s), self._progress, distance)
            return None, ''
        if now_s - anchor[0] < self.tracking.stall_s:
            return None, ''
        self._stall_anchor = None
        return 'stalled', (f"past the reference's end, the box {1000 * distance:.0f} mm "
                           f'from the goal, {1000 * (anchor[2] - distance):.1f} mm nearer in '
                           f'{now_s - anchor[0]:.1f} s')

    def _drop_assumed(self):
        """At a stall on a face whose offset was assumed from another face: the pusher
        held there pushes nothing (the box is not larger along this face), so the face
        is the model's; whether an offset was dropped."""
        face = self._contact_face()
        # only a face assumed outside: one assumed inside (a smaller box) pushes nothing
        # when it is farther inside still, and the model's face is farther out
        if face < 0 or self._found[face] or self._offsets[face] <= 0.0:
            return False
        self._offsets[face] = 0.0
        self._found[face] = True
        return True

    def _shift_inwards(self):
        """Move the model's current face ``stall_shift_step_m`` inwards, if it is not
        ``max_stall_shift_m`` in yet; whether it moved."""
        tracking, face = self.tracking, self._contact_face()
        offset = min(float(self._offsets[face]), 0.0) - tracking.stall_shift_step_m
        if offset < -tracking.max_stall_shift_m - 1e-12:
            return False
        self._offsets[face] = offset
        self._found[face] = True
        return True

    def _learn_outside_face(self, now_s, box_pose, pusher_xy):
        """A ``face_outside`` event (and the face's offset) when the pusher has moved into
        the scheduled face over the last ``outside_cycles`` cycles while its gap to the
        model's face stayed the same and larger than the offset known: it pushes a real
        face outside the model's (a larger box). None otherwise."""
        tracking = self.tracking
        face = self._contact_face() if self._reference is not None else -1
        if face < 0:
            self._contact_history = []
            return None
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        yaw = float(box_pose[2])
        rotation = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        inwards = -(rotation @ FACE_NORMALS[face])
        history = [entry for entry in self._contact_history if entry[0] == face]
        history.append((face, float(gaps[face]), float(coordinates[face]),
                        float(np.dot(inwards, pusher_xy))))
        self._contact_history = history = history[-tracking.outside_cycles:]
        if len(history) < tracking.outside_cycles:
            return None
        found = np.array([entry[1] for entry in history])
        travel = history[-1][3] - history[0][3]
        within = all(abs(entry[2]) <= self.params.face_half_width(face) for entry in history)
        residual = found - self._offsets[face]
        # a noisy pose can look like a constant gap: the gap must stand 3 noise levels
        # above the minimum
        if not within or travel < tracking.outside_travel_m or \
                np.ptp(found) > tracking.outside_spread_m or \
                np.min(residual) < tracking.outside_min_m + 3.0 * self.noise_m or \
                np.max(found) > tracking.max_face_shift_m:
            return None
        self._contact_history = []
        return self._face_found(now_s, face, float(np.mean(found)), 'face_outside',
                                f'pusher pushes {1000 * np.mean(found):.1f} mm outside '
                                f'face {face}')

    def _face_found(self, now_s, face, offset, kind, detail):
        """Keep ``offset`` (m, outward positive) for ``face`` as found, give the faces not
        found yet the same scale, and record the ``kind`` event (face_outside or
        face_inside; no re-plan): a box found larger or smaller on one face is taken to
        be so all round (scaled about the measured centre) until the other faces are
        found themselves (a stall on an assumed outward face drops it, _drop_assumed)."""
        self._offsets[face] = offset
        self._found[face] = True
        scale = offset / self.params.face_depth(face)
        for other in range(4):
            if not self._found[other]:
                self._offsets[other] = scale * self.params.face_depth(other)
        event = TrackingEvent(time_s=float(now_s), kind=kind, detail=detail,
                              replan='face_shift', replan_time_s=0.0)
        self.record.events.append(event)
        return event

    def _learn_inside_face(self, now_s, box_pose, pusher_xy):
        """A ``face_inside`` event (and the face's offset, negative) when the pusher has
        been found inside the model's box on the scheduled face, within its ends, in the
        last ``inside_cycles`` cycles, at a depth of at least ``inside_min_m`` plus 3
        noise levels beyond the offset known, spread by at most ``outside_spread_m``: a
        pusher cannot be inside the real box, so the real face lies that much inside the
        model's (a smaller box). ``face_shift`` moves such a pusher out for the cycle it
        is found in; the offset keeps it for the rest of the push, so that an approach
        to this face (a re-plan's re-approach) ends on the real face, not on the model's
        face outside it, where the horizon's contact pushes nothing (docs/decisions/0043).
        The faces not found yet get the same scale (a box smaller all round), as for a
        face found outside. None otherwise."""
        tracking = self.tracking
        face = self._contact_face() if self._reference is not None else -1
        if face < 0 or tracking.inside_cycles == 0:
            self._inside_history = []
            return None
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        if abs(coordinates[face]) > self.params.face_half_width(face):
            self._inside_history = []
            return None
        history = [entry for entry in self._inside_history if entry[0] == face]
        history.append((face, -float(gaps[face])))
        self._inside_history = history = history[-tracking.inside_cycles:]
        if len(history) < tracking.inside_cycles:
            return None
        depths = np.array([entry[1] for entry in history])
        # inside the offset found on this face (an assumed one is confirmed or replaced)
        beyond = depths + (self._offsets[face] if self._found[face] else 0.0)
        if np.min(beyond) < tracking.inside_min_m + 3.0 * self.noise_m or \
                np.ptp(depths) > tracking.outside_spread_m or \
                np.max(depths) > tracking.max_face_shift_m:
            return None
        self._inside_history = []
        return self._face_found(now_s, face, -float(np.mean(depths)), 'face_inside',
                                f'pusher {1000 * np.mean(depths):.1f} mm inside face {face}')

    def _learn_friction(self, now_s, box_pose, pusher_xy):
        """Lower the re-plans' friction (``friction``) when the pusher has slid along a
        face the reference sticks on: over the last ``slip_s`` of such a contact, with
        the pusher on the face (within ``lost_contact_m``) and inside its ends and the
        box moved at every cycle (by more than 3 noise levels), the pusher slid along the
        face (``physics.slip_velocity``: its motion less the contact point's, in the box
        frame) ``slip_m`` plus 3 noise levels and the box moved as far. A sliding
        contact's force lies on the real cone's edge, so the force that explains the
        box's motion over that window (``physics.force_of_twist``) gives the real
        coefficient, ``|f_t| / f_n``; it is kept when lower than the one known, never
        below ``friction_floor`` of the model's. A fixed-mode re-plan with the model's
        coefficient asks for the same stick again, and the pusher slides again (MuJoCo's
        half friction: the tool slid from 10 to 4 mm off face 1's centre where the plan
        sticks at 12 mm, then from 17 to 8 mm after the re-plan at 20 mm;
        docs/decisions/0051)."""
        tracking = self.tracking
        face = self._contact_face()
        if tracking.slip_m <= 0.0 or face < 0 or \
                int(self._reference.mode[self._interval(self._progress)]) != \
                int(ContactMode.STICK):
            self._slip_history = []
            return
        gaps, coordinates = face_gaps(box_pose, pusher_xy, self.params)
        noise = 3.0 * self.noise_m
        # a box that has not moved since the last cycle (0.1 mm: the push not begun, or
        # held) is not pushed: the window starts at a cycle the box moved into
        moved = len(self._measured) > 1 and \
            math.dist(self._measured[-2], box_pose[:2]) > noise + 1e-4
        if abs(gaps[face]) > tracking.lost_contact_m or not moved or \
                abs(coordinates[face]) > self.params.face_half_width(face):
            self._slip_history = []
            return
        history = [entry for entry in self._slip_history if entry[0] == face]
        history.append((face, float(now_s), float(coordinates[face]),
                        np.array(box_pose, float), np.array(pusher_xy, float)))
        while len(history) > 2 and history[1][1] <= now_s - tracking.slip_s + 1e-9:
            history.pop(0)
        self._slip_history = history
        (_, since, first, start, pushed), (_, _, last, end, pusher) = history[0], history[-1]
        # over the window, the box's body twist and the pusher's motion in the box frame
        # (both as displacements): the pusher's slide along the face is its motion less
        # the contact point's (a turning box moves the coordinate of a sticking round
        # pusher by its radius times the turn, which is no slide)
        turn = math.remainder(float(end[2] - start[2]), math.tau)
        to_box = rotation(-(float(start[2]) + 0.5 * turn))
        twist = np.r_[to_box @ (end[:2] - start[:2]), turn]
        coordinate = 0.5 * (first + last)
        slide = slip_velocity(face, coordinate, to_box @ (pusher - pushed), twist, self.params)
        bound = tracking.slip_m + noise
        if now_s - since < tracking.slip_s - 1e-9 or abs(slide) < bound or \
                math.dist(start[:2], end[:2]) < bound:
            return
        f_n, f_t = force_of_twist(face, coordinate, twist, self.params)
        if f_n <= 0.0:
            return
        floor = tracking.friction_floor * self.params.mu_p
        lowered = max(floor, min(self._friction, abs(f_t) / f_n))
        if self._friction - lowered >= 0.1 * self.params.mu_p and \
                self._friction == self.params.mu_p:
            self._slipped = True
        self._friction = lowered

    def _replan_request(self, now_s, kind, detail, box_pose, pusher_xy):
        """The re-plan of the rest of the push from the measured state (not solved yet),
        with the friction learned so far (``friction``)."""
        remaining = self._remaining_motion(box_pose, pusher_xy,
                                           from_progress=self._stalled_in_contact(kind),
                                           skip_done=kind == 'stalled')
        whole = replace(
            self.scenario,
            friction=replace(self.scenario.friction, pusher_box=self._friction),
            box=replace(self.scenario.box, start=tuple(float(v) for v in box_pose)),
            pusher=replace(self.scenario.pusher, start=tuple(float(v) for v in pusher_xy)),
            horizon=Horizon(intervals=len(remaining.times) - 1,
                            duration=float(remaining.times[-1])))
        scenario = whole
        if self._in_last_contact() and self.tracking.end_goal_fraction < 1.0:
            goal = self.scenario.goal
            scenario = replace(whole, goal=replace(
                goal, position_tolerance=self.tracking.end_goal_fraction
                * goal.position_tolerance))
        corrections = tuple(
            (replace(scenario, horizon=Horizon(intervals=len(motion.times) - 1,
                                               duration=float(motion.times[-1]))), motion)
            for motion in self._corrections(box_pose, pusher_xy))
        return ReplanRequest(time_s=float(now_s), kind=kind, detail=detail,
                             scenario=scenario, remaining=remaining,
                             allowed=self.record.replans < self.tracking.max_replans,
                             corrections=corrections,
                             whole_goal=whole if scenario is not whole else None)

    def replan_shapes(self) -> list:
        """The re-plans of the reference's contacts as they would be asked for from the
        reference's own state at each contact's start (``ReplanRequest``, time 0, kind
        'prepare'), first contact first: ``prepare_replan`` builds their problems ahead,
        so that a re-plan in a contact finds its shape built (a re-plan from a contact
        has its shape whatever the measured state, unless it is the last contact's push
        to the end). Call it before the cycles run (it moves the progress and puts it
        back)."""
        if self._reference is None:
            raise InputError('tracking has no reference: call start(plan) first')
        plan, saved, requests = self._reference, self._progress, []
        faces = np.asarray(plan.face[:self._end])
        starts = [k for k in range(len(faces)) if faces[k] >= 0 and
                  (k == 0 or faces[k - 1] != faces[k])]
        try:
            for first in starts:
                self._progress = float(first)
                requests.append(self._replan_request(0.0, 'prepare', f'contact at {first}',
                                                     plan.box_pose[first],
                                                     plan.pusher_xy[first]))
        finally:
            self._progress = saved
        return requests

    def prepare_replan(self, request) -> int:
        """Build the problem and solvers of ``request``'s first re-plan condition
        without solving (on any thread, one re-plan at a time, as ``solve_replan``); how
        many had to be built."""
        return prepare_replan(self.planner, self.tracking, request)

    def solve_replan(self, request) -> ReplanResult:
        """Solve ``request`` (C4, then C2 when it fails) with the tracker's own planner;
        it touches nothing else of the tracker, so it may run on another thread than the
        cycles, one re-plan at a time (or in another process: ``replan_worker``)."""
        return solve_replan(self.planner, self.tracking, request)

    def finish_replan(self, result, box_pose=None) -> TrackingEvent:
        """Hand a deferred re-plan's ``result`` over: its plan is tracked from its start
        (the state measured when it was asked for), the event is recorded. 'failed' ends
        the push; a stall's or a failed solve's failed re-plan keeps the reference
        ('kept'). ``box_pose``: the box measured now, when the executor went on tracking
        the reference meanwhile; a box that moved farther from the plan's start than the
        tracking bounds makes the plan stale: it is dropped and the reference kept
        ('stale'; the events go on being checked on it)."""
        if box_pose is not None and result.plan is not None:
            start = np.asarray(result.request.scenario.box.start, float)
            box_pose = np.asarray(box_pose, float)
            moved = math.dist(start[:2], box_pose[:2])
            turned = abs(math.remainder(float(box_pose[2]) - float(start[2]), math.tau))
            if moved > self.tracking.tracking_position_m or \
                    turned > self.tracking.tracking_yaw_rad:
                result = replace(result, outcome='stale', plan=None)
        event = self._adopt(result)
        # the cycles while it was solved were the executor's holds, not late cycles
        self._last_cycle_s = None
        return event

    def _adopt(self, result):
        """Track ``result``'s plan (if any) and record its event."""
        request = result.request
        if result.plan is not None:
            self._follow(result.plan.trajectory)   # the box's face offsets stay
        event = TrackingEvent(time_s=request.time_s, kind=request.kind,
                              detail=request.detail, replan=result.outcome,
                              replan_time_s=result.time_s, built=result.built,
                              replan_cpu_s=result.cpu_s, replan_attempts=result.attempts)
        self.record.events.append(event)
        if event.replan == 'failed' and request.kind in ('stalled', 'drift', 'slip',
                                                          'solve_failed') and \
                self.record.replans <= self.tracking.max_replans:
            # a stall is not a danger: when its re-plan fails the reference is kept; a
            # drift neither (the box is still within the tracking bounds), a failed solve
            # neither (the executor's limit of failed cycles ends the push)
            event = replace(event, replan='kept')
            self.record.events[-1] = event
            # the same drift would fire again in 3 cycles and use up the re-plans
            self._drift_kept = self._drift_kept or request.kind == 'drift'
        return event

    def _stalled_in_contact(self, kind):
        """Whether a re-plan of ``kind`` is a stall in the middle of a contact (past its
        first knots) that ``stall_replan_from_progress`` re-plans from the progress."""
        if kind != 'stalled' or not self.tracking.stall_replan_from_progress or \
                self._progress >= self._end:
            return False
        plan, knot = self._reference, int(math.floor(self._progress))
        return plan.face[knot] >= 0 and knot > 0 and plan.face[knot - 1] == plan.face[knot]

    def _done_contact_end(self, first):
        """``first``, or the knot after the contact the progress is in when the rest of
        that contact moves the reference's box less than ``stall_done_m`` (position, and
        yaw times the box's half diagonal) and a later contact follows: nothing is left
        to push there. A re-plan of that rest keeps a contact that holds the pusher on the
        face with the box still; the progress cannot pass it (the box does not move), and
        the loop stalls there again, re-plan after re-plan (human_fig4_b in friction_x0.5:
        five stalls on face 1, then the re-plan limit; docs/decisions/0047)."""
        plan, done = self._reference, self.tracking.stall_done_m
        face = self._contact_face()
        if done <= 0.0 or face < 0:
            return first
        stop = self._interval(self._progress)
        while stop < self._end and plan.face[stop] == face:
            stop += 1
        if not np.any(np.asarray(plan.face[stop:self._end]) >= 0):
            return first   # the last contact: its end push (_push_to_end) is the re-plan's
        boxes, _ = self._at([self._progress, float(stop)])
        scale = float(np.hypot(*self.params.half_size))
        moved = max(math.dist(boxes[0, :2], boxes[1, :2]),
                    scale * abs(math.remainder(float(boxes[1, 2] - boxes[0, 2]), math.tau)))
        return stop if moved < done else first

    def _remaining_motion(self, box_pose, pusher_xy, from_progress=False, skip_done=False):
        """The reference from the start of the contact the progress is in (from the
        progress with ``from_progress``; after that contact with ``skip_done`` when it
        has nothing left to push, ``_done_contact_end``), moved rigidly onto the measured
        box, after a free re-approach from the measured pusher to its first point. In
        the last contact, when that rigid replay would end farther from the reference's
        end than the measured box is (a re-plan near the end), the contact instead
        pushes the measured box to the reference's end (``_push_to_end``)."""
        plan = self._reference
        tracking = self.tracking
        first = min(int(math.floor(self._progress)), self._end - 1)
        # start the remaining motion at the beginning of the contact we are in
        while not from_progress and first > 0 and plan.face[first - 1] >= 0 and \
                plan.face[first - 1] == plan.face[first]:
            first -= 1
        if skip_done:
            first = self._done_contact_end(first)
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
        end = plan.box_pose[self._end, :2]
        last_contact = plan.face[first] >= 0 and not np.any(
            np.asarray(plan.face[first:self._end]) != plan.face[first])
        if last_contact and math.dist(box[self._end - first, :2], end) > \
                math.dist(box_pose[:2], end):
            box, pusher, face, mode = self._push_to_end(box_pose, first)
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

    def _in_last_contact(self):
        """Whether the progress is in the reference's last contact, in the free part just
        before it, or past the reference's end (no other contact is left)."""
        plan, stop = self._reference, self._end
        rest = np.asarray(plan.face[self._interval(min(self._progress, stop - 1)):stop])
        return int(plan.face[stop - 1]) >= 0 and not np.any((rest >= 0) &
                                                          (rest != plan.face[stop - 1]))

    def _corrections(self, box_pose, pusher_xy):
        """In the reference's last contact (or past it), the correction re-plans to try
        when the re-plan fails: per face other than the last contact's whose push points
        towards the goal (its inward normal has a positive share of the box's offset to
        the goal) and that has a contact point with ``correction_room_m`` of room to the
        walls, a free move round the box to that point, ``correction_knots`` intervals of
        push towards the goal along its normal, a free move round to the last contact's
        face at the reference's contact point, and ``correction_knots`` intervals of push
        to the reference's end box; best-pointing face first. A push near the goal can
        need a face the reference's last contact does not push (the box kicked or slid
        sideways): one push on the last face cannot get there (docs/decisions/0034,
        0047). Empty when off, elsewhere in the reference, or when no face qualifies."""
        tracking, plan, stop = self.tracking, self._reference, self._end
        knots = tracking.correction_knots
        last = int(plan.face[stop - 1])
        if knots == 0 or not self._in_last_contact():
            return []
        box = np.asarray(box_pose, float)
        target = plan.box_pose[stop]
        offset = np.asarray(self.scenario.goal.pose[:2], float) - box[:2]
        at = int(np.clip(round(self._progress), 0, stop))
        last_local = rotation(-float(plan.box_pose[at, 2])) @ \
            (plan.pusher_xy[at] - plan.box_pose[at, :2])
        gap = self.settings.problem.contact_gap
        margin = self.settings.problem.face_margin
        walls = self.scenario.obstacles
        centres = np.array([circle.center for circle in walls]).reshape(-1, 2)
        radii = np.array([circle.radius for circle in walls])
        grown = radii + self.settings.problem.clearance_margin + self.params.pusher_radius
        radius = float(np.hypot(*self.params.half_size)) + self.params.pusher_radius + 0.006
        choices = []
        for face in range(4):
            normal = FACE_NORMALS[face]
            inward = -(rotation(float(box[2])) @ normal)
            share = float(inward @ offset)
            if face == last or share <= 0.0:
                continue
            tangent = np.array([-normal[1], normal[0]])
            half = self.params.face_half_width(face) - margin
            points = [normal * (self.params.face_depth(face) + self.params.pusher_radius + gap)
                      + tangent * c for c in np.linspace(-half, half, 17)]
            room = [float(np.min(np.linalg.norm(
                centres - (box[:2] + rotation(float(box[2])) @ point), axis=1) - grown))
                if len(radii) else math.inf for point in points]
            best = int(np.argmax(room))
            if room[best] >= tracking.correction_room_m:
                choices.append((share, face, points[best]))
        motions = []
        for share, face, local in sorted(choices, key=lambda choice: -choice[0]):
            moved = box.copy()
            moved[:2] += share * -(rotation(float(box[2])) @ FACE_NORMALS[face])
            mine = rotation(-float(box[2])) @ (np.asarray(pusher_xy, float) - box[:2])
            pieces = [(box, _around(mine, local, radius, tracking.reapproach_knots), NO_FACE,
                       ContactMode.NONE)]
            pieces.append((None, (box, moved, local), face, ContactMode.STICK))
            pieces.append((moved, _around(local, last_local, radius, 2 * knots), NO_FACE,
                           ContactMode.NONE))
            pieces.append((None, (moved, target, last_local), last, ContactMode.STICK))
            boxes, pushers, faces, modes = [], [], [], []
            for held, path, face_of, mode in pieces:
                if held is not None:
                    for point in path:
                        boxes.append(held)
                        pushers.append(held[:2] + rotation(float(held[2])) @ point)
                else:
                    start, end, point = path
                    turn = math.remainder(float(end[2]) - float(start[2]), math.tau)
                    for share_k in np.arange(knots) / knots:
                        step = np.r_[start[:2] + share_k * (end[:2] - start[:2]),
                                     float(start[2]) + share_k * turn]
                        boxes.append(step)
                        pushers.append(step[:2] + rotation(float(step[2])) @ point)
                count = len(path) if held is not None else knots
                faces += [face_of] * count
                modes += [int(mode)] * count
            boxes.append(np.asarray(target, float))
            pushers.append(target[:2] + rotation(float(target[2])) @ last_local)
            faces.append(NO_FACE)
            modes.append(int(ContactMode.NONE))
            boxes, pushers = np.array(boxes), np.array(pushers)
            velocity = np.zeros_like(pushers)
            velocity[:-1] = np.diff(pushers, axis=0) / self._dt
            motions.append(PushTrajectory(times=self._dt * np.arange(len(boxes)),
                                          pusher_xy=pushers, box_pose=boxes,
                                          pusher_velocity=velocity, face=np.array(faces),
                                          mode=np.array(modes)))
        return motions

    def _push_to_end(self, box_pose, first):
        """The last contact (from knot ``first``) as a push of the measured box straight
        to the reference's end box, then the reference after its end (the retreat):
        boxes, pushers, faces and modes per knot. The contact keeps its face, its modes
        (resampled from the progress on) and the reference's pusher at the progress in
        the box frame; it takes the remaining knots of the contact, at least
        ``end_push_knots``, and enough that the pusher keeps within ``end_push_speed``
        of its max speed."""
        plan, tracking, stop = self._reference, self.tracking, self._end
        at = int(np.clip(round(self._progress), first, stop))
        yaw = float(plan.box_pose[at, 2])
        local = rotation(-yaw) @ (plan.pusher_xy[at] - plan.box_pose[at, :2])
        start = np.asarray(box_pose, float)
        target = plan.box_pose[stop]
        turn = math.remainder(float(target[2]) - float(start[2]), math.tau)
        pushers_at = [start[:2] + rotation(float(start[2])) @ local,
                      target[:2] + rotation(float(start[2]) + turn) @ local]
        step = tracking.end_push_speed * self.scenario.pusher.max_speed * self._dt
        knots = max(tracking.end_push_knots, math.ceil(stop - self._progress - 1e-9),
                    math.ceil(math.dist(*pushers_at) / step))
        share = np.linspace(0.0, 1.0, knots + 1)
        boxes = np.column_stack([start[:2] + share[:, None] * (target[:2] - start[:2]),
                                 float(start[2]) + share * turn])
        pushers = np.array([box[:2] + rotation(float(box[2])) @ local for box in boxes])
        intervals = np.arange(int(math.floor(min(self._progress, stop - 1))), stop)
        picked = intervals[np.minimum((share[:-1] * len(intervals)).astype(int),
                                      len(intervals) - 1)]
        faces = np.concatenate([plan.face[picked], plan.face[stop:stop + 1]])
        modes = np.concatenate([plan.mode[picked], plan.mode[stop:stop + 1]])
        return (np.vstack([boxes, plan.box_pose[stop + 1:]]),
                np.vstack([pushers, plan.pusher_xy[stop + 1:]]),
                np.concatenate([faces, plan.face[stop + 1:]]),
                np.concatenate([modes, plan.mode[stop + 1:]]))


def _around(start, end, radius, knots):
    """``knots`` points (box frame) from ``start`` towards ``end`` (both outside the box):
    on the circle of ``radius`` about the box's centre from the one's direction to the
    other's, the shorter way round, entered and left along straight lines."""
    first, last = math.atan2(start[1], start[0]), math.atan2(end[1], end[0])
    turn = math.remainder(last - first, math.tau)
    arc = [radius * np.array([math.cos(first + turn * k / 6), math.sin(first + turn * k / 6)])
           for k in range(1, 6)]
    path = np.array([start, *arc, end])
    length = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    at = length[-1] * np.arange(knots) / knots
    return np.column_stack([np.interp(at, length, path[:, i]) for i in range(2)])


def replan_settings(settings, tracking) -> PushSettings:
    """The ``PushSettings`` a re-plan's planner solves with: ``settings`` with IPOPT's
    iterations capped at ``tracking.replan_max_iter`` (0: as they are). A re-plan that
    has not converged by then rarely does: on 24 worlds of the grid the C4 re-plans that
    succeeded took at most 44 iterations, the C2 ones at most 67 but one (841), while
    four failed C2 ones ran to 3000 (33-52 s each; docs/decisions/0049)."""
    if not tracking.replan_max_iter:
        return settings
    return replace(settings, solver=replace(settings.solver,
                                            ipopt_max_iter=tracking.replan_max_iter))


def prepare_replan(planner, tracking, request) -> int:
    """Build with ``planner`` (a ``PushPlanner``) the problem and solvers of ``request``'s
    first re-plan condition (``tracking.replan_conditions``) without solving; how many had
    to be built (a failure builds nothing: the re-plan, when it comes, reports it)."""
    before = planner.builds
    try:
        planner.prepare(request.scenario, request.remaining,
                        condition_from_name(tracking.replan_conditions[0]))
    except (InputError, SolveError, RuntimeError):
        pass   # the re-plan, when it comes, builds (and reports) it
    return planner.builds - before


def solve_replan(planner, tracking, request) -> ReplanResult:
    """Solve ``request`` with ``planner`` under ``tracking.replan_conditions`` in turn (C4,
    then C2 when it fails), then, for a request on the last contact's tighter goal, the
    same conditions on the goal's whole tolerance (``whole_goal``: a box that cannot reach
    the tighter goal box is still planned to the whole one, decision 0053), then its
    corrections under C4 (right after the first condition with ``correction_second``),
    until one succeeds; 'failed' when none does or the request is not ``allowed``."""
    started, cpu = time.perf_counter(), time.thread_time()
    outcome, plan, builds, attempts = 'failed', None, planner.builds, []
    goals = (request.scenario,) if request.whole_goal is None else \
        (request.scenario, request.whole_goal)
    tries = [(name, scenario, request.remaining)
             for scenario in goals for name in tracking.replan_conditions]
    corrections = [('correction', scenario, remaining)
                   for scenario, remaining in request.corrections]
    at = 1 if tracking.correction_second else len(tries)
    tries[at:at] = corrections
    for name, scenario, remaining in tries if request.allowed else ():
        tried, built = time.perf_counter(), planner.builds
        try:
            plan = planner.plan(scenario, remaining,
                                condition_from_name('C4' if name == 'correction' else name))
            stats, said = plan.stats, 'ok' if plan.success else plan.failure_reason
        except (InputError, SolveError, RuntimeError) as error:
            # CasADi raises RuntimeError when an evaluation fails
            plan, stats = None, getattr(error, 'stats', None)
            said = f'{type(error).__name__}: {error}'.splitlines()[0]
        attempts.append(ReplanAttempt(
            condition=name, outcome=said,
            iterations=stats.iterations if stats is not None else -1,
            solve_s=stats.solve_time_s if stats is not None else 0.0,
            wall_s=time.perf_counter() - tried, built=planner.builds - built))
        if plan is not None and plan.success:
            outcome = name
            break
    return ReplanResult(request=request, outcome=outcome,
                        plan=plan if outcome != 'failed' else None,
                        time_s=time.perf_counter() - started,
                        built=planner.builds - builds,
                        cpu_s=time.thread_time() - cpu, attempts=tuple(attempts))


def percentile(values, q) -> float:
    """The q-th percentile of ``values`` (nan when there are none)."""
    return float(np.percentile(values, q)) if len(values) else float('nan')
