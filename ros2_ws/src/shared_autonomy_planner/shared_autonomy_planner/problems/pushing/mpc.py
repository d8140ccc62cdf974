"""The receding-horizon pushing problem: a short horizon from the measured box and pusher.

Built once, solved at the control rate. Knots ``j = 0..N`` hold the box pose ``q_j`` and
the pusher centre ``p_j`` (state ``x_j``, 5 numbers); intervals ``j = 0..N-1`` the
pusher velocity ``v_j`` and the contact force ``(f_n, g)`` (control, 4 numbers). The
model is the full plan's (model.PushModel, the face as an input): the body twist
``L J_c^T f`` on the interval's face, its slip, its gap and face coordinate. The box is
integrated by the explicit midpoint rule (second order, like the full plan's implicit
midpoint, but explicit so that ``x_{j+1} = F(x_j, u_j)`` and fatrop can take the stages).

The contact schedule is a parameter, not a shape: per interval the face (normal and depth)
and a contact flag ``c``, and the slide sign ``sigma`` (0 stick, +1 slide_pos, -1
slide_neg). The tangential force is ``f_t = sigma mu f_n + (1 - |sigma|) g``, so a slide
lies on its cone edge by construction; a stick's cone ``|f_t| <= mu f_n``, its zero slip,
the pusher on the face at both knots of a contact interval and the contact point within
the face are rows whose bounds the schedule sets at each solve (free rows get infinite
bounds). No row changes between equality and inequality, so one built problem (and one
fatrop structure) serves every schedule.

Cost: tracking of the reference (box, pusher, pusher velocity) at every knot, the least
force, and a terminal cost towards the goal. Rows everywhere: the speed limit, the pusher
inside the workspace (bounds), the pusher outside the box on free knots (the box's
outline a parameter: the model's, or the faces as the closed loop has found them,
docs/decisions/0048), pusher and box
clear of the ``slots`` nearest wall circles (the same circles at every knot of a
horizon; a measured box or pusher already inside a circle's margin may come no nearer
to it, docs/decisions/0031). Variables and rows are in stage order (x_0, u_0, x_1,
..., x_N; per stage the dynamics rows first): fatrop's manual structure; IPOPT solves
the same problem.

Solvers (``MpcSettings.solver``): ``rti`` runs real-time iterations: a few
SQP steps (``sqp_steps``) per cycle from the previous solution shifted by one step, each a
stage-wise QP (hpipm) with the Gauss-Newton Hessian of the least-squares cost (the
constraints' curvature left out: the costs are squares of linear terms, so that Hessian is
a constant), as acados' RTI does. A cycle is accepted when the iterate violates no row by
more than ``rti_violation`` and its cost is at most ``rti_cost_growth`` times the previous
cycle's or the lowest since the last cycle from the reference, whichever is lower (plus
``rti_cost_floor``): from a shifted seed the steps can settle on a poor local
point at a contact change (the pusher held beside the box while the reference pushes),
whose cost then grows cycle after cycle. An iterate that still violates a row takes more
steps (``sqp_steps`` at a time, from the iterate and its multipliers) up to
``rti_max_steps``: a cycle without a warm start (the first, after a failed cycle or a
re-plan) mostly needs 4-6 from the reference. A cycle whose cost grew is solved again by
the SQP steps from the reference (the grown one is kept when that costs no less). A cycle
still not accepted is solved by fatrop (from
the reference, which holds the way round the box, then from the shifted seed), then by
the fallback solver. ``fatrop``
(interior point, exact Hessian) and ``ipopt`` solve every horizon to convergence
(docs/decisions/0015, 0018).
"""

from dataclasses import dataclass, replace
import math
import time

import casadi as ca
import numpy as np

from shared_autonomy_planner.errors import InputError, SolveError
from shared_autonomy_planner.problems.pushing.model import no_nearer_lower_bounds, PushModel
from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distances
from shared_autonomy_planner.solvers.problem import ProblemBuilder, SolverChoice
from shared_autonomy_planner.trajectories import ContactMode

MPC_SOLVERS = ('rti', 'fatrop', 'ipopt')
_PARKED = np.array([-10.0, -10.0])   # m, where unused wall slots wait
_NX, _NU = 5, 4
_INACTIVE = 100.0                    # bound of an inactive row (m, m^2, m/s, model force)


