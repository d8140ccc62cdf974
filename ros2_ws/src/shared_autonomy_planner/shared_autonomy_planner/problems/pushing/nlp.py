"""Transcription of the push as an NLP (or MINLP), declared into the problem builder once
per shape and solved many times.

Knots ``k = 0..K``: box pose ``q_k`` and pusher centre ``p_k``; intervals ``k = 0..K-1``:
pusher velocity ``u_k`` and contact forces. ``p_{k+1} = p_k + dt u_k``; the box by the
implicit midpoint rule, ``q_{k+1} = q_k + dt G(q_m) V_k`` with ``V_k`` the sum over faces
of ``L J_c^T f`` at the midpoint ``(q_m, p_m)`` of the interval's knots (slip too).
Contacts are planned at ``contact_gap`` from the face, inside push_step's contact band.
Cost ``sum w_u ||u_k||^2 dt`` (squared, so smooth at rest and
the timing is not left free), plus, when it is on, the regulariser
``sum (xi_x ||x_k - x_H,k||^2 + xi_u ||u_k - u_H,k||^2) dt``. Everywhere: pusher speed
``||u_k|| <= v_max``, pusher inside the workspace (bounds), pusher outside the box and
box and pusher clear of every wall circle (smooth superellipse outline of the grown
box; a start inside a circle's margin: no nearer to it than the start,
``PushNlp.start_wall_bounds``), start fixed, final box pose inside the goal box.

Contact: one of the four treatments of contact.py (free, fixed, fixed faces, binary)
declares the force variables and contact rows of each interval; this module has no branch
on the treatment.

``intervals`` is K, the number of control intervals (K + 1 knots, dt = T / K), as the
pushing scenario files give it (``horizon.intervals``); see docs/solvers.md.

Variables are declared knot by knot (q_k, p_k, u_k, forces_k), rows interval by interval
then the clearance rows knot by knot; IPOPT and bonmin solve that declaration order, fatrop
the stage-wise layout the builder derives from it (the implicit midpoint rule lifts every
stage: see solvers/problem.py).

Start, goal, workspace and dt are bounds and parameters; walls are parameter slots per
knot (unused slots are parked far away with radius 0), so one shape serves many scenes.
Each knot holds the ``slots`` wall circles nearest to the seed's box and pusher there, not
every circle of the scene: a wall row far from the motion is never active but costs
IPOPT a slack and a multiplier per iteration. After a solve the circles are chosen again
around the solution; if one left out comes within ``wall_reselect_distance`` of the box
or the pusher, the NLP is solved again (warm) with the new choice.
"""

import contextlib
from dataclasses import dataclass, replace
import os
import sys

import casadi as ca
import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.contact import ContactChoice, Interval, Physics
from shared_autonomy_planner.problems.pushing.model import no_nearer_lower_bounds
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distances
from shared_autonomy_planner.solvers.problem import ProblemBuilder, SolverChoice
from shared_autonomy_planner.solvers.stats import SolverStats

_PARKED = np.array([-10.0, -10.0])   # m, where unused wall slots wait
# a pushing interval's midpoint lies on the face only to first order when the box turns
_MIDPOINT_SLACK = 1e-3               # in units of the (dimensionless) box clearance
SOLVERS = ('ipopt', 'fatrop')        # for the continuous treatments; binary is bonmin's


@dataclass(frozen=True)
class NlpShape:
    """What a built pushing problem is fixed to (everything else is a parameter)."""

    intervals: int             # control intervals K (K + 1 knots)
    slots: int                 # wall-circle capacity per knot
    contacts: ContactChoice    # the contact treatment
    regularise: bool
    solver: str = 'ipopt'      # 'ipopt' | 'fatrop' (binary treatments: bonmin)


