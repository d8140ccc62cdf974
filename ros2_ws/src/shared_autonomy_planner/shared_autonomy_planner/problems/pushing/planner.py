"""``PushPlanner``: one push under one condition (seed, regulariser, modes), checked.

The planner keeps the problems it built (one per shape) for its lifetime; ``plan_push`` is
the one-call form with a planner of its own.
"""

from dataclasses import dataclass, replace
from functools import cached_property
import math

import numpy as np

from shared_autonomy_planner.conditions import Modes, Seed
from shared_autonomy_planner.errors import InputError, SolveError
from shared_autonomy_planner.problems.pushing.check import check_plan, CheckReport
from shared_autonomy_planner.problems.pushing.contact import ContactChoice, Pattern
from shared_autonomy_planner.problems.pushing.model import PushModel
from shared_autonomy_planner.problems.pushing.nlp import NlpShape, PushNlp, SOLVERS
from shared_autonomy_planner.problems.pushing.physics import (
    contact_force,
    face_gaps,
    PushParams,
    rotation,
)
from shared_autonomy_planner.problems.pushing.rollout import (
    box_defect,
    interval_solver,
    rolled_seed,
)
from shared_autonomy_planner.problems.pushing.settings import PushSettings
from shared_autonomy_planner.solvers.stats import SolverStats
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory

_SLOT_STEP = 8          # wall-circle capacity of a built shape: multiples of this
_KEPT_SHAPES = 16       # built problems a planner keeps (the oldest goes first)
# solver statuses that mean the wall-clock limit stopped the solve
TIME_LIMIT_STATUSES = ('Maximum_WallTime_Exceeded', 'Maximum_CpuTime_Exceeded',
                       'LIMIT_EXCEEDED', 'time_limit')


@dataclass(frozen=True)
class PushPlan:
    """One planned push: the trajectory, how the solve went and the independent check."""

    condition: str
    success: bool               # the solver converged AND the independent check passed
    failure_reason: str | None
    stats: SolverStats
    trajectory: PushTrajectory  # K+1 knots, with forces; the last row closed (no contact)
    check: CheckReport
    iterations_per_step: tuple  # IPOPT iterations of each homotopy step
    knots: int                  # intervals K

    @property
    def dt(self) -> float:
        """Knot spacing, s."""
        return float(self.trajectory.times[1] - self.trajectory.times[0])


@dataclass(frozen=True, eq=False)
class HumanReference:
    """A demonstration read for planning (``PushPlanner.human_reference``): once per
    demonstration, however many plans are made from it (the repair ladder's)."""

    trajectory: PushTrajectory  # the demonstration at the knots: seed and regulariser
    scenario: object            # the scenario it was read for
    params: object              # that scenario's PushParams

    @cached_property
    def pattern(self) -> tuple:
        """z_H: (face, ContactMode) per interval, read from the knots when first asked for
        (only plans under fixed modes and the repair ladder's patterns need it)."""
        return _mode_pattern(self.trajectory, self.scenario, self.params)


