"""The pushing model of physics.py as CasADi Functions, for the transcription.

Same equations, same face numbering and signs (a test evaluates both on random inputs):
box pose ``q = (x, y, yaw)``, pusher centre ``p``, pusher velocity ``u``, force
``(f_n, f_t)`` of the pusher on face ``i`` in the model's scaled units. Kept apart from
the transcription so that the NLP reads as constraints on these named quantities.
"""

import casadi as ca
import numpy as np

from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS, FACE_TANGENTS


class PushModel:
    """CasADi Functions of one box and pusher (``physics.PushParams``)."""

    def __init__(self, params, superellipse_exponent=16):
        self.params = params
        self.exponent = superellipse_exponent
        q = ca.SX.sym('q', 3)
        p = ca.SX.sym('p', 2)
        u = ca.SX.sym('u', 2)
        force = ca.SX.sym('f', 2)
        point = ca.SX.sym('point', 2)
        local = symbolic_rotation(q[2]).T @ (p - q[:2])
        self.to_box_frame = ca.Function('to_box_frame', [q, p], [local], ['q', 'p'], ['r'])
        gaps, coordinates = [], []
        for face in range(4):
            normal, tangent = FACE_NORMALS[face], FACE_TANGENTS[face]
            gaps.append(ca.dot(local, normal) - params.face_depth(face) - params.pusher_radius)
            coordinates.append(ca.dot(local, tangent))
        self.face_gaps = ca.Function('face_gaps', [q, p], [ca.vertcat(*gaps),
                                                            ca.vertcat(*coordinates)],
                                     ['q', 'p'], ['gap', 's'])
        self.body_twist = []
        self.slip_velocity = []
        limit = ca.diag(ca.DM([1.0, 1.0, 1.0 / params.limit_radius ** 2]))
        twist = ca.SX.sym('V', 3)
        for face in range(4):
            normal, tangent = ca.DM(FACE_NORMALS[face]), ca.DM(FACE_TANGENTS[face])
            contact = params.face_depth(face) * normal + coordinates[face] * tangent
            jacobian = ca.vertcat(ca.horzcat(1, 0, -contact[1]), ca.horzcat(0, 1, contact[0]))
            direction = -force[0] * normal + force[1] * tangent
            self.body_twist.append(ca.Function(
                f'body_twist_{face}', [q, p, force], [limit @ jacobian.T @ direction],
                ['q', 'p', 'f'], ['V']))
            slip = ca.dot(tangent, symbolic_rotation(q[2]).T @ u - jacobian @ twist)
            self.slip_velocity.append(ca.Function(
                f'slip_velocity_{face}', [q, p, u, twist], [slip], ['q', 'p', 'u', 'V'],
                ['slip']))
        world = ca.vertcat(symbolic_rotation(q[2]) @ twist[:2], twist[2])
        self.world_twist = ca.Function('world_twist', [q, twist], [world], ['q', 'V'],
                                       ['twist'])
        # outside the box grown by ``radius``: a superellipse of high exponent, smooth, close
        # to the rounded rectangle (Minkowski sum) that exact clearance means
        box_local = symbolic_rotation(q[2]).T @ (point - q[:2])
        radius = ca.SX.sym('radius')
        self.box_clearance = ca.Function(
            'box_clearance', [q, point, radius],
            [self._outline_clearance(box_local, ca.DM(params.half_size) + radius)],
            ['q', 'point', 'radius'], ['clearance'])
        # the same outline round another box in q's frame: centre ``c`` and half sizes ``h``
        # (radius included), e.g. the box as the closed loop has found its faces
        centre, half = ca.SX.sym('c', 2), ca.SX.sym('h', 2)
        self.outline_clearance = ca.Function(
            'outline_clearance', [q, point, centre, half],
            [self._outline_clearance(box_local - centre, half)],
            ['q', 'point', 'c', 'h'], ['clearance'])
        self._face_as_input(q, p, u, force, twist, local, limit)

    def _outline_clearance(self, local, half):
        """The superellipse clearance (0 on the outline, negative inside) of a point at
        ``local`` in a box's frame from the box's outline of half sizes ``half``."""
        scaled = (local / half) ** 2
        exponent = self.exponent / 2
        return (scaled[0] ** exponent + scaled[1] ** exponent) ** (1.0 / self.exponent) - 1.0

    def _face_as_input(self, q, p, u, force, twist, local, limit):
        """The per-face Functions with the face as an input (its outward normal ``n`` and
        depth ``d``; tangent ``n`` turned by +90 degrees), so that one transcription
        serves every contact schedule: ``contact`` gives gap and coordinate, ``twist_on``
        the body twist, ``slip_on`` the slip, with the formulas of the fixed-face ones."""
        normal, depth = ca.SX.sym('n', 2), ca.SX.sym('d')
        tangent = ca.vertcat(-normal[1], normal[0])
        gap = ca.dot(local, normal) - depth - self.params.pusher_radius
        coordinate = ca.dot(local, tangent)
        self.contact_on = ca.Function('contact_on', [q, p, normal, depth], [gap, coordinate],
                                      ['q', 'p', 'n', 'd'], ['gap', 's'])
        contact = depth * normal + coordinate * tangent
        jacobian = ca.vertcat(ca.horzcat(1, 0, -contact[1]), ca.horzcat(0, 1, contact[0]))
        direction = -force[0] * normal + force[1] * tangent
        self.twist_on = ca.Function('twist_on', [q, p, force, normal, depth],
                                    [limit @ jacobian.T @ direction],
                                    ['q', 'p', 'f', 'n', 'd'], ['V'])
        slip = ca.dot(tangent, symbolic_rotation(q[2]).T @ u - jacobian @ twist)
        self.slip_on = ca.Function('slip_on', [q, p, u, twist, normal, depth], [slip],
                                   ['q', 'p', 'u', 'V', 'n', 'd'], ['slip'])


def symbolic_rotation(yaw) -> ca.SX:
    """The 2x2 rotation matrix of a symbolic yaw (rad)."""
    return ca.vertcat(ca.horzcat(ca.cos(yaw), -ca.sin(yaw)),
                      ca.horzcat(ca.sin(yaw), ca.cos(yaw)))


WALL_SLACK = 1e-6   # below a wall row the state it is measured at already violates


def no_nearer_lower_bounds(rows) -> np.ndarray:
    """Lower bounds for wall clearance rows whose values at a given state are ``rows``: 0
    (out of the margin) where that state is outside the margin, its own value less
    ``WALL_SLACK`` where it is inside, so the motion may come no nearer to that wall than
    the state is (decisions 0031 and 0044)."""
    return np.minimum(np.asarray(rows, float) - WALL_SLACK, 0.0)
