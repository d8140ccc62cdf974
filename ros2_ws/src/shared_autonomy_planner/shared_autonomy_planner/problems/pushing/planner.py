"""``plan_push``: one push under one condition (seed, regulariser, modes), checked."""

from dataclasses import dataclass, replace
import math

import numpy as np

from shared_autonomy_planner.conditions import Modes, Seed
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.demonstration import (
    Demonstration,
    MODE_NONE,
    MODE_SLIDE_NEG,
    MODE_SLIDE_POS,
    MODE_STICK,
)
from shared_autonomy_planner.problems.pushing.check import check_plan
from shared_autonomy_planner.problems.pushing.model import PushModel
from shared_autonomy_planner.problems.pushing.nlp import MODE_FREE_SLIP, NlpShape, PushNlp
from shared_autonomy_planner.problems.pushing.physics import (
    body_twist,
    contact_force,
    face_gaps,
    PushParams,
    rotation,
    slip_velocity,
    to_box_frame_vector,
)
from shared_autonomy_planner.problems.pushing.settings import PushSettings

_SLOT_STEP = 8          # wall-circle capacity of a built shape: multiples of this
_FORCE_FLOOR = 1e-3     # model units (m/s): smaller normal forces count as no contact
_SLIP_FLOOR = 1e-4      # m/s: smaller slip counts as sticking

_NLP_CACHE = {}


@dataclass(frozen=True)
class PushPlan:
    condition: str
    success: bool               # the solver converged AND the independent check passed
    failure_reason: str | None
    stats: object               # solvers.stats.SolverStats
    times: np.ndarray           # (K+1,) s
    pusher_xy: np.ndarray       # (K+1, 2) m
    box_pose: np.ndarray        # (K+1, 3) m, rad
    pusher_velocity: np.ndarray    # (K+1, 2) m/s over the interval from each knot (last 0)
    mode: np.ndarray            # (K+1,) 0 none, 1 stick, 2 slide_pos, 3 slide_neg (last 0)
    face: np.ndarray            # (K+1,) -1..3 (last -1)
    forces: np.ndarray          # (K+1, 2) (f_n, f_t) on the active face, model units
    check: object               # check.CheckReport
    iterations_per_step: tuple  # IPOPT iterations of each homotopy step
    knots: int                  # intervals K

    @property
    def dt(self):
        return float(self.times[1] - self.times[0])

    def demonstration(self):
        """The plan as a Demonstration (the format of /planner/plan's virtual joints)."""
        return Demonstration(times=self.times, pusher_xy=self.pusher_xy,
                             box_pose=self.box_pose, pusher_velocity=self.pusher_velocity,
                             in_contact=self.face >= 0, face=self.face, mode=self.mode)


def plan_push(scenario, demonstration, condition, solver=None, settings=None,
              pattern=None):
    """Plan the push of ``scenario`` under ``condition`` (conditions.Condition).

    ``demonstration`` (heuristics.Demonstration, or None for conditions that use no human
    input) is resampled to the scenario's knots over the scenario's duration.
    ``pattern`` (fixed modes only; repair.py builds it) overrides the (face, mode) per
    interval that the demonstration gives; a mode ``nlp.MODE_FREE_SLIP`` keeps the face
    and leaves stick or slide to the solver (solved through the warm homotopy).
    """
    settings = settings or PushSettings()
    solver = _solver_name(condition, solver, settings)
    uses_human = (condition.seed == Seed.HUMAN or condition.regularise
                  or condition.modes == Modes.FIXED)
    if uses_human and demonstration is None:
        raise InputError(f'condition {condition.name} needs a demonstration (operator '
                         'session or demonstration file)')
    params = PushParams.from_scenario(scenario, settings.check.contact_gap_tol)
    knots = scenario.horizon.knots
    reference = _reference(demonstration, scenario) if demonstration is not None else None
    if pattern is not None:
        if condition.modes != Modes.FIXED or len(pattern) != knots:
            raise InputError(f'a mode pattern needs fixed modes and {knots} intervals')
        pattern = tuple((int(face), int(mode)) for face, mode in pattern)
    elif condition.modes == Modes.FIXED:
        pattern = _mode_pattern(reference, scenario, params)
    # the nearest circles per knot are chosen on the seed: a human seed lies near the
    # solution, a straight line (C1) may run through the walls, so it gets every circle
    slots = _slots(len(scenario.obstacles))
    if condition.seed == Seed.HUMAN:
        slots = min(slots, settings.problem.wall_slots)
    shape = NlpShape(knots=knots, slots=slots,
                     modes=condition.modes.value, regularise=condition.regularise,
                     pattern=pattern, solver=solver)
    nlp = _nlp(shape, params, settings)
    seed = _goal_blended(reference, scenario, settings) if condition.seed == Seed.HUMAN \
        else _straight_seed(scenario)
    guess = nlp.initial_guess(seed.box_pose, seed.pusher_xy, seed.pusher_velocity,
                              _seed_forces(seed, params, pattern))
    relaxations = (0.0,)
    if pattern is not None and any(mode == MODE_FREE_SLIP for _, mode in pattern):
        relaxations = settings.homotopy.warm_relaxations
    if condition.modes == Modes.FREE:
        relaxations = settings.homotopy.warm_relaxations if condition.seed == Seed.HUMAN \
            else settings.homotopy.cold_relaxations
    solution = nlp.solve(scenario, guess, relaxations=relaxations,
                         reference=reference if condition.regularise else None,
                         warm=condition.seed == Seed.HUMAN)
    face, mode, forces = _contact_of(solution, pattern, params, scenario)
    times = np.linspace(0.0, scenario.horizon.duration, knots + 1)
    velocity = np.vstack([solution.pusher_velocity, np.zeros((1, 2))])
    plan = PushPlan(
        condition=condition.name, success=False, failure_reason=None, stats=solution.stats,
        times=times, pusher_xy=solution.pusher_xy, box_pose=solution.box_pose,
        pusher_velocity=velocity, mode=np.append(mode, MODE_NONE),
        face=np.append(face, -1), forces=np.vstack([forces, np.zeros((1, 2))]),
        check=None, iterations_per_step=solution.iterations_per_step, knots=knots)
    report = check_plan(scenario, params, _CheckView(plan), settings.check)
    failure = None
    if not solution.stats.converged:
        failure = f'solver did not converge: {solution.stats.status}'
    elif not report.passed:
        failure = report.failure
    return replace(plan, success=failure is None, failure_reason=failure, check=report)