class PushPlanner:
    """Plans pushes with one set of settings, keeping the problems it built between calls.

    ``plan`` takes an optional per-interval ``pattern`` of (face, ``ContactMode``) that
    replaces the z_H read from the demonstration under fixed modes, so that a repair
    step can plan with a modified z_H; with ``free_slip`` only the pattern's faces are
    fixed and stick or slide is left to the solver within the friction cone.
    """

    def __init__(self, settings: PushSettings | None = None) -> None:
        self.settings = settings or PushSettings()
        self._built: dict = {}
        self._rollout_solvers: dict = {}
        self.builds = 0          # problem shapes and solvers built so far
        self.first_solves = 0    # solves that were their solver's first call (decision 0041)

    @property
    def shapes_built(self) -> int:
        """How many problem shapes this planner holds."""
        return len(self._built)

    def plan(self, scenario, demonstration, condition, solver: str | None = None, *,
             pattern: Pattern | None = None, free_slip: bool = False,
             time_limit_s: float | None = None) -> 'PushPlan':
        """Plan the push of ``scenario`` under ``condition`` (conditions.Condition).

        ``demonstration`` (a ``PushTrajectory``, or None for conditions that use no human
        input) is resampled to the scenario's knots over the scenario's duration; a
        ``HumanReference`` of it (``human_reference``, the same settings and scenario) is
        used as it is. A plan
        that did not converge or failed the check comes back with ``success`` false and
        the reason; ``SolveError`` (with the stats) only when the solver returned no
        finite values.
        ``solver``: 'ipopt' or 'fatrop' for free and fixed modes (binary modes are
        bonmin's). ``pattern``: per interval (face or -1, mode), in place of z_H under
        fixed modes (it must have one entry per interval; a contact may begin only after
        a free interval or at a face the pusher starts on). ``free_slip``: fixed modes
        keep the faces of z_H (or ``pattern``) but not its stick / slide labels.
        ``time_limit_s`` (None: the condition's ``settings.time_limits``; 0: none) goes to
        the solver as its own wall-clock limit; a solve that reaches it fails with
        'time_limit'.
        """
        settings = self.settings
        if time_limit_s is None:
            time_limit_s = settings.time_limits.for_condition(condition)
        shape, params, reference, pattern = self._shape(scenario, demonstration, condition,
                                                        solver, pattern, free_slip)
        intervals = shape.intervals
        nlp = self._nlp(shape, params)
        seed = _goal_blended(reference, scenario, settings) \
            if condition.seed == Seed.HUMAN else _straight_seed(scenario)
        forces = _seed_forces(seed, params, pattern)
        rollout = settings.problem.seed_box_rollout
        if condition.seed == Seed.HUMAN and condition.modes == Modes.FIXED \
                and rollout != 'off' and box_defect(seed, forces, pattern, nlp.model) \
                > settings.problem.seed_box_rollout_defect:
            seed, forces = self._rolled(seed, pattern, nlp, scenario, rollout)
        guess = nlp.initial_guess(seed.box_pose, seed.pusher_xy, seed.pusher_velocity,
                                  forces)
        relaxations = self._relaxations(nlp, condition)
        solvers, first_calls = nlp.problem.solvers_built, nlp.problem.first_calls
        solution = nlp.solve(scenario, guess, relaxations=relaxations,
                             reference=reference if condition.regularise else None,
                             warm=condition.seed == Seed.HUMAN, time_limit_s=time_limit_s)
        self.builds += nlp.problem.solvers_built - solvers
        self.first_solves += nlp.problem.first_calls - first_calls
        face, mode, forces = nlp.treatment.contacts(solution.box_pose, solution.pusher_xy,
                                                    solution.pusher_velocity,
                                                    solution.forces, params)
        if not all(np.all(np.isfinite(values)) for values in (
                solution.pusher_xy, solution.box_pose, solution.pusher_velocity, forces)):
            raise SolveError(f'the solver returned non-finite values '
                             f'({solution.stats.status})', solution.stats)
        trajectory = PushTrajectory.from_intervals(
            times=np.linspace(0.0, scenario.horizon.duration, intervals + 1),
            pusher_xy=solution.pusher_xy, box_pose=solution.box_pose,
            pusher_velocity=solution.pusher_velocity, face=face, mode=mode, forces=forces)
        report = check_plan(scenario, params, trajectory, settings.check)
        failure = None
        if time_limit_s and (solution.stats.status in TIME_LIMIT_STATUSES or (
                not solution.stats.converged and solution.stats.solve_time_s >= time_limit_s)):
            failure = 'time_limit'
        elif not solution.stats.converged:
            failure = f'solver did not converge: {solution.stats.status}'
        elif not report.passed:
            failure = report.failure
        return PushPlan(condition=condition.name, success=failure is None,
                        failure_reason=failure, stats=solution.stats, trajectory=trajectory,
                        check=report, iterations_per_step=solution.iterations_per_step,
                        knots=intervals)

    def _rolled(self, seed, pattern, nlp, scenario, rollout):
        """(seed, forces) of fixed modes with the box rolled out by the NLP's model
        (rollout.py; ``plan`` calls it when the human seed breaks a box dynamics row by
        more than ``problem.seed_box_rollout_defect``); with 'rolled_blended' the rolled
        box's goal miss is then spread over the motion as the human seed's is
        (``_goal_blended``); 'rolled_anchored' also starts every later contact from the
        human's box."""
        key = nlp.model.params
        if key not in self._rollout_solvers:
            self._rollout_solvers[key] = interval_solver(nlp.model)
        rolled = rolled_seed(seed, pattern, nlp.model, self.settings.problem.contact_gap,
                             scenario.pusher.start, self._rollout_solvers[key],
                             anchored=rollout == 'rolled_anchored')
        seed = rolled.seed
        if rollout in ('rolled_blended', 'rolled_anchored'):
            seed = _goal_blended(seed, scenario, self.settings)
        return seed, rolled.forces

    def prepare(self, scenario, demonstration, condition, solver: str | None = None, *,
                pattern: Pattern | None = None, free_slip: bool = False,
                time_limit_s: float | None = None) -> int:
        """Build the problem shape and the solvers that ``plan`` with these arguments
        would use, without solving; return how many had to be built (0: all were)."""
        if time_limit_s is None:
            time_limit_s = self.settings.time_limits.for_condition(condition)
        shape, params, _, _ = self._shape(scenario, demonstration, condition, solver,
                                          pattern, free_slip)
        builds = self.builds
        nlp = self._nlp(shape, params)
        solvers = nlp.problem.solvers_built
        nlp.prepare(self._relaxations(nlp, condition), warm=condition.seed == Seed.HUMAN,
                    time_limit_s=time_limit_s)
        self.builds += nlp.problem.solvers_built - solvers
        return self.builds - builds

    def human_reference(self, scenario, demonstration) -> HumanReference:
        """``demonstration`` (a ``PushTrajectory``) as ``plan`` reads it for ``scenario``:
        at the knots (``_reference``) and its z_H (``_mode_pattern``, read on first use).
        ``plan`` and ``prepare`` take the result in place of the demonstration."""
        params = PushParams.from_scenario(scenario, self.settings.check.contact_gap_tol)
        return HumanReference(_reference(demonstration, scenario, self.settings), scenario,
                              params)

    def _relaxations(self, nlp, condition):
        """The homotopy's relaxations of a plan (one step for exact treatments)."""
        if not nlp.treatment.uses_relaxation:
            return (0.0,)
        homotopy = self.settings.homotopy
        return homotopy.warm_relaxations if condition.seed == Seed.HUMAN \
            else homotopy.cold_relaxations

    def _shape(self, scenario, demonstration, condition, solver, pattern, free_slip):
        """(NlpShape, PushParams, resampled reference or None, pattern) of a plan."""
        settings = self.settings
        solver = solver_name(condition, solver, settings)
        if (pattern is not None or free_slip) and condition.modes != Modes.FIXED:
            raise InputError(f'a mode pattern or free slip needs fixed modes; condition '
                             f'{condition.name} has modes={condition.modes.value}')
        uses_human = (condition.seed == Seed.HUMAN or condition.regularise
                      or (condition.modes == Modes.FIXED and pattern is None))
        if uses_human and demonstration is None:
            raise InputError(f'condition {condition.name} needs a demonstration (operator '
                             'session or demonstration file)')
        params = PushParams.from_scenario(scenario, settings.check.contact_gap_tol)
        intervals = scenario.horizon.intervals
        human = demonstration
        if demonstration is not None and not isinstance(demonstration, HumanReference):
            human = self.human_reference(scenario, demonstration)
        if human is not None and len(human.trajectory.times) != scenario.horizon.knots:
            raise InputError(f'the human reference has {len(human.trajectory.times)} '
                             f'knots, the scenario {scenario.horizon.knots}')
        reference = None if human is None else human.trajectory
        if condition.modes == Modes.FIXED:
            pattern = _checked_pattern(pattern, intervals) if pattern is not None \
                else human.pattern
        contacts = _contact_choice(condition.modes, pattern, free_slip)
        # the nearest circles per knot are chosen on the seed: a human seed lies near the
        # solution, a straight line (C1) may run through the walls, so it gets every circle
        slots = _slots(len(scenario.obstacles))
        if condition.seed == Seed.HUMAN:
            slots = min(slots, settings.problem.wall_slots)
        shape = NlpShape(intervals=intervals, slots=slots, contacts=contacts,
                         regularise=condition.regularise, solver=solver)
        return shape, params, reference, pattern

    def _nlp(self, shape, params):
        key = (shape, params)
        if key not in self._built:
            if len(self._built) >= _KEPT_SHAPES:
                self._built.pop(next(iter(self._built)))
            model = PushModel(params, self.settings.problem.superellipse_exponent)
            self._built[key] = PushNlp(shape, model, self.settings)
            self.builds += 1
        return self._built[key]


