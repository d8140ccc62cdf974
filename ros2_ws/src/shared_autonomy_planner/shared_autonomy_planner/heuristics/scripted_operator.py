"""A scripted operator: human-like /joy streams for any pushing scenario, without a person.

It watches the virtual pusher and box of the heuristic model (as a person watches the
screen) and plays a plan a person would: split the box's displacement into pushes along
the box's axes (in the order whose straight box path keeps clear of the walls), and for
each push drive the pusher around the box to the face opposite the motion, press the
trigger, push while steering towards the target, release. Human traits: a reaction
delay before every press and release, a first-order lag on the stick, stick noise, and a
speed below the maximum. Seeded, so a session is reproducible.
"""

from dataclasses import dataclass
import math

import numpy as np

from shared_autonomy_planner.heuristics.joystick import JoyMapping, JoystickHeuristic
from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS, FACE_TANGENTS, rotation
from shared_autonomy_planner.problems.pushing.scenario import box_circle_distance


@dataclass(frozen=True)
class OperatorProfile:
    """How the simulated person handles the stick."""

    speed_fraction: float = 0.65     # of the mapping's full-deflection speed
    reaction_delay_s: float = 0.3    # mean delay before a button press or release, s
    reaction_jitter_s: float = 0.1   # standard deviation of that delay, s
    stick_noise: float = 0.05        # standard deviation of axis noise (axis units)
    stick_lag_s: float = 0.12        # time constant of the hand on the stick, s
    standoff: float = 0.012          # m kept between pusher and box while moving around it
    yaw_gain: float = 2.0            # sideways stick per radian of yaw error while pushing
    arrive_tolerance: float = 0.004  # m: close enough to a waypoint
    timeout_s: float = 40.0          # gives up and ends the session after this long


@dataclass(frozen=True)
class PushSegment:
    face: int                   # face of the box frame the pusher pushes on
    target_xy: tuple            # box position the push aims for, m


