"""C4 that survives an imperfect demonstration: a ladder of small changes to z_H.

The paper's C4 fixes the contact modes the human demonstrated, z_H (a face and stick or
slide per interval). A person's z_H is rough: a brush against a face, a slide where they
meant to stick, a contact a little early or late, a push that stops short. When the plan
with z_H as demonstrated is infeasible or fails the check, ``plan_with_repair`` tries, in
this order, and keeps the first plan that converges and passes the check:

1. ``contacts shifted`` (shrunk): every contact starts a few knots later and ends a few
   knots earlier, stick/slide free (``RepairSettings.shrink_first``; false puts it back
   after step 2 with the other shifts).
2. ``stick/slide free``: every contact keeps its face and its knots; stick or slide
   within it is left to the solver. Then ``contacts shifted`` (moved): every contact
   starts earlier, then later, each with stick/slide free.
3. ``short contacts merged or dropped``: a contact shorter than ``short_knots`` joins the
   next contact on the same face when the gap is short, and is dropped otherwise; gaps of
   at most ``short_knots`` between two contacts on one face (a slip) are closed.
4. ``final push added``: when the demonstration stops short of the goal, the last
   contact goes on to the end of the horizon (after the cleaning of step 3).
5. ``free moves re-planned``: between contacts on different faces, the free move gets
   the knots the pusher needs to go round the box at its speed limit, taken from the
   contacts either side (after the cleaning of step 3).
6. ``C2 from the demonstration``: the human seed with contact modes free.

Each step says what it changed. Steps 1 to 5 need a contact: a demonstration that never
touches the box goes to step 6 at once. Steps 1 to 5 plan with ``PushPlanner.plan``'s
``pattern`` (the changed z_H) and ``free_slip=True`` (the pattern's faces fixed, stick or
slide free within the friction cone); one ``PushPlanner`` solves every step, so a shape
built once is reused, and the demonstration is read for planning once
(``PushPlanner.human_reference``: its knots and z_H) for every attempt.
"""

from dataclasses import dataclass, field
import math
import time

import numpy as np

from shared_autonomy_planner.conditions import condition_from_name, Modes
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.planner import PushPlanner
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distance
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE

FACE_NAMES = ('+x', '+y', '-x', '-y')
STEPS = ('stick/slide free', 'contacts shifted', 'short contacts merged or dropped',
         'final push added', 'free moves re-planned', 'C2 from the demonstration')


@dataclass(frozen=True)
class RepairSettings:
    """How far the ladder may move z_H."""

    shift_knots: int = 2        # contacts start/end this many knots earlier or later
    short_knots: int = 3        # contacts (and same-face gaps) this short are cleaned
    travel_margin: float = 1.3  # free moves get this times the knots the path needs
    shrink_first: bool = True   # contacts shrunk at both ends tried before stick/slide free


@dataclass(frozen=True)
class RepairAttempt:
    """One step of the ladder: what it changed and how the solve went."""

    step: str
    changed: str
    success: bool
    failure_reason: str | None
    iterations: int
    solve_time_s: float

    def to_dict(self) -> dict:
        """The attempt as JSON-able values."""
        return {'step': self.step, 'changed': self.changed, 'success': self.success,
                'failure_reason': self.failure_reason, 'iterations': self.iterations,
                'solve_time_s': self.solve_time_s}


