"""The navigation NLP, built once per shape and solved many times with new parameters.

Point mass, ``x_{k+1} = x_k + dt u_k``; cost ``sum ||u_k||^2 dt`` (or the paper's
``sum ||u_k|| dt``), plus the regulariser ``sum (xi_x ||x_k - x_H,k||^2 +
xi_u ||u_k - u_H,k||^2) dt`` when it is on; start and goal equalities, box bounds and one
clearance constraint per obstacle slot at every interior knot.

A shape is (knots, obstacle slots, regulariser on or off, cost form, obstacle form,
solver). Start, goal, dt, obstacles, the regulariser's reference and weights are
parameters; unused obstacle slots are parked far outside the box with radius 0, so the
same shape serves every obstacle count up to its capacity.

Variables and constraints are in stage order (x_0, u_0, x_1, ..., x_N; per stage the gap
constraint x_{k+1} - x_k - dt u_k first, then that stage's path constraints): the layout
fatrop's manual structure detection takes. IPOPT solves the same layout.
"""

from dataclasses import dataclass
import time

import casadi as ca
import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.solvers.stats import stats_from_casadi

_PARKED_OFFSET = 1.0   # m outside the lower corner where unused obstacle slots wait


@dataclass(frozen=True)
class NlpShape:
    knots: int             # states, start and goal included
    slots: int             # obstacle capacity
    regularise: bool
    cost_form: str         # 'squared' | 'norm'
    obstacle_form: str     # 'squared' | 'distance'
    solver: str            # 'ipopt' | 'fatrop'
    warm: bool = False     # seeded near a solution (human seed): start with a small barrier


@dataclass(frozen=True)
class NlpSolution:
    states: np.ndarray     # (K, 2) m
    controls: np.ndarray   # (K-1, 2) m/s
    stats: object          # solvers.stats.SolverStats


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


def _solver_options(shape, settings, equality, path_rows):
    mu_init = settings.warm_mu_init if shape.warm else settings.mu_init
    bound_push = settings.warm_bound_push if shape.warm else settings.bound_push
    if shape.solver == 'ipopt':
        return {
            'print_time': False,
            'ipopt': {'print_level': 0, 'sb': 'yes', 'tol': settings.ipopt_tol,
                      'max_iter': settings.ipopt_max_iter,
                      'mu_strategy': settings.ipopt_mu_strategy, 'mu_init': mu_init,
                      'bound_push': bound_push, 'bound_frac': bound_push},
        }
    intervals = shape.knots - 1
    return {
        'print_time': False,
        'structure_detection': 'manual',
        'N': intervals,
        'nx': [2] * shape.knots,
        'nu': [2] * intervals + [0],
        'ng': path_rows,
        'equality': equality,
        'fatrop': {'print_level': 0, 'tol': settings.fatrop_tol,
                   'max_iter': settings.fatrop_max_iter, 'mu_init': mu_init,
                   'bound_push': bound_push, 'bound_frac': bound_push},
    }


def _readable_status(casadi_stats):
    """fatrop reports an integer code; name it with CasADi's unified status."""
    casadi_stats = dict(casadi_stats)
    code = casadi_stats.get('return_status')
    if not isinstance(code, str):
        unified = casadi_stats.get('unified_return_status', 'unknown')
        casadi_stats['return_status'] = f'{unified} (code {code})'
    return casadi_stats


