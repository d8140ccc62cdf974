"""The virtual pushing scene drawn with matplotlib: walls, goal, box, pusher and motions.

One drawing serves the operator's live window (scene_viewer), its headless PNG snapshots
and the picture of an executed push that the demo writes. The scene comes in as plain
values (``SceneGeometry``, ``SceneState``) so the drawing knows nothing of topics.
"""

from dataclasses import dataclass, field

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon, Rectangle
import numpy as np

from shared_autonomy_planner.trajectories import PushTrajectory

FACE_COLOURS = ('tab:red', 'tab:green', 'tab:purple', 'tab:orange')  # faces +x, +y, -x, -y
FACE_LABELS = ('+x face', '+y face', '-x face', '-y face')
FREE_COLOUR = 'tab:gray'
CONTACT_COLOUR = 'tab:red'
WORLD_COLOUR = 'tab:cyan'   # the executed world (simulator or robot), drawn as outlines
# The operator's cycle, in order, with the banner colour of each stage.
STAGE_COLOURS = {
    'waiting for input': '0.85', 'demonstrating': '#cfe8ff', 'planning': '#fff2b3',
    'executing': '#ffe0b3', 'done': '#c8f0c8', 'failed': '#ffc8c8',
}


@dataclass(frozen=True)
class SceneGeometry:
    """What does not move: the scenario's box size, pusher, walls, goal and workspace."""

    box_size: tuple          # (length along box x, width along box y), m
    pusher_radius: float     # m
    goal_pose: tuple         # (x, y, yaw) m, m, rad, table frame
    goal_tolerance: float    # m, position tolerance drawn around the goal
    obstacles: tuple         # ((x, y, radius), ...) m: the walls as circles
    workspace_lower: tuple   # (x, y) m: the pusher stays inside this rectangle
    workspace_upper: tuple   # (x, y) m


@dataclass(frozen=True)
class SceneState:
    """What the viewer knows at one moment; ``None`` or empty arrays for the unknown."""

    box_pose: tuple | None = None           # (x, y, yaw) now
    pusher_xy: tuple | None = None          # (x, y) now
    in_contact: bool = False
    demonstration: PushTrajectory | None = None   # of the human
    plan: PushTrajectory | None = None            # of the optimiser
    executed_pusher: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # m
    executed_box: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))     # m, rad
    executed_face: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # -1 free
    title: str = ''
    world_box_pose: tuple | None = None     # (x, y, yaw) of the executed world's box now
    world_pusher_xy: tuple | None = None    # (x, y) of the executed world's tool now
    stage: str = ''                         # a key of STAGE_COLOURS, '' draws no banner
    detail: str = ''                        # banner's second line: reason and what to do


def scene_geometry(scenario) -> SceneGeometry:
    """The ``SceneGeometry`` of a ``PushScenario``."""
    return SceneGeometry(
        box_size=tuple(scenario.box.size),
        pusher_radius=scenario.pusher.radius,
        goal_pose=tuple(scenario.goal.pose),
        goal_tolerance=scenario.goal.position_tolerance,
        obstacles=tuple((c.center[0], c.center[1], c.radius) for c in scenario.obstacles),
        workspace_lower=tuple(scenario.workspace.lower),
        workspace_upper=tuple(scenario.workspace.upper))


def box_corners(pose, size) -> np.ndarray:
    """(4, 2) corners of a box of ``size`` at ``pose`` (x, y, yaw)."""
    x, y, yaw = pose
    half = np.asarray(size, dtype=float) / 2.0
    local = np.array([[half[0], half[1]], [-half[0], half[1]],
                      [-half[0], -half[1]], [half[0], -half[1]]])
    rotation = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    return local @ rotation.T + np.array([x, y])


def draw_scene(axes, geometry, state) -> None:
    """Draw the scene on ``axes`` (cleared first)."""
    axes.clear()
    axes.set_aspect('equal')
    axes.set_xlabel('x (m, table frame)')
    axes.set_ylabel('y (m)')
    _draw_static(axes, geometry)
    if state.demonstration is not None:
        axes.plot(state.demonstration.pusher_xy[:, 0], state.demonstration.pusher_xy[:, 1],
                  ':', color='tab:blue', lw=1.2, label='demonstration (pusher)')
    if state.plan is not None:
        _draw_plan(axes, geometry, state.plan)
    if len(state.executed_pusher):
        _draw_executed(axes, geometry, state)
    if state.box_pose is not None:
        axes.add_patch(Polygon(box_corners(state.box_pose, geometry.box_size), closed=True,
                               facecolor='tab:brown', edgecolor='black', alpha=0.8,
                               label='box' if state.world_box_pose is None
                               else 'virtual box (you drive)'))
    if state.pusher_xy is not None:
        colour = CONTACT_COLOUR if state.in_contact else FREE_COLOUR
        axes.add_patch(Circle(state.pusher_xy, geometry.pusher_radius, facecolor=colour,
                              edgecolor='black', zorder=5,
                              label='pusher (in contact)' if state.in_contact
                              else 'pusher (free)'))
    _draw_world(axes, geometry, state)
    _set_limits(axes, geometry, state)
    axes.legend(loc='upper left', bbox_to_anchor=(1.02, 1.0), fontsize=8, framealpha=0.9)
    if state.title:
        axes.set_title(state.title, fontsize=9)
    if state.stage:
        _draw_banner(axes, state)


