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
  ``+t`` relative to the box (``slide_pos``), ``-mu_p f_n`` when it slips along ``-t``
  (``slide_neg``). The friction the box feels opposes the slip of its own surface against
  the pusher (its surface moves along ``-t`` relative to the pusher when the pusher
  slips along ``+t``), and the friction on the pusher opposes the pusher's slip.

Faces are numbered in the box frame: 0 is +x, 1 is +y, 2 is -x, 3 is -y. Face ``i`` has
outward normal ``o_i`` at angle ``i * pi / 2``, tangent ``t_i`` = ``o_i`` turned by
+90 degrees, and the normal force pushes along ``-o_i``. This module is the reference
the planner's CasADi model (model.py) is tested against, and what the plan check, the
heuristic model and the simulator step.
"""

from dataclasses import dataclass
import math

import numpy as np

MODES = ('none', 'stick', 'slide_pos', 'slide_neg')   # index = Demonstration.mode code
MODE_CODES = {name: code for code, name in enumerate(MODES)}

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
    def from_scenario(cls, scenario, contact_tolerance=1e-3):
        half = tuple(float(h) for h in scenario.box.half_size)
        return cls(half_size=half, limit_radius=limit_surface_radius(half),
                   mu_p=scenario.friction.pusher_box, pusher_radius=scenario.pusher.radius,
                   contact_tolerance=contact_tolerance)

    def face_depth(self, face):
        """Distance from the box centre to face ``face``, m."""
        return self.half_size[face % 2]

    def face_half_width(self, face):
        """Half the length of face ``face``, m."""
        return self.half_size[(face + 1) % 2]


@dataclass(frozen=True)
class PushStepResult:
    box_pose: np.ndarray        # (3,) x, y, yaw after the step
    box_twist: np.ndarray       # (3,) world vx, vy (m/s), omega (rad/s) during the step
    in_contact: bool
    face: int | None            # 0:+x, 1:+y, 2:-x, 3:-y in the box frame; None if free
    mode: str                   # 'none' | 'stick' | 'slide_pos' | 'slide_neg'
    pusher_xy: np.ndarray       # (2,) after the step, projected out of the box
    force: np.ndarray           # (2,) (f_n, f_t) in the model's scaled units
    slip_velocity: float        # pusher slip along t_i relative to the box, m/s


def limit_surface_radius(half_size, samples=400):
    """``c = (1/A) * integral of ||r|| dA`` for uniform pressure on the box base, m.

    Midpoint rule on a ``samples x samples`` grid (error below 1e-6 m at box scale).
    """
    a, b = half_size
    xs = (np.arange(samples) + 0.5) / samples * 2.0 * a - a
    ys = (np.arange(samples) + 0.5) / samples * 2.0 * b - b
    grid_x, grid_y = np.meshgrid(xs, ys)
    return float(np.mean(np.hypot(grid_x, grid_y)))


def rotation(yaw):
    cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
    return np.array([[cos_yaw, -sin_yaw], [sin_yaw, cos_yaw]])


def to_box_frame(box_pose, point):
    """A world point (2,) in the box frame."""
    return rotation(box_pose[2]).T @ (np.asarray(point, dtype=float) - box_pose[:2])


def contact_point(face, face_coordinate, params):
    """Point on face ``face`` at tangential coordinate ``s`` (box frame), m."""
    return params.face_depth(face) * FACE_NORMALS[face] + face_coordinate * FACE_TANGENTS[face]


def contact_jacobian(point):
    """``J_c``: body twist (vx, vy, omega) -> velocity of the box point ``point``."""
    return np.array([[1.0, 0.0, -point[1]], [0.0, 1.0, point[0]]])


def limit_surface_matrix(params):
    return np.diag([1.0, 1.0, 1.0 / params.limit_radius ** 2])


def body_twist(face, face_coordinate, force, params):
    """Body twist of the box under pusher force (f_n, f_t) on a face."""
    direction = -force[0] * FACE_NORMALS[face] + force[1] * FACE_TANGENTS[face]
    jacobian = contact_jacobian(contact_point(face, face_coordinate, params))
    return limit_surface_matrix(params) @ jacobian.T @ direction


def face_gaps(box_pose, pusher_xy, params):
    """Per face: (gap between pusher circle and face plane, tangential coordinate), m."""
    local = to_box_frame(box_pose, pusher_xy)
    gaps = np.array([local @ FACE_NORMALS[f] - params.face_depth(f) - params.pusher_radius
                     for f in range(4)])
    coordinates = np.array([local @ FACE_TANGENTS[f] for f in range(4)])
    return gaps, coordinates


def touching_face(box_pose, pusher_xy, params):
    """The face the pusher touches (within the tolerance), or None."""
    gaps, coordinates = face_gaps(box_pose, pusher_xy, params)
    best = None
    for face in range(4):
        on_face = abs(coordinates[face]) <= params.face_half_width(face)
        if on_face and abs(gaps[face]) <= params.contact_tolerance:
            if best is None or abs(gaps[face]) < abs(gaps[best]):
                best = face
    return best


def contact_force(face, face_coordinate, velocity_box, params):
    """Force (f_n, f_t) and mode for a pusher moving at ``velocity_box`` on a face.

    Returns ``(None, 'none')`` when the pusher moves away from the face.
    """
    normal_in = -FACE_NORMALS[face]
    tangent = FACE_TANGENTS[face]
    jacobian = contact_jacobian(contact_point(face, face_coordinate, params))
    mobility = jacobian @ limit_surface_matrix(params) @ jacobian.T   # force -> velocity
    sticking = np.linalg.solve(mobility, velocity_box)
    f_n, f_t = float(sticking @ normal_in), float(sticking @ tangent)
    if f_n <= 0.0:
        return None, 'none'
    if abs(f_t) <= params.mu_p * f_n:
        return np.array([f_n, f_t]), 'stick'
    sign = 1.0 if f_t > 0.0 else -1.0
    edge = normal_in + sign * params.mu_p * tangent
    # the pusher keeps touching: normal velocities of pusher and contact point agree
    f_n = float(normal_in @ velocity_box) / float(normal_in @ mobility @ edge)
    if f_n <= 0.0:
        return None, 'none'
    return np.array([f_n, sign * params.mu_p * f_n]), 'slide_pos' if sign > 0 else 'slide_neg'


def project_out_of_box(box_pose, pusher_xy, params):
    """The pusher circle moved to the nearest place where it does not overlap the box."""
    local = to_box_frame(box_pose, pusher_xy)
    half = np.asarray(params.half_size)
    radius = params.pusher_radius
    closest = np.clip(local, -half, half)
    offset = local - closest
    distance = float(np.linalg.norm(offset))
    if distance >= radius:
        return np.asarray(pusher_xy, dtype=float).copy()
    if distance > 1e-12:
        local = closest + offset / distance * radius
    else:   # centre inside the box: leave through the nearest face
        depths = half - np.abs(local)
        axis = int(np.argmin(depths))
        local = local.copy()
        local[axis] = math.copysign(half[axis] + radius, local[axis] or 1.0)
    return box_pose[:2] + rotation(box_pose[2]) @ local


def push_step(box_pose, pusher_xy, pusher_velocity, dt, params):
    """One explicit-Euler step of pusher and box over ``dt`` seconds.

    Contact is found from the geometry: the pusher touches a face within the tolerance
    and moves into it. The pusher then either sticks or slides (see the module text); the
    box moves with the resulting twist, and the pusher moves with its own velocity and is
    projected out of the box should the step make it overlap.
    """
    box_pose = np.asarray(box_pose, dtype=float)
    pusher_xy = np.asarray(pusher_xy, dtype=float)
    velocity = np.asarray(pusher_velocity, dtype=float)
    frame = rotation(box_pose[2])
    velocity_box = frame.T @ velocity
    face = touching_face(box_pose, pusher_xy, params)
    force, mode, twist_body = None, 'none', np.zeros(3)
    if face is not None and velocity_box @ FACE_NORMALS[face] < 0.0:
        _, coordinates = face_gaps(box_pose, pusher_xy, params)
        force, mode = contact_force(face, coordinates[face], velocity_box, params)
        if force is not None:
            twist_body = body_twist(face, coordinates[face], force, params)
    in_contact = force is not None
    slip = 0.0
    if in_contact:
        jacobian = contact_jacobian(contact_point(face, coordinates[face], params))
        slip = float(FACE_TANGENTS[face] @ (velocity_box - jacobian @ twist_body))
    twist_world = np.concatenate([frame @ twist_body[:2], twist_body[2:]])
    new_box = box_pose + dt * twist_world
    new_pusher = project_out_of_box(new_box, pusher_xy + dt * velocity, params)
    return PushStepResult(
        box_pose=new_box, box_twist=twist_world, in_contact=in_contact,
        face=face if in_contact else None, mode=mode, pusher_xy=new_pusher,
        force=force if in_contact else np.zeros(2), slip_velocity=slip)