class ScriptedOperator:
    def __init__(self, scenario, mapping=None, profile=None, seed=0):
        self.scenario = scenario
        self.mapping = mapping or JoyMapping()
        self.profile = profile or OperatorProfile()
        self.rng = np.random.default_rng(seed)

    def record(self) -> tuple[list, JoystickHeuristic]:
        """Run the closed loop once: ``(samples, heuristic)``; samples at the mapping rate.

        ``samples`` are ``(t_seconds, axes, buttons)`` as a joystick would publish them;
        replaying them through ``demonstration_from_joy_samples`` gives the same
        demonstration as ``heuristic.demonstration()``.
        """
        heuristic = JoystickHeuristic(self.scenario, self.mapping)
        period = 1.0 / self.mapping.rate_hz
        axes_count = max(self.mapping.min_axes, self.mapping.axis_rotation + 1)
        button_count = self.mapping.min_buttons
        samples = []
        stick = np.zeros(2)
        script = self._script(heuristic)
        t = 0.0
        command = next(script)
        while not heuristic.finished:
            wanted, trigger, end = command
            stick += (period / (self.profile.stick_lag_s + period)) * (wanted - stick)
            noisy = stick + self.rng.normal(0.0, self.profile.stick_noise, 2) * (
                np.linalg.norm(wanted) > 0.0)
            noisy = np.clip(noisy, -1.0, 1.0)
            axes = [0.0] * axes_count
            axes[self.mapping.axis_x] = float(noisy[0])
            axes[self.mapping.axis_y] = float(noisy[1])
            buttons = [0] * button_count
            buttons[self.mapping.trigger_button] = int(trigger)
            buttons[self.mapping.end_button] = int(end)
            samples.append((t, tuple(axes), tuple(buttons)))
            heuristic.step(axes, buttons, t)
            t += period
            command = script.send(t) if t < self.profile.timeout_s else (np.zeros(2), 0, 1)
        return samples, heuristic

    def _delay(self):
        return max(0.05, self.rng.normal(self.profile.reaction_delay_s,
                                         self.profile.reaction_jitter_s))

    # how close to the face (m) an early trigger goes on (``_go_round`` with ``early``)
    early_distance = 0.03
    # how long (s) the trigger is held to capture a face before pushing anyway; None:
    # until the pusher holds it
    capture_limit_s = None

    def _script(self, heuristic):
        """Generator of (stick xy in axis units, trigger, end); receives the time.

        The one loop of every operator: per push, ``_before_push``, the route round the
        box to its face (``_go_round``), the press (``_capture``), the push (``_push``),
        ``_after_push``, then the release and a step away. The hooks
        (``_before_push``, ``_presses_early``, ``_between_waypoints``, ``_push_flaws``,
        ``_after_push``) are where a person's mistakes go in; here they make none.
        """
        t = yield np.zeros(2), 0, 0
        segments = self.plan_segments()
        for index, segment in enumerate(segments):
            last = index == len(segments) - 1
            t = yield from self._before_push(heuristic, segment, index, t)
            early = self._presses_early(t)
            t = yield from self._go_round(heuristic, segment.face, t, early=early)
            if not early:
                t = yield from self._wait(t, self._delay(), 0)
            t = yield from self._capture(heuristic, segment.face, t)
            t = yield from self._push(heuristic, segment, last, t)
            t = yield from self._after_push(heuristic, segment, last, t)
            t = yield from self._wait(t, self._delay(), 1, keep=self._push_command(
                heuristic, segment) * 0.5)
            t = yield from self._wait(t, 0.2, 0, keep=self._away(heuristic, segment.face))
        t = yield from self._wait(t, self._delay(), 0)
        while True:
            t = yield np.zeros(2), 0, 1

    def _before_push(self, heuristic, segment, index, t):
        """Hook: stick commands before the route to push ``index``'s face (none here)."""
        yield from ()
        return t

    def _presses_early(self, t) -> bool:
        """Hook: whether the next press comes while still moving in on the face (never)."""
        return False

    def _between_waypoints(self, heuristic, waypoints, t):
        """Hook: a generator function ``(number, t)`` run after reaching each waypoint but
        the last of a route round the box (it does nothing here)."""
        def nothing(number, t):
            yield from ()
            return t
        return nothing

    def _push_flaws(self, last, t) -> tuple:
        """Hook: ``(fraction, slip_at)`` of the next push: it ends at ``fraction`` of its
        length and lets go once at ``slip_at`` of it (None: never). Here (1.0, None)."""
        return 1.0, None

    def _after_push(self, heuristic, segment, last, t):
        """Hook: stick commands after a push, before its release (none here)."""
        yield from ()
        return t

    def _go_round(self, heuristic, face, t, early=False):
        """Round the box to ``face`` along ``_route_to_face``; with ``early`` the trigger
        goes on ``early_distance`` from the face, where the route ends."""
        waypoints = self._route_to_face(heuristic, face)
        between = self._between_waypoints(heuristic, waypoints, t)
        for number, waypoint in enumerate(waypoints):
            final = number == len(waypoints) - 1
            while not self._arrived(heuristic, waypoint()):
                if early and final and float(np.linalg.norm(
                        heuristic.pusher_xy - waypoint())) < self.early_distance:
                    return t
                t = yield self._toward(heuristic.pusher_xy, waypoint()), int(
                    early and final and self._near(heuristic, face)), 0
            if not final:
                t = yield from between(number, t)
        return t

    def _near(self, heuristic, face):
        distance = float(np.linalg.norm(heuristic.pusher_xy - self._face_point(
            heuristic, face, 0.0)))
        return distance < self.early_distance

    def _capture(self, heuristic, face, t):
        """Trigger held until the pusher holds a face, closing in on ``face`` while it
        does not (for at most ``capture_limit_s``)."""
        tries = None if self.capture_limit_s is None else int(
            self.capture_limit_s * self.mapping.rate_hz)
        while tries is None or tries > 0:
            tries = None if tries is None else tries - 1
            t = yield np.zeros(2), 1, 0
            if heuristic.held_face is not None:
                break
            t = yield self._toward(heuristic.pusher_xy,
                                   self._face_point(heuristic, face, 0.0)), 1, 0
            if heuristic.held_face is not None:
                break
        return t

    def _push(self, heuristic, segment, last, t):
        """Push ``segment`` until done or the pusher loses the face; ``_push_flaws`` may
        end it short or let go once in the middle (``_slip``)."""
        fraction, slip_at = self._push_flaws(last, t)
        start_box = heuristic.box_pose[:2].copy()
        length = float(np.linalg.norm(np.array(segment.target_xy) - start_box))
        while not self._pushed(heuristic, segment, fraction, length):
            progress = float(np.linalg.norm(heuristic.box_pose[:2] - start_box)) / max(
                length, 1e-9)
            if slip_at is not None and progress >= slip_at:
                slip_at = None
                t = yield from self._slip(heuristic, segment, t)
                continue
            t = yield self._push_command(heuristic, segment), 1, 0
            if heuristic.held_face is None:
                break
        return t

    def _slip(self, heuristic, segment, t):
        """The trigger let go for 0.1 to 0.3 s mid-push, then pressed again."""
        command = self._push_command(heuristic, segment)
        t = yield from self._wait(t, self.rng.uniform(0.1, 0.3), 0, keep=command)
        return (yield from self._capture(heuristic, segment.face, t))

    def _pushed(self, heuristic, segment, fraction, length):
        if fraction >= 1.0:
            return self._push_done(heuristic, segment)
        inward = -rotation(heuristic.box_pose[2]) @ FACE_NORMALS[segment.face]
        remaining = float((np.array(segment.target_xy) - heuristic.box_pose[:2]) @ inward)
        return remaining <= (1.0 - fraction) * length

    def _wait(self, t, duration, trigger, keep=None):
        end = t + duration
        while t < end:
            t = yield (np.zeros(2) if keep is None else keep), trigger, 0
        return t

    def plan_segments(self) -> list['PushSegment']:
        """The pushes: one per axis of the box with a displacement, in a wall-clear order."""
        start = np.array(self.scenario.box.start)
        goal = np.array(self.scenario.goal.pose)
        frame = rotation(start[2])
        delta_local = frame.T @ (goal[:2] - start[:2])
        orders = ((0, 1), (1, 0))
        best, best_clearance = None, -math.inf
        for order in orders:
            segments, position = [], start[:2].copy()
            for axis in order:
                if abs(delta_local[axis]) < 0.5 * self.scenario.goal.position_tolerance:
                    continue
                step_local = np.zeros(2)
                step_local[axis] = delta_local[axis]
                position = position + frame @ step_local
                face = axis + (2 if delta_local[axis] > 0 else 0)   # face behind the motion
                segments.append(PushSegment(face=face, target_xy=tuple(position)))
            clearance = self._path_clearance(start, segments)
            if clearance > best_clearance + 1e-9:
                best, best_clearance = segments, clearance
        return best

    def _path_clearance(self, start, segments):
        clearance = math.inf
        previous = start[:2]
        for segment in segments:
            for fraction in np.linspace(0.0, 1.0, 20):
                point = previous + fraction * (np.array(segment.target_xy) - previous)
                pose = (point[0], point[1], start[2])
                for circle in self.scenario.obstacles:
                    clearance = min(clearance, box_circle_distance(
                        pose, self.scenario.box.half_size, circle.center) - circle.radius)
            previous = np.array(segment.target_xy)
        return clearance

    def _face_point(self, heuristic, face, standoff):
        params = heuristic.params
        distance = params.face_depth(face) + params.pusher_radius + standoff
        frame = rotation(heuristic.box_pose[2])
        return heuristic.box_pose[:2] + frame @ (distance * FACE_NORMALS[face])

    def _route_to_face(self, heuristic, face):
        """Waypoints (as callables of the live box pose) around the box to the face."""
        params = heuristic.params
        margin = params.pusher_radius + self.profile.standoff
        half = np.asarray(params.half_size) + margin

        def local_of(point):
            return rotation(heuristic.box_pose[2]).T @ (point - heuristic.box_pose[:2])

        workspace = self.scenario.workspace
        inner_lower = np.array(workspace.lower) + self.profile.arrive_tolerance
        inner_upper = np.array(workspace.upper) - self.profile.arrive_tolerance

        def world_of(local):
            point = heuristic.box_pose[:2] + rotation(heuristic.box_pose[2]) @ local
            return np.clip(point, inner_lower, inner_upper)   # the pusher cannot leave it

        start_local = local_of(heuristic.pusher_xy)
        target_local = half[face % 2] * FACE_NORMALS[face]
        corners = [np.array(c) * half for c in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
        start_angle = math.atan2(start_local[1] / half[1], start_local[0] / half[0])
        target_angle = math.atan2(target_local[1] / half[1], target_local[0] / half[0])
        turn = (target_angle - start_angle + math.pi) % (2.0 * math.pi) - math.pi
        corner_angles = [math.atan2(c[1] / half[1], c[0] / half[0]) for c in corners]
        passed = []
        for corner, angle in zip(corners, corner_angles, strict=True):
            offset = (angle - start_angle) % (2.0 * math.pi) if turn > 0 else \
                (start_angle - angle) % (2.0 * math.pi)
            if 0.0 < offset < abs(turn):
                passed.append((offset, corner))
        leave = start_local.copy()
        if np.all(np.abs(leave) < half):   # within the margin of the box: step out first
            axis = int(np.argmax(np.abs(leave) / half))
            leave[axis] = math.copysign(half[axis], leave[axis])
        waypoints = [leave] + [corner for _, corner in sorted(passed, key=lambda p: p[0])]
        waypoints.append(target_local)
        return [(lambda local=local: world_of(local)) for local in waypoints]

    def _arrived(self, heuristic, point):
        return np.linalg.norm(heuristic.pusher_xy - point) <= self.profile.arrive_tolerance

    def _toward(self, position, point):
        """Stick command towards a point: full speed far away, slowing down near it."""
        offset = np.asarray(point) - position
        distance = float(np.linalg.norm(offset))
        speed = self.profile.speed_fraction * min(1.0, distance / 0.02 + 0.15)
        return offset / max(distance, 1e-9) * speed

    def _push_command(self, heuristic, segment):
        """Push towards the target, steering sideways to hold the goal's yaw.

        A push at the middle of a face turns the box the way its tangential force points
        (torque = depth * f_t), so a sideways component against the yaw error turns it
        back, as a person corrects a box that starts to turn.
        """
        frame = rotation(heuristic.box_pose[2])
        inward = -frame @ FACE_NORMALS[segment.face]
        tangent = frame @ FACE_TANGENTS[segment.face]
        along = float((np.array(segment.target_xy) - heuristic.box_pose[:2]) @ inward)
        to_target = np.array(segment.target_xy) - heuristic.pusher_xy
        yaw_error = heuristic.box_pose[2] - self.scenario.goal.pose[2]
        direction = (0.5 * inward + 0.5 * to_target / max(np.linalg.norm(to_target), 1e-9)
                     - self.profile.yaw_gain * yaw_error * tangent)
        direction /= np.linalg.norm(direction)
        speed = self.profile.speed_fraction * min(1.0, max(along, 0.0) / 0.03 + 0.25)
        return direction * speed

    def _push_done(self, heuristic, segment):
        inward = -rotation(heuristic.box_pose[2]) @ FACE_NORMALS[segment.face]
        remaining = float((np.array(segment.target_xy) - heuristic.box_pose[:2]) @ inward)
        return remaining <= 0.15 * self.scenario.goal.position_tolerance

    def _away(self, heuristic, face):
        outward = rotation(heuristic.box_pose[2]) @ FACE_NORMALS[face]
        return outward * 0.4 * self.profile.speed_fraction
