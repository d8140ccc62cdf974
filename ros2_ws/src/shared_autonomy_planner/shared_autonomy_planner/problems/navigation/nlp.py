"""The navigation NLP, declared into the problem builder once per shape, solved many times.

Point mass, ``x_{k+1} = x_k + dt u_k``; cost ``sum ||u_k||^2 dt`` (or the paper's
``sum ||u_k|| dt``), plus the regulariser ``sum (xi_x ||x_k - x_H,k||^2 +
xi_u ||u_k - u_H,k||^2) dt`` when it is on; start and goal equalities, box bounds and one
clearance constraint per obstacle slot at every interior knot.

A shape is (knots, obstacle slots, regulariser on or off, cost form, obstacle form,
solver). Start, goal, dt, obstacles, the regulariser's reference and weights are
parameters; unused obstacle slots are parked far outside the box with radius 0, so the
same shape serves every obstacle count up to its capacity. Warm or cold is not part of
the shape: it is the start profile of one solve (a smaller barrier from a human seed).

``knots`` here counts states (start and goal included) as in the navigation scenario
files: K states, K - 1 intervals, dt = T / (K - 1); see docs/solvers.md.

Variables and rows are declared stage by stage (x_0, u_0, x_1, ..., x_N; per stage the
gap row x_{k+1} - x_k - dt u_k first, then that stage's path rows), so the declaration
order and the stage-wise order fatrop takes are the same layout.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.solvers.problem import BuiltProblem, ProblemBuilder, SolverChoice
from shared_autonomy_planner.solvers.stats import SolverStats

_PARKED_OFFSET = 1.0   # m outside the lower corner where unused obstacle slots wait


@dataclass(frozen=True)
class NlpShape:
    """What a built navigation problem is fixed to (everything else is a parameter)."""

    knots: int             # states, start and goal included
    slots: int             # obstacle capacity
    regularise: bool
    cost_form: str         # 'squared' | 'norm'
    obstacle_form: str     # 'squared' | 'distance'
    solver: str            # 'ipopt' | 'fatrop'


@dataclass(frozen=True)
class NlpSolution:
    """States and controls of one solve with its statistics."""

    states: np.ndarray     # (K, 2) m
    controls: np.ndarray   # (K-1, 2) m/s
    stats: SolverStats


def _distances(x, centers):
    offsets = ca.repmat(x, 1, centers.shape[1]) - centers
    return ca.sum1(offsets ** 2).T


def _clearance_rows(x, step, centers, radii, form):
    """Rows >= 0 when the plan is clear of every (inflated) obstacle slot.

    The squared form keeps the whole segment from x to x + step clear: if both ends of a
    segment of length l are at least sqrt(r^2 + l^2/4) from a centre, no point of the
    segment is closer than r; so two rows per slot, one per end. The distance form is
    the paper's knot-only ``||x - c|| >= r``.
    """
    if form == 'squared':
        half_step = ca.sumsqr(step) / 4
        return [_distances(x, centers) - half_step - radii ** 2,
                _distances(x + step, centers) - half_step - radii ** 2]
    return [ca.sqrt(_distances(x, centers)) - radii]


def declare_navigation(builder: ProblemBuilder, shape: NlpShape) -> None:
    """Declare the navigation problem of ``shape`` into ``builder``.

    Variables ``x`` (state, stages 0..K-1) and ``u`` (control, stages 0..K-2);
    parameters ``start``, ``goal``, ``dt``, ``centers`` (2, slots), ``radii`` (slots)
    and, with the regulariser, ``x_ref`` (2, K), ``u_ref`` (2, K-1), ``weights`` (2).
    """
    knots, intervals, slots = shape.knots, shape.knots - 1, shape.slots
    start, goal = builder.parameter('start', 2), builder.parameter('goal', 2)
    dt = builder.parameter('dt')
    centers, radii = builder.parameter('centers', (2, slots)), builder.parameter('radii', slots)
    if shape.regularise:
        x_ref = builder.parameter('x_ref', (2, knots))
        u_ref = builder.parameter('u_ref', (2, intervals))
        weights = builder.parameter('weights', 2)
    states = [builder.variable('x', 2, stage=k, role='state') if k == 0 else None
              for k in range(knots)]
    for k in range(knots):
        x = states[k]
        if k < intervals:
            u = builder.variable('u', 2, stage=k)
            states[k + 1] = builder.variable('x', 2, stage=k + 1, role='state')
            effort = ca.sumsqr(u) if shape.cost_form == 'squared' else ca.norm_2(u)
            builder.cost('effort', effort * dt, stage=k)
            if shape.regularise:
                builder.cost('regulariser', dt * (weights[0] * ca.sumsqr(x - x_ref[:, k])
                                                  + weights[1] * ca.sumsqr(u - u_ref[:, k])),
                             stage=k)
            builder.equality('dynamics', states[k + 1] - x - dt * u, stage=k)
        elif shape.regularise:
            builder.cost('regulariser', dt * weights[0] * ca.sumsqr(x - x_ref[:, k]), stage=k)
        if k == 0:
            builder.equality('start', x - start, stage=k)
        elif k == intervals:
            builder.equality('goal', x - goal, stage=k)
        # The squared form has rows for every segment; the distance form for knots
        # 1..N-1 (start and goal are free by the scenario's validation).
        clear_here = k < intervals if shape.obstacle_form == 'squared' else 0 < k < intervals
        if slots and clear_here:
            rows = _clearance_rows(x, dt * u, centers, radii, shape.obstacle_form)
            builder.constraint('clearance', ca.vertcat(*rows), 0.0, np.inf, stage=k)


def solver_choice(solver: str, settings) -> SolverChoice:
    """IPOPT or fatrop with ``settings`` (config.SolverSettings); warm is a start profile."""
    if solver == 'ipopt':
        return SolverChoice('ipopt', {
            'print_time': False,
            'ipopt': {'print_level': 0, 'sb': 'yes', 'tol': settings.ipopt_tol,
                      'max_iter': settings.ipopt_max_iter,
                      'mu_strategy': settings.ipopt_mu_strategy, 'mu_init': settings.mu_init,
                      'bound_push': settings.bound_push, 'bound_frac': settings.bound_push}},
            starts={'warm': {'ipopt': {'mu_init': settings.warm_mu_init,
                                       'bound_push': settings.warm_bound_push,
                                       'bound_frac': settings.warm_bound_push}}})
    return SolverChoice('fatrop', {
        'print_time': False,
        'fatrop': {'print_level': 0, 'tol': settings.fatrop_tol,
                   'max_iter': settings.fatrop_max_iter, 'mu_init': settings.mu_init,
                   'bound_push': settings.bound_push, 'bound_frac': settings.bound_push}},
        starts={'warm': {'fatrop': {'mu_init': settings.warm_mu_init,
                                    'bound_push': settings.warm_bound_push,
                                    'bound_frac': settings.warm_bound_push}}})


class NavigationNlp:
    """One built problem shape; ``solve`` runs it for one set of parameters and a seed."""

    def __init__(self, shape: NlpShape, solver_settings) -> None:
        if shape.knots < 2:
            raise InputError(f'navigation NLP: need at least 2 knots, got {shape.knots}')
        self.shape = shape
        builder = ProblemBuilder(f'nav_{shape.solver}')
        declare_navigation(builder, shape)
        self.problem: BuiltProblem = builder.build(solver_choice(shape.solver,
                                                                 solver_settings))
        self.build_time_s = self.problem.build_time_s

    def _parameters(self, start, goal, dt, centers, radii, lower, reference, weights):
        slots = self.shape.slots
        count = len(radii)
        if count > slots:
            raise InputError(f'navigation NLP: {count} obstacles exceed the {slots} slots')
        parked = np.tile(np.asarray(lower, float) - _PARKED_OFFSET, (slots, 1))
        all_centers = np.vstack([np.asarray(centers, float).reshape(-1, 2), parked[count:]])
        all_radii = np.concatenate([np.asarray(radii, float), np.zeros(slots - count)])
        parameters = {'start': start, 'goal': goal, 'dt': dt, 'centers': all_centers.T,
                      'radii': all_radii}
        if self.shape.regularise:
            if reference is None:
                raise InputError('navigation NLP: the regulariser needs a reference x_H, u_H')
            parameters.update(x_ref=np.asarray(reference.states, float).T,
                              u_ref=np.asarray(reference.controls, float).T,
                              weights=weights)
        return parameters

    def solve(self, *, start, goal, dt, centers, radii, lower, upper, seed_states,
              seed_controls, reference=None, weights=(0.0, 0.0),
              warm: bool = False) -> NlpSolution:
        """Solve from the seed; obstacle radii here already include any margin.

        ``warm``: the seed lies near a solution (a human seed), so start with the small
        barrier of the warm profile.
        """
        parameters = self._parameters(start, goal, dt, centers, radii, lower, reference,
                                      weights)
        knots = self.shape.knots
        solution = self.problem.solve(
            parameters, {'x': seed_states, 'u': seed_controls},
            warm_start='warm' if warm else 'cold',
            bounds={'x': (np.tile(lower, (knots, 1)), np.tile(upper, (knots, 1)))})
        return NlpSolution(states=solution['x'], controls=solution['u'],
                           stats=solution.stats)


class NlpCache:
    """Built shapes by key, so a study builds each shape once per process."""

    def __init__(self, solver_settings) -> None:
        self._settings = solver_settings
        self._built = {}

    def get(self, shape: NlpShape) -> NavigationNlp:
        """The built problem of ``shape``, built on first use."""
        if shape not in self._built:
            self._built[shape] = NavigationNlp(shape, self._settings)
        return self._built[shape]

    def __len__(self) -> int:
        return len(self._built)