@dataclass(frozen=True)
class MpcSettings:
    """The receding-horizon problem: horizon, weights, bands and solver."""

    intervals: int = 10               # N: intervals of the horizon (the reference's dt each)
    solver: str = 'fatrop'            # 'fatrop' (stage-wise), 'rti' (SQP steps) or 'ipopt'
    wall_slots: int = 8               # wall circles per horizon (the nearest ones)
    box_weight: float = 400.0         # on ||q_xy - q_ref||^2 per knot, 1/m^2
    yaw_weight: float = 10.0          # on (yaw - yaw_ref)^2 per knot, 1/rad^2
    pusher_weight: float = 40.0       # on ||p - p_ref||^2 per knot, 1/m^2
    velocity_weight: float = 1.0      # on ||v - v_ref||^2 per interval, s^2/m^2
    force_weight: float = 0.1         # on f_n^2 + g^2 per interval
    terminal_weight: float = 2000.0   # on the final knot's distance to its target, 1/m^2
    terminal_yaw_weight: float = 50.0  # the same for yaw, 1/rad^2
    contact_gap_min: float = 0.0      # m: a contact's pusher-face gap lies in [min, max],
    contact_gap_max: float = 0.00095  # inside the model's 1 mm band where pushing happens
    stick_slip: float = 1e-5          # m/s, |slip| of a sticking interval
    face_margin: float = 0.005        # m kept between the contact point and a face's end
    max_normal_force: float = 0.5     # bound on f_n, model units
    clearance_margin: float = 0.001   # m added to every wall radius
    fallback_solver: str = 'ipopt'    # solves a cycle the first solver failed; '' none
    tol: float = 1e-4                 # solver tolerance (docs/decisions/0015)
    max_iter: int = 60                # solver iterations; more: the cycle failed
    sqp_steps: int = 2                # rti: SQP steps of a cycle
    rti_max_steps: int = 6            # rti: steps of a cycle whose iterate violates a row
    rti_violation: float = 5e-4       # rti: largest row violation of an accepted cycle
    rti_cost_growth: float = 2.0      # rti: largest cost of an accepted cycle, times the
    rti_cost_floor: float = 0.05      # previous cycle's cost, plus this floor

    def __post_init__(self):
        if isinstance(self.intervals, bool) or not isinstance(self.intervals, int) or \
                not 2 <= self.intervals <= 60:
            raise InputError(f'mpc horizon intervals must be an integer in [2, 60], '
                             f'got {self.intervals!r}')
        if self.solver not in MPC_SOLVERS:
            raise InputError(f'mpc solver must be one of {", ".join(MPC_SOLVERS)}, '
                             f'got {self.solver!r}')
        if self.fallback_solver not in ('', *MPC_SOLVERS):
            raise InputError(f'mpc fallback_solver must be empty or one of '
                             f'{", ".join(MPC_SOLVERS)}, got {self.fallback_solver!r}')
        if self.wall_slots < 0 or self.max_iter < 1:
            raise InputError('mpc wall_slots must be >= 0 and max_iter >= 1')
        if isinstance(self.sqp_steps, bool) or not isinstance(self.sqp_steps, int) or \
                not 1 <= self.sqp_steps <= self.max_iter:
            raise InputError(f'mpc sqp_steps must be an integer in [1, max_iter], '
                             f'got {self.sqp_steps!r}')
        if isinstance(self.rti_max_steps, bool) or not isinstance(self.rti_max_steps, int) \
                or not self.sqp_steps <= self.rti_max_steps <= self.max_iter:
            raise InputError(f'mpc rti_max_steps must be an integer in [sqp_steps, max_iter], '
                             f'got {self.rti_max_steps!r}')
        if not (math.isfinite(self.rti_violation) and self.rti_violation > 0.0):
            raise InputError(f'mpc rti_violation must be positive, got {self.rti_violation!r}')
        if not (math.isfinite(self.rti_cost_growth) and self.rti_cost_growth >= 1.0
                and math.isfinite(self.rti_cost_floor) and self.rti_cost_floor >= 0.0):
            raise InputError('mpc rti_cost_growth must be >= 1 and rti_cost_floor >= 0')


