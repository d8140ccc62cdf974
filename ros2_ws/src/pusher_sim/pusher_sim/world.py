"""The world the simulated cell runs in, where it differs from the planner's scenario.

A world file (YAML, every key optional) gives the values of the "real" world:

    friction: {pusher_box: 0.15, box_table: 0.35}
    box: {size: [0.10, 0.10], start: [0.39, 0.07, 0.0], mass: 1.2, com_offset: [0.01, 0.0]}
    pose_noise: {position_m: 0.001, yaw_rad: 0.01}    # Gaussian, on /box/pose only
    pose_delay_s: 0.03                                 # /box/pose lags the truth
    disturbances:                                      # s after the first accepted trajectory
      - {t: 4.0, dx: 0.01, dy: -0.005, dyaw: 0.05}
    seed: 7

The sections are read with the project's settings reader (``settings_io``): unknown keys
and values of the wrong kind are refused with one line; on top of that impossible values
(a box of no size, a centre of mass outside the box, a friction below zero) are refused
here. ``World.scenario_for`` gives the scenario the physics sees: the planner's with the
world's box and friction (goal, walls and tolerances stay the planner's). This module
imports no ROS.
"""

from dataclasses import dataclass, field, replace
import math
from pathlib import Path

import numpy as np
import yaml

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.scenario import PushScenario
from shared_autonomy_planner.settings_io import settings_from_mapping

SECTIONS = ('friction', 'box', 'pose_noise')
TOP_LEVEL = ('pose_delay_s', 'disturbances', 'seed')
DISTURBANCE_KEYS = ('t', 'dx', 'dy', 'dyaw')
MAX_POSE_DELAY_S = 10.0


@dataclass(frozen=True)
class Disturbance:
    """The box is moved by (dx, dy, dyaw) at ``t`` s after the first accepted trajectory."""

    t: float            # s
    dx: float = 0.0     # m, table frame
    dy: float = 0.0     # m, table frame
    dyaw: float = 0.0   # rad


@dataclass(frozen=True)
class World:
    """What differs from the scenario; ``None`` means "as the scenario says"."""

    pusher_box_friction: float | None = None   # Coulomb coefficient mu_p
    box_table_friction: float | None = None    # Coulomb coefficient mu_g
    box_size: tuple | None = None              # (length, width), m
    box_start: tuple | None = None             # (x, y, yaw), m and rad
    box_mass: float | None = None              # kg
    com_offset: tuple = (0.0, 0.0)             # m, centre of mass from the box centre, box frame
    position_noise_m: float = 0.0              # standard deviation on /box/pose x and y
    yaw_noise_rad: float = 0.0                 # standard deviation on /box/pose yaw
    pose_delay_s: float = 0.0                  # /box/pose shows the box this long ago
    disturbances: tuple = ()                   # of Disturbance, sorted by t
    seed: int = 0                              # of the pose noise
    source: Path | None = field(default=None, compare=False)   # the file, if any

    def scenario_for(self, scenario) -> PushScenario:
        """``scenario`` (a ``PushScenario``) with this world's box and friction."""
        box = scenario.box
        box = replace(box,
                      size=self.box_size if self.box_size is not None else box.size,
                      start=self.box_start if self.box_start is not None else box.start,
                      mass=self.box_mass if self.box_mass is not None else box.mass)
        friction = scenario.friction
        friction = replace(
            friction,
            pusher_box=(self.pusher_box_friction if self.pusher_box_friction is not None
                        else friction.pusher_box),
            box_table=(self.box_table_friction if self.box_table_friction is not None
                       else friction.box_table))
        if max(abs(value) for value in self.com_offset) > 0.0:
            half = np.asarray(box.size) / 2.0
            if np.any(np.abs(self.com_offset) >= half):
                raise InputError(f'{self._where()}box.com_offset {list(self.com_offset)} '
                                 f'is not inside the box of size {list(box.size)}')
        return replace(scenario, box=box, friction=friction)

    def describe(self) -> str:
        """One line saying how this world differs from the scenario ('' if it does not)."""
        parts = []
        for name, value in (('pusher_box friction', self.pusher_box_friction),
                            ('box_table friction', self.box_table_friction),
                            ('box size', self.box_size), ('box start', self.box_start),
                            ('box mass', self.box_mass)):
            if value is not None:
                parts.append(f'{name} {_short(value)}')
        if any(self.com_offset):
            parts.append(f'com offset {_short(self.com_offset)}')
        if self.position_noise_m or self.yaw_noise_rad:
            parts.append(f'pose noise {self.position_noise_m:g} m, {self.yaw_noise_rad:g} rad')
        if self.pose_delay_s:
            parts.append(f'pose delay {self.pose_delay_s:g} s')
        if self.disturbances:
            parts.append(f'{len(self.disturbances)} disturbance(s)')
        return ', '.join(parts)

    def summary(self) -> str:
        """'the scenario', or the file and how it differs, for logs and demo summaries."""
        if self.source is None and self == World():
            return 'the scenario'
        name = str(self.source) if self.source is not None else 'world'
        return f'{name} ({self.describe() or "as the scenario"})'

    def _where(self):
        return f'{self.source}: ' if self.source is not None else ''


