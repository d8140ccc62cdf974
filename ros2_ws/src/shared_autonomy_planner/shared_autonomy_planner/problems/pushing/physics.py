"""Quasi-static planar pushing of a rectangular box by a round pusher, in NumPy.

The model (Lynch and Mason 1996; Hogan and Rodriguez, WAFR 2016 / IJRR 2020): the box
slides quasi-statically on the table with an ellipsoidal limit surface, so its body
twist is ``V = L J_c^T f`` with ``L = diag(1, 1, 1/c^2)``, ``c`` the limit-surface radius
and ``J_c = [[1, 0, -y_c], [0, 1, x_c]]`` at the contact point ``(x_c, y_c)`` of the box
frame. ``f`` is the force of the pusher on the box, in the model's scaled (velocity)
units: quasi-static pushing fixes its direction, the pusher's speed its size. At the
contact Coulomb friction holds, ``|f_t| <= mu_p f_n``, ``f_n >= 0``:

- sticking: the contact point does not slip, ``J_c V`` equals the pusher velocity;
- sliding: ``f`` lies on the cone edge ``f_t = +mu_p f_n`` when the pusher slips along
  ``+t`` relative to the box (``ContactMode.SLIDE_POS``), ``-mu_p f_n`` when it slips
  along ``-t`` (``SLIDE_NEG``). The friction the box feels opposes the slip of its own
  surface against the pusher (its surface moves along ``-t`` relative to the pusher when
  the pusher slips along ``+t``), and the friction on the pusher opposes the pusher's
  slip.

Faces are numbered in the box frame: 0 is +x, 1 is +y, 2 is -x, 3 is -y. Face ``i`` has
outward normal ``o_i`` at angle ``i * pi / 2``, tangent ``t_i`` = ``o_i`` turned by
+90 degrees, and the normal force pushes along ``-o_i``. This module is the reference
the planner's CasADi model (model.py) is tested against, and what the plan check, the
heuristic model and the simulator step.

The model is computed on plain Python floats (NumPy's per-call overhead dwarfs the
arithmetic on 2-vectors; decision 0032). The float functions, ``step_floats`` (the box's
step), ``band_entry_floats`` (where a free pusher enters a face's contact band) and
``project_out_of_box_floats``, take sequences of floats (``as_floats``) and serve loops
that step many times, such as the plan check. The functions on arrays (``push_step``,
``face_gaps``, ``touching_face``, ``contact_force``, ...) convert their inputs with
``as_floats`` and call the same float pieces, so the model is written once.
"""

from dataclasses import dataclass
import functools
import math

import numpy as np

from shared_autonomy_planner.trajectories import ContactMode

FACE_NORMALS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
FACE_TANGENTS = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class PushParams:
    """What the pushing model needs to know about box, pusher and contact."""

    half_size: tuple              # (a, b): half length along box x and y, m
    limit_radius: float           # c of the ellipsoidal limit surface, m
    mu_p: float                   # pusher-box Coulomb friction coefficient
    pusher_radius: float          # m
    contact_tolerance: float = 1e-3   # m: a gap this small counts as touching

    @classmethod
    def from_scenario(cls, scenario, contact_tolerance=1e-3) -> 'PushParams':
        """The parameters of a ``PushScenario``'s box, pusher and friction."""
        half = tuple(float(h) for h in scenario.box.half_size)
        return cls(half_size=half, limit_radius=limit_surface_radius(half),
                   mu_p=scenario.friction.pusher_box, pusher_radius=scenario.pusher.radius,
                   contact_tolerance=contact_tolerance)

    def face_depth(self, face) -> float:
        """Distance from the box centre to face ``face``, m."""
        return self.half_size[face % 2]

    def face_half_width(self, face) -> float:
        """Half the length of face ``face``, m."""
        return self.half_size[(face + 1) % 2]


@dataclass(frozen=True)
class PushStepResult:
    box_pose: np.ndarray        # (3,) x, y, yaw after the step
    box_twist: np.ndarray       # (3,) world vx, vy (m/s), omega (rad/s) during the step
    in_contact: bool
    face: int | None            # 0:+x, 1:+y, 2:-x, 3:-y in the box frame; None if free
    mode: ContactMode           # NONE when free
    pusher_xy: np.ndarray       # (2,) after the step, projected out of the box
    force: np.ndarray           # (2,) (f_n, f_t) in the model's scaled units
    slip_velocity: float        # pusher slip along t_i relative to the box, m/s