@dataclass(frozen=True)
class RepairResult:
    """The plan the ladder kept (or the last one tried) and how it got there."""

    plan: object                   # planner.PushPlan
    attempts: tuple                # RepairAttempt, in the order tried
    problems: tuple = field(default=())   # what is wrong with the demonstration

    @property
    def repaired_by(self) -> str | None:
        """The step whose plan was kept; None when z_H as demonstrated gave it."""
        for attempt in self.attempts:
            if attempt.success:
                return None if attempt.step == 'as demonstrated' else attempt.step
        return None

    @property
    def total_iterations(self) -> int:
        """IPOPT iterations of every attempt, the one kept included."""
        return sum(attempt.iterations for attempt in self.attempts)

    @property
    def total_solve_time_s(self) -> float:
        """Solve time of every attempt, s."""
        return sum(attempt.solve_time_s for attempt in self.attempts)

    def to_dict(self) -> dict | None:
        """The ``repair`` value of sa-plan's JSON: None when z_H needed no change."""
        if self.attempts and self.attempts[0].success and \
                self.attempts[0].step == 'as demonstrated':
            return None
        kept = next((a for a in self.attempts if a.success), None)
        return {'step': None if kept is None else kept.step,
                'changed': None if kept is None else kept.changed,
                'problems': list(self.problems),
                'attempts': [attempt.to_dict() for attempt in self.attempts],
                'total_iterations': self.total_iterations,
                'total_solve_time_s': self.total_solve_time_s}

    def summary(self) -> str:
        """One line: which step gave the plan and what it changed, or what was tried."""
        kept = next((a for a in self.attempts if a.success), None)
        problems = '; '.join(self.problems)
        if kept is not None and kept.step == 'as demonstrated':
            return 'z_H as demonstrated' + (f' ({problems})' if problems else '')
        if kept is not None:
            return f'{kept.step}: {kept.changed}' + (f' ({problems})' if problems else '')
        tried = ', '.join(a.step for a in self.attempts)
        return (f'{problems + "; " if problems else ""}no plan; tried {tried}')


def contacts_of(pattern) -> list[tuple[int, int, int]]:
    """Contacts of a pattern: (first interval, end interval exclusive, face)."""
    runs, start = [], None
    for k, (face, _) in enumerate(list(pattern) + [(NO_FACE, ContactMode.NONE)]):
        if start is not None and face != pattern[start][0]:
            runs.append((start, k, pattern[start][0]))
            start = None
        if start is None and face >= 0 and k < len(pattern):
            start = k
    return runs


def pattern_of(contacts, intervals, mode=ContactMode.STICK, modes=None) -> tuple:
    """A pattern of ``intervals`` (face, ContactMode) with these contacts (``modes`` per
    interval kept where given, else ``mode``); a face change gets a free interval in
    between. Under ``free_slip`` only the faces count: the ladder's label is STICK."""
    knots = intervals
    pattern = [(NO_FACE, ContactMode.NONE)] * knots
    previous_end, previous_face = None, None
    for start, end, face in sorted(contacts):
        start, end = max(0, start), min(knots, end)
        if previous_end is not None and start <= previous_end and face != previous_face:
            start = previous_end + 1
        for k in range(start, end):
            pattern[k] = (face, modes[k][1] if modes is not None and modes[k][0] == face
                          else mode)
        if end > start:
            previous_end, previous_face = end, face
    return tuple(pattern)


def describe(contacts) -> str:
    """Contacts as text: 'face +y knots 3-20, face -x knots 31-52'."""
    return ', '.join(f'face {FACE_NAMES[face]} knots {start}-{end}'
                     for start, end, face in contacts) or 'no contact'


def demonstration_problems(scenario, demonstration, pattern) -> tuple[str, ...]:
    """What is wrong with a demonstration, as short phrases (empty: nothing seen)."""
    problems = []
    runs = contacts_of(pattern)
    if not runs and not np.any(np.asarray(demonstration.face) >= 0):
        problems.append('the demonstration never touches the box')
    elif runs and sum(end - start for start, end, _ in runs) >= len(pattern) - 1:
        problems.append('the demonstration is in contact all the time (no free move)')
    final = np.asarray(demonstration.box_pose[-1])
    for circle in scenario.obstacles:
        overlap = circle.radius - box_circle_distance(final, scenario.box.half_size,
                                                      circle.center)
        if overlap > 0.0:
            problems.append(f'the demonstration ends with the box {1000 * overlap:.1f} mm '
                            'inside a wall')
            break
    miss = math.dist(final[:2], scenario.goal.pose[:2])
    if miss > scenario.goal.position_tolerance:
        problems.append(f'the demonstration stops {1000 * miss:.0f} mm from the goal')
    return tuple(problems)


