"""Navigation scenario: the YAML format of DESIGN.md section 4, loaded and validated.

Every problem with a file is reported as one ``ScenarioError`` line that names the key.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
import yaml

from shared_autonomy_planner.errors import ScenarioError
from shared_autonomy_planner.scenario_io import load_yaml_mapping

DEFAULT_KNOTS = 50          # states along the path, start and goal included
DEFAULT_DURATION_S = 1.0    # time from start to goal, seconds

MAX_KNOTS = 1000    # horizon.knots; the paper's studies use 50
MAX_OBSTACLES = 2000    # circles; the paper's studies use at most 35
_TOP_KEYS = {'task', 'start', 'goal', 'bounds', 'obstacles', 'horizon', 'operator'}
_REQUIRED_KEYS = ('task', 'start', 'goal', 'bounds', 'obstacles')


@dataclass(frozen=True)
class NavScenario:
    """One point-mass navigation problem; arrays are read-only copies."""

    start: np.ndarray                # (2,) m
    goal: np.ndarray                 # (2,) m
    lower: np.ndarray                # (2,) m, lower corner of the box the path stays in
    upper: np.ndarray                # (2,) m, upper corner
    centers: np.ndarray              # (M, 2) m, obstacle circle centres
    radii: np.ndarray                # (M,) m, obstacle radii (> 0)
    knots: int = DEFAULT_KNOTS       # number of states, start and goal included
    duration: float = DEFAULT_DURATION_S  # s
    waypoints: np.ndarray | None = None   # (W, 2) m, the operator's clicks, or None

    @property
    def dt(self) -> float:
        """Time step between knots, seconds."""
        return self.duration / (self.knots - 1)

    @property
    def obstacle_count(self) -> int:
        """Number of obstacle circles."""
        return int(self.radii.shape[0])

    def with_waypoints(self, waypoints) -> 'NavScenario':
        """The same problem with other operator clicks (validated like a file's)."""
        mapping = scenario_to_mapping(self)
        mapping['operator'] = {'waypoints': np.asarray(waypoints, dtype=float).tolist()}
        return load_nav_scenario(mapping)


def _vector2(value, where):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ScenarioError(f'{where}: expected a list of two numbers, got {value!r}')
    numbers = []
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ScenarioError(f'{where}: expected numbers, got {item!r}')
        if not math.isfinite(item):
            raise ScenarioError(f'{where}: {item!r} is not finite')
        numbers.append(float(item))
    return np.array(numbers)


def _positive_number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f'{where}: expected a finite number, got {value!r}')
    if value <= 0:
        raise ScenarioError(f'{where}: must be positive, got {value!r}')
    return float(value)


def _mapping(value, where, allowed, required):
    if not isinstance(value, dict):
        raise ScenarioError(f'{where}: expected a mapping, got {value!r}')
    unknown = sorted(set(value) - set(allowed), key=str)
    if unknown:
        raise ScenarioError(f'{where}: unknown key {unknown[0]!r} (allowed: '
                            f'{", ".join(sorted(allowed))})')
    for key in required:
        if key not in value:
            raise ScenarioError(f'{where}: missing key {key!r}')
    return value


def _inside(point, lower, upper):
    return bool(np.all(point >= lower) and np.all(point <= upper))


def _obstacles(value):
    if value is None:
        value = []
    if not isinstance(value, list):
        raise ScenarioError(f'obstacles: expected a list, got {value!r}')
    if len(value) > MAX_OBSTACLES:
        raise ScenarioError(f'obstacles: {len(value)} circles, above the limit of '
                            f'{MAX_OBSTACLES}')
    centers, radii = [], []
    for index, item in enumerate(value):
        where = f'obstacles[{index}]'
        item = _mapping(item, where, {'center', 'radius'}, ('center', 'radius'))
        centers.append(_vector2(item['center'], f'{where}.center'))
        radii.append(_positive_number(item['radius'], f'{where}.radius'))
    return np.array(centers, dtype=float).reshape(-1, 2), np.array(radii, dtype=float)