def limit_surface_radius(half_size, samples=400) -> float:
    """``c = (1/A) * integral of ||r|| dA`` for uniform pressure on the box base, m.

    Midpoint rule on a ``samples x samples`` grid (error below 1e-6 m at box scale). The
    grid costs milliseconds and every plan asks for the same box: values are kept.
    """
    a, b = half_size
    return _limit_surface_radius(float(a), float(b), int(samples))


@functools.lru_cache(maxsize=64)
def _limit_surface_radius(a, b, samples):
    """``limit_surface_radius`` of a box of half sizes ``a``, ``b`` (floats), kept."""
    xs = (np.arange(samples) + 0.5) / samples * 2.0 * a - a
    ys = (np.arange(samples) + 0.5) / samples * 2.0 * b - b
    grid_x, grid_y = np.meshgrid(xs, ys)
    return float(np.mean(np.hypot(grid_x, grid_y)))


def rotation(yaw) -> np.ndarray:
    """The 2x2 rotation matrix of yaw (rad)."""
    cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
    return np.array([[cos_yaw, -sin_yaw], [sin_yaw, cos_yaw]])


def to_box_frame(box_pose, point) -> np.ndarray:
    """A world point (2,) in the box frame."""
    return np.array(_box_frame(as_floats(box_pose), as_floats(point)))


def to_box_frame_vector(yaw, vector) -> np.ndarray:
    """A world vector (2,), such as a velocity, in the frame of a box at ``yaw``."""
    return np.array(_rotated(math.cos(yaw), -math.sin(yaw), as_floats(vector)))


def contact_point(face, face_coordinate, params) -> np.ndarray:
    """Point on face ``face`` at tangential coordinate ``s`` (box frame), m."""
    return np.array(_contact_point(face, float(face_coordinate), params))


def contact_jacobian(point) -> np.ndarray:
    """``J_c``: body twist (vx, vy, omega) -> velocity of the box point ``point``.

    This and ``limit_surface_matrix`` are the model's matrices as the literature writes
    them; the step uses their closed forms (``_spin_lever``, ``_mobility_solve``).
    """
    return np.array([[1.0, 0.0, -point[1]], [0.0, 1.0, point[0]]])


def limit_surface_matrix(params) -> np.ndarray:
    """The limit-surface matrix diag(1, 1, 1/c^2) of the box."""
    return np.diag([1.0, 1.0, 1.0 / params.limit_radius ** 2])


def body_twist(face, face_coordinate, force, params) -> np.ndarray:
    """Body twist of the box under pusher force (f_n, f_t) on a face."""
    f_n, f_t = as_floats(force)
    lever = _spin_lever(face, float(face_coordinate), params)
    return np.array(_body_twist(face, lever, f_n, f_t, params))


def force_of_twist(face, face_coordinate, twist_body, params) -> np.ndarray:
    """The force (f_n, f_t) on ``face`` at ``face_coordinate`` whose ``body_twist`` best
    explains ``twist_body`` (vx, vy, omega; any common scale, e.g. a displacement over
    some time): ``body_twist``'s ``L J_c^T f = V`` solved for ``f`` by least squares (three
    rows, two unknowns; the spin row scaled by ``c`` to metres). A sliding contact's
    ``|f_t| / f_n`` is the friction coefficient that holds it on its cone's edge."""
    lever = _spin_lever(face, float(face_coordinate), params)
    radius = params.limit_radius
    vx, vy, omega = as_floats(twist_body)
    rows = np.array([[1.0, 0.0], [0.0, 1.0], [lever[0] / radius, lever[1] / radius]])
    direction = np.linalg.lstsq(rows, np.array([vx, vy, radius * omega]), rcond=None)[0]
    normal_in = -FACE_NORMALS[face]
    return np.array([float(direction @ normal_in), float(direction @ FACE_TANGENTS[face])])