def plan_with_repair(scenario, demonstration, solver=None, settings=None,
                     repair_settings=None, condition=None, *, planner=None,
                     time_limit_s=None) -> RepairResult:
    """C4 (or ``condition``, fixed modes) on ``demonstration``, then the ladder of the
    module docstring until a plan converges and passes the check. Returns every attempt;
    ``result.plan`` is the plan kept, or the last one tried when none passed.

    ``planner``: a ``PushPlanner`` to solve with (its built problems are reused; by
    default one of ``settings``); ``time_limit_s`` covers the whole ladder: each attempt
    gets what is left of it (as ``PushPlanner.plan`` takes a limit), and no attempt starts
    once it is used up."""
    if demonstration is None:
        raise InputError('repairing z_H needs a demonstration (operator session or '
                         'demonstration file)')
    planner = planner or PushPlanner(settings)
    settings = planner.settings
    repair_settings = repair_settings or RepairSettings()
    condition = condition or condition_from_name('C4')
    if condition.modes != Modes.FIXED:
        raise InputError(f'repair changes fixed contact modes; {condition.name} has '
                         f'{condition.modes.value} modes')
    knots = scenario.horizon.intervals
    human = planner.human_reference(scenario, demonstration)   # read once, for every attempt
    base = human.pattern
    problems = demonstration_problems(scenario, demonstration, base)
    attempts, last = [], None
    deadline = None if not time_limit_s else time.monotonic() + float(time_limit_s)

    def out_of_time():
        return deadline is not None and time.monotonic() >= deadline and bool(attempts)

    def attempt(step, changed, pattern=None, condition_=condition):
        nonlocal last
        left = None if deadline is None else max(deadline - time.monotonic(), 1e-3)
        plan = planner.plan(scenario, human, condition_, solver=solver,
                            pattern=pattern, free_slip=pattern is not None,
                            time_limit_s=left)
        last = plan
        attempts.append(RepairAttempt(step, changed, plan.success, plan.failure_reason,
                                      max(plan.stats.iterations, 0),
                                      float(plan.stats.solve_time_s)))
        return plan.success

    runs = contacts_of(base)
    if runs and attempt('as demonstrated', describe(runs)):
        return RepairResult(last, tuple(attempts), problems)
    reach = max(scenario.box.half_size) + scenario.pusher.radius
    if not scenario.workspace.contains(scenario.goal.pose[:2], margin=reach):
        # no change to z_H brings the box there: the pusher cannot get behind it
        problems += ('the goal lies beyond the pusher workspace: no change of z_H helps',)
        if not attempts:
            attempt('as demonstrated', describe(runs))
        return RepairResult(last, tuple(attempts), problems)
    tried = set()   # patterns planned with free slip (z_H as demonstrated is not one)
    for step, changed, pattern in _ladder(scenario, demonstration, base, runs, knots,
                                          repair_settings, settings):
        if pattern is None or pattern in tried:
            continue
        if out_of_time():
            return RepairResult(last, tuple(attempts), problems + (
                f'the time limit ({time_limit_s:g} s) ended the ladder before {step}',))
        tried.add(pattern)
        if attempt(step, changed, pattern):
            return RepairResult(last, tuple(attempts), problems)
    if out_of_time():
        return RepairResult(last, tuple(attempts), problems + (
            f'the time limit ({time_limit_s:g} s) ended the ladder before {STEPS[-1]}',))
    attempt(STEPS[-1], 'contact modes left free (human seed, no fixed z_H)', None,
            condition_from_name('C2'))
    return RepairResult(last, tuple(attempts), problems)