@dataclass(frozen=True)
class NlpSolution:
    """The solved motion with its summed statistics."""

    box_pose: np.ndarray       # (K+1, 3)
    pusher_xy: np.ndarray      # (K+1, 2)
    pusher_velocity: np.ndarray    # (K, 2)
    forces: np.ndarray         # (K, 4, 2): (f_n, f_t) per face
    stats: SolverStats
    iterations_per_step: tuple  # homotopy steps (one entry when there is none)


@contextlib.contextmanager
def _native_stdout_silenced(active):
    """Bonmin's node log ignores its log-level options: keep it off our stdout (JSON)."""
    if not active:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, 'w') as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def declare_push(builder: ProblemBuilder, shape: NlpShape, treatment, physics: Physics) -> None:
    """Declare the push of ``shape`` into ``builder`` with a contact ``treatment``.

    Variables ``q`` (box pose, state, stages 0..K), ``p`` (pusher centre, state), ``u``
    (pusher velocity, control, stages 0..K-1) and the treatment's force variables;
    parameters ``dt``, ``v_max``, ``centers`` (2, slots (K+1)), ``radii``, ``eps`` (with
    a relaxed treatment) and, with the regulariser, ``x_ref`` (5, K+1), ``u_ref`` (2, K),
    ``xi_x``, ``xi_u``.
    """
    model, params, problem = physics.model, physics.params, physics.problem
    intervals = shape.intervals
    dt = builder.parameter('dt')
    speed_limit = builder.parameter('v_max')
    centers = builder.parameter('centers', (2, shape.slots * (intervals + 1)))
    radii = builder.parameter('radii', shape.slots * (intervals + 1))
    relaxation = builder.parameter('eps') if treatment.uses_relaxation else ca.SX(0)
    if shape.regularise:
        reference_x = builder.parameter('x_ref', (5, intervals + 1))
        reference_u = builder.parameter('u_ref', (2, intervals))
        xi_x, xi_u = builder.parameter('xi_x'), builder.parameter('xi_u')
    q, p, u, forces = [], [], [], []
    for k in range(intervals + 1):
        q.append(builder.variable('q', 3, stage=k, role='state'))
        p.append(builder.variable('p', 2, stage=k, role='state'))
        if k == intervals:
            break
        u.append(builder.variable('u', 2, stage=k))
        forces.append(treatment.variables(builder, k, physics))
    # push_step touches within its contact tolerance, so a real approach starts pushing
    # there: contacts are planned at that gap, not at zero
    offset = problem.contact_gap
    for k in range(intervals):
        # implicit midpoint (second order): twist and slip at the interval's midpoint
        middle_q, middle_p = 0.5 * (q[k] + q[k + 1]), 0.5 * (p[k] + p[k + 1])
        faces = [face for face in range(4) if face in forces[k]]
        twist = 0
        for face in faces:
            twist += model.body_twist[face](middle_q, middle_p, forces[k][face][0])
        builder.equality('pusher_dynamics', p[k + 1] - p[k] - dt * u[k], stage=k)
        builder.equality('box_dynamics', q[k + 1] - q[k] - dt * model.world_twist(middle_q,
                                                                                 twist),
                         stage=k)
        builder.constraint('speed', ca.sumsqr(u[k]) - speed_limit ** 2, -np.inf, 0.0,
                           stage=k)
        gaps_now, coordinates = model.face_gaps(q[k], p[k])
        gaps_next, _ = model.face_gaps(q[k + 1], p[k + 1])
        treatment.constrain(builder, Interval(k, u[k], (middle_q, middle_p), twist,
                                              gaps_now - offset, gaps_next - offset,
                                              coordinates, relaxation),
                            forces[k], physics)
        builder.cost('effort', problem.control_weight * ca.sumsqr(u[k]) * dt, stage=k)
        for face in faces:
            builder.cost('force', problem.force_weight * ca.sumsqr(forces[k][face][0]) * dt,
                         stage=k)
        if shape.regularise:
            state = ca.vertcat(q[k + 1], p[k + 1])
            builder.cost('state_reference',
                         xi_x * ca.sumsqr(state - reference_x[:, k + 1]) * dt, stage=k)
            builder.cost('control_reference',
                         xi_u * ca.sumsqr(u[k] - reference_u[:, k]) * dt, stage=k)
    for k in range(1, intervals + 1):
        builder.constraint('box_clearance',
                           model.box_clearance(q[k], p[k], params.pusher_radius), 0.0,
                           np.inf, stage=k)
        # and half-way along each interval, so that the pusher cannot cut a corner of the
        # box between two knots (push_step would see it touch and push there)
        if not treatment.touches(k - 1):
            middle_q, middle_p = 0.5 * (q[k - 1] + q[k]), 0.5 * (p[k - 1] + p[k])
            builder.constraint('midpoint_clearance',
                               model.box_clearance(middle_q, middle_p, params.pusher_radius),
                               -_MIDPOINT_SLACK, np.inf, stage=k - 1)
        for index, slot in enumerate(range(k * shape.slots, (k + 1) * shape.slots)):
            grown = radii[slot] + problem.clearance_margin
            builder.constraint(f'wall_{index}', ca.vertcat(
                ca.sumsqr(p[k] - centers[:, slot]) - (grown + params.pusher_radius) ** 2,
                model.box_clearance(q[k], centers[:, slot], grown)), 0.0, np.inf, stage=k)
    treatment.declare_cost(builder, physics, dt)


