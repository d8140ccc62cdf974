"""scene_viewer: the operator's window onto the virtual pushing scene.

Draws the walls, goal, box, pusher and contact state with matplotlib from the topics. The
main picture is the virtual scene the operator drives (/heuristic/preview: filled box,
pusher coloured by contact); the executed world (/box/pose, /pusher/pose of the sim or
robot) is a separate layer of cyan outlines, never mixed into the virtual scene. The
demonstration and the plan are drawn once they exist, the executed tool path as the arm
pushes (/task/status gives its contact face). A banner says where the cycle is (waiting
for input, demonstrating, planning, executing, done, failed) and, when it failed, why and
what to do next. With ``snapshot_path`` set it runs headless and writes the drawing to
that PNG file instead of opening a window.
"""

from pathlib import Path
import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.nodes.entry import run_node
from shared_autonomy_planner.nodes.messages import (
    contact_face,
    diagnostic_values,
    pose_xy_yaw,
    push_trajectory_or_warn,
    require,
)
from shared_autonomy_planner.nodes.parameters import declare_parameters, SCENARIO_PARAMETER
from shared_autonomy_planner.plots.scene_view import (
    draw_scene,
    render_scene_png,
    scene_geometry,
    SceneState,
)
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

PARAMETERS = {
    'scenario': SCENARIO_PARAMETER,
    'snapshot_path': ('', 'PNG file to write headless; empty opens a matplotlib window'),
    'refresh_rate_hz': (5.0, 'how often the drawing is refreshed (Hz)'),
    'executed_height_m': (0.03, 'tool tip heights above this are not part of the push (m)'),
}
# Name of the preview markers the heuristic_model node publishes, and of the sim's status.
PREVIEW_BOX, PREVIEW_PUSHER, PREVIEW_CONTACT = 'box', 'pusher', 'contact'
PREVIEW_CYCLE = 'cycle'   # text: heuristic_model's stage; id: its cycle number
NEXT_STEP = 'press r in key_joy to reset, then demonstrate again'
WAITING_HINT = ('drive the pusher (w/a/s/d), space: contact on/off, Enter: end; '
                'r: reset')


