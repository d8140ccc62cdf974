"""A noisy human at the keyboard: the key presses a person types into key_joy for a push.

Unlike the scripted operator (heuristics/scripted_operator.py, an analogue stick with
lag and noise), this person has only keys: full speed or nothing on each axis, a diagonal
by alternating two keys, a stop with x. They see the virtual scene late (a perception
delay) and anticipate only part of it, so they overshoot and correct. Their key presses
follow a terminal's timing: a press, the terminal's repeat delay, repeats at its repeat
rate while the key is held. And they make the mistakes of a person (each with a
probability set by ``flaws``, 0 none, 1 many):

- pauses: standing still a second or more before a push;
- wrong face first: the first contact on a neighbouring face, briefly, then the right one;
- brushes: a short press of the trigger while passing a face on the way round the box;
- early contact: the trigger pressed while still approaching the face;
- late release: the push continued past its target before letting go;
- slips: the trigger let go for a moment in the middle of a push;
- stopping short: the last push ended before the box reaches the goal;
- stray taps: a sideways key tapped while pushing (the box turns).

The model is closed-loop on the heuristic model (what key_joy's keys do to the virtual
pusher, through joystick_bridge.keyboard's KeyJoyState, the code key_joy runs), so the
key script it returns drives the scene as planned when played into key_joy in real time;
record_human_sessions.py does that through a pseudo-terminal and records /joy.
"""

from dataclasses import dataclass
import math

import numpy as np

from joystick_bridge.keyboard import KeyJoySettings, KeyJoyState
from shared_autonomy_planner.heuristics.joystick import JoyMapping, JoystickHeuristic
from shared_autonomy_planner.heuristics.scripted_operator import PushSegment, ScriptedOperator
from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS, FACE_TANGENTS, rotation

# Keys of key_joy: world direction (+x forward, +y left) -> key.
KEY_OF = {(0, 1): 'w', (0, -1): 's', (1, 1): 'a', (1, -1): 'd'}


@dataclass(frozen=True)
class KeyboardProfile:
    """Timing of the person and of their terminal."""

    perception_delay_s: float = 0.18   # the scene they react to is this old, s
    anticipation: float = 0.6          # fraction of that delay they predict ahead
    reaction_delay_s: float = 0.35     # mean delay before pressing or letting go, s
    reaction_jitter_s: float = 0.12    # its standard deviation, s
    repeat_delay_s: float = 0.5        # the terminal's delay before it repeats a key, s
    repeat_rate_hz: float = 30.0       # the terminal's repeat rate, Hz
    alternate_rate_hz: float = 8.0     # key changes per second for a diagonal
    arrive_tolerance: float = 0.006    # m: close enough to a waypoint
    standoff: float = 0.012            # m kept from the box while moving round it
    timeout_s: float = 40.0            # gives up and ends the session after this long