NO_TIME_LIMIT_S = 1e10   # bonmin's own default: a solve without a wall-clock limit


def solver_choice(plugin: str, treatment, solver) -> SolverChoice:
    """The solver of a treatment with ``solver`` (settings.SolverSettings).

    Start profiles: ``cold`` (a straight seed), ``seed`` (a human seed, no multipliers)
    and ``step`` (a homotopy or wall step from the previous solution, with multipliers).
    """
    if plugin == 'bonmin':
        return SolverChoice('bonmin', {'print_time': False, 'bonmin': {
            'print_level': 0, 'time_limit': NO_TIME_LIMIT_S,
            'algorithm': solver.bonmin_algorithm, 'bb_log_level': 0, 'nlp_log_level': 0,
            'lp_log_level': 0, 'tol': solver.ipopt_tol,
            'max_iter': solver.bonmin_node_max_iter,
            'obj_scaling_factor': solver.objective_scaling}}, starts={'seed': {}, 'step': {}})
    relaxed = treatment.uses_relaxation
    mu_init = solver.free_warm_mu_init if relaxed else solver.warm_mu_init
    warm = {'mu_init': mu_init, 'bound_push': solver.warm_bound_push,
            'bound_frac': solver.warm_bound_push}
    if plugin == 'fatrop':
        base = {'print_level': 0, 'tol': solver.ipopt_tol, 'max_iter': solver.ipopt_max_iter}
        return SolverChoice('fatrop', {'print_time': False, 'fatrop': base},
                            starts={'cold': {'fatrop': {'mu_init': solver.cold_mu_init}},
                                    'seed': {'fatrop': warm}, 'step': {'fatrop': warm}},
                            objective_scale=solver.objective_scaling)
    seed = dict(warm)
    if not relaxed:
        seed['constr_mult_init_max'] = solver.warm_constr_mult_init_max
        seed['barrier_tol_factor'] = solver.warm_barrier_tol_factor
    # only a seed: from a previous solution (C1's homotopy) the warm start point with its
    # multipliers costs IPOPT iterations instead of saving them (docs/solvers.md)
    if relaxed and solver.free_warm_start_point:
        seed.update({'warm_start_init_point': 'yes',
                     'warm_start_bound_push': solver.warm_bound_push,
                     'warm_start_bound_frac': solver.warm_bound_push,
                     'warm_start_mult_bound_push': solver.warm_mult_bound_push})
    base = {'print_level': 0, 'sb': 'yes', 'tol': solver.ipopt_tol,
            'max_iter': solver.ipopt_max_iter, 'obj_scaling_factor': solver.objective_scaling,
            'mumps_permuting_scaling': solver.mumps_permuting_scaling,
            'mumps_scaling': solver.mumps_scaling}
    return SolverChoice('ipopt', {'print_time': False, 'ipopt': base},
                        starts={'cold': {'ipopt': {'mu_init': solver.cold_mu_init}},
                                'seed': {'ipopt': seed}, 'step': {'ipopt': warm}})