def slip_velocity(face, face_coordinate, velocity_box, twist_body, params) -> float:
    """Pusher velocity along ``t_i`` relative to the contact point of a box moving with
    ``twist_body`` (box frame), m/s."""
    lever = _spin_lever(face, float(face_coordinate), params)
    return _slip_velocity(face, lever, as_floats(velocity_box), as_floats(twist_body))


def face_gaps(box_pose, pusher_xy, params) -> tuple[np.ndarray, np.ndarray]:
    """Per face: (gap between pusher circle and face plane, tangential coordinate), m."""
    gaps, coordinates = _face_gaps(_box_frame(as_floats(box_pose), as_floats(pusher_xy)), params)
    return np.array(gaps), np.array(coordinates)


def touching_face(box_pose, pusher_xy, params) -> int | None:
    """The face the pusher touches (within the tolerance), or None."""
    return _touching_face(_box_frame(as_floats(box_pose), as_floats(pusher_xy)), params)


def contact_force(face, face_coordinate, velocity_box,
                  params) -> tuple[np.ndarray | None, ContactMode]:
    """Force (f_n, f_t) and mode for a pusher moving at ``velocity_box`` on a face.

    Returns ``(None, ContactMode.NONE)`` when the pusher moves away from the face.
    """
    lever = _spin_lever(face, float(face_coordinate), params)
    force, mode = _contact_force(face, lever, as_floats(velocity_box), params)
    return (None if force is None else np.array(force)), mode


def project_out_of_box(box_pose, pusher_xy, params) -> np.ndarray:
    """The pusher circle moved to the nearest place where it does not overlap the box."""
    return np.array(project_out_of_box_floats(as_floats(box_pose), as_floats(pusher_xy), params))


def push_step(box_pose, pusher_xy, pusher_velocity, dt, params) -> PushStepResult:
    """One explicit-Euler step of pusher and box over ``dt`` seconds.

    Contact is found from the geometry: the pusher touches a face within the tolerance
    and moves into it. The pusher then either sticks or slides (see the module text); the
    box moves with the resulting twist, and the pusher moves with its own velocity and is
    projected out of the box should the step make it overlap.
    """
    box_pose, pusher_xy = as_floats(box_pose), as_floats(pusher_xy)
    velocity = as_floats(pusher_velocity)
    new_box, twist_world, face, mode, force, slip = step_floats(box_pose, pusher_xy, velocity,
                                                                dt, params)
    in_contact = force is not None
    moved = [pusher_xy[0] + dt * velocity[0], pusher_xy[1] + dt * velocity[1]]
    return PushStepResult(
        box_pose=np.array(new_box), box_twist=np.array(twist_world), in_contact=in_contact,
        face=face, mode=mode,
        pusher_xy=np.array(project_out_of_box_floats(new_box, moved, params)),
        force=np.array(force if in_contact else (0.0, 0.0)), slip_velocity=slip)


# The model on plain floats (see the module text): the public float functions, then the
# pieces every function of this module is built from.


def step_floats(box_pose, pusher_xy, velocity, dt, params) -> tuple:
    """``push_step``'s box on plain floats, for loops that step many times (the plan check).

    ``box_pose`` (x, y, yaw), ``pusher_xy`` and ``velocity`` are sequences of Python floats.
    Returns ``(box pose after the step, world twist, face or None, mode, (f_n, f_t) or None,
    slip velocity)``: the pusher's own move and projection are left to the caller
    (``push_step`` does them).
    """
    yaw = box_pose[2]
    cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
    local = _box_frame(box_pose, pusher_xy)
    velocity_box = _rotated(cos_yaw, -sin_yaw, velocity)
    face = _touching_face(local, params)
    force, mode, twist_body, slip = None, ContactMode.NONE, (0.0, 0.0, 0.0), 0.0
    if face is not None and _dot(velocity_box, _NORMALS[face]) < 0.0:
        lever = _spin_lever(face, _dot(local, _TANGENTS[face]), params)
        force, mode = _contact_force(face, lever, velocity_box, params)
        if force is not None:
            twist_body = _body_twist(face, lever, *force, params)
            slip = _slip_velocity(face, lever, velocity_box, twist_body)
    twist_world = (*_rotated(cos_yaw, sin_yaw, twist_body[:2]), twist_body[2])
    new_box = [pose + dt * rate for pose, rate in zip(box_pose, twist_world, strict=True)]
    return new_box, twist_world, face if force is not None else None, mode, force, slip