def plan_push(scenario, demonstration, condition, solver: str | None = None,
              settings: PushSettings | None = None,
              time_limit_s: float | None = None) -> 'PushPlan':
    """``PushPlanner(settings).plan(...)`` with a planner of its own (nothing is kept
    between calls: use a ``PushPlanner`` to solve one shape many times)."""
    return PushPlanner(settings).plan(scenario, demonstration, condition, solver,
                                      time_limit_s=time_limit_s)


def solver_name(condition, solver, settings) -> str:
    """The CasADi plugin that solves ``condition``; ``InputError`` if ``solver`` cannot."""
    if condition.modes == Modes.BINARY:
        if solver not in (None, 'bonmin'):
            raise InputError(f'binary modes (C5) are solved by bonmin, not {solver}')
        return 'bonmin'
    solver = solver or settings.solver.default_solver
    if solver not in SOLVERS:
        raise InputError(f'continuous pushing NLPs are solved by {" or ".join(SOLVERS)}, '
                         f'not {solver}')
    return solver


def _contact_choice(modes, pattern, free_slip):
    if modes == Modes.FIXED:
        return ContactChoice('faces' if free_slip else 'fixed', pattern)
    return ContactChoice(modes.value)


def _checked_pattern(pattern, intervals):
    """A caller's pattern as (face, ContactMode) per interval, or a one-line error."""
    pattern = tuple(pattern)
    if len(pattern) != intervals:
        raise InputError(f'a mode pattern needs one (face, mode) per interval: {intervals}, '
                         f'got {len(pattern)}')
    checked = []
    for k, entry in enumerate(pattern):
        try:
            face, mode = int(entry[0]), ContactMode(int(entry[1]))
        except (TypeError, ValueError, IndexError):
            raise InputError(f'mode pattern interval {k}: expected (face, mode), '
                             f'got {entry!r}') from None
        if face not in (-1, 0, 1, 2, 3) or (face < 0) != (mode == ContactMode.NONE):
            raise InputError(f'mode pattern interval {k}: face {face} with mode '
                             f'{mode.label} (a face 0..3 needs stick or slide, -1 none)')
        previous = checked[-1][0] if checked else -1
        if face >= 0 and previous >= 0 and face != previous:
            raise InputError(f'mode pattern interval {k}: face {previous} to face {face} '
                             'needs a free interval between them')
        checked.append((face, mode))
    return tuple(checked)