@dataclass(frozen=True)
class Schedule:
    """The contact schedule of one horizon: per interval a face (-1 free) and a mode."""

    face: np.ndarray           # (N,) int, -1 or 0..3
    mode: np.ndarray           # (N,) int, 0 none, 1 stick, 2 slide_pos, 3 slide_neg


@dataclass(frozen=True)
class HorizonReference:
    """What a horizon tracks: reference states, velocities, schedule, goal, walls."""

    dt: float                  # s per interval
    box_pose: np.ndarray       # (N+1, 3)
    pusher_xy: np.ndarray      # (N+1, 2)
    pusher_velocity: np.ndarray    # (N, 2)
    schedule: Schedule
    goal: np.ndarray           # (3,)
    goal_share: float = 1.0    # terminal cost: 0 towards the last reference knot, 1 the goal
    outline: np.ndarray | None = None   # (4,): centre x, y and half sizes x, y (m, the box
    #                            frame) of the box the pusher keeps outside on free knots
    #                            (the faces as the loop has found them); None: the model's


@dataclass(frozen=True)
class MpcSolution:
    box_pose: np.ndarray       # (N+1, 3)
    pusher_xy: np.ndarray      # (N+1, 2)
    pusher_velocity: np.ndarray    # (N, 2)
    forces: np.ndarray         # (N, 2) (f_n, f_t), model units
    stats: object              # solvers.stats.SolverStats
    dt: float

    def shifted(self, steps) -> 'MpcSolution':
        """This solution ``steps`` intervals later (fractional; the end is held)."""
        knots = len(self.box_pose)
        at = np.clip(np.arange(knots) + steps, 0.0, knots - 1.0)
        index = np.arange(knots)
        box = np.column_stack([np.interp(at, index, self.box_pose[:, i]) for i in range(3)])
        pusher = np.column_stack([np.interp(at, index, self.pusher_xy[:, i])
                                  for i in range(2)])
        intervals = np.clip(np.floor(at[:-1]).astype(int), 0, knots - 2)
        return MpcSolution(box_pose=box, pusher_xy=pusher,
                           pusher_velocity=self.pusher_velocity[intervals],
                           forces=self.forces[intervals], stats=self.stats, dt=self.dt)


class _AttemptLadder:
    """The solver attempts of one horizon, in order, and what they gave.

    rti: the SQP steps from the seed, then (when the seed's cycle was not accepted) from
    the reference, then the full solve from the reference, then from the seed; the
    others: the solver from the seed, then from the reference (when there was a seed);
    then the fallback. It keeps the last solution, the feasible rti cycle rejected
    because its cost grew, the attempts tried and the time they took, and decides the
    outcome: which solution the horizon gets and the rti cost test's new baseline.
    """

    def __init__(self, rti, steps, full, fallback, warm):
        """``steps``: the first solver's problem (rti: its SQP steps); ``full``: rti's full
        solve (the first solver's otherwise); ``fallback``: or None; ``warm``: the seed,
        or None for the reference."""
        if warm is None:
            attempts = [(steps, None), (full, None)] if rti else [(steps, None)]
        elif rti:
            attempts = [(steps, warm), (steps, None), (full, None), (full, warm)]
        else:
            attempts = [(steps, warm), (full, None)]
        if fallback is not None:
            attempts.append((fallback, None))
        self.attempts = tuple(attempts)
        self.rti, self.warm = rti, warm
        self.tried, self.elapsed = 0, 0.0
        self.solution, self.grown, self.status = None, None, ''

    def __iter__(self):
        """(problem, seed) of each attempt; a seed of None: from the reference."""
        for attempt in self.attempts:
            self.tried += 1
            yield attempt

    def failed(self, seconds, error) -> None:
        """An attempt whose evaluation failed after ``seconds``."""
        self.elapsed += seconds
        self.status = f'evaluation failed: {str(error).splitlines()[0][:120]}'

    def gave(self, solution, grew=False) -> bool:
        """An attempt's solution (``grew``: an rti cycle rejected because its cost grew);
        whether it converged (the ladder stops there)."""
        self.elapsed += solution.stats.solve_time_s
        if grew:
            self.grown = solution   # feasible, its cost grew: kept if the reference
        self.solution = solution    # costs more
        return bool(solution.stats.converged)

    def outcome(self, baseline) -> tuple:
        """(the horizon's solution, timed with every attempt, and the rti cost test's
        ``baseline`` after it); ``SolveError`` when no attempt gave a solution."""
        solution = self.solution
        if solution is None:
            raise SolveError(f'mpc: {self.status}')
        if self.rti and solution.stats.converged:
            # a cycle from the reference (or checked against it) sets the cost test's
            # baseline; a warm cycle accepted at once can only lower it
            baseline = solution.stats.cost if self.warm is None or self.tried > 1 or \
                not math.isfinite(baseline) else min(baseline, solution.stats.cost)
        grown = self.grown
        if grown is not None and solution is not grown and (
                not solution.stats.converged or solution.stats.solver == 'rti'
                and grown.stats.cost <= solution.stats.cost):
            # from the reference the steps cost no less (the growth was the problem's), or
            # nothing else converged: the feasible cycle whose cost grew is kept
            solution = replace(grown, stats=replace(grown.stats, converged=True,
                                                    status=grown.stats.status + ', kept'))
            baseline = grown.stats.cost
        return replace(solution, stats=replace(solution.stats,
                                               solve_time_s=self.elapsed)), baseline