def band_entry_floats(box_pose, pusher_xy, velocity, step, params) -> float | None:
    """Time (s, < ``step``) at which a free pusher moving at ``velocity`` enters a face's
    contact band during a step, or None (the box stays put while the pusher is free).

    On plain floats, as ``step_floats``. The plan check splits a free substep there, so
    that a push begins where an infinitely fine step would begin it.
    """
    gaps, _ = _face_gaps(_box_frame(box_pose, pusher_xy), params)
    yaw = box_pose[2]
    velocity_box = _rotated(math.cos(yaw), -math.sin(yaw), velocity)
    entry = None
    for face in range(4):
        normal_speed = _dot(_NORMALS[face], velocity_box)
        if normal_speed >= 0.0 or gaps[face] <= params.contact_tolerance:
            continue
        time = (gaps[face] - params.contact_tolerance) / -normal_speed
        if time >= step:
            continue
        moved = (pusher_xy[0] + velocity[0] * time * (1.0 + 1e-9),
                 pusher_xy[1] + velocity[1] * time * (1.0 + 1e-9))
        if _touching_face(_box_frame(box_pose, moved), params) == face and \
                (entry is None or time < entry):
            entry = time
    return entry


def project_out_of_box_floats(box_pose, pusher_xy, params) -> tuple[float, float]:
    """``project_out_of_box`` on plain floats: the pusher centre as a float pair."""
    local_x, local_y = _box_frame(box_pose, pusher_xy)
    half_x, half_y = params.half_size
    radius = params.pusher_radius
    closest_x = min(max(local_x, -half_x), half_x)
    closest_y = min(max(local_y, -half_y), half_y)
    offset_x, offset_y = local_x - closest_x, local_y - closest_y
    distance = math.hypot(offset_x, offset_y)
    if distance >= radius:
        return pusher_xy[0], pusher_xy[1]
    if distance > 1e-12:
        local = (closest_x + offset_x / distance * radius,
                 closest_y + offset_y / distance * radius)
    elif half_x - abs(local_x) <= half_y - abs(local_y):   # inside: leave by the nearest face
        local = (math.copysign(half_x + radius, local_x or 1.0), local_y)
    else:
        local = (local_x, math.copysign(half_y + radius, local_y or 1.0))
    return _world_frame(box_pose, local)


def as_floats(values) -> list:
    """A short vector (array, list or tuple) as a list of Python floats: the float
    functions' input."""
    return np.asarray(values, dtype=float).tolist()


# A box-frame vector is a pair of floats; the face directions are tuples of FACE_NORMALS and
# FACE_TANGENTS.
_NORMALS = tuple(tuple(row) for row in FACE_NORMALS.tolist())
_TANGENTS = tuple(tuple(row) for row in FACE_TANGENTS.tolist())


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1]


def _rotated(cos_angle, sin_angle, vector):
    """``vector`` turned by the angle with this cosine and sine."""
    x, y = vector[0], vector[1]
    return cos_angle * x - sin_angle * y, sin_angle * x + cos_angle * y


def _box_frame(box_pose, point):
    """A world point in the frame of the box at ``box_pose`` (x, y, yaw floats)."""
    x, y, yaw = box_pose
    return _rotated(math.cos(yaw), -math.sin(yaw), (point[0] - x, point[1] - y))


def _world_frame(box_pose, local):
    """A box-frame point in the world."""
    x, y, yaw = box_pose
    turned = _rotated(math.cos(yaw), math.sin(yaw), local)
    return x + turned[0], y + turned[1]


def _face_gaps(local, params):
    """Gaps and tangential coordinates (lists of 4) of a box-frame pusher centre."""
    # the dot products with FACE_NORMALS and FACE_TANGENTS (signed unit axes), written out
    x, y = local
    half_x, half_y = params.half_size
    radius = params.pusher_radius
    return ([x - half_x - radius, y - half_y - radius, -x - half_x - radius,
             -y - half_y - radius], [y, -x, -y, x])


