"""A noisier operator than the scripted one, at a skill level: the study's operator axis.

``ScriptedOperator`` plays a clean plan with an analogue stick (lag, noise, reaction
delays). ``NoisyOperator`` plays the same plan with the same stick, and makes the
mistakes of a person as well, each with a probability that grows with ``level``:

- ``wrong face first``: the first contact goes on a neighbouring face, briefly (0.3 to
  0.7 s held still), then the pusher goes round to the right face;
- ``brush``: on the way round the box, the trigger pressed for 0.1 to 0.25 s halfway
  along a side (a contact of a few samples on the side face of a route round two
  corners, else on the face the route leaves);
- ``early contact``: the trigger pressed while still moving in on the face (from
  ``early_distance``), with no pause on arrival;
- ``late release``: the push goes on for 0.2 to 0.5 s past its target before letting go
  (not on the last push);
- ``slip``: the trigger let go for 0.1 to 0.3 s in the middle of a push, then pressed
  again (the same face twice with a gap between);
- ``stopping short``: the last push ends at 55 to 85 % of its length.

The probability of a mistake at each chance for it (per push, or per route round the box
for a brush) is ``BASE_PROBABILITY[kind] * level / MAX_LEVEL``; stick noise and reaction
jitter grow as ``1 + level / MAX_LEVEL``. ``level`` 0 is the scripted operator itself
(``operator_for`` returns a ``ScriptedOperator``), 3 makes most of the mistakes in most
sessions. Seeded: the same scenario, level and seed give the same samples.
"""

from dataclasses import replace
import math

import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.joystick import JoystickHeuristic
from shared_autonomy_planner.heuristics.scripted_operator import (
    OperatorProfile,
    ScriptedOperator,
)
from shared_autonomy_planner.problems.pushing.physics import FACE_NORMALS, rotation

MAX_LEVEL = 3
MISTAKES = ('wrong face first', 'brush', 'early contact', 'late release', 'slip',
            'stopping short')
BASE_PROBABILITY = {'wrong face first': 0.35, 'brush': 0.4, 'early contact': 0.4,
                    'late release': 0.4, 'slip': 0.4, 'stopping short': 0.5}


class NoisyOperator(ScriptedOperator):
    """The scripted operator's plan and stick, with a person's mistakes at ``level``.

    ``forced``: mistake kinds made at every chance (probability 1) whatever the level,
    the others never (for tests that need one kind). ``mistakes`` lists ``(t, kind)`` of
    every mistake made, once ``record()`` has run.
    """

    capture_limit_s = 3.0   # s of trigger held to capture a face before pushing anyway

    def __init__(self, scenario, level=1.0, mapping=None, profile=None, seed=0,
                 forced=None):
        level = float(level)
        if not 0.0 <= level <= MAX_LEVEL or not math.isfinite(level):
            raise InputError(f'operator level must be within 0 to {MAX_LEVEL}, got {level}')
        unknown = sorted(set(forced or ()) - set(MISTAKES))
        if unknown:
            raise InputError(f'unknown operator mistakes {unknown}; known: '
                             f'{", ".join(MISTAKES)}')
        profile = profile or OperatorProfile()
        growth = 1.0 + level / MAX_LEVEL
        profile = replace(profile, stick_noise=profile.stick_noise * growth,
                          reaction_jitter_s=profile.reaction_jitter_s * growth)
        super().__init__(scenario, mapping, profile, seed)
        self.level = level
        self.forced = None if forced is None else frozenset(forced)
        self.mistakes = []

    def probability(self, kind) -> float:
        """Chance of mistake ``kind`` at each opportunity for it."""
        if self.forced is not None:
            return 1.0 if kind in self.forced else 0.0
        return min(1.0, BASE_PROBABILITY[kind] * self.level / MAX_LEVEL)

    def _chance(self, kind, t):
        happens = bool(self.rng.random() < self.probability(kind))
        if happens:
            self.mistakes.append((round(float(t), 2), kind))
        return happens

    def record(self) -> tuple[list, JoystickHeuristic]:
        """Run the closed loop once: ``(samples, heuristic)``, as ``ScriptedOperator``."""
        self.mistakes = []
        return super().record()

    def _before_push(self, heuristic, segment, index, t):
        """Wrong face first: before the first push, by chance, a neighbouring face is
        pushed briefly (0.3 to 0.7 s held still) and left."""
        if index == 0 and self._chance('wrong face first', t):
            wrong = (segment.face + int(self.rng.choice((1, 3)))) % 4
            t = yield from self._go_round(heuristic, wrong, t)
            t = yield from self._wait(t, self._delay(), 0)
            t = yield from self._capture(heuristic, wrong, t)
            t = yield from self._wait(t, self.rng.uniform(0.3, 0.7), 1)
            t = yield from self._wait(t, 0.2, 0, keep=self._away(heuristic, wrong))
        return t

    def _presses_early(self, t) -> bool:
        """Early contact, by chance."""
        return self._chance('early contact', t)

    def _between_waypoints(self, heuristic, waypoints, t):
        """A brush, by chance, halfway along a side of the box: the side face of a route
        round two corners, else the face the route leaves."""
        brush_at = (1 if len(waypoints) >= 4 else 0) if self._chance('brush', t) else None

        def brush(number, t):
            if number == brush_at:
                t = yield from self._brush(heuristic, waypoints[number + 1], t,
                                           self.rng.uniform(0.1, 0.25))
            return t
        return brush

    def _push_flaws(self, last, t) -> tuple:
        """Stopping short (the last push only, at 55 to 85 % of its length) and a slip
        (at 30 to 70 % of the push), each by chance."""
        short = last and self._chance('stopping short', t)
        fraction = self.rng.uniform(0.55, 0.85) if short else 1.0
        slip_at = self.rng.uniform(0.3, 0.7) if self._chance('slip', t) else None
        return fraction, slip_at

    def _after_push(self, heuristic, segment, last, t):
        """Late release, by chance (not on the last push): 0.2 to 0.5 s past the target."""
        if not last and self._chance('late release', t):
            t = yield from self._overshoot(heuristic, segment, t, self.rng.uniform(0.2, 0.5))
        return t

    def _brush(self, heuristic, next_waypoint, t, duration):
        """Halfway to ``next_waypoint``, the trigger pressed for ``duration`` (the pusher
        snaps onto the face it passes), then let go a little away from the box."""
        halfway = 0.5 * float(np.linalg.norm(next_waypoint() - heuristic.pusher_xy))
        while float(np.linalg.norm(next_waypoint() - heuristic.pusher_xy)) > halfway:
            t = yield self._toward(heuristic.pusher_xy, next_waypoint()), 0, 0
        t = yield from self._wait(t, duration, 1)
        held = heuristic.held_face
        if held is not None:
            t = yield from self._wait(t, 0.15, 0, keep=self._away(heuristic, held))
        return t

    def _overshoot(self, heuristic, segment, t, duration):
        """Push on along the face's inward normal for ``duration`` past the target."""
        end = t + duration
        while t < end:
            inward = -rotation(heuristic.box_pose[2]) @ FACE_NORMALS[segment.face]
            t = yield inward * self.profile.speed_fraction, 1, 0
        return t


def operator_for(scenario, level, seed) -> ScriptedOperator:
    """The study's operator at ``level``: the scripted operator at 0, else NoisyOperator."""
    if float(level) == 0.0:
        return ScriptedOperator(scenario, seed=seed)
    return NoisyOperator(scenario, level=level, seed=seed)


__all__ = ['BASE_PROBABILITY', 'MAX_LEVEL', 'MISTAKES', 'NoisyOperator', 'operator_for']