def _slots(count):
    return max(_SLOT_STEP, int(math.ceil(count / _SLOT_STEP)) * _SLOT_STEP)


def _reference(demonstration, scenario, settings):
    """The demonstration at the knots, its time scaled onto the scenario's horizon.

    With ``settings.problem.seed_speed_retime`` a demonstration whose uniform time
    scaling would take the pusher over ``seed_speed_fraction`` of
    ``scenario.pusher.max_speed`` is retimed instead (``speed_retimed``), so that the
    knots, the contact modes z_H read from them, the regulariser's reference and the seed
    are all on the retimed clock. The fraction leaves room for the goal blend, which adds
    its own speed (``_goal_blended``). Otherwise (or when the uniform scaling keeps
    within it) every sample's time is scaled by the same factor.
    """
    duration = scenario.horizon.duration
    if settings.problem.seed_speed_retime:
        limit = settings.problem.seed_speed_fraction * scenario.pusher.max_speed
        retimed = speed_retimed(demonstration, duration, limit)
        if retimed is not None:
            return retimed.resampled(scenario.horizon.knots)
    return demonstration.resampled(scenario.horizon.knots, duration=duration)


def speed_retimed(demonstration, duration, max_speed) -> PushTrajectory | None:
    """``demonstration`` on new times from 0 to ``duration`` that keep its pusher within
    ``max_speed``, or None when scaling every time by one factor already does.

    Each sample interval gets ``max(alpha * dt_i, length_i / max_speed)``: a step of the
    pusher that would be too fast (a snap onto a face, a demonstration longer than the
    horizon) is given the time it needs at the limit, and the slow parts (pauses) are
    shortened by one factor ``alpha`` to pay for it. When the path is longer than
    ``max_speed * duration`` no timing keeps within the limit: the time then goes by arc
    length (the same speed everywhere, a little over the limit; pauses keep a thousandth
    of their time, so that the times stay strictly increasing). A piecewise-linear path
    sampled at any times then covers at most ``max_speed * dt`` in ``dt``.
    """
    steps = np.diff(demonstration.times)
    lengths = np.linalg.norm(np.diff(demonstration.pusher_xy, axis=0), axis=1)
    needed = lengths / max_speed
    uniform = duration / float(demonstration.times[-1] - demonstration.times[0])
    if np.all(needed <= uniform * steps):
        return None
    low, high = 0.0, uniform
    if needed.sum() >= duration:
        low = high = 1e-3 * uniform
    else:
        for _ in range(60):
            alpha = 0.5 * (low + high)
            if np.maximum(alpha * steps, needed).sum() > duration:
                high = alpha
            else:
                low = alpha
    intervals = np.maximum(low * steps, needed)
    intervals *= duration / intervals.sum()
    times = np.concatenate([[0.0], np.cumsum(intervals)])
    times[-1] = duration
    return replace(demonstration, times=times)