def _ladder(scenario, demonstration, base, runs, knots, repair, settings):
    """(step, what it changes, pattern) in the ladder's order; patterns built lazily."""
    if not runs:
        return
    shift = repair.shift_knots
    shifts = [
        (f'{shift} knots shorter at each end', [(s + shift, e - shift, f)
                                                for s, e, f in runs]),
        (f'{shift} knots earlier', [(s - shift, e - shift, f) for s, e, f in runs]),
        (f'{shift} knots later', [(s + shift, e + shift, f) for s, e, f in runs])]
    shifted = []
    for label, moved in shifts:
        moved = [(s, e, f) for s, e, f in moved if e - s >= 1]
        if moved:
            shifted.append((STEPS[1], f'contacts {label}: {describe(moved)}',
                            pattern_of(moved, knots)))
    if repair.shrink_first and shifted and shifts[0][0] in shifted[0][1]:
        # the shrunk contacts first: on the demonstrations measured (docs/repair.md) the
        # step that most often gave the plan where stick/slide free failed, at its cost
        yield shifted.pop(0)
    yield STEPS[0], f'stick/slide left free in {describe(runs)}', pattern_of(runs, knots)
    yield from shifted
    cleaned, notes = _cleaned(runs, repair.short_knots)
    if notes:
        yield STEPS[2], '; '.join(notes) + f' -> {describe(cleaned)}', \
            pattern_of(cleaned, knots)
    if not cleaned:
        return
    final = np.asarray(demonstration.box_pose[-1])
    short = math.dist(final[:2], scenario.goal.pose[:2]) > scenario.goal.position_tolerance
    if short and cleaned[-1][1] < knots:
        start, _, face = cleaned[-1]
        pushed = cleaned[:-1] + [(start, knots, face)]
        yield STEPS[3], (f'the last push on face {FACE_NAMES[face]} goes on to the end '
                         f'(knots {start}-{knots})'), pattern_of(pushed, knots)
    replanned, notes = _free_moves(cleaned, scenario, repair)
    if notes:
        yield STEPS[4], '; '.join(notes) + f' -> {describe(replanned)}', \
            pattern_of(replanned, knots)


def cleaned_pattern(base, repair_settings=None) -> tuple | None:
    """The pre-solve clean-up of z_H ``base``: same-face gaps of at most ``short_knots``
    closed and contacts shorter than that dropped (``_cleaned``). Returns ``(pattern with
    the demonstrated stick/slide kept, pattern for free slip, what changed)``, or None
    when the clean-up changes nothing or leaves no contact."""
    repair_settings = repair_settings or RepairSettings()
    runs = contacts_of(base)
    cleaned, notes = _cleaned(runs, repair_settings.short_knots)
    if not notes or not cleaned:
        return None
    knots = len(base)
    return (pattern_of(cleaned, knots, modes=base), pattern_of(cleaned, knots),
            '; '.join(notes) + f' -> {describe(cleaned)}')


def _cleaned(runs, short):
    """Same-face gaps of at most ``short`` knots closed; contacts shorter than ``short``
    dropped. Returns (contacts, notes)."""
    notes, merged = [], []
    for start, end, face in runs:
        if merged and merged[-1][2] == face and start - merged[-1][1] <= short:
            notes.append(f'gap of {start - merged[-1][1]} knots on face {FACE_NAMES[face]} '
                         f'closed at knot {merged[-1][1]}')
            merged[-1] = (merged[-1][0], end, face)
        else:
            merged.append((start, end, face))
    kept = []
    for start, end, face in merged:
        if end - start < short:
            notes.append(f'contact of {end - start} knots on face {FACE_NAMES[face]} at '
                         f'knot {start} dropped')
        else:
            kept.append((start, end, face))
    return kept, notes


def _free_moves(runs, scenario, repair):
    """Free moves between faces widened to the knots the pusher needs round the box."""
    dt = scenario.horizon.duration / scenario.horizon.intervals
    half = np.asarray(scenario.box.half_size) + scenario.pusher.radius
    step = scenario.pusher.max_speed * dt
    notes, result = [], [list(run) for run in runs]
    for index in range(len(result) - 1):
        before, after = result[index], result[index + 1]
        if before[2] == after[2]:
            continue
        # round the box from one face to the next: a quarter (neighbours) or a half
        quarter = 1 if (before[2] - after[2]) % 2 else 2
        distance = quarter * float(half.sum()) + 0.02
        needed = int(math.ceil(repair.travel_margin * distance / step))
        gap = after[0] - before[1]
        if gap >= needed:
            continue
        missing = needed - gap
        take_before = min(missing // 2 + missing % 2, before[1] - before[0] - 1)
        take_after = min(missing - take_before, after[1] - after[0] - 1)
        before[1] -= take_before
        after[0] += take_after
        notes.append(f'free move from face {FACE_NAMES[before[2]]} to '
                     f'{FACE_NAMES[after[2]]} widened from {gap} to '
                     f'{after[0] - before[1]} knots')
    return [tuple(run) for run in result], notes
