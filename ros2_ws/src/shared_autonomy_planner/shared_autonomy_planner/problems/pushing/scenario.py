"""The pushing scenario: a box, a pusher, walls of circles and a goal pose on the table.

Every length is in metres in the ``table`` frame (x forward, y left), yaw in radians.
``load_push_scenario`` validates the whole document and raises ``ScenarioError`` with
one line that names the offending key.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from shared_autonomy_planner.errors import ScenarioError
from shared_autonomy_planner.scenario_io import load_yaml_mapping

MAX_INTERVALS = 1000  # horizon.intervals: far above the 25 Hz x 10 s of a push, far below memory
MAX_CIRCLES = 2000    # obstacles plus wall circles: each is a constraint at every knot


@dataclass(frozen=True)
class Box:
    size: tuple          # (length along box x, width along box y), m
    height: float        # m (drawing and the robot's tool clearance only)
    mass: float          # kg (sets the force scale, not the quasi-static motion)
    start: tuple         # (x, y, yaw) in the table frame, m and rad

    @property
    def half_size(self) -> np.ndarray:
        """(a, b): half the box's size along its x and y, m."""
        return np.array(self.size) / 2.0


@dataclass(frozen=True)
class Pusher:
    radius: float        # m, a circular tool tip
    start: tuple         # (x, y), m
    max_speed: float     # m/s, bound on the pusher's planar speed


@dataclass(frozen=True)
class Friction:
    pusher_box: float    # Coulomb coefficient at the pusher contact (mu_p)
    box_table: float     # Coulomb coefficient of the box on the table (mu_g)


@dataclass(frozen=True)
class Goal:
    pose: tuple                  # (x, y, yaw), m and rad
    position_tolerance: float    # m, Euclidean
    yaw_tolerance: float         # rad


@dataclass(frozen=True)
class Circle:
    center: tuple        # (x, y), m
    radius: float        # m


@dataclass(frozen=True)
class Workspace:
    lower: tuple         # (x, y), m: every pusher position stays inside
    upper: tuple         # (x, y), m

    def contains(self, point, margin=0.0) -> bool:
        """Whether point (x, y) is inside the workspace grown by margin, m."""
        x, y = point
        return (self.lower[0] - margin <= x <= self.upper[0] + margin
                and self.lower[1] - margin <= y <= self.upper[1] + margin)


@dataclass(frozen=True)
class Horizon:
    """The time grid: ``intervals`` control intervals K over ``duration``.

    A knot is a grid point, start and end included (the meaning navigation uses too):
    ``knots`` = K + 1 and ``dt`` = duration / K.
    """

    intervals: int       # number of control intervals K
    duration: float      # s

    @property
    def knots(self) -> int:
        """Grid points, start and end included: K + 1."""
        return self.intervals + 1

    @property
    def dt(self) -> float:
        """Time step of one interval, s."""
        return self.duration / self.intervals


@dataclass(frozen=True)
class Operator:
    session: Path | None          # rosbag2 directory (or file) holding /joy
    demonstration: Path | None    # a demonstration file (save_demonstration)