def render_scene_png(path, geometry, state, size_inches=(9.5, 6.5), dpi=110) -> None:
    """Write the scene to a PNG file at ``path`` without any window system."""
    figure = Figure(figsize=size_inches)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot(1, 1, 1)
    draw_scene(axes, geometry, state)
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)


def _draw_static(axes, geometry):
    lower, upper = np.asarray(geometry.workspace_lower), np.asarray(geometry.workspace_upper)
    axes.add_patch(Rectangle(lower, *(upper - lower), fill=False, linestyle='--',
                             edgecolor='0.6', label='pusher workspace'))
    for index, (x, y, radius) in enumerate(geometry.obstacles):
        axes.add_patch(Circle((x, y), radius, facecolor='0.35', edgecolor='0.2',
                              label='walls' if index == 0 else None))
    axes.add_patch(Polygon(box_corners(geometry.goal_pose, geometry.box_size), closed=True,
                           fill=False, edgecolor='tab:green', lw=2.0, linestyle='--',
                           label='goal'))
    axes.add_patch(Circle(geometry.goal_pose[:2], geometry.goal_tolerance, fill=False,
                          edgecolor='tab:green', lw=1.0))


def _draw_plan(axes, geometry, plan):
    axes.plot(plan.box_pose[:, 0], plan.box_pose[:, 1], '-', color='tab:olive', lw=1.0,
              label='plan (box centre)')
    axes.add_patch(Polygon(box_corners(plan.box_pose[-1], geometry.box_size), closed=True,
                           fill=False, edgecolor='tab:olive', lw=1.5, linestyle=':',
                           label='plan (final box)', zorder=4))
    _draw_contact_coloured(axes, plan.pusher_xy, plan.face, lw=1.2, alpha=0.9, what='plan',
                           style='--')
    axes.plot([], [], '--', color=FREE_COLOUR, lw=1.2, label='plan (pusher free)')


def _draw_executed(axes, geometry, state):
    for pose in state.executed_box[::max(1, len(state.executed_box) // 8)]:
        axes.add_patch(Polygon(box_corners(pose, geometry.box_size), closed=True, fill=False,
                               edgecolor='tab:brown', lw=0.6, alpha=0.5))
    if len(state.executed_box):
        axes.plot(state.executed_box[:, 0], state.executed_box[:, 1], '-', color='tab:brown',
                  lw=1.0, label='executed (box centre)')
    _draw_contact_coloured(axes, state.executed_pusher, state.executed_face, lw=2.5,
                           alpha=1.0, what='tool')
    axes.add_line(Line2D([], [], color=FREE_COLOUR, lw=2.5, label='tool free'))


def _draw_world(axes, geometry, state):
    """The executed world as a layer of its own: cyan outlines, never filled."""
    if state.world_box_pose is not None:
        axes.add_patch(Polygon(box_corners(state.world_box_pose, geometry.box_size),
                               closed=True, fill=False, edgecolor=WORLD_COLOUR, lw=2.0,
                               hatch='//', zorder=6, label='executed world: box'))
    if state.world_pusher_xy is not None:
        axes.add_patch(Circle(state.world_pusher_xy, geometry.pusher_radius, fill=False,
                              edgecolor=WORLD_COLOUR, lw=2.0, zorder=6,
                              label='executed world: tool'))


def _draw_banner(axes, state):
    """The cycle's stage in a coloured band above the scene, the detail under it."""
    text = state.stage.upper() + (f'\n{state.detail}' if state.detail else '')
    axes.text(0.0, 1.0 + (0.13 if state.detail else 0.08), text, transform=axes.transAxes,
              fontsize=10, va='bottom', ha='left', wrap=True,
              bbox={'boxstyle': 'round', 'facecolor': STAGE_COLOURS.get(state.stage, 'white'),
                    'edgecolor': '0.4'})


def _draw_contact_coloured(axes, points, faces, lw, alpha, what, style='-'):
    """A polyline whose segments take the colour of the contact face (grey when free)."""
    seen = set()
    for index in range(len(points) - 1):
        face = int(faces[index])
        colour = FREE_COLOUR if face < 0 else FACE_COLOURS[face]
        label = None
        if face >= 0 and face not in seen:
            label = f'{what} on {FACE_LABELS[face]}'
            seen.add(face)
        axes.plot(points[index:index + 2, 0], points[index:index + 2, 1], style, color=colour,
                  lw=lw, alpha=alpha, label=label, solid_capstyle='round', zorder=3)


def _set_limits(axes, geometry, state):
    points = [np.asarray(geometry.workspace_lower), np.asarray(geometry.workspace_upper),
              np.asarray(geometry.goal_pose[:2])]
    points += [np.array([x, y]) + sign * r for x, y, r in geometry.obstacles
               for sign in (-1.0, 1.0)]
    for pose in (state.box_pose, state.world_box_pose, state.world_pusher_xy):
        if pose is not None:
            points.append(np.asarray(pose[:2]))
    stacked = np.vstack(points)
    margin = 0.02 + max(geometry.box_size) / 2.0
    axes.set_xlim(stacked[:, 0].min() - margin, stacked[:, 0].max() + margin)
    axes.set_ylim(stacked[:, 1].min() - margin, stacked[:, 1].max() + margin)