def _touching_face(local, params):
    """The face a box-frame pusher centre touches (within the tolerance), or None."""
    gaps, coordinates = _face_gaps(local, params)
    half_x, half_y = params.half_size
    half_widths = (half_y, half_x, half_y, half_x)   # face_half_width of faces 0..3
    tolerance = params.contact_tolerance
    best = None
    for face in range(4):
        if abs(coordinates[face]) <= half_widths[face] and abs(gaps[face]) <= tolerance:
            if best is None or abs(gaps[face]) < abs(gaps[best]):
                best = face
    return best


def _contact_point(face, face_coordinate, params):
    depth = params.face_depth(face)
    (normal_x, normal_y), (tangent_x, tangent_y) = _NORMALS[face], _TANGENTS[face]
    return (depth * normal_x + face_coordinate * tangent_x,
            depth * normal_y + face_coordinate * tangent_y)


def _spin_lever(face, face_coordinate, params):
    """Velocity of the contact point per unit box spin: ``J_c``'s last column."""
    x, y = _contact_point(face, face_coordinate, params)
    return -y, x


def _mobility_times(lever, inverse_c2, vector):
    """``J_c L J_c^T @ vector``: with ``L`` diagonal this is ``v + (1/c^2) q (q . v)``,
    ``q`` the spin lever, the identity plus a rank-one term."""
    spin = inverse_c2 * _dot(lever, vector)
    return vector[0] + spin * lever[0], vector[1] + spin * lever[1]


def _mobility_solve(lever, inverse_c2, vector):
    """``(J_c L J_c^T)^-1 @ vector`` in closed form (Sherman-Morrison of the rank-one term)."""
    spin = inverse_c2 * _dot(lever, vector) / (1.0 + inverse_c2 * _dot(lever, lever))
    return vector[0] - spin * lever[0], vector[1] - spin * lever[1]


def _contact_force(face, lever, velocity_box, params):
    """``((f_n, f_t), mode)`` of ``contact_force``, from the contact point's spin lever."""
    normal_x, normal_y = _NORMALS[face]
    normal_in = (-normal_x, -normal_y)
    tangent = _TANGENTS[face]
    inverse_c2 = 1.0 / params.limit_radius ** 2
    sticking = _mobility_solve(lever, inverse_c2, velocity_box)
    f_n, f_t = _dot(sticking, normal_in), _dot(sticking, tangent)
    if f_n <= 0.0:
        return None, ContactMode.NONE
    if abs(f_t) <= params.mu_p * f_n:
        return (f_n, f_t), ContactMode.STICK
    sign = 1.0 if f_t > 0.0 else -1.0
    edge = (normal_in[0] + sign * params.mu_p * tangent[0],
            normal_in[1] + sign * params.mu_p * tangent[1])
    # the pusher keeps touching: normal velocities of pusher and contact point agree
    f_n = _dot(normal_in, velocity_box) / _dot(normal_in, _mobility_times(lever, inverse_c2,
                                                                         edge))
    if f_n <= 0.0:
        return None, ContactMode.NONE
    return ((f_n, sign * params.mu_p * f_n),
            ContactMode.SLIDE_POS if sign > 0 else ContactMode.SLIDE_NEG)


def _body_twist(face, lever, f_n, f_t, params):
    """``L J_c^T (-f_n o_i + f_t t_i)`` as a float triple (vx, vy, omega)."""
    (normal_x, normal_y), (tangent_x, tangent_y) = _NORMALS[face], _TANGENTS[face]
    direction = (-f_n * normal_x + f_t * tangent_x, -f_n * normal_y + f_t * tangent_y)
    return (*direction, _dot(lever, direction) / params.limit_radius ** 2)


def _slip_velocity(face, lever, velocity_box, twist_body):
    """Pusher velocity along ``t_i`` relative to the contact point of the moving box."""
    vx, vy, omega = twist_body
    point = (vx + omega * lever[0], vy + omega * lever[1])
    return _dot(_TANGENTS[face], (velocity_box[0] - point[0], velocity_box[1] - point[1]))