def _mode_pattern(reference, scenario, params):
    """z_H per interval: (face, mode); a face change needs a free interval in between,
    and a contact cannot begin at the start unless the pusher starts on that face."""
    pattern = [(int(face), ContactMode(mode)) for face, mode in
               zip(reference.face[:-1], reference.mode[:-1], strict=True)]
    gaps, _ = face_gaps(np.array(scenario.box.start), np.array(scenario.pusher.start), params)
    for k, (face, _) in enumerate(pattern):
        previous = pattern[k - 1][0] if k > 0 else NO_FACE
        starts_here = face != NO_FACE and face != previous
        if starts_here and previous != NO_FACE:
            pattern[k] = (NO_FACE, ContactMode.NONE)
        elif starts_here and k == 0 and abs(gaps[face]) > params.contact_tolerance:
            pattern[k] = (NO_FACE, ContactMode.NONE)
    return tuple(pattern)


def _goal_blended(reference, scenario, settings):
    """The human seed with its final miss of the goal box spread over the whole motion.

    The demonstration seldom ends inside the goal box; clipping only its last knot into
    the box would leave one large dynamics defect. Moving knot k by k/K of the miss
    keeps every defect small. With ``settings.problem.rigid_goal_blend`` the move is
    rigid: the pusher goes with the box, turned about the box's centre by the same
    fraction of the yaw miss, so that it keeps its place on the box's faces (shifted by
    the position miss only, a pusher in contact leaves its face by about ``depth * yaw``
    as the box turns: tens of millimetres on a keyboard demonstration that ends 1 rad
    off; docs/repair.md). With no yaw miss both are the same, bit for bit.
    """
    fraction = settings.problem.goal_fraction
    goal = np.array(scenario.goal.pose)
    reach = fraction * np.array([scenario.goal.position_tolerance / np.sqrt(2.0)] * 2
                                + [scenario.goal.yaw_tolerance])
    final = reference.box_pose[-1]
    miss = np.clip(final, goal - reach, goal + reach) - final
    ramp = np.linspace(0.0, 1.0, len(reference.times))
    box = reference.box_pose + ramp[:, None] * miss
    # the pusher about the box centre, turned by ramp * yaw miss; the change of its offset
    # is exactly zero where the turn is zero (then this is the plain shift, bit for bit)
    offset = reference.pusher_xy - reference.box_pose[:, :2]
    turn = ramp * miss[2] if settings.problem.rigid_goal_blend else np.zeros_like(ramp)
    cos, sin = np.cos(turn), np.sin(turn)
    turned = np.column_stack([cos * offset[:, 0] - sin * offset[:, 1],
                              sin * offset[:, 0] + cos * offset[:, 1]])
    pusher = np.clip(reference.pusher_xy + ramp[:, None] * miss[:2] + (turned - offset),
                     scenario.workspace.lower, scenario.workspace.upper)
    velocity = np.zeros_like(reference.pusher_velocity)
    velocity[:-1] = np.diff(pusher, axis=0) / np.diff(reference.times)[:, None]
    return replace(reference, pusher_xy=pusher, box_pose=box, pusher_velocity=velocity)


def _straight_seed(scenario):
    """Box on the straight line from start to goal; the pusher translates with it."""
    knots = scenario.horizon.knots
    fractions = np.linspace(0.0, 1.0, knots)[:, None]
    start, goal = np.array(scenario.box.start), np.array(scenario.goal.pose)
    box = start + fractions * (goal - start)
    pusher = np.array(scenario.pusher.start) + box[:, :2] - start[:2]
    pusher = np.clip(pusher, scenario.workspace.lower, scenario.workspace.upper)
    dt = scenario.horizon.dt
    velocity = np.zeros((knots, 2))
    velocity[:-1] = np.diff(pusher, axis=0) / dt
    return PushTrajectory(times=np.linspace(0.0, scenario.horizon.duration, knots),
                          pusher_xy=pusher, box_pose=box, pusher_velocity=velocity,
                          face=np.full(knots, NO_FACE, dtype=int),
                          mode=np.full(knots, ContactMode.NONE, dtype=int))


def _seed_forces(seed, params, pattern):
    """Forces (K, 4, 2) of the seed: what the model gives on the seed's contact faces."""
    intervals = len(seed.times) - 1
    forces = np.zeros((intervals, 4, 2))
    for k in range(intervals):
        face = int(seed.face[k]) if pattern is None else pattern[k][0]
        if face == NO_FACE:
            continue
        _, coordinates = face_gaps(seed.box_pose[k], seed.pusher_xy[k], params)
        velocity_box = rotation(seed.box_pose[k, 2]).T @ seed.pusher_velocity[k]
        force, _ = contact_force(face, np.clip(coordinates[face],
                                               -params.face_half_width(face),
                                               params.face_half_width(face)),
                                 velocity_box, params)
        if force is not None:
            forces[k, face] = force
    return forces
