"""Transcription of the push as an NLP (or MINLP), built once per shape, solved many times.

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
box), start fixed, final box pose inside the goal box.

Contact, by the ``modes`` switch:

- ``fixed`` (C4): per interval a face and stick / slide_pos / slide_neg from z_H. A contact
  interval has one force ``(f_n, f_t)``, the pusher on the face plane at both its knots,
  the contact point within the face, ``f_n >= 0``; stick: ``|f_t| <= mu f_n`` and zero
  slip; slide: ``f_t = +-mu f_n`` and slip of that sign. Free intervals have no force.
- ``free`` (C1..C3): forces on all four faces with the complementarity conditions
  ``|f_n * gap| <= eps`` at both knots, ``f_n * (s^2 - w^2) <= eps`` (contact inside the
  face), and the slip split ``slip = v+ - v-`` with ``v+ (mu f_n - f_t) <= eps``,
  ``v- (mu f_n + f_t) <= eps``; ``eps`` is a parameter that the homotopy tightens.
- ``binary`` (C5): per interval and face a binary contact variable ``z`` and per interval
  two binary slide variables, with big-M forms of the same conditions (bonmin).

Start, goal, workspace and dt are bounds and parameters; walls are parameter slots per
knot (unused slots are parked far away with radius 0), so one shape serves many scenes.
Each knot holds the ``slots`` wall circles nearest to the seed's box and pusher there, not
every circle of the scene: a wall row far from the motion is never active but costs
IPOPT a slack and a multiplier per iteration. After a solve the circles are chosen again
around the solution; if one left out comes within ``wall_reselect_distance`` of the box
or the pusher, the NLP is solved again (warm) with the new choice.
"""

import contextlib
from dataclasses import dataclass
import os
import sys
import time

import casadi as ca
import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distances
from shared_autonomy_planner.solvers.stats import SolverStats, stats_from_casadi

_PARKED = np.array([-10.0, -10.0])   # m, where unused wall slots wait
_BIG_GAP = 0.5                       # m, big-M for gaps (far larger than any scene)
# a pushing interval's midpoint lies on the face only to first order when the box turns
_MIDPOINT_SLACK = 1e-3               # in units of the (dimensionless) box clearance


MODE_FREE_SLIP = 4   # pattern mode: the face is fixed, stick/slide chosen by the solver


@dataclass(frozen=True)
class NlpShape:
    knots: int                 # intervals K
    slots: int                 # wall-circle capacity per knot
    modes: str                 # 'free' | 'fixed' | 'binary'
    regularise: bool
    pattern: tuple | None      # fixed: per interval (face or -1, mode code 0..3, or
    #                            MODE_FREE_SLIP: the face fixed, stick or slide left free)
    solver: str = 'ipopt'


@dataclass(frozen=True)
class NlpSolution:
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


class _Layout:
    """Decision variables with default bounds, constraints with bounds, in build order."""

    def __init__(self):
        self.blocks, self.lower, self.upper, self.discrete = [], [], [], []
        self.rows, self.row_lower, self.row_upper = [], [], []
        self.size = 0

    def variable(self, name, count, lower=-np.inf, upper=np.inf, discrete=False):
        symbol = ca.SX.sym(name, count)
        self.blocks.append(symbol)
        self.lower.extend([lower] * count)
        self.upper.extend([upper] * count)
        self.discrete.extend([discrete] * count)
        start = self.size
        self.size += count
        return symbol, slice(start, start + count)

    def constrain(self, expression, lower, upper):
        expression = ca.vec(expression)
        count = expression.numel()
        self.rows.append(expression)
        self.row_lower.extend(np.broadcast_to(lower, count).tolist())
        self.row_upper.extend(np.broadcast_to(upper, count).tolist())

    def equal(self, expression):
        self.constrain(expression, 0.0, 0.0)