@dataclass(frozen=True)
class _Friction:
    pusher_box: float = math.nan
    box_table: float = math.nan


@dataclass(frozen=True)
class _Box:
    size: tuple = (math.nan,)
    start: tuple = (math.nan,)
    mass: float = math.nan
    com_offset: tuple = (0.0, 0.0)


@dataclass(frozen=True)
class _PoseNoise:
    position_m: float = 0.0
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class _Sections:
    friction: _Friction = _Friction()
    box: _Box = _Box()
    pose_noise: _PoseNoise = _PoseNoise()


def load_world(path) -> World:
    """The ``World`` of a world file; ``InputError`` with one line naming what is wrong.

    An empty file is the empty world (everything as the scenario says).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f'{path}: no such world file')
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise InputError(f'{path}: not valid YAML{where}') from None
    return world_from_mapping({} if document is None else document, where=str(path),
                              source=path)


def world_from_mapping(mapping, where='world', source=None) -> World:
    """The ``World`` of an already parsed mapping; ``where`` starts every error message."""
    if not isinstance(mapping, dict):
        raise InputError(f'{where}: expected a mapping at the top level, got '
                         f'{type(mapping).__name__}')
    unknown = [key for key in mapping if key not in SECTIONS + TOP_LEVEL]
    if unknown:
        raise InputError(f'{where}: unknown key {unknown[0]!r} (known: '
                         f'{", ".join(SECTIONS + TOP_LEVEL)})')
    sections = {key: mapping[key] for key in SECTIONS if key in mapping}
    read = settings_from_mapping(sections, _Sections(), where)
    given = {section: set((mapping.get(section) or {}).keys()) for section in SECTIONS}

    def chosen(section, key):
        return getattr(getattr(read, section), key) if key in given[section] else None

    size = chosen('box', 'size')
    if size is not None and (len(size) != 2 or min(size) <= 0.0):
        raise InputError(f'{where}: box.size must be two positive lengths (m), got '
                         f'{list(size)}')
    start = chosen('box', 'start')
    if start is not None and len(start) != 3:
        raise InputError(f'{where}: box.start must be [x, y, yaw] (m, m, rad), got '
                         f'{list(start)}')
    mass = chosen('box', 'mass')
    if mass is not None and mass <= 0.0:
        raise InputError(f'{where}: box.mass must be positive (kg), got {mass:g}')
    com_offset = read.box.com_offset
    if len(com_offset) != 2:
        raise InputError(f'{where}: box.com_offset must be [x, y] (m, box frame), got '
                         f'{list(com_offset)}')
    if size is not None and any(abs(c) >= s / 2.0 for c, s in zip(com_offset, size,
                                                                     strict=True)):
        raise InputError(f'{where}: box.com_offset {list(com_offset)} is not inside the '
                         f'box of size {list(size)}')
    delay = mapping.get('pose_delay_s', 0.0)
    if isinstance(delay, bool) or not isinstance(delay, int | float) or \
            not math.isfinite(delay) or not 0.0 <= delay <= MAX_POSE_DELAY_S:
        raise InputError(f'{where}: pose_delay_s must be a number of seconds in '
                         f'[0, {MAX_POSE_DELAY_S:g}], got {delay!r}')
    seed = mapping.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f'{where}: seed must be a non-negative integer, got {seed!r}')
    return World(
        pusher_box_friction=chosen('friction', 'pusher_box'),
        box_table_friction=chosen('friction', 'box_table'),
        box_size=size, box_start=start, box_mass=mass, com_offset=com_offset,
        position_noise_m=read.pose_noise.position_m, yaw_noise_rad=read.pose_noise.yaw_rad,
        pose_delay_s=float(delay),
        disturbances=_disturbances(mapping.get('disturbances', []), where),
        seed=seed, source=source)


def world_document(world) -> dict:
    """The world-file mapping of ``world`` (``load_world`` of its YAML gives it back)."""
    document = {}
    friction = {key: value for key, value in (('pusher_box', world.pusher_box_friction),
                                              ('box_table', world.box_table_friction))
                if value is not None}
    box = {key: list(value) if isinstance(value, tuple) else value
           for key, value in (('size', world.box_size), ('start', world.box_start),
                              ('mass', world.box_mass)) if value is not None}
    if any(world.com_offset):
        box['com_offset'] = list(world.com_offset)
    if friction:
        document['friction'] = friction
    if box:
        document['box'] = box
    if world.position_noise_m or world.yaw_noise_rad:
        document['pose_noise'] = {'position_m': world.position_noise_m,
                                  'yaw_rad': world.yaw_noise_rad}
    if world.pose_delay_s:
        document['pose_delay_s'] = world.pose_delay_s
    if world.disturbances:
        document['disturbances'] = [{'t': item.t, 'dx': item.dx, 'dy': item.dy,
                                     'dyaw': item.dyaw} for item in world.disturbances]
    if world.seed:
        document['seed'] = world.seed
    return document


def _disturbances(items, where):
    if items is None:
        return ()
    if not isinstance(items, list):
        raise InputError(f'{where}: disturbances must be a list of {{t, dx, dy, dyaw}}, got '
                         f'{type(items).__name__}')
    result = []
    for index, item in enumerate(items):
        name = f'{where}: disturbances[{index}]'
        if not isinstance(item, dict):
            raise InputError(f'{name} must be a mapping {{t, dx, dy, dyaw}}, got {item!r}')
        unknown = [key for key in item if key not in DISTURBANCE_KEYS]
        if unknown:
            raise InputError(f'{name}: unknown key {unknown[0]!r} (known: '
                             f'{", ".join(DISTURBANCE_KEYS)})')
        if 't' not in item:
            raise InputError(f'{name}: t (s after the first accepted trajectory) is missing')
        values = {}
        for key in DISTURBANCE_KEYS:
            value = item.get(key, 0.0)
            if isinstance(value, bool) or not isinstance(value, int | float) or \
                    not math.isfinite(value):
                raise InputError(f'{name}.{key}: expected a finite number, got {value!r}')
            values[key] = float(value)
        if values['t'] < 0.0:
            raise InputError(f'{name}.t: expected a non-negative time (s), got '
                             f'{values["t"]:g}')
        result.append(Disturbance(**values))
    return tuple(sorted(result, key=lambda disturbance: disturbance.t))


def _short(value):
    if isinstance(value, tuple):
        return '[' + ', '.join(f'{item:g}' for item in value) + ']'
    return f'{value:g}'


class PoseSensor:
    """What a perception system reports of the box: delayed and with Gaussian noise.

    ``record`` stores the true pose at each step; ``measure`` gives the pose of
    ``delay_s`` ago (the newest stored one at or before that time, the oldest before the
    history is that long) plus noise drawn from the seeded generator.
    """

    def __init__(self, world):
        self.delay_s = world.pose_delay_s
        self.sigma = np.array([world.position_noise_m, world.position_noise_m,
                               world.yaw_noise_rad])
        self._seed = world.seed
        self.clear()

    def clear(self) -> None:
        """Forget the history and restart the noise from the seed."""
        self._rng = np.random.default_rng(self._seed)
        self._times = []
        self._poses = []

    def record(self, now_s, pose) -> None:
        """The true box pose (3,) at clock time ``now_s``."""
        self._times.append(now_s)
        self._poses.append(np.array(pose, dtype=float))
        horizon = now_s - self.delay_s
        drop = 0
        while drop + 1 < len(self._times) and self._times[drop + 1] <= horizon:
            drop += 1
        if drop:
            del self._times[:drop], self._poses[:drop]

    def measure(self, now_s) -> np.ndarray:
        """The reported pose (3,) at ``now_s``; ``record`` must have been called once."""
        horizon = now_s - self.delay_s
        index = 0
        while index + 1 < len(self._times) and self._times[index + 1] <= horizon:
            index += 1
        pose = self._poses[index].copy()
        if np.any(self.sigma > 0.0):
            pose = pose + self._rng.normal(0.0, 1.0, 3) * self.sigma
            pose[2] = math.remainder(pose[2], math.tau)
        return pose