class SceneViewerNode(Node):

    def __init__(self, **node_options):
        super().__init__('scene_viewer', **node_options)
        parameters = declare_parameters(self, PARAMETERS)
        require(parameters['refresh_rate_hz'] > 0.0, 'refresh_rate_hz must be positive')
        self._geometry = scene_geometry(load_push_scenario(parameters['scenario']))
        self._snapshot_path = parameters['snapshot_path']
        self._executed_height = parameters['executed_height_m']
        self._lock = threading.Lock()
        self._state = SceneState(title='waiting for a demonstration',
                                 stage='waiting for input', detail=WAITING_HINT)
        self._executed = ([], [], [])  # pusher xy, box pose, contact flag per pusher sample
        self._face = -1                # contact face the sim reports, -1 free
        self._box_pose = None
        self._cycle = None             # heuristic_model's cycle number last seen
        self._arm_moving = False       # the sim has tracked the trajectory of this cycle
        self._window = None if self._snapshot_path else _open_window()
        self._dirty = True
        self.snapshots_written = 0

        self.create_subscription(MarkerArray, 'heuristic/preview', self._on_preview, 10)
        self.create_subscription(JointTrajectory, 'heuristic/demonstration',
                                 self._on_demonstration, 10)
        self.create_subscription(JointTrajectory, 'planner/plan', self._on_plan, 10)
        self.create_subscription(DiagnosticArray, 'planner/status', self._on_planner_status, 10)
        self.create_subscription(PoseStamped, 'box/pose', self._on_box_pose, 10)
        self.create_subscription(PoseStamped, 'pusher/pose', self._on_pusher_pose, 10)
        self.create_subscription(DiagnosticArray, 'task/status', self._on_task_status, 10)
        self.create_timer(1.0 / parameters['refresh_rate_hz'], self._refresh)
        self.get_logger().info(
            f'drawing to {self._snapshot_path}' if self._snapshot_path else 'window open')

    def _update(self, **changes):
        with self._lock:
            self._state = SceneState(**{**self._state.__dict__, **changes})
            self._dirty = True

    def _on_preview(self, message):
        by_name = {marker.ns: marker for marker in message.markers}
        changes = {}
        if PREVIEW_BOX in by_name:
            changes['box_pose'] = pose_xy_yaw(by_name[PREVIEW_BOX].pose)
        if PREVIEW_PUSHER in by_name:
            position = by_name[PREVIEW_PUSHER].pose.position
            changes['pusher_xy'] = (position.x, position.y)
        if PREVIEW_CONTACT in by_name:
            changes['in_contact'] = by_name[PREVIEW_CONTACT].text == 'in contact'
        cycle = by_name.get(PREVIEW_CYCLE)
        if cycle is not None and cycle.id != self._cycle:
            # A new cycle (a reset, or a demonstration that started): its stage takes over
            # and what belonged to the last cycle goes.
            first = self._cycle is None
            self._cycle = cycle.id
            if cycle.text == 'demonstrating':
                changes.update(stage='demonstrating', detail='space: contact on/off, '
                               'Enter: end of demonstration')
            elif not first:
                changes.update(stage='waiting for input', detail=WAITING_HINT)
            if not first:
                with self._lock:
                    self._executed = ([], [], [])
                changes.update(demonstration=None, plan=None,
                               executed_pusher=np.zeros((0, 2)),
                               executed_box=np.zeros((0, 3)),
                               executed_face=np.zeros(0, int))
        if changes:
            self._update(**changes)

    def _on_demonstration(self, message):
        motion = push_trajectory_or_warn(message, self.get_logger(), 'dropped demonstration')
        if motion is None:
            return
        self._update(demonstration=motion, plan=None, title='demonstration received: planning',
                     stage='planning', detail='the optimiser is solving')

    def _on_plan(self, message):
        motion = push_trajectory_or_warn(message, self.get_logger(), 'dropped plan')
        if motion is None:
            return
        with self._lock:
            self._executed = ([], [], [])
        self._update(plan=motion, executed_pusher=np.zeros((0, 2)),
                     executed_box=np.zeros((0, 3)), executed_face=np.zeros(0, int))

    def _on_planner_status(self, message):
        for status in message.status:
            values = diagnostic_values(status)
            changes = {'title': planner_title(status.message, values)}
            stage = values.get('stage', '')
            current = self._state.stage
            if stage == 'solving':
                changes.update(stage='planning', detail='the optimiser is solving')
            elif stage == 'failed' and current != 'failed':
                reason = values.get('failure_reason') or status.message
                changes.update(stage='failed', detail=f'{reason}\nnext: {NEXT_STEP}')
            elif stage == 'done' and current in ('planning', 'demonstrating',
                                                 'waiting for input'):
                self._arm_moving = False
                repair = values.get('repair', '')
                changes.update(stage='executing', detail='the arm pushes the box'
                               + (f' (plan from repair: {repair})' if repair else ''))
            self._update(**changes)

    def _on_box_pose(self, message):
        self._box_pose = pose_xy_yaw(message.pose)
        self._update(world_box_pose=self._box_pose)

    def _on_pusher_pose(self, message):
        x, y, z = message.pose.position.x, message.pose.position.y, message.pose.position.z
        if z <= self._executed_height and self._box_pose is not None:
            with self._lock:
                self._executed[0].append((x, y))
                self._executed[1].append(self._box_pose)
                self._executed[2].append(self._face)
            self._update(executed_pusher=np.array(self._executed[0]),
                         executed_box=np.array(self._executed[1]),
                         executed_face=np.array(self._executed[2], dtype=int))
        self._update(world_pusher_xy=(x, y))

    def _on_task_status(self, message):
        for status in message.status:
            values = diagnostic_values(status)
            self._face = contact_face(values)
            if self._state.stage != 'executing':
                continue
            state = values.get('trajectory_state', '')
            if state in ('waiting', 'tracking'):
                self._arm_moving = True
            elif state == 'done' and self._arm_moving:
                reached = values.get('goal_reached', '').lower() == 'true'
                error = values.get('goal_position_error_m', '?')
                self._update(stage='done' if reached else 'failed', detail=(
                    f'box {_short(error)} m from the goal'
                    + (' (reached); press r in key_joy for another cycle' if reached else
                       f' (not reached)\nnext: {NEXT_STEP}')))

    def _refresh(self):
        with self._lock:
            if not self._dirty:
                return
            state, self._dirty = self._state, False
        if self._window is None:
            path = Path(self._snapshot_path)
            temporary = path.with_name(path.stem + '.partial.png')
            render_scene_png(temporary, self._geometry, state)
            temporary.replace(path)  # readers never see a half-written file
            self.snapshots_written += 1
        else:
            figure, axes = self._window
            draw_scene(axes, self._geometry, state)
            figure.canvas.draw_idle()
            figure.canvas.flush_events()


def planner_title(message, values) -> str:
    """The window title from a /planner/status entry, with no empty fields."""
    numbers = []
    if values.get('iterations', ''):
        numbers.append(f'{values["iterations"]} iterations')
    if values.get('solve_time_s', ''):
        numbers.append(f'{_short(values["solve_time_s"])} s')
    if values.get('repair', ''):
        numbers.append(f'repair: {values["repair"]}')
    title = f'{values.get("condition") or "planner"}: {message}'
    return title + (f' ({", ".join(numbers)})' if numbers else '')


def _short(text):
    """A number's text with three significant digits; other text unchanged."""
    try:
        return f'{float(text):.3g}'
    except ValueError:
        return text


_FILE_BACKENDS = ('agg', 'pdf', 'pgf', 'ps', 'svg', 'cairo', 'template')


def _open_window():
    from matplotlib import pyplot

    if pyplot.get_backend().lower() in _FILE_BACKENDS:
        raise InputError(f'matplotlib backend {pyplot.get_backend()!r} cannot open a window '
                         '(no display?): set snapshot_path to write PNG snapshots instead')
    pyplot.ion()
    figure, axes = pyplot.subplots(figsize=(9.5, 6.5))
    figure.canvas.manager.set_window_title('scene_viewer')
    pyplot.show(block=False)
    return figure, axes


def main(args=None) -> int:
    """The scene_viewer executable: run the node; return the exit code."""
    return run_node('scene_viewer', SceneViewerNode, args)


if __name__ == '__main__':
    sys.exit(main())