@dataclass(frozen=True)
class _CheckView:
    """The arrays of a plan as check_plan reads them: per interval, not per knot."""

    plan: PushPlan

    @property
    def box_pose(self):
        return self.plan.box_pose

    @property
    def pusher_xy(self):
        return self.plan.pusher_xy

    @property
    def pusher_velocity(self):
        return self.plan.pusher_velocity[:-1]

    @property
    def face(self):
        return self.plan.face[:-1]

    @property
    def forces(self):
        return self.plan.forces[:-1]


def _solver_name(condition, solver, settings):
    if condition.modes == Modes.BINARY:
        if solver not in (None, 'bonmin'):
            raise InputError(f'binary modes (C5) are solved by bonmin, not {solver}')
        return 'bonmin'
    solver = solver or settings.solver.default_solver
    if solver != 'ipopt':
        raise InputError(f'continuous pushing NLPs are solved by ipopt, not {solver}')
    return solver


def _slots(count):
    return max(_SLOT_STEP, int(math.ceil(count / _SLOT_STEP)) * _SLOT_STEP)


def _nlp(shape, params, settings):
    key = (shape, params, settings)
    if key not in _NLP_CACHE:
        if len(_NLP_CACHE) > 16:
            _NLP_CACHE.clear()
        model = PushModel(params, settings.problem.superellipse_exponent)
        _NLP_CACHE[key] = PushNlp(shape, model, settings)
    return _NLP_CACHE[key]


def _reference(demonstration, scenario):
    """The demonstration at the knots, its time scaled onto the scenario's horizon."""
    knots = scenario.horizon.knots
    resampled = demonstration.resampled(knots + 1)
    times = np.linspace(0.0, scenario.horizon.duration, knots + 1)
    velocity = np.zeros((knots + 1, 2))
    velocity[:-1] = np.diff(resampled.pusher_xy, axis=0) / np.diff(times)[:, None]
    return Demonstration(times=times, pusher_xy=resampled.pusher_xy,
                         box_pose=resampled.box_pose, pusher_velocity=velocity,
                         in_contact=resampled.in_contact, face=resampled.face,
                         mode=resampled.mode)


def _mode_pattern(reference, scenario, params):
    """z_H per interval: (face, mode); a face change needs a free interval in between,
    and a contact cannot begin at the start unless the pusher starts on that face."""
    pattern = [(int(face), int(mode)) for face, mode in
               zip(reference.face[:-1], reference.mode[:-1], strict=True)]
    gaps, _ = face_gaps(np.array(scenario.box.start), np.array(scenario.pusher.start), params)
    for k, (face, _) in enumerate(pattern):
        previous = pattern[k - 1][0] if k > 0 else -1
        starts_here = face >= 0 and face != previous
        if starts_here and previous >= 0:
            pattern[k] = (-1, MODE_NONE)
        elif starts_here and k == 0 and abs(gaps[face]) > params.contact_tolerance:
            pattern[k] = (-1, MODE_NONE)
    return tuple(pattern)


