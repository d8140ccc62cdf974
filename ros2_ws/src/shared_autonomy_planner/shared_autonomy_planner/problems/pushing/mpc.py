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
inside the workspace (bounds), the pusher outside the box on free knots, pusher and box
clear of the ``slots`` nearest wall circles (the same circles at every knot of a
horizon). Variables and rows are in stage order (x_0, u_0, x_1, ..., x_N; per stage the
dynamics rows first): fatrop's manual structure; IPOPT solves the same problem.
"""

from dataclasses import dataclass
import math
import time

import casadi as ca
import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.demonstration import MODE_SLIDE_NEG, MODE_SLIDE_POS
from shared_autonomy_planner.problems.pushing.model import PushModel
from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distances
from shared_autonomy_planner.solvers.stats import stats_from_casadi

MPC_SOLVERS = ('fatrop', 'ipopt')
_PARKED = np.array([-10.0, -10.0])   # m, where unused wall slots wait
_NX, _NU = 5, 4


@dataclass(frozen=True)
class MpcSettings:
    """The receding-horizon problem: horizon, weights, bands and solver."""

    intervals: int = 10               # N: intervals of the horizon (the reference's dt each)
    solver: str = 'fatrop'            # 'fatrop' (stage-wise) or 'ipopt'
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
    tol: float = 1e-5                 # solver tolerance
    max_iter: int = 60                # solver iterations; more: the cycle failed

    def __post_init__(self):
        if isinstance(self.intervals, bool) or not isinstance(self.intervals, int) or \
                not 2 <= self.intervals <= 60:
            raise InputError(f'mpc horizon intervals must be an integer in [2, 60], '
                             f'got {self.intervals!r}')
        if self.solver not in MPC_SOLVERS:
            raise InputError(f'mpc solver must be one of {", ".join(MPC_SOLVERS)}, '
                             f'got {self.solver!r}')
        if self.wall_slots < 0 or self.max_iter < 1:
            raise InputError('mpc wall_slots must be >= 0 and max_iter >= 1')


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


@dataclass(frozen=True)
class MpcSolution:
    box_pose: np.ndarray       # (N+1, 3)
    pusher_xy: np.ndarray      # (N+1, 2)
    pusher_velocity: np.ndarray    # (N, 2)
    forces: np.ndarray         # (N, 2) (f_n, f_t), model units
    stats: object              # solvers.stats.SolverStats
    dt: float

    def shifted(self, steps):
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

    # --- building ---------------------------------------------------------------------

    def _build(self):
        settings, params = self.settings, self.params
        model = PushModel(params)
        n, slots = settings.intervals, settings.wall_slots
        dt = ca.SX.sym('dt')
        v_max = ca.SX.sym('v_max')
        measured = ca.SX.sym('x_now', _NX)
        goal = ca.SX.sym('goal', 3)
        goal_share = ca.SX.sym('goal_share')
        ref_x = ca.SX.sym('x_ref', _NX, n + 1)
        ref_v = ca.SX.sym('v_ref', 2, n)
        normals = ca.SX.sym('normal', 2, n)
        depths = ca.SX.sym('depth', n)
        contact = ca.SX.sym('contact', n)
        slide = ca.SX.sym('slide', n)
        centers = ca.SX.sym('centers', 2, slots)
        radii = ca.SX.sym('radii', slots)
        parameters = [dt, v_max, measured, goal, goal_share, ca.vec(ref_x), ca.vec(ref_v),
                      ca.vec(normals), depths, contact, slide, ca.vec(centers), radii]
        mu = params.mu_p
        states = [ca.SX.sym(f'x{j}', _NX) for j in range(n + 1)]
        controls = [ca.SX.sym(f'u{j}', _NU) for j in range(n)]
        variables, rows, equality, stage_rows = [], [], [], []
        # switching rows: name -> list of row indices (filled in build order)
        self._rows = {name: [] for name in ('cone', 'slip', 'gap', 'coordinate', 'outside',
                                            'at_most_0', 'at_least_0')}
        self._row_meta = {name: [] for name in self._rows}
        cost = 0

        def add(expression, is_equality, kind=None, meta=None):
            expression = ca.vec(expression)
            start = sum(int(r.numel()) for r in rows)
            rows.append(expression)
            equality.extend([is_equality] * expression.numel())
            if kind is not None:
                self._rows[kind].extend(range(start, start + expression.numel()))
                self._row_meta[kind].extend([meta] * expression.numel())
            return expression.numel()

        def face_rows(x, interval, end):
            gap, coordinate = model.contact_on(x[:3], x[3:], normals[:, interval],
                                               depths[interval])
            count = add(gap, False, 'gap', (interval, end))
            return count + add(coordinate ** 2, False, 'coordinate', (interval, end))

        def derivative(x, force, interval):
            twist = contact[interval] * model.twist_on(x[:3], x[3:], force,
                                                       normals[:, interval], depths[interval])
            return twist

        for j in range(n + 1):
            x = states[j]
            variables.append(x)
            path = 0
            if j < n:
                u = controls[j]
                variables.append(u)
                velocity, f_n, free_t = u[:2], u[2], u[3]
                stick = 1 - ca.fabs(slide[j])
                f_t = slide[j] * mu * f_n + stick * free_t
                force = ca.vertcat(f_n, f_t)
                twist = derivative(x, force, j)
                rate = ca.vertcat(model.world_twist(x[:3], twist), velocity)
                middle = x + 0.5 * dt * rate
                middle_twist = derivative(middle, force, j)
                middle_rate = ca.vertcat(model.world_twist(middle[:3], middle_twist), velocity)
                add(states[j + 1] - x - dt * middle_rate, True)
                cost += settings.velocity_weight * ca.sumsqr(velocity - ref_v[:, j])
                cost += settings.force_weight * (f_n ** 2 + free_t ** 2)
                if j == 0:
                    path += add(x - measured, True)
                path += add(ca.sumsqr(velocity) - v_max ** 2, False, 'at_most_0')
                path += add(ca.vertcat(mu * f_n - f_t, mu * f_n + f_t), False, 'cone', j)
                slip = model.slip_on(middle[:3], middle[3:], velocity, middle_twist,
                                     normals[:, j], depths[j])
                path += add(slip, False, 'slip', j)
            if j > 0:
                cost += settings.box_weight * ca.sumsqr(x[:2] - ref_x[:2, j])
                cost += settings.yaw_weight * (x[2] - ref_x[2, j]) ** 2
                cost += settings.pusher_weight * ca.sumsqr(x[3:] - ref_x[3:, j])
                path += face_rows(x, j - 1, True)
                if j < n:
                    path += face_rows(x, j, False)
                path += add(model.box_clearance(x[:3], x[3:], params.pusher_radius), False,
                            'outside', j)
                for slot in range(slots):
                    grown = radii[slot] + settings.clearance_margin
                    path += add(ca.sumsqr(x[3:] - centers[:, slot])
                                - (grown + params.pusher_radius) ** 2, False, 'at_least_0')
                    path += add(model.box_clearance(x[:3], centers[:, slot], grown), False,
                                'at_least_0')
            if j == n:
                # towards the reference's knot, and towards the goal as the horizon
                # reaches past the reference's end
                target = (1 - goal_share) * ref_x[:3, j] + goal_share * goal
                cost += settings.terminal_weight * ca.sumsqr(x[:2] - target[:2])
                cost += settings.terminal_yaw_weight * (x[2] - target[2]) ** 2
            stage_rows.append(path)
        self._equality = np.array(equality)
        self._count = len(equality)
        nlp = {'x': ca.vertcat(*variables), 'p': ca.vertcat(*parameters), 'f': cost,
               'g': ca.vertcat(*rows)}
        self._solver = ca.nlpsol(f'push_mpc_{settings.solver}', settings.solver, nlp,
                                 self._options(stage_rows, equality))

    def _options(self, stage_rows, equality):
        settings = self.settings
        if settings.solver == 'ipopt':
            return {'print_time': False,
                    'ipopt': {'print_level': 0, 'sb': 'yes', 'tol': settings.tol,
                              'max_iter': settings.max_iter, 'mu_init': 1e-3,
                              'warm_start_init_point': 'no', 'bound_push': 1e-6,
                              'bound_frac': 1e-6}}
        n = settings.intervals
        return {'print_time': False, 'structure_detection': 'manual', 'N': n,
                'nx': [_NX] * (n + 1), 'nu': [_NU] * n + [0], 'ng': stage_rows,
                'equality': [bool(value) for value in equality],
                'fatrop': {'print_level': 0, 'tol': settings.tol,
                           'max_iter': settings.max_iter, 'mu_init': 1e-3,
                           'bound_push': 1e-6, 'bound_frac': 1e-6}}

    # --- solving ----------------------------------------------------------------------

    def solve(self, box_pose, pusher_xy, reference, warm=None):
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
        lbg, ubg = self._row_bounds(schedule)
        lbx, ubx = self._variable_bounds()
        seed = warm if warm is not None else None
        guess = self._guess(measured, reference, seed)
        parameters = self._parameters(measured, reference)
        started = time.perf_counter()
        result = self._solver(x0=np.clip(guess, lbx, ubx), p=parameters, lbx=lbx, ubx=ubx,
                              lbg=lbg, ubg=ubg)
        elapsed = time.perf_counter() - started
        stats = stats_from_casadi(self.settings.solver, _readable(self._solver.stats()),
                                  float(result['f']), elapsed)
        values = np.array(result['x']).ravel()
        return self._unpack(values, stats, reference.dt, schedule)

    def _parameters(self, measured, reference):
        schedule = reference.schedule
        faces = np.asarray(schedule.face)
        normals = np.array([FACE_NORMALS[face] if face >= 0 else (1.0, 0.0) for face in faces])
        depths = np.array([self.params.face_depth(face) if face >= 0 else 0.0
                           for face in faces])
        contact = (faces >= 0).astype(float)
        slide = np.where(np.asarray(schedule.mode) == MODE_SLIDE_POS, 1.0,
                         np.where(np.asarray(schedule.mode) == MODE_SLIDE_NEG, -1.0, 0.0))
        slide = slide * contact
        ref_x = np.hstack([reference.box_pose, reference.pusher_xy])
        centers, radii = self._walls(reference)
        return np.concatenate([
            [reference.dt, self.scenario.pusher.max_speed], measured, reference.goal,
            [reference.goal_share],
            ref_x.ravel(), np.asarray(reference.pusher_velocity).ravel(), normals.ravel(),
            depths, contact, slide, centers.T.ravel(order='F'), radii])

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

    def _row_bounds(self, schedule):
        """Bounds of every row for this schedule (the switching rows from the schedule)."""
        settings = self.settings
        lower = np.zeros(self._count)
        upper = np.where(self._equality, 0.0, np.inf)
        lower[~self._equality] = -np.inf
        faces, modes = np.asarray(schedule.face), np.asarray(schedule.mode)
        contact = faces >= 0
        for row, interval in zip(self._rows['cone'], self._row_meta['cone'], strict=True):
            if contact[interval] and modes[interval] not in (MODE_SLIDE_POS, MODE_SLIDE_NEG):
                lower[row], upper[row] = 0.0, np.inf
        for row, interval in zip(self._rows['slip'], self._row_meta['slip'], strict=True):
            if not contact[interval]:
                continue
            if modes[interval] == MODE_SLIDE_POS:
                lower[row], upper[row] = 0.0, np.inf
            elif modes[interval] == MODE_SLIDE_NEG:
                lower[row], upper[row] = -np.inf, 0.0
            else:
                lower[row], upper[row] = -settings.stick_slip, settings.stick_slip
        for row, (interval, _) in zip(self._rows['gap'], self._row_meta['gap'], strict=True):
            if contact[interval]:
                lower[row] = settings.contact_gap_min
                upper[row] = settings.contact_gap_max
        for row, (interval, _) in zip(self._rows['coordinate'], self._row_meta['coordinate'],
                                      strict=True):
            if contact[interval]:
                face = faces[interval]
                width = self.params.face_half_width(face) - settings.face_margin
                lower[row], upper[row] = -np.inf, width ** 2
        n = settings.intervals
        for row, knot in zip(self._rows['outside'], self._row_meta['outside'], strict=True):
            touching = contact[knot - 1] or (knot < n and contact[knot])
            lower[row] = -np.inf if touching else 0.0
        lower[self._rows['at_least_0']], upper[self._rows['at_least_0']] = 0.0, np.inf
        lower[self._rows['at_most_0']], upper[self._rows['at_most_0']] = -np.inf, 0.0
        return lower, upper

    def _variable_bounds(self):
        n, scenario = self.settings.intervals, self.scenario
        speed, force = scenario.pusher.max_speed, self.settings.max_normal_force
        lower, upper = [], []
        for j in range(n + 1):
            if j == 0:
                lower += [-np.inf] * _NX
                upper += [np.inf] * _NX
            else:
                lower += [-np.inf] * 3 + list(scenario.workspace.lower)
                upper += [np.inf] * 3 + list(scenario.workspace.upper)
            if j < n:
                lower += [-speed, -speed, 0.0, -force]
                upper += [speed, speed, force, force]
        return np.array(lower), np.array(upper)

    def _guess(self, measured, reference, warm):
        n = self.settings.intervals
        if warm is not None:
            box, pusher = warm.box_pose.copy(), warm.pusher_xy.copy()
            velocity, forces = warm.pusher_velocity, warm.forces
        else:
            box, pusher = reference.box_pose.copy(), reference.pusher_xy.copy()
            velocity, forces = reference.pusher_velocity, np.zeros((n, 2))
        box[0], pusher[0] = measured[:3], measured[3:]
        values = []
        for j in range(n + 1):
            values += [*box[j], *pusher[j]]
            if j < n:
                values += [*velocity[j], forces[j, 0], forces[j, 1]]
        return np.array(values)

    def _unpack(self, values, stats, dt, schedule):
        n = self.settings.intervals
        width = _NX + _NU
        states = np.array([values[width * j:width * j + _NX] for j in range(n + 1)])
        controls = np.array([values[width * j + _NX:width * (j + 1)] for j in range(n)])
        mu = self.params.mu_p
        modes = np.asarray(schedule.mode)
        slide = np.where(modes == MODE_SLIDE_POS, 1.0, np.where(modes == MODE_SLIDE_NEG,
                                                                -1.0, 0.0))
        f_t = slide * mu * controls[:, 2] + (1.0 - np.abs(slide)) * controls[:, 3]
        forces = np.column_stack([controls[:, 2], f_t])
        forces[np.asarray(schedule.face) < 0] = 0.0
        return MpcSolution(box_pose=states[:, :3], pusher_xy=states[:, 3:],
                           pusher_velocity=controls[:, :2], forces=forces, stats=stats,
                           dt=float(dt))


def _readable(casadi_stats):
    """fatrop reports an integer code; name it with CasADi's unified status."""
    casadi_stats = dict(casadi_stats)
    code = casadi_stats.get('return_status')
    if not isinstance(code, str):
        unified = casadi_stats.get('unified_return_status', 'unknown')
        casadi_stats['return_status'] = f'{unified} (code {code})'
    return casadi_stats


def wrapped(angle):
    """An angle in [-pi, pi)."""
    return math.remainder(float(angle), math.tau)