class KeyboardOperator:
    """Plays ``segments`` (pushes) on ``scenario`` with keys; ``record()`` runs it."""

    def __init__(self, scenario, segments=None, flaws=0.5, seed=0, profile=None,
                 key_settings=None, rate_hz=50.0):
        self.scenario = scenario
        self.flaws = float(flaws)
        self.rng = np.random.default_rng(seed)
        self.profile = profile or KeyboardProfile()
        self.key_settings = key_settings or KeyJoySettings()
        self.mapping = JoyMapping(rate_hz=rate_hz)
        self._geometry = ScriptedOperator(scenario, self.mapping)
        self.segments = list(segments) if segments is not None else \
            self._geometry.plan_segments()
        self.mistakes = []        # (t, what) of every mistake made, for the session notes

    def record(self):
        """Run the closed loop: ``(key_events, samples, heuristic)``.

        ``key_events`` are ``(t_seconds, key)`` to type (key names as
        joystick_bridge.keyboard decodes them: 'w', ' ', '\\r', ...); ``samples`` the
        ``(t, axes, buttons)`` key_joy would publish at the mapping rate from them.
        """
        heuristic = JoystickHeuristic(self.scenario, self.mapping)
        keys = KeyJoyState(self.key_settings)
        period = 1.0 / self.mapping.rate_hz
        history = []                       # (t, pusher xy, box pose) as seen
        events, samples = [], []
        typed = {'held': None, 'next_repeat': math.inf, 'alt_next': 0.0, 'alt_index': 0}
        script = self._script(heuristic, lambda: self._seen(history, t))
        t = 0.0
        command = next(script)
        while not heuristic.finished:
            for key in self._type(command, typed, t):
                events.append((t, key))
                keys.press(key, t)
            axes, buttons = keys.snapshot(t)
            axes = tuple(axes)
            samples.append((t, axes, buttons))
            heuristic.step(axes, buttons, t)
            history.append((t, heuristic.pusher_xy.copy(), heuristic.box_pose.copy()))
            t += period
            if t >= self.profile.timeout_s:
                command = ('end',)
            else:
                command = script.send(t)
        return events, samples, heuristic

    # What the person types for a command.

    def _type(self, command, typed, t):
        """Key presses at ``t`` for ``command``: ('move', direction xy), ('stop',),
        ('trigger',) a toggle, ('end',)."""
        kind = command[0]
        if kind in ('trigger', 'end', 'stop'):
            typed['held'] = None
            return [{'trigger': ' ', 'end': '\r', 'stop': 'x'}[kind]]
        wanted = self._keys_for(command[1])
        if not wanted:
            if typed['held'] is not None:
                typed['held'] = None
                return ['x']
            return []
        if len(wanted) == 1:
            key = wanted[0]
            if typed['held'] != key:
                typed['held'] = key
                typed['next_repeat'] = t + self.profile.repeat_delay_s
                return [key]
            if t >= typed['next_repeat']:
                typed['next_repeat'] = t + 1.0 / self.profile.repeat_rate_hz
                return [key]
            return []
        # A diagonal: the two keys in turn (the terminal repeats neither).
        typed['held'] = tuple(wanted)
        if t >= typed['alt_next']:
            typed['alt_next'] = t + 1.0 / self.profile.alternate_rate_hz
            typed['alt_index'] += 1
            return [wanted[typed['alt_index'] % 2]]
        return []

    @staticmethod
    def _keys_for(direction):
        direction = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(direction))
        if norm < 1e-9:
            return []
        keys = []
        for axis_index, world_axis in ((0, 0), (1, 1)):   # 0: x, 1: y
            component = direction[world_axis] / norm
            if abs(component) > 0.38:
                keys.append(KEY_OF[(axis_index, int(math.copysign(1, component)))])
        return keys

    # What the person sees.

    def _seen(self, history, now):
        """(pusher xy, box pose) as the person sees them: late, partly anticipated."""
        if not history:
            return (np.array(self.scenario.pusher.start, dtype=float),
                    np.array(self.scenario.box.start, dtype=float))
        delay = self.profile.perception_delay_s
        index = max(0, len(history) - 1 - int(round(delay * self.mapping.rate_hz)))
        _, pusher, box = history[index]
        if index > 0:
            dt = history[index][0] - history[index - 1][0]
            velocity = (pusher - history[index - 1][1]) / max(dt, 1e-9)
            pusher = pusher + velocity * delay * self.profile.anticipation
        return pusher, box

    # What the person means to do.

    def _chance(self, probability, what, t):
        happens = bool(self.rng.random() < probability * self.flaws)
        if happens:
            self.mistakes.append((round(t, 2), what))
        return happens

    def _delay(self):
        return max(0.08, self.rng.normal(self.profile.reaction_delay_s,
                                         self.profile.reaction_jitter_s))

    def _script(self, heuristic, seen):
        t = yield ('move', (0.0, 0.0))
        trigger = False
        for index, segment in enumerate(self.segments):
            last = index == len(self.segments) - 1
            if self._chance(0.5, 'pause', t):
                t = yield from self._hold_still(t, self.rng.uniform(1.0, 3.0))
            if index == 0 and self._chance(0.35, 'wrong face first', t):
                wrong = (segment.face + self.rng.choice((1, 3))) % 4
                t = yield from self._go_to_face(heuristic, seen, wrong, t)
                t = yield ('trigger',)
                t = yield from self._hold_still(t, self.rng.uniform(0.3, 0.7))
                t = yield ('trigger',)
                t = yield from self._hold_still(t, self._delay())
            early = self._chance(0.4, 'early contact', t)
            t = yield from self._go_to_face(heuristic, seen, segment.face, t, early=early)
            if not early:
                t = yield from self._hold_still(t, self._delay())
                t = yield ('trigger',)
            trigger = True
            # Snap onto the face; close in if not captured.
            for _ in range(int(2.0 * self.mapping.rate_hz)):
                if heuristic.held_face is not None:
                    break
                t = yield ('move', self._geometry._face_point(heuristic, segment.face, 0.0)
                           - seen()[0])
            short = last and self._chance(0.5, 'stopping short', t)
            fraction = self.rng.uniform(0.55, 0.85) if short else 1.0
            slip_at = self.rng.uniform(0.3, 0.7) if self._chance(0.4, 'slip', t) else None
            tap_at = self.rng.uniform(0.2, 0.8) if self._chance(0.4, 'stray tap', t) else None
            start_box = heuristic.box_pose[:2].copy()
            total = float(np.linalg.norm(np.array(segment.target_xy) - start_box))
            while not self._push_done(heuristic, segment, fraction):
                progress = float(np.linalg.norm(heuristic.box_pose[:2] - start_box)) / max(
                    total, 1e-9)
                if slip_at is not None and progress >= slip_at:
                    slip_at = None
                    t = yield ('trigger',)
                    t = yield from self._hold_still(t, self.rng.uniform(0.1, 0.3), keep=(
                        'move', self._push_direction(heuristic, segment)))
                    t = yield ('trigger',)
                    continue
                if tap_at is not None and progress >= tap_at:
                    tap_at = None
                    side = rotation(heuristic.box_pose[2]) @ FACE_TANGENTS[segment.face]
                    t = yield ('move', side * self.rng.choice((-1.0, 1.0)))
                    continue
                t = yield ('move', self._push_direction(heuristic, segment))
                if heuristic.held_face is None and heuristic.box_pose is not None:
                    break
            if not last and self._chance(0.4, 'late release', t):
                t = yield from self._hold_still(t, self.rng.uniform(0.2, 0.5), keep=(
                    'move', self._push_direction(heuristic, segment)))
            t = yield from self._hold_still(t, self._delay(), keep=('stop',))
            t = yield ('trigger',)
            trigger = False
            if last:
                break
            away = rotation(heuristic.box_pose[2]) @ FACE_NORMALS[segment.face]
            t = yield from self._hold_still(t, 0.25, keep=('move', away))
        if trigger:
            t = yield ('trigger',)
        t = yield from self._hold_still(t, self._delay(), keep=('stop',))
        while True:
            t = yield ('end',)

    def _hold_still(self, t, duration, keep=None):
        end = t + duration
        first = True
        while t < end:
            command = keep if keep is not None else ('move', (0.0, 0.0))
            if command[0] == 'stop' and not first:
                command = ('move', (0.0, 0.0))
            first = False
            t = yield command
        return t

    def _go_to_face(self, heuristic, seen, face, t, early=False):
        """Round the box to ``face``; with ``early`` the trigger goes on before arriving."""
        brush = self._chance(0.4, 'brush', t)
        waypoints = self._geometry._route_to_face(heuristic, face)
        for number, waypoint in enumerate(waypoints):
            final = number == len(waypoints) - 1
            while True:
                pusher, _ = seen()
                offset = waypoint() - pusher
                distance = float(np.linalg.norm(offset))
                if early and final and distance < 0.018:
                    t = yield ('trigger',)
                    return t
                if distance <= self.profile.arrive_tolerance:
                    break
                t = yield ('move', offset)
            t = yield ('stop',)
            if brush and not final:
                brush = False
                t = yield ('trigger',)
                t = yield from self._hold_still(t, self.rng.uniform(0.1, 0.25))
                t = yield ('trigger',)
        return t

    def _push_direction(self, heuristic, segment):
        frame = rotation(heuristic.box_pose[2])
        inward = -frame @ FACE_NORMALS[segment.face]
        tangent = frame @ FACE_TANGENTS[segment.face]
        yaw_error = heuristic.box_pose[2] - self.scenario.goal.pose[2]
        if abs(yaw_error) < 0.08:
            return inward
        return inward - 0.9 * math.copysign(1.0, yaw_error) * tangent

    def _push_done(self, heuristic, segment, fraction):
        inward = -rotation(heuristic.box_pose[2]) @ FACE_NORMALS[segment.face]
        start_to_target = np.array(segment.target_xy) - heuristic.box_pose[:2]
        remaining = float(start_to_target @ inward)
        if fraction < 1.0:
            return remaining <= (1.0 - fraction) * self._segment_length(segment)
        return remaining <= 0.3 * self.scenario.goal.position_tolerance

    def _segment_length(self, segment):
        index = self.segments.index(segment)
        previous = (np.array(self.scenario.box.start[:2]) if index == 0
                    else np.array(self.segments[index - 1].target_xy))
        return float(np.linalg.norm(np.array(segment.target_xy) - previous))


__all__ = ['KeyboardOperator', 'KeyboardProfile', 'PushSegment']