class PushNlp:
    """One transcription shape with its solver; ``solve`` takes the scene and the seed."""

    def __init__(self, shape, model, settings):
        self.shape = shape
        self.model = model
        self.settings = settings
        self.params = model.params
        problem = settings.problem
        layout = _Layout()
        knots = shape.knots
        parameter_dt = ca.SX.sym('dt')
        speed_limit = ca.SX.sym('v_max')
        centers = ca.SX.sym('centers', 2, shape.slots * (knots + 1))
        radii = ca.SX.sym('radii', shape.slots * (knots + 1))
        relaxation = ca.SX.sym('eps')
        reference_x = ca.SX.sym('x_ref', 5, knots + 1)
        reference_u = ca.SX.sym('u_ref', 2, knots)
        xi_x, xi_u = ca.SX.sym('xi_x'), ca.SX.sym('xi_u')
        parameters = [parameter_dt, speed_limit, ca.vec(centers), radii, relaxation,
                      ca.vec(reference_x), ca.vec(reference_u), xi_x, xi_u]
        self._q_slices, self._p_slices, self._u_slices, self._force_slices = [], [], [], []
        self._slip_penalty = 0
        self._slip_split = []    # free modes: (slip expression, v+ slice, v- slice)
        self._slides = {}
        q, p, u, forces = [], [], [], []
        for k in range(knots + 1):
            q_k, q_slice = layout.variable(f'q{k}', 3)
            p_k, p_slice = layout.variable(f'p{k}', 2)
            q.append(q_k)
            p.append(p_k)
            self._q_slices.append(q_slice)
            self._p_slices.append(p_slice)
            if k == knots:
                break
            u_k, u_slice = layout.variable(f'u{k}', 2)
            u.append(u_k)
            self._u_slices.append(u_slice)
            forces.append(self._force_variables(layout, k))
        cost = 0
        for k in range(knots):
            # implicit midpoint (second order): twist and slip at the interval's midpoint
            middle_q, middle_p = 0.5 * (q[k] + q[k + 1]), 0.5 * (p[k] + p[k + 1])
            twist = 0
            for face, (force, _) in forces[k].items():
                twist += model.body_twist[face](middle_q, middle_p, force)
            layout.equal(p[k + 1] - p[k] - parameter_dt * u[k])
            layout.equal(q[k + 1] - q[k]
                         - parameter_dt * model.world_twist(middle_q, twist))
            layout.constrain(ca.sumsqr(u[k]) - speed_limit ** 2, -np.inf, 0.0)
            self._contact_rows(layout, k, q, p, u[k], forces, twist, relaxation,
                               (middle_q, middle_p))
            cost += problem.control_weight * ca.sumsqr(u[k]) * parameter_dt
            for force, _ in forces[k].values():
                cost += problem.force_weight * ca.sumsqr(force) * parameter_dt
            if shape.regularise:
                state = ca.vertcat(q[k + 1], p[k + 1])
                cost += xi_x * ca.sumsqr(state - reference_x[:, k + 1]) * parameter_dt
                cost += xi_u * ca.sumsqr(u[k] - reference_u[:, k]) * parameter_dt
        for k in range(1, knots + 1):
            layout.constrain(model.box_clearance(q[k], p[k], self.params.pusher_radius),
                             0.0, np.inf)
            # and half-way along each interval, so that the pusher cannot cut a corner of
            # the box between two knots (push_step would see it touch and push there)
            if shape.modes != 'fixed' or shape.pattern[k - 1][0] < 0:
                middle_q, middle_p = 0.5 * (q[k - 1] + q[k]), 0.5 * (p[k - 1] + p[k])
                layout.constrain(model.box_clearance(middle_q, middle_p,
                                                     self.params.pusher_radius),
                                 -_MIDPOINT_SLACK, np.inf)
            for slot in range(k * shape.slots, (k + 1) * shape.slots):
                grown = radii[slot] + problem.clearance_margin
                layout.constrain(ca.sumsqr(p[k] - centers[:, slot])
                                 - (grown + self.params.pusher_radius) ** 2, 0.0, np.inf)
                layout.constrain(model.box_clearance(q[k], centers[:, slot], grown), 0.0, np.inf)
        cost += problem.slip_weight * self._slip_penalty * parameter_dt
        self.layout = layout
        nlp = {'x': ca.vertcat(*layout.blocks), 'f': cost, 'g': ca.vertcat(*layout.rows),
               'p': ca.vertcat(*parameters)}
        self._solvers = {}
        self._nlp = nlp
        self._slip_of = None
        if self._slip_split:
            self._slip_of = ca.Function('slip_of', [nlp['x']], [ca.vertcat(
                *[slip for slip, _, _ in self._slip_split])])

    # --- building ---------------------------------------------------------------------

    def _force_variables(self, layout, k):
        """Per face in use at interval k: (force symbol, extra symbols dict)."""
        limit = self.settings.problem.max_normal_force
        shape = self.shape
        if shape.modes == 'fixed':
            face, mode = shape.pattern[k]
            if face < 0:
                return {}
            force, slice_ = layout.variable(f'f{k}', 2, -limit, limit)
            layout.lower[slice_.start] = 0.0
            self._force_slices.append((k, face, slice_))
            extras = {}
            if mode == MODE_FREE_SLIP:   # the slip split of the free modes, on one face
                extras['slip_pos'], extras['pos_slice'] = layout.variable(f'vp{k}', 1, 0.0)
                extras['slip_neg'], extras['neg_slice'] = layout.variable(f'vn{k}', 1, 0.0)
                self._slip_penalty = self._slip_penalty + extras['slip_pos'] + \
                    extras['slip_neg']
            return {face: (force, extras)}
        result = {}
        for face in range(4):
            force, slice_ = layout.variable(f'f{k}_{face}', 2, -limit, limit)
            layout.lower[slice_.start] = 0.0
            self._force_slices.append((k, face, slice_))
            extras = {}
            if shape.modes == 'free':
                extras['slip_pos'], extras['pos_slice'] = layout.variable(f'vp{k}_{face}',
                                                                          1, 0.0)
                extras['slip_neg'], extras['neg_slice'] = layout.variable(f'vn{k}_{face}',
                                                                          1, 0.0)
                self._slip_penalty = self._slip_penalty + extras['slip_pos'] + \
                    extras['slip_neg']
            else:
                extras['contact'], _ = layout.variable(f'z{k}_{face}', 1, 0.0, 1.0, True)
            result[face] = (force, extras)
        if shape.modes == 'binary':
            self._slides[k] = layout.variable(f'sigma{k}', 2, 0.0, 1.0, True)[0]
        return result

    def _contact_rows(self, layout, k, q, p, u, forces, twist, relaxation, middle):
        model, mu = self.model, self.params.mu_p
        margin = self.settings.problem.face_margin
        # push_step touches within its contact tolerance, so a real approach starts
        # pushing there: contacts are planned at that gap, not at zero
        offset = self.settings.problem.contact_gap
        gaps_now, coordinates = model.face_gaps(q[k], p[k])
        gaps_next, _ = model.face_gaps(q[k + 1], p[k + 1])
        gaps_now, gaps_next = gaps_now - offset, gaps_next - offset
        interval = forces[k]
        if self.shape.modes == 'fixed':
            face, mode = self.shape.pattern[k]
            if face < 0:
                return
            force, extras = interval[face]
            width = self.params.face_half_width(face) - margin
            previous = self.shape.pattern[k - 1][0] if k > 0 else -1
            if previous != face:
                layout.equal(gaps_now[face])
            layout.equal(gaps_next[face])
            layout.constrain(coordinates[face] ** 2 - width ** 2, -np.inf, 0.0)
            slip = model.slip_velocity[face](*middle, u, twist)
            if mode == MODE_FREE_SLIP:
                # inside the friction cone; slip only on its edge (complementarity,
                # relaxed by the homotopy's relaxation as in the free modes)
                layout.constrain(ca.vertcat(mu * force[0] - force[1], mu * force[0] + force[1]),
                                 0.0, np.inf)
                layout.equal(slip - extras['slip_pos'] + extras['slip_neg'])
                self._slip_split.append((slip, extras['pos_slice'], extras['neg_slice']))
                layout.constrain(ca.vertcat(
                    extras['slip_pos'] * (mu * force[0] - force[1]),
                    extras['slip_neg'] * (mu * force[0] + force[1])) - relaxation,
                    -np.inf, 0.0)
                return
            if mode == 1:
                layout.constrain(ca.vertcat(mu * force[0] - force[1], mu * force[0] + force[1]),
                                 0.0, np.inf)
                layout.equal(slip)
            else:
                sign = 1.0 if mode == 2 else -1.0
                layout.equal(force[1] - sign * mu * force[0])
                layout.constrain(sign * slip, 0.0, np.inf)
            return
        if self.shape.modes == 'free':
            for face in range(4):
                force, extras = interval[face]
                width = self.params.face_half_width(face) - margin
                slip = model.slip_velocity[face](*middle, u, twist)
                layout.constrain(ca.vertcat(mu * force[0] - force[1], mu * force[0] + force[1]),
                                 0.0, np.inf)
                products = ca.vertcat(force[0] * gaps_now[face], force[0] * gaps_next[face])
                layout.constrain(products - relaxation, -np.inf, 0.0)
                layout.constrain(products + relaxation, 0.0, np.inf)
                layout.constrain(force[0] * (coordinates[face] ** 2 - width ** 2) - relaxation,
                                 -np.inf, 0.0)
                layout.equal(slip - extras['slip_pos'] + extras['slip_neg'])
                self._slip_split.append((slip, extras['pos_slice'], extras['neg_slice']))
                layout.constrain(ca.vertcat(
                    extras['slip_pos'] * (mu * force[0] - force[1]),
                    extras['slip_neg'] * (mu * force[0] + force[1])) - relaxation,
                    -np.inf, 0.0)
            return
        # binary: big-M forms; at most one face, at most one slide direction
        limit = self.settings.problem.max_normal_force
        sigma = self._slides[k]
        contacts = [interval[face][1]['contact'] for face in range(4)]
        layout.constrain(ca.sum1(ca.vertcat(*contacts)), -np.inf, 1.0)
        layout.constrain(sigma[0] + sigma[1] - ca.sum1(ca.vertcat(*contacts)), -np.inf, 0.0)
        slip_limit = 4.0 * self.settings.problem.max_normal_force
        for face in range(4):
            force, extras = interval[face]
            z = extras['contact']
            width = self.params.face_half_width(face) - margin
            slip = model.slip_velocity[face](*middle, u, twist)
            layout.constrain(force[0] - limit * z, -np.inf, 0.0)
            layout.constrain(ca.vertcat(mu * force[0] - force[1], mu * force[0] + force[1]),
                             0.0, np.inf)
            for gap in (gaps_now[face], gaps_next[face]):
                layout.constrain(ca.vertcat(gap - _BIG_GAP * (1 - z), -gap - _BIG_GAP * (1 - z)),
                                 -np.inf, 0.0)
            layout.constrain(coordinates[face] ** 2 - width ** 2 - _BIG_GAP * (1 - z),
                             -np.inf, 0.0)
            # stick (no sigma): zero slip; slide_pos: f_t = mu f_n, slip >= 0; slide_neg
            free_slip = slip_limit * (1 - z + sigma[0] + sigma[1])
            layout.constrain(ca.vertcat(slip - free_slip, -slip - free_slip), -np.inf, 0.0)
            for index, sign in ((0, 1.0), (1, -1.0)):
                off = 1 - sigma[index]
                layout.constrain(ca.vertcat(
                    sign * force[1] - mu * force[0] + 2 * limit * off,
                    sign * slip + slip_limit * (off + 1 - z)), 0.0, np.inf)

    # --- solving ----------------------------------------------------------------------

    def _solver(self, start):
        """The solver for a start: 'cold' (straight seed), 'seed' (a human seed, no
        multipliers) or 'step' (a homotopy or wall step from the previous solution)."""
        key = start
        if key not in self._solvers:
            options = self._options(start)
            plugin = 'bonmin' if self.shape.modes == 'binary' else 'ipopt'
            self._solvers[key] = ca.nlpsol(f'push_{self.shape.modes}', plugin, self._nlp,
                                           options)
        return self._solvers[key]

    def _options(self, start):
        solver = self.settings.solver
        if self.shape.modes == 'binary':
            return {'discrete': self.layout.discrete, 'print_time': False,
                    'bonmin': {'print_level': 0, 'time_limit': solver.bonmin_time_limit_s,
                               'algorithm': solver.bonmin_algorithm,
                               'bb_log_level': 0, 'nlp_log_level': 0, 'lp_log_level': 0,
                               'tol': solver.ipopt_tol, 'max_iter': solver.bonmin_node_max_iter,
                               'obj_scaling_factor': solver.objective_scaling}}
        ipopt = {'print_level': 0, 'sb': 'yes', 'tol': solver.ipopt_tol,
                 'max_iter': solver.ipopt_max_iter,
                 'obj_scaling_factor': solver.objective_scaling}
        if start in ('seed', 'step'):
            mu_init = solver.free_warm_mu_init if self.shape.modes == 'free' \
                else solver.warm_mu_init
            ipopt.update({'mu_init': mu_init,
                          'bound_push': solver.warm_bound_push,
                          'bound_frac': solver.warm_bound_push})
            # only a seed: from a previous solution (C1's homotopy) the warm start
            # point with its multipliers took fig4's C1 from 1259 to 2831 iterations
            if start == 'seed' and self.shape.modes == 'free' and \
                    solver.free_warm_start_point:
                ipopt.update({'warm_start_init_point': 'yes',
                              'warm_start_bound_push': solver.warm_bound_push,
                              'warm_start_bound_frac': solver.warm_bound_push,
                              'warm_start_mult_bound_push': solver.warm_mult_bound_push})
        else:
            ipopt['mu_init'] = solver.cold_mu_init
        return {'print_time': False, 'ipopt': ipopt}

    def bounds(self, scenario):
        """Variable bounds of this scene: start fixed, goal box, workspace."""
        lower = np.array(self.layout.lower, dtype=float)
        upper = np.array(self.layout.upper, dtype=float)
        fraction = self.settings.problem.goal_fraction
        position = fraction * scenario.goal.position_tolerance / np.sqrt(2.0)
        yaw = fraction * scenario.goal.yaw_tolerance
        # the box centre cannot leave the pusher's reach by more than a box diagonal
        reach = float(np.hypot(*scenario.box.size))
        start_yaw = scenario.box.start[2]
        for u_slice in self._u_slices:
            lower[u_slice] = -scenario.pusher.max_speed
            upper[u_slice] = scenario.pusher.max_speed
        for k, (q_slice, p_slice) in enumerate(zip(self._q_slices, self._p_slices,
                                                   strict=True)):
            lower[p_slice] = scenario.workspace.lower
            upper[p_slice] = scenario.workspace.upper
            lower[q_slice] = [*(np.array(scenario.workspace.lower) - reach), start_yaw - np.pi]
            upper[q_slice] = [*(np.array(scenario.workspace.upper) + reach), start_yaw + np.pi]
            if k == 0:
                lower[q_slice] = upper[q_slice] = scenario.box.start
                lower[p_slice] = upper[p_slice] = scenario.pusher.start
            if k == self.shape.knots:
                goal = np.array(scenario.goal.pose)
                lower[q_slice] = goal - [position, position, yaw]
                upper[q_slice] = goal + [position, position, yaw]
        return lower, upper

    def wall_selection(self, scenario, box_pose, pusher_xy, used=None):
        """Per knot the indices of the ``slots`` wall circles nearest to box and pusher
        (all of them when the scene has no more), and the smallest clearance of a circle
        that ``used`` (a previous selection) left out at its knot (inf without one)."""
        centers, radii = scenario.obstacle_arrays()
        knots, slots = self.shape.knots, self.shape.slots
        if not len(radii):
            return [np.zeros(0, dtype=int)] * (knots + 1), np.inf
        distances = _wall_distances(box_pose, pusher_xy, centers, radii,
                                    np.asarray(self.params.half_size),
                                    self.params.pusher_radius)
        order = np.argsort(distances, axis=1)
        chosen = [order[k, :slots] for k in range(knots + 1)]
        left_out = np.inf
        if used is not None:
            for k in range(1, knots + 1):
                outside = np.ones(len(radii), dtype=bool)
                outside[used[k]] = False
                if np.any(outside):
                    left_out = min(left_out, float(np.min(distances[k, outside])))
        return chosen, left_out

    def parameter_vector(self, scenario, relaxation, reference=None, selection=None):
        centers, radii = scenario.obstacle_arrays()
        knots, slots = self.shape.knots, self.shape.slots
        if selection is None:
            if len(radii) > slots:
                raise InputError(f'{len(radii)} wall circles exceed the {slots} slots')
            selection = [np.arange(len(radii))] * (knots + 1)
        slot_centers = np.tile(_PARKED[:, None], (1, slots * (knots + 1)))
        slot_radii = np.zeros(slots * (knots + 1))
        for k, chosen in enumerate(selection):
            start = k * slots
            slot_centers[:, start:start + len(chosen)] = centers[chosen].T
            slot_radii[start:start + len(chosen)] = radii[chosen]
        reference_x = np.zeros((5, knots + 1))
        reference_u = np.zeros((2, knots))
        if reference is not None:
            reference_x = np.vstack([reference.box_pose.T, reference.pusher_xy.T])
            reference_u = reference.pusher_velocity[:knots].T
        problem = self.settings.problem
        return np.concatenate([
            [scenario.horizon.duration / knots, scenario.pusher.max_speed],
            slot_centers.T.ravel(), slot_radii, [relaxation],
            reference_x.T.ravel(), reference_u.T.ravel(),
            [problem.state_weight, problem.reference_control_weight]])

    def initial_guess(self, box_pose, pusher_xy, pusher_velocity, forces):
        guess = np.zeros(self.layout.size)
        for k, (q_slice, p_slice) in enumerate(zip(self._q_slices, self._p_slices,
                                                   strict=True)):
            guess[q_slice] = box_pose[k]
            guess[p_slice] = pusher_xy[k]
        for k, u_slice in enumerate(self._u_slices):
            guess[u_slice] = pusher_velocity[k]
        for k, face, f_slice in self._force_slices:
            guess[f_slice] = forces[k, face]
        return self._with_slip_split(guess)

    def _with_slip_split(self, guess):
        """Free modes: the slip split ``v+ - v-`` of the guess equal to its slip (the
        positive and negative parts), so that the seed satisfies those rows."""
        if self._slip_of is None:
            return guess
        slips = np.array(self._slip_of(guess)).ravel()
        for slip, (_, pos_slice, neg_slice) in zip(slips, self._slip_split, strict=True):
            guess[pos_slice] = max(slip, 0.0)
            guess[neg_slice] = max(-slip, 0.0)
        return guess

    def solve(self, scenario, guess, relaxations=(0.0,), reference=None, warm=False):
        """Solve from ``guess``; free modes run the homotopy over ``relaxations``.

        Then, while a wall circle left out of a knot's slots comes closer than
        ``wall_reselect_distance``, solve again (warm, at the last relaxation) with the
        circles chosen around the solution.
        """
        lower, upper = self.bounds(scenario)
        guess = np.clip(guess, lower, upper)
        total_iterations, total_time, per_step = 0, 0.0, []
        stats = None
        result = None
        dual_x, dual_g = None, None
        problem = self.settings.problem
        selection, _ = self.wall_selection(scenario, *self._states(guess))
        steps = [(relaxation, 'step' if index else 'seed' if warm else 'cold')
                 for index, relaxation in enumerate(relaxations)]
        while steps:
            relaxation, start = steps.pop(0)
            if per_step:    # a homotopy step: the circles nearest to the last solution
                chosen, _ = self.wall_selection(scenario, *self._states(guess))
                if any(set(a) != set(b) for a, b in zip(chosen, selection, strict=True)):
                    selection = chosen
                    dual_x, dual_g = None, None   # the rows now mean other circles
            solver = self._solver(start)
            arguments = {'x0': guess, 'lbx': lower, 'ubx': upper,
                         'lbg': self.layout.row_lower, 'ubg': self.layout.row_upper,
                         'p': self.parameter_vector(scenario, relaxation, reference,
                                                    selection)}
            if dual_x is not None:
                arguments.update(lam_x0=dual_x, lam_g0=dual_g)
            started = time.perf_counter()
            with _native_stdout_silenced(self.shape.modes == 'binary'):
                result = solver(**arguments)
            elapsed = time.perf_counter() - started
            stats = stats_from_casadi(self.shape.solver if self.shape.modes != 'binary'
                                      else 'bonmin', solver.stats(), float(result['f']),
                                      elapsed)
            total_iterations += max(stats.iterations, 0)
            total_time += elapsed
            per_step.append(stats.iterations)
            guess = np.array(result['x']).ravel()
            dual_x, dual_g = result['lam_x'], result['lam_g']
            if not steps and len(per_step) < len(relaxations) + problem.wall_reselections:
                chosen, left_out = self.wall_selection(scenario, *self._states(guess),
                                                       used=selection)
                if left_out < problem.wall_reselect_distance:
                    steps.append((relaxation, 'step'))
        stats = SolverStats(solver=stats.solver, converged=stats.converged,
                            status=stats.status, iterations=total_iterations,
                            solve_time_s=total_time, cost=stats.cost)
        return self._unpack(guess, stats, tuple(per_step))

    def _states(self, values):
        """Box poses (K+1, 3) and pusher positions (K+1, 2) of a decision vector."""
        return (np.array([values[s] for s in self._q_slices]),
                np.array([values[s] for s in self._p_slices]))

    def _unpack(self, values, stats, per_step):
        knots = self.shape.knots
        forces = np.zeros((knots, 4, 2))
        for k, face, f_slice in self._force_slices:
            forces[k, face] = values[f_slice]
        return NlpSolution(
            box_pose=np.array([values[s] for s in self._q_slices]),
            pusher_xy=np.array([values[s] for s in self._p_slices]),
            pusher_velocity=np.array([values[s] for s in self._u_slices]),
            forces=forces, stats=stats, iterations_per_step=per_step)


def _wall_distances(box_pose, pusher_xy, centers, radii, half_size, pusher_radius):
    """(K+1, n): per knot and wall circle, the smaller clearance of box and pusher, m."""
    box_distance = box_circle_distances(box_pose, half_size, centers)
    pusher_distance = np.linalg.norm(centers[None, :, :] - pusher_xy[:, None, :], axis=-1) \
        - pusher_radius
    return np.minimum(box_distance, pusher_distance) - radii[None, :]
