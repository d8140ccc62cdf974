"""The four contact treatments of the pushing NLP, each one small class.

Every treatment answers the same questions about interval ``k`` of the transcription:
which force variables it has (``variables``), which rows tie them to the motion
(``constrain``), whether the pusher touches a face there (``touches``, the NLP then
leaves out its half-interval clearance row), how a seed's forces fill those variables
(``seed``) and which face, mode and force a solution has (``read``). The NLP itself has
no branch on the treatment.

- ``FreeContacts`` (C1..C3): forces on all four faces with the relaxed complementarity
  ``|f_n * gap| <= eps`` at both knots, ``f_n (s^2 - w^2) <= eps`` (contact inside the
  face) and the slip split ``slip = v+ - v-`` with ``v+ (mu f_n - f_t) <= eps``,
  ``v- (mu f_n + f_t) <= eps``; ``eps`` is the parameter the homotopy tightens.
- ``FixedContacts`` (C4): per interval a face and stick / slide_pos / slide_neg from
  z_H. A contact interval has one force ``(f_n, f_t)``, the pusher on the face plane at
  both its knots, the contact point within the face, ``f_n >= 0``; stick:
  ``|f_t| <= mu f_n`` and zero slip; slide: ``f_t = +-mu f_n`` and slip of that sign.
- ``FixedFaces``: the faces of a pattern, stick or slide left to the solver: one force
  per contact interval inside the friction cone with the slip split and its relaxed
  complementarity of the free treatment (the repair step of a demonstration whose
  stick/slide labels do not fit the physics).
- ``BinaryContacts`` (C5): per interval and face a binary contact variable ``z`` and per
  interval two binary slide variables, with big-M forms of the same conditions (bonmin).
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from shared_autonomy_planner.problems.pushing.physics import (
    body_twist,
    face_gaps,
    slip_velocity,
    to_box_frame_vector,
)
from shared_autonomy_planner.trajectories import ContactMode

_BIG_GAP = 0.5          # m, big-M for gaps (far larger than any scene)
_FORCE_FLOOR = 1e-3     # model units (m/s): smaller normal forces count as no contact
_SLIP_FLOOR = 1e-4      # m/s: smaller slip counts as sticking

Pattern = tuple[tuple[int, ContactMode], ...]   # per interval (face or -1, mode)


@dataclass(frozen=True)
class ContactChoice:
    """Which treatment a problem shape uses, hashable: ``kind`` is 'free', 'fixed'
    (``pattern``: per interval (face, mode)), 'faces' (``pattern``'s faces only) or
    'binary'."""

    kind: str
    pattern: Pattern | None = None

    def treatment(self) -> 'FreeContacts | FixedContacts | FixedFaces | BinaryContacts':
        """A fresh treatment of this choice for one declaration."""
        if self.kind == 'free':
            return FreeContacts()
        if self.kind == 'fixed':
            return FixedContacts(self.pattern)
        if self.kind == 'faces':
            return FixedFaces(tuple(face for face, _ in self.pattern))
        if self.kind == 'binary':
            return BinaryContacts()
        raise ValueError(f'unknown contact treatment {self.kind!r}')


@dataclass(frozen=True)
class Interval:
    """What the rows of interval ``k`` read: the motion and its contact geometry."""

    k: int
    u: ca.SX                    # pusher velocity u_k
    middle: tuple               # (q_m, p_m), midpoint of the interval's knots
    twist: ca.SX                # body twist at the midpoint
    gaps_now: ca.SX             # face gaps at knot k minus the planned contact gap
    gaps_next: ca.SX            # the same at knot k + 1
    coordinates: ca.SX          # contact coordinate along each face at knot k
    relaxation: ca.SX           # eps of the complementarity rows


@dataclass(frozen=True)
class Physics:
    """The constants and CasADi model the rows use."""

    model: object               # model.PushModel
    params: object              # physics.PushParams
    problem: object             # settings.ProblemSettings


def _cone(builder, k, force, mu, name='cone'):
    builder.constraint(name, ca.vertcat(mu * force[0] - force[1], mu * force[0] + force[1]),
                       0.0, np.inf, stage=k)


def _force(builder, name, k, limit):
    lower = np.array([0.0, -limit])
    return builder.variable(name, 2, stage=k, lower=lower, upper=limit)


def _slip_mode_of(box_pose, pusher_xy, velocity, forces, k, face, params):
    """Stick or slide of a planned contact interval from the planned motion (evaluated at
    the interval's midpoint, as the transcription does)."""
    box = 0.5 * (box_pose[k] + box_pose[k + 1])
    pusher = 0.5 * (pusher_xy[k] + pusher_xy[k + 1])
    _, coordinates = face_gaps(box, pusher, params)
    twist = body_twist(face, coordinates[face], forces[k, face], params)
    velocity_box = to_box_frame_vector(box[2], velocity[k])
    slip = slip_velocity(face, coordinates[face], velocity_box, twist, params)
    if slip > _SLIP_FLOOR:
        return ContactMode.SLIDE_POS
    if slip < -_SLIP_FLOOR:
        return ContactMode.SLIDE_NEG
    return ContactMode.STICK


class _SlipSplit:
    """The slip split ``slip = v+ - v-`` with its relaxed complementarity and penalty."""

    def __init__(self):
        self.penalty = 0
        self.slips = []          # (k, face, slip expression)

    def variables(self, builder, k, face) -> tuple[ca.SX, ca.SX]:
        """Declare v+ and v- (non-negative) of ``face`` at stage ``k``; add them to the penalty."""
        positive = builder.variable(f'slip_pos_{face}', 1, stage=k, lower=0.0)
        negative = builder.variable(f'slip_neg_{face}', 1, stage=k, lower=0.0)
        self.penalty = self.penalty + positive + negative
        return positive, negative

    def constrain(self, builder, k, face, force, slip, split, mu, relaxation) -> None:
        """Rows slip = v+ - v- and the relaxed complementarity of v+, v- with the cone edges."""
        positive, negative = split
        builder.equality(f'slip_split_{face}', slip - positive + negative, stage=k)
        self.slips.append((k, face, slip))
        builder.constraint(f'slip_complementarity_{face}', ca.vertcat(
            positive * (mu * force[0] - force[1]),
            negative * (mu * force[0] + force[1])) - relaxation, -np.inf, 0.0, stage=k)

    def declare_cost(self, builder, slip_weight, dt) -> None:
        """The slip penalty term of the cost, when any slip was split."""
        if self.slips:
            builder.cost('slip', slip_weight * self.penalty * dt)

    def seed(self, problem, values) -> dict:
        """``values`` with each v+ and v- the positive and negative part of the slip the
        other seed values give, so that the seed satisfies the split rows."""
        if not self.slips:
            return values
        slips = problem.evaluator(ca.vertcat(*[s for _, _, s in self.slips]))(values)
        values = dict(values)
        for face in range(4):
            if f'slip_pos_{face}' not in problem.variable_names:
                continue
            stages = problem.stages(f'slip_pos_{face}')
            positive, negative = np.zeros((len(stages), 1)), np.zeros((len(stages), 1))
            for slip, (k, slip_face, _) in zip(slips, self.slips, strict=True):
                if slip_face == face:
                    positive[stages.index(k)] = max(slip, 0.0)
                    negative[stages.index(k)] = max(-slip, 0.0)
            values[f'slip_pos_{face}'] = positive
            values[f'slip_neg_{face}'] = negative
        return values


class FreeContacts:
    """Contact-implicit: forces on every face, complementarity relaxed by ``eps``."""

    plugin = 'ipopt'
    uses_relaxation = True

    def __init__(self) -> None:
        self._split = _SlipSplit()

    def touches(self, k: int) -> bool:
        """The treatment does not fix contact: every interval keeps its clearance row."""
        return False

    def variables(self, builder, k: int, physics: Physics) -> dict:
        """Per face (force, slip split) of interval ``k``."""
        limit = physics.problem.max_normal_force
        return {face: (_force(builder, f'force_{face}', k, limit),
                       self._split.variables(builder, k, face)) for face in range(4)}

    def constrain(self, builder, interval: Interval, forces: dict, physics: Physics) -> None:
        """Cone, relaxed gap and face-width complementarity, slip split, per face."""
        params, mu = physics.params, physics.params.mu_p
        k = interval.k
        for face in range(4):
            force, split = forces[face]
            width = params.face_half_width(face) - physics.problem.face_margin
            slip = physics.model.slip_velocity[face](*interval.middle, interval.u,
                                                     interval.twist)
            _cone(builder, k, force, mu, f'cone_{face}')
            products = ca.vertcat(force[0] * interval.gaps_now[face],
                                  force[0] * interval.gaps_next[face])
            builder.constraint(f'gap_above_{face}', products - interval.relaxation,
                               -np.inf, 0.0, stage=k)
            builder.constraint(f'gap_below_{face}', products + interval.relaxation,
                               0.0, np.inf, stage=k)
            builder.constraint(f'on_face_{face}', force[0] * (interval.coordinates[face] ** 2
                                                              - width ** 2)
                               - interval.relaxation, -np.inf, 0.0, stage=k)
            self._split.constrain(builder, k, face, force, slip, split, mu,
                                  interval.relaxation)

    def declare_cost(self, builder, physics: Physics, dt) -> None:
        """The slip split's penalty ``w_v sum (v+ + v-) dt``."""
        self._split.declare_cost(builder, physics.problem.slip_weight, dt)

    def seed(self, problem, values: dict, forces: np.ndarray) -> dict:
        """Seed values with the forces (K, 4, 2) and the slip split they imply."""
        values = {**values, **{f'force_{face}': forces[:, face] for face in range(4)}}
        return self._split.seed(problem, values)

    def read(self, solution) -> np.ndarray:
        """Forces (K, 4, 2) of a solution."""
        return np.stack([solution[f'force_{face}'] for face in range(4)], axis=1)

    def contacts(self, box_pose, pusher_xy, velocity, forces,
                 params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Face, mode and active force per interval: the face with the largest normal
        force (none below a floor), stick or slide from the planned slip."""
        return _strongest_contacts(box_pose, pusher_xy, velocity, forces, params)


def _strongest_contacts(box_pose, pusher_xy, velocity, forces, params):
    intervals = len(velocity)
    face = -np.ones(intervals, dtype=int)
    mode = np.zeros(intervals, dtype=int)
    active = np.zeros((intervals, 2))
    for k in range(intervals):
        normal = forces[k, :, 0]
        best = int(np.argmax(normal))
        if normal[best] <= _FORCE_FLOOR:
            continue
        face[k] = best
        active[k] = forces[k, best]
        mode[k] = _slip_mode_of(box_pose, pusher_xy, velocity, forces, k, best, params)
    return face, mode, active


def _on_face_rows(builder, interval, face, previous, physics):
    """The pusher on the face plane at both knots (at the start knot only when the
    contact begins here) and the contact point within the face."""
    k = interval.k
    width = physics.params.face_half_width(face) - physics.problem.face_margin
    if previous != face:
        builder.equality('touch_start', interval.gaps_now[face], stage=k)
    builder.equality('touch_end', interval.gaps_next[face], stage=k)
    builder.constraint('within_face', interval.coordinates[face] ** 2 - width ** 2,
                       -np.inf, 0.0, stage=k)


class FixedContacts:
    """Faces and stick/slide fixed per interval to ``pattern`` (z_H)."""

    plugin = 'ipopt'
    uses_relaxation = False

    def __init__(self, pattern: Pattern) -> None:
        self.pattern = pattern

    def touches(self, k: int) -> bool:
        """The pattern has a contact at interval ``k``."""
        return self.pattern[k][0] >= 0

    def variables(self, builder, k: int, physics: Physics) -> dict:
        """One force on the pattern's face (none on a free interval)."""
        face = self.pattern[k][0]
        if face < 0:
            return {}
        return {face: (_force(builder, 'force', k, physics.problem.max_normal_force), None)}

    def constrain(self, builder, interval: Interval, forces: dict, physics: Physics) -> None:
        """On the face; stick: in the cone, no slip; slide: on the cone's edge, slip of
        that sign."""
        k = interval.k
        face, mode = self.pattern[k]
        if face < 0:
            return
        force, _ = forces[face]
        previous = self.pattern[k - 1][0] if k > 0 else -1
        _on_face_rows(builder, interval, face, previous, physics)
        mu = physics.params.mu_p
        slip = physics.model.slip_velocity[face](*interval.middle, interval.u, interval.twist)
        if mode == ContactMode.STICK:
            _cone(builder, k, force, mu)
            builder.equality('stick', slip, stage=k)
        else:
            sign = 1.0 if mode == ContactMode.SLIDE_POS else -1.0
            builder.equality('cone_edge', force[1] - sign * mu * force[0], stage=k)
            builder.constraint('slide', sign * slip, 0.0, np.inf, stage=k)

    def declare_cost(self, builder, physics: Physics, dt) -> None:
        """No cost of its own."""

    def seed(self, problem, values: dict, forces: np.ndarray) -> dict:
        """Seed values with the pattern face's force of each contact interval."""
        stages = problem.stages('force') if 'force' in problem.variable_names else ()
        if not stages:
            return values
        return {**values, 'force': np.array([forces[k, self.pattern[k][0]] for k in stages])}

    def read(self, solution) -> np.ndarray:
        """Forces (K, 4, 2) of a solution (zero off the pattern's faces)."""
        forces = np.zeros((len(self.pattern), 4, 2))
        for k, (face, _) in enumerate(self.pattern):
            if face >= 0:
                forces[k, face] = solution.at('force', k)
        return forces

    def contacts(self, box_pose, pusher_xy, velocity, forces,
                 params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pattern's face and mode, the force on that face."""
        face = np.array([f for f, _ in self.pattern], dtype=int)
        mode = np.array([int(m) for _, m in self.pattern], dtype=int)
        active = np.zeros((len(self.pattern), 2))
        for k, f in enumerate(face):
            if f >= 0:
                active[k] = forces[k, f]
        return face, mode, active


class FixedFaces:
    """Faces fixed per interval (``faces``, -1 for none); stick or slide left free."""

    plugin = 'ipopt'
    uses_relaxation = True

    def __init__(self, faces: tuple[int, ...]) -> None:
        self.faces = faces
        self._split = _SlipSplit()

    def touches(self, k: int) -> bool:
        """A face is fixed at interval ``k``."""
        return self.faces[k] >= 0

    def variables(self, builder, k: int, physics: Physics) -> dict:
        """One force and its slip split on the fixed face (none on a free interval)."""
        face = self.faces[k]
        if face < 0:
            return {}
        return {face: (_force(builder, 'force', k, physics.problem.max_normal_force),
                       self._split.variables(builder, k, face))}

    def constrain(self, builder, interval: Interval, forces: dict, physics: Physics) -> None:
        """On the face, in the friction cone, slip split with relaxed complementarity."""
        k = interval.k
        face = self.faces[k]
        if face < 0:
            return
        force, split = forces[face]
        previous = self.faces[k - 1] if k > 0 else -1
        _on_face_rows(builder, interval, face, previous, physics)
        mu = physics.params.mu_p
        slip = physics.model.slip_velocity[face](*interval.middle, interval.u, interval.twist)
        _cone(builder, k, force, mu)
        self._split.constrain(builder, k, face, force, slip, split, mu, interval.relaxation)

    def declare_cost(self, builder, physics: Physics, dt) -> None:
        """The slip split's penalty."""
        self._split.declare_cost(builder, physics.problem.slip_weight, dt)

    def seed(self, problem, values: dict, forces: np.ndarray) -> dict:
        """Seed values with the fixed face's force and the slip split it implies."""
        stages = problem.stages('force') if 'force' in problem.variable_names else ()
        if stages:
            values = {**values, 'force': np.array([forces[k, self.faces[k]]
                                                    for k in stages])}
        return self._split.seed(problem, values)

    def read(self, solution) -> np.ndarray:
        """Forces (K, 4, 2) of a solution (zero off the fixed faces)."""
        forces = np.zeros((len(self.faces), 4, 2))
        for k, face in enumerate(self.faces):
            if face >= 0:
                forces[k, face] = solution.at('force', k)
        return forces

    def contacts(self, box_pose, pusher_xy, velocity, forces,
                 params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The fixed face, stick or slide from the planned slip, the force on the face."""
        intervals = len(self.faces)
        face = np.array(self.faces, dtype=int)
        mode = np.zeros(intervals, dtype=int)
        active = np.zeros((intervals, 2))
        for k, f in enumerate(face):
            if f >= 0:
                active[k] = forces[k, f]
                mode[k] = _slip_mode_of(box_pose, pusher_xy, velocity, forces, k, f, params)
        return face, mode, active


class BinaryContacts:
    """Mixed-integer: binary contact per face and binary slide directions (bonmin)."""

    plugin = 'bonmin'
    uses_relaxation = False

    def __init__(self) -> None:
        self._slides = {}

    def touches(self, k: int) -> bool:
        """Contact is a decision: every interval keeps its clearance row."""
        return False

    def variables(self, builder, k: int, physics: Physics) -> dict:
        """Per face (force, binary contact); then the interval's two binary slides (kept
        by the treatment)."""
        limit = physics.problem.max_normal_force
        result = {}
        for face in range(4):
            force = _force(builder, f'force_{face}', k, limit)
            result[face] = (force, builder.variable(f'contact_{face}', 1, stage=k,
                                                    lower=0.0, upper=1.0, discrete=True))
        self._slides[k] = builder.variable('slide', 2, stage=k, lower=0.0, upper=1.0,
                                           discrete=True)
        return result

    def constrain(self, builder, interval: Interval, forces: dict, physics: Physics) -> None:
        """Big-M forms: at most one face, at most one slide direction, and per face the
        cone, the gaps, the face width and stick / slide."""
        k, mu = interval.k, physics.params.mu_p
        limit = physics.problem.max_normal_force
        sigma = self._slides[k]
        contacts = [forces[face][1] for face in range(4)]
        builder.constraint('one_face', ca.sum1(ca.vertcat(*contacts)), -np.inf, 1.0,
                           stage=k)
        builder.constraint('one_slide', sigma[0] + sigma[1] - ca.sum1(ca.vertcat(*contacts)),
                           -np.inf, 0.0, stage=k)
        slip_limit = 4.0 * limit
        for face in range(4):
            force, z = forces[face]
            width = physics.params.face_half_width(face) - physics.problem.face_margin
            slip = physics.model.slip_velocity[face](*interval.middle, interval.u,
                                                     interval.twist)
            builder.constraint(f'force_if_contact_{face}', force[0] - limit * z, -np.inf,
                               0.0, stage=k)
            _cone(builder, k, force, mu, f'cone_{face}')
            for name, gap in (('now', interval.gaps_now[face]),
                              ('next', interval.gaps_next[face])):
                builder.constraint(f'gap_{name}_{face}', ca.vertcat(
                    gap - _BIG_GAP * (1 - z), -gap - _BIG_GAP * (1 - z)), -np.inf, 0.0,
                    stage=k)
            builder.constraint(f'on_face_{face}', interval.coordinates[face] ** 2
                               - width ** 2 - _BIG_GAP * (1 - z), -np.inf, 0.0, stage=k)
            # stick (no sigma): zero slip; slide_pos: f_t = mu f_n, slip >= 0; slide_neg
            free_slip = slip_limit * (1 - z + sigma[0] + sigma[1])
            builder.constraint(f'stick_{face}', ca.vertcat(slip - free_slip,
                                                           -slip - free_slip),
                               -np.inf, 0.0, stage=k)
            for index, sign in ((0, 1.0), (1, -1.0)):
                off = 1 - sigma[index]
                builder.constraint(f'slide_{index}_{face}', ca.vertcat(
                    sign * force[1] - mu * force[0] + 2 * limit * off,
                    sign * slip + slip_limit * (off + 1 - z)), 0.0, np.inf, stage=k)

    def declare_cost(self, builder, physics: Physics, dt) -> None:
        """No cost of its own."""

    def seed(self, problem, values: dict, forces: np.ndarray) -> dict:
        """Seed values with the forces (K, 4, 2); the binaries start at 0."""
        return {**values, **{f'force_{face}': forces[:, face] for face in range(4)}}

    def read(self, solution) -> np.ndarray:
        """Forces (K, 4, 2) of a solution."""
        return np.stack([solution[f'force_{face}'] for face in range(4)], axis=1)

    def contacts(self, box_pose, pusher_xy, velocity, forces,
                 params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As the free treatment: the strongest face, stick or slide from the slip."""
        return _strongest_contacts(box_pose, pusher_xy, velocity, forces, params)
