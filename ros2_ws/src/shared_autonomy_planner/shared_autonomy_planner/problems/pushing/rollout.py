"""The model-rolled human seed of fixed modes: the box moved by the NLP's own rows.

A human's box path is not what the quasi-static model makes of the human's pusher path
and contact modes, so at the plain seed the fixed-mode rows of the NLP (box dynamics,
stick / cone edge, the pusher on the face) are broken (docs/repair.md). ``rolled_seed``
builds the box instead by integrating the transcription's own equations forward from
the start pose, one interval at a time, with the same implicit midpoint rule and the
same CasADi Functions (model.PushModel): on a contact interval of face ``i`` the pusher
stays on the face plane at ``contact_gap``, its velocity in the box frame is the
human's (the human's pusher velocity in the human's box frame), and the force solves

    q' - q - dt G(q_m) L J_c(s_m)^T f = 0         (box_dynamics)
    slip(q_m, p_m, u, V) = 0   or   f_t = +-mu f_n   (stick, or slide's cone edge)
    R(q_m)^T u = v_H                             (the human's push, two rows)

for ``(q', f, s')``, with ``p' = q' + R(q') ((d_i + r + gap) n_i + s' t_i)`` and
``u = (p' - p) / dt``. A contact begins with the pusher on the rolled box at the human's
face coordinate. Free intervals keep the box still (no force: the rows say so) and keep
the human's pusher path, shifted by the rolled pusher's offset from it at the contacts
on either side (linearly in the knot index), so the pusher rows hold everywhere too.
"""

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from shared_autonomy_planner.problems.pushing.model import symbolic_rotation
from shared_autonomy_planner.problems.pushing.physics import (
    face_gaps,
    FACE_NORMALS,
    FACE_TANGENTS,
    rotation,
)
from shared_autonomy_planner.trajectories import ContactMode

_RESIDUAL_TOL = 1e-9     # an interval's rows solved to this, else the box is not moved


@dataclass(frozen=True)
class RolledSeed:
    """The rolled seed: the motion at the knots and the force per interval."""

    seed: object                # PushTrajectory (box, pusher, velocity replaced)
    forces: np.ndarray          # (K, 4, 2), the rolled force on the pattern's face
    held: int                   # contact intervals whose rows had no pushing solution


def interval_solver(model) -> tuple[ca.Function, ca.Function]:
    """The CasADi rootfinder of one contact interval's rows (the module text) and the
    rows themselves (to check what it found).

    Unknowns ``z = (q', f_n, f_t, s')``; parameters ``(q, p, v_H, dt, n, d, offset,
    stick, sign)`` with ``offset = r + contact_gap`` and ``stick`` 1 (stick row) or 0
    (cone edge ``f_t = sign mu f_n``).
    """
    z = ca.SX.sym('z', 6)
    q, p, velocity = ca.SX.sym('q', 3), ca.SX.sym('p', 2), ca.SX.sym('v', 2)
    dt, normal, depth = ca.SX.sym('dt'), ca.SX.sym('n', 2), ca.SX.sym('d')
    offset, stick, sign = ca.SX.sym('offset'), ca.SX.sym('stick'), ca.SX.sym('sign')
    q_next, force, coordinate = z[:3], z[3:5], z[5]
    tangent = ca.vertcat(-normal[1], normal[0])
    p_next = q_next[:2] + symbolic_rotation(q_next[2]) @ ((depth + offset) * normal
                                                  + coordinate * tangent)
    u = (p_next - p) / dt
    middle_q, middle_p = 0.5 * (q + q_next), 0.5 * (p + p_next)
    twist = model.twist_on(middle_q, middle_p, force, normal, depth)
    slip = model.slip_on(middle_q, middle_p, u, twist, normal, depth)
    mu = model.params.mu_p
    rows = ca.vertcat(
        q_next - q - dt * model.world_twist(middle_q, twist),
        stick * slip + (1 - stick) * (force[1] - sign * mu * force[0]),
        symbolic_rotation(middle_q[2]).T @ u - velocity)
    parameters = ca.vertcat(q, p, velocity, dt, normal, depth, offset, stick, sign)
    residual = ca.Function('rollout_rows', [z, parameters], [rows])
    solver = ca.rootfinder('rollout_interval', 'newton', residual,
                           {'error_on_fail': False, 'abstol': 1e-12, 'max_iter': 40})
    return solver, residual


def box_defect(seed, forces, pattern, model) -> float:
    """The largest residual of the box dynamics rows (implicit midpoint, m or rad) at
    ``seed`` with ``forces`` (K, 4, 2) on ``pattern``'s faces.

    The model's functions run once per face over all its intervals (CasADi ``map``),
    not once per interval: the same operations per column, so the same figure, for a
    tenth of the calls from Python."""
    box, pusher = seed.box_pose, seed.pusher_xy
    dt = np.diff(seed.times)
    middle_q, middle_p = 0.5 * (box[:-1] + box[1:]), 0.5 * (pusher[:-1] + pusher[1:])
    faces = np.array([face for face, _ in pattern], dtype=int)
    twist = np.zeros((len(faces), 3))
    for face in np.unique(faces[faces >= 0]):
        rows = np.flatnonzero(faces == face)
        twist[rows] = np.array(model.body_twist[face].map(len(rows))(
            middle_q[rows].T, middle_p[rows].T, forces[rows, face].T)).T
    world = np.array(model.world_twist.map(len(faces))(middle_q.T, twist.T)).T
    step = box[1:] - box[:-1] - dt[:, None] * world
    return float(np.abs(step).max(initial=0.0))