def _horizon(value):
    if value is None:
        return DEFAULT_KNOTS, DEFAULT_DURATION_S
    value = _mapping(value, 'horizon', {'knots', 'duration'}, ())
    knots = value.get('knots', DEFAULT_KNOTS)
    if isinstance(knots, bool) or not isinstance(knots, int):
        raise ScenarioError(f'horizon.knots: expected an integer, got {knots!r}')
    if knots < 2:
        raise ScenarioError(f'horizon.knots: need at least 2 knots (start and goal), got {knots}')
    if knots > MAX_KNOTS:
        raise ScenarioError(f'horizon.knots: {knots} is above the limit of {MAX_KNOTS}')
    duration = _positive_number(value.get('duration', DEFAULT_DURATION_S), 'horizon.duration')
    return knots, duration


def _waypoints(value, lower, upper):
    if value is None:
        return None
    value = _mapping(value, 'operator', {'waypoints'}, ('waypoints',))
    points = value['waypoints']
    if not isinstance(points, list):
        raise ScenarioError(f'operator.waypoints: expected a list of [x, y], got {points!r}')
    waypoints = np.array([_vector2(point, f'operator.waypoints[{index}]')
                          for index, point in enumerate(points)], dtype=float).reshape(-1, 2)
    for index, point in enumerate(waypoints):
        if not _inside(point, lower, upper):
            raise ScenarioError(f'operator.waypoints[{index}]: {point.tolist()} is outside the '
                                f'bounds {lower.tolist()}..{upper.tolist()}')
    return waypoints


def _check_free(name, point, lower, upper, centers, radii):
    if not _inside(point, lower, upper):
        raise ScenarioError(f'{name}: {point.tolist()} is outside the bounds '
                            f'{lower.tolist()}..{upper.tolist()}')
    distances = np.linalg.norm(centers - point, axis=1) - radii
    if distances.size and distances.min() <= 0.0:
        index = int(np.argmin(distances))
        raise ScenarioError(f'{name}: {point.tolist()} is inside obstacles[{index}]')


def _read_only(array):
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


def load_nav_scenario(source) -> NavScenario:
    """A ``NavScenario`` from a YAML path or an already-parsed mapping."""
    if isinstance(source, (str, Path)):
        source = load_yaml_mapping(source)
    document = _mapping(source, 'scenario', _TOP_KEYS, _REQUIRED_KEYS)
    if document['task'] != 'navigation':
        raise ScenarioError(f"task: expected 'navigation', got {document['task']!r}")
    start = _vector2(document['start'], 'start')
    goal = _vector2(document['goal'], 'goal')
    bounds = _mapping(document['bounds'], 'bounds', {'lower', 'upper'}, ('lower', 'upper'))
    lower = _vector2(bounds['lower'], 'bounds.lower')
    upper = _vector2(bounds['upper'], 'bounds.upper')
    if not np.all(lower < upper):
        raise ScenarioError(f'bounds: lower {lower.tolist()} must be below upper '
                            f'{upper.tolist()} in x and y')
    centers, radii = _obstacles(document['obstacles'])
    _check_free('start', start, lower, upper, centers, radii)
    _check_free('goal', goal, lower, upper, centers, radii)
    knots, duration = _horizon(document.get('horizon'))
    waypoints = _waypoints(document.get('operator'), lower, upper)
    return NavScenario(
        start=_read_only(start), goal=_read_only(goal), lower=_read_only(lower),
        upper=_read_only(upper), centers=_read_only(centers), radii=_read_only(radii),
        knots=knots, duration=duration,
        waypoints=None if waypoints is None else _read_only(waypoints))


def scenario_to_mapping(scenario) -> dict:
    """The YAML mapping of ``scenario`` (the inverse of ``load_nav_scenario``)."""
    mapping = {
        'task': 'navigation',
        'start': scenario.start.tolist(),
        'goal': scenario.goal.tolist(),
        'bounds': {'lower': scenario.lower.tolist(), 'upper': scenario.upper.tolist()},
        'obstacles': [{'center': center.tolist(), 'radius': float(radius)}
                      for center, radius in zip(scenario.centers, scenario.radii, strict=True)],
        'horizon': {'knots': scenario.knots, 'duration': scenario.duration},
    }
    if scenario.waypoints is not None:
        mapping['operator'] = {'waypoints': scenario.waypoints.tolist()}
    return mapping


def save_nav_scenario(scenario, path) -> None:
    """Write ``scenario`` as a navigation scenario YAML file."""
    Path(path).write_text(yaml.safe_dump(scenario_to_mapping(scenario), sort_keys=False,
                                         default_flow_style=None))