@dataclass(frozen=True)
class PushScenario:
    name: str
    box: Box
    pusher: Pusher
    friction: Friction
    goal: Goal
    workspace: Workspace
    obstacles: tuple             # of Circle, walls already expanded into circles
    horizon: Horizon
    operator: Operator
    source: Path | None          # the file it was read from, if any

    def obstacle_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres (M, 2) and radii (M,) of every wall circle."""
        if not self.obstacles:
            return np.zeros((0, 2)), np.zeros(0)
        centers = np.array([c.center for c in self.obstacles], dtype=float)
        radii = np.array([c.radius for c in self.obstacles], dtype=float)
        return centers, radii


def load_push_scenario(path_or_mapping, base_dir=None) -> 'PushScenario':
    """Read and validate a pushing scenario from a YAML path or an already-parsed mapping.

    Relative operator paths resolve against ``base_dir`` (default: the scenario file's
    directory), then against each of its parent directories in turn, so that
    ``data/sessions/...`` works from a scenario under ``config/scenarios/``.
    """
    source = None
    if isinstance(path_or_mapping, dict):
        document = path_or_mapping
    else:
        source = Path(path_or_mapping)
        document = load_yaml_mapping(source)
    if base_dir is None:
        base_dir = source.resolve().parent if source is not None else Path.cwd()
    where = f'{source}: ' if source is not None else ''
    try:
        return _parse(document, Path(base_dir), source)
    except ScenarioError as error:
        raise ScenarioError(f'{where}{error}') from None


def _parse(document, base_dir, source):
    task = document.get('task', 'pushing')
    if task != 'pushing':
        raise ScenarioError(f"task must be 'pushing', got {task!r}")
    box_doc = _mapping(document, 'box')
    box = Box(
        size=_vector(box_doc, 'size', 2, 'box.size', positive=True),
        height=_number(box_doc.get('height', 0.065), 'box.height', positive=True),
        mass=_number(box_doc.get('mass', 1.0), 'box.mass', positive=True),
        start=_vector(box_doc, 'start', 3, 'box.start'),
    )
    pusher_doc = _mapping(document, 'pusher')
    pusher = Pusher(
        radius=_number(pusher_doc.get('radius', 0.008), 'pusher.radius', positive=True),
        start=_vector(pusher_doc, 'start', 2, 'pusher.start'),
        max_speed=_number(pusher_doc.get('max_speed', 0.1), 'pusher.max_speed',
                          positive=True),
    )
    friction_doc = _mapping(document, 'friction')
    friction = Friction(
        pusher_box=_number(friction_doc.get('pusher_box'), 'friction.pusher_box',
                           non_negative=True),
        box_table=_number(friction_doc.get('box_table'), 'friction.box_table',
                          non_negative=True),
    )
    goal_doc = _mapping(document, 'goal')
    tolerance = goal_doc.get('tolerance', {}) or {}
    if not isinstance(tolerance, dict):
        raise ScenarioError('goal.tolerance must be a mapping {position, yaw}')
    goal = Goal(
        pose=_vector(goal_doc, 'pose', 3, 'goal.pose'),
        position_tolerance=_number(tolerance.get('position', 0.01),
                                   'goal.tolerance.position', positive=True),
        yaw_tolerance=_number(tolerance.get('yaw', 0.1), 'goal.tolerance.yaw',
                              positive=True),
    )
    workspace_doc = _mapping(document, 'workspace')
    workspace = Workspace(lower=_vector(workspace_doc, 'lower', 2, 'workspace.lower'),
                          upper=_vector(workspace_doc, 'upper', 2, 'workspace.upper'))
    if not all(lo < hi for lo, hi in zip(workspace.lower, workspace.upper, strict=True)):
        raise ScenarioError('workspace.lower must be below workspace.upper in x and y')
    obstacles = _obstacles(document)
    horizon_doc = document.get('horizon', {}) or {}
    if not isinstance(horizon_doc, dict):
        raise ScenarioError('horizon must be a mapping {intervals, duration}')
    if 'knots' in horizon_doc:
        raise ScenarioError(f'horizon.knots: pushing scenarios give horizon.intervals (control '
                            f'intervals K; knots now mean the K + 1 grid points): write '
                            f'intervals: {horizon_doc["knots"]!r} for the old knots: '
                            f'{horizon_doc["knots"]!r}')
    intervals = horizon_doc.get('intervals', 60)
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 2:
        raise ScenarioError(f'horizon.intervals must be an integer >= 2, got {intervals!r}')
    if intervals > MAX_INTERVALS:
        raise ScenarioError(f'horizon.intervals {intervals} is above the limit of '
                            f'{MAX_INTERVALS}')
    horizon = Horizon(intervals=intervals,
                      duration=_number(horizon_doc.get('duration', 6.0), 'horizon.duration',
                                       positive=True))
    scenario = PushScenario(
        name=str(document.get('name', source.stem if source is not None else 'pushing')),
        box=box, pusher=pusher, friction=friction, goal=goal, workspace=workspace,
        obstacles=obstacles, horizon=horizon,
        operator=_operator(document.get('operator'), base_dir), source=source)
    _check_geometry(scenario)
    return scenario


def _mapping(document, key):
    value = document.get(key)
    if not isinstance(value, dict):
        raise ScenarioError(f'{key} must be a mapping, got {type(value).__name__}')
    return value


def _number(value, name, positive=False, non_negative=False):
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f'{name} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f'{name} must be finite, got {value}')
    if positive and value <= 0.0:
        raise ScenarioError(f'{name} must be positive, got {value}')
    if non_negative and value < 0.0:
        raise ScenarioError(f'{name} must not be negative, got {value}')
    return value


def _vector(mapping, key, length, name, positive=False):
    value = mapping.get(key)
    if not isinstance(value, list | tuple) or len(value) != length:
        raise ScenarioError(f'{name} must be a list of {length} numbers, got {value!r}')
    return tuple(_number(v, name, positive=positive) for v in value)


def _obstacles(document):
    circles = []
    for index, item in enumerate(document.get('obstacles', []) or []):
        if not isinstance(item, dict):
            raise ScenarioError(f'obstacles[{index}] must be a mapping {{center, radius}}')
        circles.append(Circle(
            center=_vector(item, 'center', 2, f'obstacles[{index}].center'),
            radius=_number(item.get('radius'), f'obstacles[{index}].radius', positive=True)))
        _check_circle_count(len(circles))
    for index, wall in enumerate(document.get('walls', []) or []):
        circles.extend(_wall_circles(wall, f'walls[{index}]', MAX_CIRCLES - len(circles)))
    return tuple(circles)


def _check_circle_count(count, name='obstacles'):
    if count > MAX_CIRCLES:
        raise ScenarioError(f'{name} make {count} circles, above the limit of {MAX_CIRCLES}')


def _wall_circles(wall, name, room=None):
    """A polyline wall drawn as a chain of equal circles spaced along it (Fig. 4)."""
    if not isinstance(wall, dict):
        raise ScenarioError(f'{name} must be a mapping {{points, radius, spacing}}')
    points = wall.get('points')
    if not isinstance(points, list) or len(points) < 2:
        raise ScenarioError(f'{name}.points must be a list of at least two [x, y] points')
    vertices = [_vector({'p': p}, 'p', 2, f'{name}.points') for p in points]
    radius = _number(wall.get('radius'), f'{name}.radius', positive=True)
    spacing = _number(wall.get('spacing', radius), f'{name}.spacing', positive=True)
    if spacing > 2.0 * radius:
        raise ScenarioError(f'{name}.spacing {spacing} leaves gaps between circles of '
                            f'radius {radius}')
    total = 1 + sum(max(1, math.ceil(math.dist(a, b) / spacing))
                    for a, b in zip(vertices[:-1], vertices[1:], strict=True))
    if room is not None and total > room:
        raise ScenarioError(f'{name} makes {total} circles (spacing {spacing:g} m), more than '
                            f'the {room} left under the limit of {MAX_CIRCLES} circles')
    circles = [Circle(center=vertices[0], radius=radius)]
    for start, end in zip(vertices[:-1], vertices[1:], strict=True):
        length = math.dist(start, end)
        count = max(1, math.ceil(length / spacing))
        for step in range(1, count + 1):
            fraction = step / count
            circles.append(Circle(
                center=(start[0] + fraction * (end[0] - start[0]),
                        start[1] + fraction * (end[1] - start[1])),
                radius=radius))
    return circles


def _operator(document, base_dir):
    if document is None:
        return Operator(session=None, demonstration=None)
    if not isinstance(document, dict):
        raise ScenarioError('operator must be a mapping {session} or {demonstration}')
    session = document.get('session')
    demonstration = document.get('demonstration')
    if session is not None and demonstration is not None:
        raise ScenarioError('operator: give either session or demonstration, not both')
    return Operator(
        session=_resolve(session, base_dir, 'operator.session') if session else None,
        demonstration=(_resolve(demonstration, base_dir, 'operator.demonstration')
                       if demonstration else None))


def _resolve(text, base_dir, name):
    if not isinstance(text, str):
        raise ScenarioError(f'{name} must be a path string, got {text!r}')
    path = Path(text)
    if path.is_absolute():
        return path
    for directory in (base_dir, *base_dir.parents):
        if (directory / path).exists():
            return directory / path
    return base_dir / path   # may not exist: the loader of the session says so


def box_circle_distance(box_pose, half_size, center) -> float:
    """Signed distance from a point to the box rectangle (negative inside), metres."""
    x, y, yaw = float(box_pose[0]), float(box_pose[1]), float(box_pose[2])
    cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
    dx, dy = float(center[0]) - x, float(center[1]) - y
    outside_x = abs(cos_yaw * dx + sin_yaw * dy) - float(half_size[0])
    outside_y = abs(-sin_yaw * dx + cos_yaw * dy) - float(half_size[1])
    if outside_x <= 0.0 and outside_y <= 0.0:
        return max(outside_x, outside_y)
    return math.hypot(max(outside_x, 0.0), max(outside_y, 0.0))


def box_circle_distances(box_poses, half_size, centers) -> np.ndarray:
    """``box_circle_distance`` of every point of ``centers`` (n, 2) to every box of
    ``box_poses`` (K, 3), as a (K, n) array: the same formula on arrays, for many pairs."""
    offset = centers[None, :, :] - box_poses[:, None, :2]
    cos_yaw, sin_yaw = np.cos(box_poses[:, 2])[:, None], np.sin(box_poses[:, 2])[:, None]
    local = np.stack([cos_yaw * offset[..., 0] + sin_yaw * offset[..., 1],
                      -sin_yaw * offset[..., 0] + cos_yaw * offset[..., 1]], axis=-1)
    outside = np.abs(local) - np.asarray(half_size)
    return np.where(np.all(outside <= 0.0, axis=-1), np.max(outside, axis=-1),
                    np.linalg.norm(np.maximum(outside, 0.0), axis=-1))


def _box_corners(pose, half):
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * dx - s * dy, y + s * dx + c * dy)
            for dx in (-half[0], half[0]) for dy in (-half[1], half[1])]


def _check_geometry(scenario):
    half = scenario.box.half_size
    radius = scenario.pusher.radius
    for label, pose in (('box.start', scenario.box.start), ('goal.pose', scenario.goal.pose)):
        corners = _box_corners(pose, half)
        if not all(scenario.workspace.contains(corner) for corner in corners):
            raise ScenarioError(
                f'{label} {list(pose)} with box.size {list(scenario.box.size)} does not fit '
                f'the workspace {list(scenario.workspace.lower)}..'
                f'{list(scenario.workspace.upper)}')
    for label, pose in (('box.start', scenario.box.start), ('goal.pose', scenario.goal.pose)):
        for index, circle in enumerate(scenario.obstacles):
            if box_circle_distance(pose, half, circle.center) < circle.radius:
                raise ScenarioError(f'{label} {list(pose)} puts the box inside wall circle '
                                    f'{index} at {list(circle.center)}')
    if not scenario.workspace.contains(scenario.pusher.start):
        raise ScenarioError(f'pusher.start {list(scenario.pusher.start)} lies outside the '
                            'workspace')
    if box_circle_distance(scenario.box.start, half, scenario.pusher.start) < radius - 1e-9:
        raise ScenarioError('pusher.start overlaps the box')
    for index, circle in enumerate(scenario.obstacles):
        if math.dist(circle.center, scenario.pusher.start) < circle.radius + radius:
            raise ScenarioError(f'pusher.start overlaps wall circle {index}')


def demonstration_start_mismatch(demonstration_box_start, measured_box_start,
                                 max_offset_m: float, max_yaw_rad: float) -> str:
    """Why a demonstration cannot be planned from the measured box, or '' when it can.

    A demonstration is made in the operator's virtual scene. When the box is measured far
    from where that scene's box started (the box was pushed and the model not reset, or
    it was moved by hand), the human's contacts and path belong to another scene: plan it
    and the solver works on a push that cannot be what the operator meant.
    """
    shown = np.asarray(demonstration_box_start, dtype=float)
    measured = np.asarray(measured_box_start, dtype=float)
    offset = float(np.hypot(*(measured[:2] - shown[:2])))
    turn = abs(math.remainder(float(measured[2] - shown[2]), math.tau))
    if offset <= max_offset_m and turn <= max_yaw_rad:
        return ''
    return (f'the demonstration starts with the box at ({shown[0]:.3f}, {shown[1]:.3f}, '
            f'{shown[2]:.2f} rad) but it is measured at ({measured[0]:.3f}, '
            f'{measured[1]:.3f}, {measured[2]:.2f} rad), {offset:.3f} m and {turn:.2f} rad '
            'away: reset the heuristic model (~/reset) and demonstrate from where the box is')