def rolled_seed(seed, pattern, model, contact_gap: float, pusher_start,
                solvers=None, anchored: bool = False) -> RolledSeed:
    """``seed`` (the human seed at the knots) with its box rolled out by the model under
    the human's pusher path and the fixed ``pattern`` (per interval (face, mode)).

    ``contact_gap`` is the NLP's planned pusher-face gap, ``pusher_start`` the fixed start
    of the pusher. ``solvers`` (from ``interval_solver``) may be passed to reuse them.
    A contact interval whose rows have no solution with a pushing force (``f_n < 0``,
    the human pulling away, or Newton failing) holds the box and the pusher still.
    ``anchored``: every contact after the first begins from the human's box at its first
    knot, the box moving there linearly over the free knots before it (so the rolled box
    does not drift from the human's over several contacts; the box rows of those free
    intervals then carry the difference).
    """
    params = model.params
    solver, residual = solvers or interval_solver(model)
    intervals = len(pattern)
    dt = np.diff(seed.times)
    human_box, human_pusher = seed.box_pose, seed.pusher_xy
    box = np.array(human_box, dtype=float)
    pusher = np.full((intervals + 1, 2), np.nan)
    pusher[0] = pusher_start
    forces = np.zeros((intervals, 4, 2))
    offset = params.pusher_radius + contact_gap
    held = 0
    released = 0                 # the knot where the last contact ended
    for k, (face, mode) in enumerate(pattern):
        if face < 0:
            box[k + 1] = box[k]
            continue
        normal, tangent = FACE_NORMALS[face], FACE_TANGENTS[face]
        depth = params.face_depth(face)
        previous = pattern[k - 1][0] if k > 0 else -1
        if previous != face and anchored and released > 0:
            ramp = np.linspace(0.0, 1.0, k - released + 1)[:, None]
            box[released:k + 1] = box[released] + ramp * (human_box[k] - box[released])
        if k + 1 == intervals or pattern[k + 1][0] != face:
            released = k + 1
        if previous != face and k > 0:
            _, coordinates = face_gaps(human_box[k], human_pusher[k], params)
            width = params.face_half_width(face)
            coordinate = float(np.clip(coordinates[face], -width, width))
            pusher[k] = box[k, :2] + rotation(box[k, 2]) @ ((depth + offset) * normal
                                                           + coordinate * tangent)
        _, coordinates = face_gaps(box[k], pusher[k], params)
        middle_yaw = 0.5 * (human_box[k, 2] + human_box[k + 1, 2])
        velocity = rotation(middle_yaw).T @ (human_pusher[k + 1] - human_pusher[k]) / dt[k]
        stick = 1.0 if mode == ContactMode.STICK else 0.0
        sign = 1.0 if mode == ContactMode.SLIDE_POS else -1.0
        parameters = np.concatenate([box[k], pusher[k], velocity, [dt[k]], normal,
                                     [depth, offset, stick, sign]])
        guess = np.concatenate([box[k] + (human_box[k + 1] - human_box[k]),
                                [0.05, 0.0], [coordinates[face]]])
        z = np.array(solver(guess, parameters)).ravel()
        rows = np.array(residual(z, parameters)).ravel()
        if not np.all(np.isfinite(z)) or np.max(np.abs(rows)) > _RESIDUAL_TOL or z[3] < 0.0:
            held += 1
            box[k + 1] = box[k]
            pusher[k + 1] = pusher[k]
            continue
        box[k + 1] = z[:3]
        pusher[k + 1] = z[:2] + rotation(z[2]) @ ((depth + offset) * normal + z[5] * tangent)
        forces[k, face] = z[3:5]
    rolled = np.flatnonzero(np.all(np.isfinite(pusher), axis=1))   # knots set above
    shift = pusher[rolled] - human_pusher[rolled]
    knots = np.arange(intervals + 1)
    correction = np.column_stack([np.interp(knots, rolled, shift[:, axis])
                                  for axis in range(2)])
    free = ~np.all(np.isfinite(pusher), axis=1)
    pusher[free] = human_pusher[free] + correction[free]
    velocity = np.zeros_like(seed.pusher_velocity)
    velocity[:intervals] = np.diff(pusher, axis=0) / dt[:, None]
    return RolledSeed(seed=replace(seed, box_pose=box, pusher_xy=pusher,
                                   pusher_velocity=velocity),
                      forces=forces, held=held)