class PushNlp:
    """One built transcription shape; ``solve`` takes the scene and the seed."""

    def __init__(self, shape: NlpShape, model, settings) -> None:
        self.shape = shape
        self.model = model
        self.settings = settings
        self.params = model.params
        self.treatment = shape.contacts.treatment()
        plugin = self.treatment.plugin if self.treatment.plugin == 'bonmin' else shape.solver
        if plugin not in (*SOLVERS, 'bonmin'):
            raise InputError(f'pushing NLPs are solved by {", ".join(SOLVERS)} or bonmin, '
                             f'not {plugin}')
        builder = ProblemBuilder(f'push_{shape.contacts.kind}')
        declare_push(builder, shape, self.treatment,
                     Physics(model, self.params, settings.problem))
        self.problem = builder.build(solver_choice(plugin, self.treatment, settings.solver))

    def bounds(self, scenario) -> dict:
        """Variable bounds of this scene by name: start fixed, goal box, workspace."""
        intervals = self.shape.intervals
        fraction = self.settings.problem.goal_fraction
        position = fraction * scenario.goal.position_tolerance / np.sqrt(2.0)
        yaw = fraction * scenario.goal.yaw_tolerance
        # the box centre cannot leave the pusher's reach by more than a box diagonal
        reach = float(np.hypot(*scenario.box.size))
        start_yaw = scenario.box.start[2]
        box_lower = np.tile([*(np.array(scenario.workspace.lower) - reach), start_yaw - np.pi],
                            (intervals + 1, 1))
        box_upper = np.tile([*(np.array(scenario.workspace.upper) + reach), start_yaw + np.pi],
                            (intervals + 1, 1))
        pusher_lower = np.tile(scenario.workspace.lower, (intervals + 1, 1)).astype(float)
        pusher_upper = np.tile(scenario.workspace.upper, (intervals + 1, 1)).astype(float)
        box_lower[0] = box_upper[0] = scenario.box.start
        pusher_lower[0] = pusher_upper[0] = scenario.pusher.start
        goal = np.array(scenario.goal.pose)
        box_lower[intervals] = goal - [position, position, yaw]
        box_upper[intervals] = goal + [position, position, yaw]
        speed = scenario.pusher.max_speed
        return {'q': (box_lower, box_upper), 'p': (pusher_lower, pusher_upper),
                'u': (-speed, speed)}

    def wall_selection(self, scenario, box_pose, pusher_xy, used=None) -> tuple:
        """Per knot the indices of the ``slots`` wall circles nearest to box and pusher
        (all of them when the scene has no more), and the smallest clearance of a circle
        that ``used`` (a previous selection) left out at its knot (inf without one)."""
        centers, radii = scenario.obstacle_arrays()
        intervals, slots = self.shape.intervals, self.shape.slots
        if not len(radii):
            return [np.zeros(0, dtype=int)] * (intervals + 1), np.inf
        distances = _wall_distances(box_pose, pusher_xy, centers, radii,
                                    np.asarray(self.params.half_size),
                                    self.params.pusher_radius)
        order = np.argsort(distances, axis=1)
        chosen = [order[k, :slots] for k in range(intervals + 1)]
        left_out = np.inf
        if used is not None:
            for k in range(1, intervals + 1):
                outside = np.ones(len(radii), dtype=bool)
                outside[used[k]] = False
                if np.any(outside):
                    left_out = min(left_out, float(np.min(distances[k, outside])))
        return chosen, left_out

    def start_wall_bounds(self, scenario, selection) -> dict:
        """The bounds of the wall rows (``{'wall_i': (lower, upper)}``, for
        ``ProblemBuilder.solve``'s ``constraint_bounds``) when the fixed start (box or
        pusher) is inside a wall circle's margin: every knot's row of that circle gets the
        start's own value (less 1e-6) as its lower bound instead of 0, so the push may come
        no nearer to that wall than it starts, instead of having to be out of its margin
        at the first knot, which a box held by a free approach cannot be (a re-plan from a
        measured box that touches a wall; the receding-horizon problem's rule, decisions
        0031 and 0044). Empty when the start is outside every margin (the rows keep 0).
        ``selection``: the circles of each knot's slots (``wall_selection``)."""
        centers, radii = scenario.obstacle_arrays()
        if not len(radii):
            return {}
        start_q = np.asarray(scenario.box.start, float)
        start_p = np.asarray(scenario.pusher.start, float)
        grown = radii + self.settings.problem.clearance_margin
        pusher_rows = np.sum((centers - start_p) ** 2, axis=1) \
            - (grown + self.params.pusher_radius) ** 2
        box_rows = np.array([float(self.model.box_clearance(start_q, center, radius))
                             for center, radius in zip(centers, grown, strict=True)])
        rows = np.column_stack([pusher_rows, box_rows])
        if np.all(rows >= 0.0):
            return {}
        lower = no_nearer_lower_bounds(rows)
        intervals, slots = self.shape.intervals, self.shape.slots
        bounds = {}
        for index in range(slots):
            # rows of stages 1..K, (pusher, box) each; a parked slot keeps 0
            low = np.zeros((intervals, 2))
            for k in range(1, intervals + 1):
                if index < len(selection[k]):
                    low[k - 1] = lower[selection[k][index]]
            if np.any(low < 0.0):
                bounds[f'wall_{index}'] = (low.ravel(), np.inf)
        return bounds

    def parameters(self, scenario, relaxation, reference=None, selection=None) -> dict:
        """The parameters by name: dt, speed limit, the wall slots of ``selection`` (all
        circles when None), the relaxation and the regulariser's reference."""
        centers, radii = scenario.obstacle_arrays()
        intervals, slots = self.shape.intervals, self.shape.slots
        if selection is None:
            if len(radii) > slots:
                raise InputError(f'{len(radii)} wall circles exceed the {slots} slots')
            selection = [np.arange(len(radii))] * (intervals + 1)
        slot_centers = np.tile(_PARKED[:, None], (1, slots * (intervals + 1)))
        slot_radii = np.zeros(slots * (intervals + 1))
        for k, chosen in enumerate(selection):
            start = k * slots
            slot_centers[:, start:start + len(chosen)] = centers[chosen].T
            slot_radii[start:start + len(chosen)] = radii[chosen]
        values = {'dt': scenario.horizon.duration / intervals, 'v_max': scenario.pusher.max_speed,
                  'centers': slot_centers, 'radii': slot_radii}
        if self.treatment.uses_relaxation:
            values['eps'] = relaxation
        if self.shape.regularise:
            if reference is None:
                raise InputError('the regulariser needs a reference trajectory')
            problem = self.settings.problem
            values.update(x_ref=np.vstack([reference.box_pose.T, reference.pusher_xy.T]),
                          u_ref=reference.pusher_velocity[:intervals].T,
                          xi_x=problem.state_weight, xi_u=problem.reference_control_weight)
        return values

    def initial_guess(self, box_pose, pusher_xy, pusher_velocity, forces) -> dict:
        """Seed values by name: the motion, its forces (K, 4, 2) on the treatment's
        variables (and what the treatment derives from them, e.g. the slip split)."""
        values = {'q': box_pose, 'p': pusher_xy, 'u': pusher_velocity[:self.shape.intervals]}
        return self.treatment.seed(self.problem, values, forces)

    def prepare(self, relaxations=(0.0,), warm: bool = False,
                time_limit_s: float = 0.0) -> None:
        """Create the solvers that ``solve`` with these arguments runs: its first step's
        and, when a homotopy or a wall reselection may follow, the later steps'."""
        self.problem.prepare_solver('seed' if warm else 'cold', time_limit_s)
        if len(relaxations) > 1 or self.settings.problem.wall_reselections > 0:
            self.problem.prepare_solver('step', time_limit_s)

    def solve(self, scenario, guess: dict, relaxations=(0.0,), reference=None,
              warm: bool = False, time_limit_s: float = 0.0) -> NlpSolution:
        """Solve from ``guess``; relaxed treatments run the homotopy over ``relaxations``.

        Then, while a wall circle left out of a knot's slots comes closer than
        ``wall_reselect_distance``, solve again (warm, at the last relaxation) with the
        circles chosen around the solution. ``time_limit_s`` (0: none) is each solver
        call's own wall-clock limit, and no further step starts once the steps together
        have used it (the status is then 'time_limit').
        """
        bounds = self.bounds(scenario)
        guess = self.problem.clipped(guess, bounds)
        total_iterations, total_time, per_step = 0, 0.0, []
        stats, multipliers = None, None
        problem = self.settings.problem
        selection, _ = self.wall_selection(scenario, guess['q'], guess['p'])
        steps = [(relaxation, 'step' if index else 'seed' if warm else 'cold')
                 for index, relaxation in enumerate(relaxations)]
        while steps:
            if time_limit_s and per_step and total_time >= time_limit_s:
                stats = replace(stats, converged=False, status='time_limit')
                break
            relaxation, start = steps.pop(0)
            if per_step:    # a homotopy step: the circles nearest to the last solution
                chosen, _ = self.wall_selection(scenario, guess['q'], guess['p'])
                if any(set(a) != set(b) for a, b in zip(chosen, selection, strict=True)):
                    selection = chosen
                    multipliers = None   # the rows now mean other circles
            with _native_stdout_silenced(self.problem.choice.plugin == 'bonmin'):
                solution = self.problem.solve(
                    self.parameters(scenario, relaxation, reference, selection), guess,
                    warm_start=start, multipliers=multipliers, bounds=bounds,
                    constraint_bounds=self.start_wall_bounds(scenario, selection),
                    time_limit_s=time_limit_s)
            stats = solution.stats
            total_iterations += max(stats.iterations, 0)
            total_time += stats.solve_time_s
            per_step.append(stats.iterations)
            guess, multipliers = solution.values, solution.multipliers
            if not steps and len(per_step) < len(relaxations) + problem.wall_reselections:
                chosen, left_out = self.wall_selection(scenario, guess['q'], guess['p'],
                                                       used=selection)
                if left_out < problem.wall_reselect_distance:
                    steps.append((relaxation, 'step'))
        stats = SolverStats(solver=stats.solver, converged=stats.converged,
                            status=stats.status, iterations=total_iterations,
                            solve_time_s=total_time, cost=stats.cost)
        return NlpSolution(box_pose=solution['q'], pusher_xy=solution['p'],
                           pusher_velocity=solution['u'],
                           forces=self.treatment.read(solution), stats=stats,
                           iterations_per_step=tuple(per_step))


def _wall_distances(box_pose, pusher_xy, centers, radii, half_size, pusher_radius):
    """(K+1, n): per knot and wall circle, the smaller clearance of box and pusher, m."""
    box_distance = box_circle_distances(box_pose, half_size, centers)
    pusher_distance = np.linalg.norm(centers[None, :, :] - pusher_xy[:, None, :], axis=-1) \
        - pusher_radius
    return np.minimum(box_distance, pusher_distance) - radii[None, :]