class NavigationNlp:
    """One built problem shape; ``solve`` runs it for one set of parameters and a seed."""

    def __init__(self, shape, solver_settings):
        if shape.knots < 2:
            raise InputError(f'navigation NLP: need at least 2 knots, got {shape.knots}')
        self.shape = shape
        started = time.perf_counter()
        self._build(solver_settings)
        self.build_time_s = time.perf_counter() - started

    def _build(self, settings):
        shape = self.shape
        knots, intervals, slots = shape.knots, shape.knots - 1, shape.slots
        states = [ca.SX.sym(f'x{k}', 2) for k in range(knots)]
        controls = [ca.SX.sym(f'u{k}', 2) for k in range(intervals)]
        start, goal, dt = ca.SX.sym('start', 2), ca.SX.sym('goal', 2), ca.SX.sym('dt')
        centers, radii = ca.SX.sym('centers', 2, slots), ca.SX.sym('radii', slots)
        parameters = [start, goal, dt, ca.vec(centers), radii]
        if shape.regularise:
            x_ref, u_ref = ca.SX.sym('x_ref', 2, knots), ca.SX.sym('u_ref', 2, intervals)
            weights = ca.SX.sym('weights', 2)
            parameters += [ca.vec(x_ref), ca.vec(u_ref), weights]

        variables, rows, equality, path_rows = [], [], [], []
        cost = 0
        for k in range(knots):
            variables.append(states[k])
            if k < intervals:
                u = controls[k]
                variables.append(u)
                effort = ca.sumsqr(u) if shape.cost_form == 'squared' else ca.norm_2(u)
                cost += effort * dt
                if shape.regularise:
                    cost += dt * (weights[0] * ca.sumsqr(states[k] - x_ref[:, k])
                                  + weights[1] * ca.sumsqr(u - u_ref[:, k]))
                rows.append(states[k + 1] - states[k] - dt * u)
                equality += [True, True]
            elif shape.regularise:
                cost += dt * weights[0] * ca.sumsqr(states[k] - x_ref[:, k])
            path, path_equality = [], []
            if k == 0:
                path, path_equality = [states[k] - start], [True, True]
            elif k == intervals:
                path, path_equality = [states[k] - goal], [True, True]
            # The squared form has rows for every segment; the distance form for knots
            # 1..N-1 (start and goal are free by the scenario's validation).
            if shape.obstacle_form == 'squared':
                clear_here = k < intervals
            else:
                clear_here = 0 < k < intervals
            if slots and clear_here:
                rows_here = _clearance_rows(states[k], dt * controls[k], centers, radii,
                                            shape.obstacle_form)
                path += rows_here
                path_equality += [False] * slots * len(rows_here)
            rows += path
            equality += path_equality
            path_rows.append(len(path_equality))

        self._equality = np.array(equality)
        self._lbg = np.zeros(len(equality))
        self._ubg = np.where(self._equality, 0.0, np.inf)
        nlp = {'x': ca.vertcat(*variables), 'p': ca.vertcat(*parameters), 'f': cost,
               'g': ca.vertcat(*rows)}
        self._solver = ca.nlpsol(f'nav_{shape.solver}', shape.solver, nlp,
                                 _solver_options(shape, settings, equality, path_rows))

    def _parameters(self, start, goal, dt, centers, radii, lower, reference, weights):
        slots = self.shape.slots
        count = len(radii)
        if count > slots:
            raise InputError(f'navigation NLP: {count} obstacles exceed the {slots} slots')
        parked = np.tile(np.asarray(lower, float) - _PARKED_OFFSET, (slots, 1))
        all_centers = np.vstack([np.asarray(centers, float).reshape(-1, 2), parked[count:]])
        all_radii = np.concatenate([np.asarray(radii, float), np.zeros(slots - count)])
        parts = [start, goal, [dt], all_centers.reshape(-1), all_radii]
        if self.shape.regularise:
            if reference is None:
                raise InputError('navigation NLP: the regulariser needs a reference x_H, u_H')
            parts += [reference.states.reshape(-1), reference.controls.reshape(-1), weights]
        return np.concatenate([np.asarray(part, float).reshape(-1) for part in parts])

    def _stagewise(self, states, controls):
        knots = self.shape.knots
        flat = np.zeros(4 * knots - 2)
        for k in range(knots):
            flat[4 * k:4 * k + 2] = states[k]
            if k < knots - 1:
                flat[4 * k + 2:4 * k + 4] = controls[k]
        return flat

    def _split(self, flat):
        knots = self.shape.knots
        flat = np.asarray(flat, float).reshape(-1)
        states = np.array([flat[4 * k:4 * k + 2] for k in range(knots)])
        controls = np.array([flat[4 * k + 2:4 * k + 4] for k in range(knots - 1)])
        return states, controls

    def solve(self, *, start, goal, dt, centers, radii, lower, upper, seed_states,
              seed_controls, reference=None, weights=(0.0, 0.0)):
        """Solve from the seed; obstacle radii here already include any margin."""
        parameters = self._parameters(start, goal, dt, centers, radii, lower, reference,
                                      weights)
        knots = self.shape.knots
        lbx = self._stagewise(np.tile(lower, (knots, 1)), np.full((knots - 1, 2), -np.inf))
        ubx = self._stagewise(np.tile(upper, (knots, 1)), np.full((knots - 1, 2), np.inf))
        seed = self._stagewise(seed_states, seed_controls)
        started = time.perf_counter()
        result = self._solver(x0=seed, p=parameters, lbx=lbx, ubx=ubx, lbg=self._lbg,
                              ubg=self._ubg)
        wall_time = time.perf_counter() - started
        states, controls = self._split(result['x'])
        stats = stats_from_casadi(self.shape.solver, _readable_status(self._solver.stats()),
                                  float(result['f']), wall_time)
        return NlpSolution(states=states, controls=controls, stats=stats)


class NlpCache:
    """Built shapes by key, so a study builds each shape once per process."""

    def __init__(self, solver_settings):
        self._settings = solver_settings
        self._built = {}

    def get(self, shape):
        if shape not in self._built:
            self._built[shape] = NavigationNlp(shape, self._settings)
        return self._built[shape]

    def __len__(self):
        return len(self._built)