def _goal_blended(reference, scenario, settings):
    """The human seed with its final miss of the goal box spread over the whole motion.

    The demonstration seldom ends inside the goal box; clipping only its last knot into
    the box would leave one large dynamics defect. Shifting knot k by k/K of the miss
    (box and pusher together) keeps every defect small.
    """
    fraction = settings.problem.goal_fraction
    goal = np.array(scenario.goal.pose)
    reach = fraction * np.array([scenario.goal.position_tolerance / np.sqrt(2.0)] * 2
                                + [scenario.goal.yaw_tolerance])
    final = reference.box_pose[-1]
    miss = np.clip(final, goal - reach, goal + reach) - final
    ramp = np.linspace(0.0, 1.0, len(reference.times))[:, None]
    box = reference.box_pose + ramp * miss
    pusher = np.clip(reference.pusher_xy + ramp * miss[:2], scenario.workspace.lower,
                     scenario.workspace.upper)
    velocity = np.zeros_like(reference.pusher_velocity)
    velocity[:-1] = np.diff(pusher, axis=0) / np.diff(reference.times)[:, None]
    return Demonstration(times=reference.times, pusher_xy=pusher, box_pose=box,
                         pusher_velocity=velocity, in_contact=reference.in_contact,
                         face=reference.face, mode=reference.mode)


def _straight_seed(scenario):
    """Box on the straight line from start to goal; the pusher translates with it."""
    knots = scenario.horizon.knots
    fractions = np.linspace(0.0, 1.0, knots + 1)[:, None]
    start, goal = np.array(scenario.box.start), np.array(scenario.goal.pose)
    box = start + fractions * (goal - start)
    pusher = np.array(scenario.pusher.start) + box[:, :2] - start[:2]
    pusher = np.clip(pusher, scenario.workspace.lower, scenario.workspace.upper)
    dt = scenario.horizon.duration / knots
    velocity = np.zeros((knots + 1, 2))
    velocity[:-1] = np.diff(pusher, axis=0) / dt
    face = -np.ones(knots + 1, dtype=int)
    return Demonstration(times=np.linspace(0.0, scenario.horizon.duration, knots + 1),
                         pusher_xy=pusher, box_pose=box, pusher_velocity=velocity,
                         in_contact=face >= 0, face=face, mode=np.zeros(knots + 1, dtype=int))


def _seed_forces(seed, params, pattern):
    """Forces (K, 4, 2) of the seed: what the model gives on the seed's contact faces."""
    knots = len(seed.times) - 1
    forces = np.zeros((knots, 4, 2))
    for k in range(knots):
        face = int(seed.face[k]) if pattern is None else pattern[k][0]
        if face < 0:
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


def _contact_of(solution, pattern, params, scenario):
    """Face, mode and active force per interval of a solution."""
    knots = len(solution.pusher_velocity)
    face = -np.ones(knots, dtype=int)
    mode = np.zeros(knots, dtype=int)
    forces = np.zeros((knots, 2))
    for k in range(knots):
        if pattern is not None:
            face[k], mode[k] = pattern[k]
            if face[k] >= 0:
                forces[k] = solution.forces[k, face[k]]
            if mode[k] == MODE_FREE_SLIP:   # the solver chose: read it off the motion
                mode[k] = _slip_mode(solution, k, face[k], params)
            continue
        normal = solution.forces[k, :, 0]
        best = int(np.argmax(normal))
        if normal[best] <= _FORCE_FLOOR:
            continue
        face[k] = best
        forces[k] = solution.forces[k, best]
        mode[k] = _slip_mode(solution, k, best, params)
    return face, mode, forces


def _slip_mode(solution, k, face, params):
    """Stick or slide of a planned contact interval from the planned motion (evaluated at
    the interval's midpoint, as the transcription does)."""
    box = 0.5 * (solution.box_pose[k] + solution.box_pose[k + 1])
    pusher = 0.5 * (solution.pusher_xy[k] + solution.pusher_xy[k + 1])
    _, coordinates = face_gaps(box, pusher, params)
    twist = body_twist(face, coordinates[face], solution.forces[k, face], params)
    velocity_box = to_box_frame_vector(box[2], solution.pusher_velocity[k])
    slip = slip_velocity(face, coordinates[face], velocity_box, twist, params)
    if slip > _SLIP_FLOOR:
        return MODE_SLIDE_POS
    if slip < -_SLIP_FLOOR:
        return MODE_SLIDE_NEG
    return MODE_STICK