class PushMpc:
    """The receding-horizon problem of one box and pusher, built once."""

    def __init__(self, params, scenario_limits, settings=None):
        """``params``: physics.PushParams of the model; ``scenario_limits``: the
        scenario (workspace, pusher speed and walls are read from it)."""
        self.settings = settings or MpcSettings()
        self.params = params
        self.scenario = scenario_limits
        started = time.perf_counter()
        self._build()
        self.build_time_s = time.perf_counter() - started
        self._face_normals = np.vstack([FACE_NORMALS, [1.0, 0.0]])
        self._face_depths = np.array([params.face_depth(face) for face in range(4)] + [0.0])
        self._bounds_cache = {}   # row bounds by schedule (faces and modes)

    # --- building ---------------------------------------------------------------------

    def _build(self):
        settings, params = self.settings, self.params
        model = PushModel(params)
        n, slots = settings.intervals, settings.wall_slots
        builder = ProblemBuilder(f'push_mpc_{settings.solver}')
        dt = builder.parameter('dt')
        v_max = builder.parameter('v_max')
        measured = builder.parameter('x_now', _NX)
        goal = builder.parameter('goal', 3)
        goal_share = builder.parameter('goal_share')
        ref_x = builder.parameter('x_ref', (_NX, n + 1))
        ref_v = builder.parameter('v_ref', (2, n))
        normals = builder.parameter('normal', (2, n))
        depths = builder.parameter('depth', n)
        contact = builder.parameter('contact', n)
        slide = builder.parameter('slide', n)
        centers = builder.parameter('centers', (2, slots))
        radii = builder.parameter('radii', slots)
        outline = builder.parameter('outline', 4)
        mu = params.mu_p
        scenario = self.scenario
        speed, limit = scenario.pusher.max_speed, settings.max_normal_force
        states = []
        for j in range(n + 1):
            lower = [-np.inf] * _NX if j == 0 else [-np.inf] * 3 + list(scenario.workspace.lower)
            upper = [np.inf] * _NX if j == 0 else [np.inf] * 3 + list(scenario.workspace.upper)
            states.append(builder.variable('x', _NX, stage=j, role='state', lower=lower,
                                           upper=upper))
        controls = [builder.variable('u', _NU, stage=j, lower=[-speed, -speed, 0.0, -limit],
                                     upper=[speed, speed, limit, limit]) for j in range(n)]

        def twist_at(x, force, interval):
            return contact[interval] * model.twist_on(x[:3], x[3:], force,
                                                      normals[:, interval], depths[interval])

        def face_rows(x, interval, stage, which):
            gap, coordinate = model.contact_on(x[:3], x[3:], normals[:, interval],
                                               depths[interval])
            builder.constraint(f'gap_{which}', gap, stage=stage)
            builder.constraint(f'coordinate_{which}', coordinate ** 2, stage=stage)

        def wall_rows(x):
            grown = radii + settings.clearance_margin
            pusher_rows = ca.vertcat(*[
                ca.sumsqr(x[3:] - centers[:, slot])
                - (grown[slot] + params.pusher_radius) ** 2 for slot in range(slots)])
            box_rows = ca.vertcat(*[model.box_clearance(x[:3], centers[:, slot], grown[slot])
                                    for slot in range(slots)])
            return ca.vertcat(pusher_rows, box_rows)

        # the wall rows of the measured state (the bounds of every knot's, see _wall_bounds)
        self._wall_rows = ca.Function('mpc_wall_rows', [measured, centers, radii],
                                      [wall_rows(measured)]) if slots else None
        for j in range(n + 1):
            x = states[j]
            if j < n:
                u = controls[j]
                velocity, f_n, free_t = u[:2], u[2], u[3]
                f_t = slide[j] * mu * f_n + (1 - ca.fabs(slide[j])) * free_t
                force = ca.vertcat(f_n, f_t)
                rate = ca.vertcat(model.world_twist(x[:3], twist_at(x, force, j)), velocity)
                middle = x + 0.5 * dt * rate
                middle_twist = twist_at(middle, force, j)
                middle_rate = ca.vertcat(model.world_twist(middle[:3], middle_twist), velocity)
                builder.equality('dynamics', states[j + 1] - x - dt * middle_rate, stage=j)
                if j == 0:
                    builder.equality('start', x - measured, stage=0)
                builder.constraint('speed', ca.sumsqr(velocity) - v_max ** 2, -np.inf, 0.0,
                                   stage=j)
                builder.constraint('cone', ca.vertcat(mu * f_n - f_t, mu * f_n + f_t),
                                   stage=j)
                builder.constraint('slip', model.slip_on(middle[:3], middle[3:], velocity,
                                                         middle_twist, normals[:, j],
                                                         depths[j]), stage=j)
                builder.cost('velocity', settings.velocity_weight
                             * ca.sumsqr(velocity - ref_v[:, j]), stage=j)
                builder.cost('force', settings.force_weight * (f_n ** 2 + free_t ** 2),
                             stage=j)
            if j > 0:
                builder.cost('tracking', settings.box_weight * ca.sumsqr(x[:2] - ref_x[:2, j])
                             + settings.yaw_weight * (x[2] - ref_x[2, j]) ** 2
                             + settings.pusher_weight * ca.sumsqr(x[3:] - ref_x[3:, j]),
                             stage=j)
                face_rows(x, j - 1, j, 'end')
                if j < n:
                    face_rows(x, j, j, 'start')
                builder.constraint('outside', model.outline_clearance(
                    x[:3], x[3:], outline[:2], outline[2:] + params.pusher_radius), stage=j)
                if slots:
                    builder.constraint('walls', wall_rows(x), 0.0, np.inf, stage=j)
            if j == n:
                # towards the reference's knot, and towards the goal as the horizon
                # reaches past the reference's end
                target = (1 - goal_share) * ref_x[:3, j] + goal_share * goal
                builder.cost('terminal', settings.terminal_weight
                             * ca.sumsqr(x[:2] - target[:2])
                             + settings.terminal_yaw_weight * (x[2] - target[2]) ** 2,
                             stage=j)
        self._last_problem = None
        # rti: the lowest cost since the last cycle solved from the reference (the cost
        # test's measure: a cost that grows a little each cycle is caught too)
        self._cost_baseline = math.nan
        self._problem = builder.build(self._choice(settings.solver))
        # rti: the full solve of the cycles the SQP steps do not settle
        self._full = builder.build(self._choice('fatrop')) if settings.solver == 'rti' \
            else None
        self._fallback = None
        if settings.fallback_solver and settings.fallback_solver != settings.solver and \
                not (self._full is not None and settings.fallback_solver == 'fatrop'):
            self._fallback = builder.build(self._choice(settings.fallback_solver))
        self.prepare()

    def prepare(self) -> None:
        """Create the solvers ``solve`` runs (the first solver's and the fallback's) now,
        so that the first cycle does not pay for them."""
        self._problem.prepare_solver()
        if self._full is not None:
            self._full.prepare_solver()
        if self._fallback is not None:
            self._fallback.prepare_solver()

    def _choice(self, plugin):
        settings = self.settings
        if plugin == 'rti':
            quiet = {'print_time': False, 'error_on_fail': False}
            options = {**quiet, 'print_header': False, 'print_iteration': False,
                       'print_status': False, 'qpsol': 'hpipm',
                       'qpsol_options': {**quiet, 'hpipm': {'mode': 'speed_abs'}},
                       'max_iter': settings.sqp_steps, 'tol_pr': settings.tol,
                       'tol_du': settings.tol}
            return SolverChoice('sqpmethod', options, hessian='objective')
        options = {'print_level': 0, 'tol': settings.tol, 'max_iter': settings.max_iter,
                   'mu_init': 1e-3, 'bound_push': 1e-6, 'bound_frac': 1e-6}
        if plugin == 'ipopt':
            options['sb'] = 'yes'
        return SolverChoice(plugin, {'print_time': False, plugin: options})

    # --- solving ----------------------------------------------------------------------

    def solve(self, box_pose, pusher_xy, reference, warm=None) -> MpcSolution:
        """Solve one horizon from the measured ``box_pose`` and ``pusher_xy``.

        ``reference`` is a ``HorizonReference``; ``warm`` a previous ``MpcSolution``
        already shifted to now (``MpcSolution.shifted``), or None for the reference as the
        seed.
        """
        n = self.settings.intervals
        if len(reference.pusher_velocity) != n:
            raise InputError(f'mpc reference has {len(reference.pusher_velocity)} intervals, '
                             f'the problem {n}')
        measured = np.concatenate([np.asarray(box_pose, float), np.asarray(pusher_xy, float)])
        if not np.all(np.isfinite(measured)):
            raise InputError('mpc: measured box pose or pusher position is not finite')
        schedule = reference.schedule
        parameters = self._parameters(measured, reference)
        bounds = self._wall_bounds(parameters, self._row_bounds(schedule))
        rti = self.settings.solver == 'rti'
        ladder = _AttemptLadder(rti, self._problem, self._full if rti else self._problem,
                                self._fallback, warm)
        for problem, seed in ladder:
            self._last_problem = problem
            started = time.perf_counter()
            try:
                guess = self._guess(measured, reference, seed)
                grew = False
                if problem is self._problem and rti:
                    solution, grew = self._rti_steps(parameters, guess, bounds,
                                                     warm if seed is not None else None)
                    if not grew and seed is None and warm is not None:
                        solution = replace(solution, stats=replace(
                            solution.stats, status=solution.stats.status
                            + ', from the reference'))
                else:
                    solution = problem.solve(parameters, guess, clip_seed=True,
                                             constraint_bounds=bounds)
            except RuntimeError as error:   # CasADi: an evaluation failed (NaN, inf)
                ladder.failed(time.perf_counter() - started, error)
                continue
            if ladder.gave(solution, grew):
                break
        solution, self._cost_baseline = ladder.outcome(self._cost_baseline)
        stats = solution.stats
        return self._unpack(solution, stats, reference.dt, schedule)

    def _rti_steps(self, parameters, guess, bounds, warm):
        """The SQP steps of an rti cycle from ``guess``: ``sqp_steps`` at a time, from
        the last iterate and its multipliers, while the iterate violates a row by more
        than ``rti_violation``, up to ``rti_max_steps``. Returns (the judged solution,
        whether it was rejected because its cost grew)."""
        settings = self.settings
        steps, elapsed, multipliers = 0, 0.0, None
        while True:
            solution = self._problem.solve(parameters, guess, clip_seed=True,
                                           constraint_bounds=bounds,
                                           multipliers=multipliers)
            steps += solution.stats.iterations
            elapsed += solution.stats.solve_time_s
            if solution.stats.converged or solution.violation <= settings.rti_violation \
                    or not math.isfinite(solution.violation) or \
                    steps + settings.sqp_steps > settings.rti_max_steps:
                break
            guess = {'x': solution['x'], 'u': solution['u']}
            multipliers = solution.multipliers
        solution = replace(solution, stats=replace(solution.stats, iterations=steps,
                                                   solve_time_s=elapsed))
        return self._judged_rti(solution, warm)

    def _judged_rti(self, solution, warm):
        """An rti solve's solution, named ``rti``, accepted (``converged``) when the SQP
        converged or its iterate violates no row by more than ``rti_violation``, and
        (warm-started) its cost has not grown past ``rti_cost_growth`` times the previous
        cycle's (``warm``) or the baseline's, the lowest since the last cycle solved from
        or checked against the reference, whichever is lower, plus ``rti_cost_floor``.
        Returns (the solution, whether its cost grew)."""
        stats, settings = solution.stats, self.settings
        accepted = stats.converged or solution.violation <= settings.rti_violation
        accepted = accepted and math.isfinite(stats.cost)
        status = f'{stats.status}, {stats.iterations} SQP steps, largest violation ' \
                 f'{solution.violation:.1e}'
        previous = math.nan if warm is None else warm.stats.cost
        if math.isfinite(self._cost_baseline):
            previous = min(previous, self._cost_baseline) if math.isfinite(previous) \
                else self._cost_baseline
        grew = warm is not None and accepted and math.isfinite(previous) and stats.cost > \
            settings.rti_cost_growth * previous + settings.rti_cost_floor
        if grew:
            accepted = False
            status += f', cost {stats.cost:.3g} grew from {previous:.3g}'
        return replace(solution, stats=replace(stats, solver='rti', converged=accepted,
                                               status=status)), grew

    def last_solver_stats(self) -> dict:
        """CasADi's statistics of the last solver call (BuiltProblem.last_solver_stats)."""
        return self._last_problem.last_solver_stats() if self._last_problem else {}

    def _parameters(self, measured, reference):
        schedule = reference.schedule
        faces = np.asarray(schedule.face, int)
        # per face 0..3 its normal and depth, a free interval (-1) the table's last row
        normals = self._face_normals[faces]
        depths = self._face_depths[faces]
        contact = (faces >= 0).astype(float)
        modes = np.asarray(schedule.mode)
        slide = np.where(modes == ContactMode.SLIDE_POS, 1.0,
                         np.where(modes == ContactMode.SLIDE_NEG, -1.0, 0.0))
        slide = slide * contact
        centers, radii = self._walls(reference)
        outline = np.array([0.0, 0.0, *self.params.half_size]) if reference.outline is None \
            else np.asarray(reference.outline, float)
        return {'dt': reference.dt, 'v_max': self.scenario.pusher.max_speed,
                'x_now': measured, 'goal': reference.goal, 'goal_share': reference.goal_share,
                'x_ref': np.hstack([reference.box_pose, reference.pusher_xy]).T,
                'v_ref': np.asarray(reference.pusher_velocity).T, 'normal': normals.T,
                'depth': depths, 'contact': contact, 'slide': slide, 'centers': centers.T,
                'radii': radii, 'outline': outline}

    def _walls(self, reference):
        """The ``slots`` wall circles nearest to the reference's boxes and pushers."""
        slots = self.settings.wall_slots
        centers = np.tile(_PARKED, (slots, 1))
        radii = np.zeros(slots)
        all_centers, all_radii = self.scenario.obstacle_arrays()
        if not slots or not len(all_radii):
            return centers, radii
        box = box_circle_distances(reference.box_pose, np.asarray(self.params.half_size),
                                   all_centers)
        pusher = np.linalg.norm(all_centers[None, :, :] - reference.pusher_xy[:, None, :],
                                axis=-1) - self.params.pusher_radius
        nearest = np.min(np.minimum(box, pusher), axis=0) - all_radii
        chosen = np.argsort(nearest)[:slots]
        centers[:len(chosen)] = all_centers[chosen]
        radii[:len(chosen)] = all_radii[chosen]
        return centers, radii

    def _wall_bounds(self, parameters, bounds):
        """``bounds`` with the wall rows' lower bounds lowered to the measured state's own
        rows where it is inside a wall's margin (the world is not the model): every knot
        may come no nearer to that wall than the box and pusher are now, instead of being
        out of the margin at the next knot, which a box that no contact moves cannot be
        (every horizon of a free part would be infeasible; docs/decisions/0031)."""
        if self._wall_rows is None:
            return bounds
        now = np.array(self._wall_rows(parameters['x_now'], parameters['centers'],
                                       parameters['radii'])).ravel()
        if np.all(now >= 0.0):
            return bounds
        lower = no_nearer_lower_bounds(now)
        return {**bounds, 'walls': (np.tile(lower, self.settings.intervals), np.inf)}

    def _row_bounds(self, schedule):
        """Bounds of the switching rows for this schedule (free rows: infinite); a
        schedule seen before gets the bounds built then (read-only arrays)."""
        faces, modes = np.asarray(schedule.face, int), np.asarray(schedule.mode, int)
        key = (faces.tobytes(), modes.tobytes())
        bounds = self._bounds_cache.get(key)
        if bounds is None:
            if len(self._bounds_cache) >= 256:
                self._bounds_cache.clear()
            bounds = self._bounds_cache[key] = self._built_row_bounds(faces, modes)
        return bounds

    def _built_row_bounds(self, faces, modes):
        settings, n = self.settings, self.settings.intervals
        contact = faces >= 0
        sliding = np.isin(modes, (ContactMode.SLIDE_POS, ContactMode.SLIDE_NEG))
        free = (np.full(n, -np.inf), np.full(n, np.inf))
        cone_lower = np.where(contact & ~sliding, 0.0, -np.inf)
        slip_lower, slip_upper = free[0].copy(), free[1].copy()
        for j in np.flatnonzero(contact):
            if modes[j] == ContactMode.SLIDE_POS:
                slip_lower[j] = 0.0
            elif modes[j] == ContactMode.SLIDE_NEG:
                slip_upper[j] = 0.0
            else:
                slip_lower[j], slip_upper[j] = -settings.stick_slip, settings.stick_slip
        widths = np.array([self.params.face_half_width(face) - settings.face_margin
                           if face >= 0 else np.inf for face in faces]) ** 2
        gap_lower = np.where(contact, settings.contact_gap_min, -np.inf)
        gap_upper = np.where(contact, settings.contact_gap_max, np.inf)
        # knot j ends interval j - 1 (j = 1..n) and starts interval j (j = 1..n-1)
        touching = contact | np.append(contact[1:], False)
        bounds = {
            'cone': (np.repeat(cone_lower, 2), np.inf),
            'slip': (slip_lower, slip_upper),
            'gap_end': (gap_lower, gap_upper),
            'coordinate_end': (-np.inf, widths),
            'outside': (np.where(touching, -np.inf, 0.0), np.inf),
        }
        if n > 1:
            bounds.update({'gap_start': (gap_lower[1:], gap_upper[1:]),
                           'coordinate_start': (-np.inf, widths[1:])})
        # an inactive row gets a finite bound far outside its range instead of an infinite
        # one: fatrop converged far more often and faster so (bench/closed_loop.py)
        bounds = {name: (np.maximum(low, -_INACTIVE), np.minimum(high, _INACTIVE))
                  for name, (low, high) in bounds.items()}
        for value in (value for pair in bounds.values() for value in pair):
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        return bounds

    def _guess(self, measured, reference, warm):
        n = self.settings.intervals
        if warm is not None:
            box, pusher = warm.box_pose.copy(), warm.pusher_xy.copy()
            velocity, forces = warm.pusher_velocity, warm.forces
        else:
            box, pusher = reference.box_pose.copy(), reference.pusher_xy.copy()
            velocity, forces = reference.pusher_velocity, np.zeros((n, 2))
        box[0], pusher[0] = measured[:3], measured[3:]
        return {'x': np.hstack([box, pusher]),
                'u': np.column_stack([velocity, forces[:, 0], forces[:, 1]])}

    def _unpack(self, solution, stats, dt, schedule):
        states, controls = solution['x'], solution['u']
        mu = self.params.mu_p
        modes = np.asarray(schedule.mode)
        slide = np.where(modes == ContactMode.SLIDE_POS, 1.0,
                         np.where(modes == ContactMode.SLIDE_NEG, -1.0, 0.0))
        f_t = slide * mu * controls[:, 2] + (1.0 - np.abs(slide)) * controls[:, 3]
        forces = np.column_stack([controls[:, 2], f_t])
        forces[np.asarray(schedule.face) < 0] = 0.0
        return MpcSolution(box_pose=states[:, :3], pusher_xy=states[:, 3:],
                           pusher_velocity=controls[:, :2], forces=forces,
                           stats=stats, dt=float(dt))


def wrapped(angle) -> float:
    """An angle in [-pi, pi)."""
    return math.remainder(float(angle), math.tau)
