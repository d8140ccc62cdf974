"""heuristic_model: the human's joystick drives a virtual pusher and box (the model H).

Subscribes /joy and steps the core JoystickHeuristic at a fixed rate with the latest
values. A demonstration starts at the first /joy that is not idle (an axis past
``idle_threshold`` or a button pressed; a joystick's idle zeros start nothing) and ends
when the end button is pressed or when no /joy message has arrived for
``idle_timeout_s``. The ``~/reset`` service (std_srvs/srv/Trigger) drops the demonstration
under way and puts the virtual scene back: the box at the last measured /box/pose when
one has arrived, the scenario's start otherwise. After start-up and after each reset,
until the first /joy that is not idle, the virtual box follows every /box/pose (the
pusher at the scenario's start, moved out of the box should it overlap); that input
freezes it until the next reset (core: ``heuristics.scene_start.SceneStart``). So a reset
of the model before the world's reset (key_joy's ``r`` calls both at once) still starts
the next demonstration from the box the world put back, and the cycle demonstrate, plan,
execute, reset runs any number of times without a restart. Each finished
demonstration is published once on /heuristic/demonstration (virtual joints) and written
to a demonstration file in ``output_dir``. /heuristic/preview (MarkerArray) shows the
virtual box, pusher, its path and the contact state while the human drives, and the
box as it follows /box/pose while the model waits for input.

With ``use_sim_time: true`` every time the node measures (the idle timeout, the input
latency, a message's arrival for the stamp check) is on the simulated clock, the one the
/joy stamps of a replay with ``clock: true`` are on; otherwise it is the monotonic clock
and the middleware's arrival time. So a session replayed at any rate gives the
demonstration it gives at rate 1.
"""

from collections import deque
import math
from pathlib import Path
import sys
import time

from geometry_msgs.msg import Point, PoseStamped
import numpy as np
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import Joy
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.joy_timeline import JoyTimeline
from shared_autonomy_planner.heuristics.joystick import (
    is_idle_input,
    JoyMapping,
    JoystickHeuristic,
    save_demonstration,
)
from shared_autonomy_planner.heuristics.scene_start import SceneStart
from shared_autonomy_planner.nodes.entry import run_node
from shared_autonomy_planner.nodes.messages import (
    EVENT_QOS,
    joint_trajectory_message,
    JOY_QUEUE_DEPTH,
    pose_xy_yaw,
    require,
    yaw_quaternion,
)
from shared_autonomy_planner.nodes.parameters import declare_parameters, SCENARIO_PARAMETER
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.throttle import WarningThrottle

PARAMETERS = {
    'scenario': SCENARIO_PARAMETER,
    'axis_x': (1, 'Joy axis that moves the pusher +x (forward)'),
    'axis_y': (0, 'Joy axis that moves the pusher +y (left)'),
    'axis_rotation': (2, 'Joy axis reserved for rotation'),
    'trigger_button': (0, 'Joy button held while the pusher is in contact'),
    'end_button': (1, 'Joy button that ends the demonstration'),
    'speed': (0.0, 'pusher speed at full deflection (m/s); 0 takes the scenario max_speed'),
    'rate_hz': (50.0, 'fixed update rate of the heuristic model (Hz)'),
    'capture_distance': (0.02, 'the trigger snaps the pusher onto a face this near (m)'),
    'idle_threshold': (0.05, 'axis value below which the stick counts as centred'),
    'idle_timeout_s': (3.0, 'a demonstration ends when /joy has been silent this long (s)'),
    'input_latency_s': (0.25, 'with /joy quiet this long the preview runs ahead (s)'),
    'output_dir': ('out/demonstrations', 'where demonstration files go; empty: not written'),
    'preview_rate_hz': (10.0, 'rate of the /heuristic/preview markers (Hz)'),
    'frame_id': ('table', 'frame of the preview markers and trajectories'),
}
WARNING_PERIOD_S = 5.0    # a warning about /joy repeats at most this often
# /joy's callback takes the MessageInfo (arrival time, sequence numbers), which Jazzy's
# EventsExecutor cannot deliver (nodes/entry.py): this node spins on the Python one
EXECUTOR = SingleThreadedExecutor
_SEQUENCE_UNSUPPORTED = 2**64 - 1   # RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED


class HeuristicModelNode(Node):

    def __init__(self, **node_options):
        super().__init__('heuristic_model', **node_options)
        parameters = declare_parameters(self, PARAMETERS)
        require(parameters['idle_timeout_s'] > 0.0, 'idle_timeout_s must be positive')
        require(parameters['preview_rate_hz'] > 0.0, 'preview_rate_hz must be positive')
        require(parameters['speed'] >= 0.0, 'speed must not be negative')
        self._scenario = load_push_scenario(parameters['scenario'])
        self._scene_start = SceneStart(self._scenario)   # follows /box/pose while waiting
        self._mapping = JoyMapping(
            axis_y=parameters['axis_y'], axis_x=parameters['axis_x'],
            axis_rotation=parameters['axis_rotation'],
            trigger_button=parameters['trigger_button'], end_button=parameters['end_button'],
            speed=parameters['speed'] or None, rate_hz=parameters['rate_hz'],
            capture_distance=parameters['capture_distance'],
            idle_threshold=parameters['idle_threshold'])
        self._idle_timeout = parameters['idle_timeout_s']
        require(parameters['input_latency_s'] >= 0.0, 'input_latency_s must not be negative')
        self._input_latency = parameters['input_latency_s']
        self._output_dir = Path(parameters['output_dir']) if parameters['output_dir'] else None
        self._frame_id = parameters['frame_id']
        self.demonstrations_published = 0
        self._waiting_for_release = False   # after an end press, until it is released
        self._cycle = 0                     # counts demonstrations started and resets
        self._throttle = WarningThrottle(WARNING_PERIOD_S)
        self.joy_messages_lost = 0          # /joy lost on the way (the larger of the two below)
        self._lost_reported = 0             # /joy the middleware reported (message_lost)
        self._lost_seen = 0                 # /joy missing from the publisher's sequence numbers
        self._sequence = None               # publication sequence number of the last /joy
        self.updates_maybe_stale = 0        # updates whose due /joy may have been lost
        self._finished_loss = None          # (since s, next update) of the last one ended
        self._reset()

        self._demonstration_publisher = self.create_publisher(
            JointTrajectory, 'heuristic/demonstration', EVENT_QOS)
        self._preview_publisher = self.create_publisher(MarkerArray, 'heuristic/preview', 10)
        # Ten times the usual depth: a second of a 10 kHz flood waits while the executor is
        # starved, and the drain in _on_joy then takes it all.
        self._joy_subscription = self.create_subscription(
            Joy, 'joy', self._on_joy, 10 * JOY_QUEUE_DEPTH,
            event_callbacks=SubscriptionEventCallbacks(message_lost=self._on_joy_lost))
        self.create_subscription(PoseStamped, 'box/pose', self._on_box_pose, 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        # runs only while a demonstration is under way (restarted by its first input)
        self._step_timer = self.create_timer(1.0 / self._mapping.rate_hz, self._step)
        self.create_timer(1.0 / parameters['preview_rate_hz'], self._publish_preview)
        self.get_logger().info(
            f'heuristic model on {self._scenario.name}: trigger = button '
            f'{self._mapping.trigger_button}, end = button {self._mapping.end_button}, idle '
            f'timeout {self._idle_timeout:g} s')

    def _reset(self):
        self._heuristic = JoystickHeuristic(self._scene_start.start_scenario, self._mapping)
        self._inputs = deque()         # (s since start, axes, buttons) of valid /joy, in order
        self._start = None             # s (_now) of the first /joy of this demonstration
        self._timeline = JoyTimeline()  # message times from header stamps, checked
        self._last_joy = None          # s (_now) of the last valid /joy
        self._next_tick = 0.0          # s since start of the next fixed-rate update
        self._ahead = None             # [fork of the model, its next update] while quiet
        self._path = []                # pusher positions for the preview
        self._idle_before = None       # (s (_now), arrival, stamp, axes, buttons): last idle
        self._shown = (self._heuristic, self._path)   # what the preview draws
        self._loss_checked_at = None   # time of the last input taken when a loss was said
        self._lost_after = None        # (since s, messages): a loss not yet placed
        self._stale_updates = 0        # updates of this demonstration counted after a loss

    def _on_joy(self, message, info):
        """Take this /joy and every other one already waiting, oldest first.

        Draining the queue here, instead of one message per executor round, keeps up with
        floods far above the update rate: no message is dropped from a full queue, so each
        update holds the latest message due rather than an older one.
        """
        while message is not None:
            self._note_sequence(info)
            self._take_joy(message, info)
            with self._joy_subscription.handle:
                taken = self._joy_subscription.handle.take_message(Joy, False)
            message, info = taken if taken is not None else (None, None)

    def _note_sequence(self, info):
        """Place the /joy messages missing between the last one taken and this one.

        A publisher numbers its messages 1, 2, 3, ...; reliable delivery is in order, so
        with one publisher a jump in the numbers is exactly the messages lost between
        the two. The middleware does not always say so: Fast DDS reports a loss that a
        heartbeat announces as ``message_lost``, but one answered by a GAP (the reader
        asked for messages the publisher had already dropped) is silent. The updates
        whose due time lies between the last input and this message are counted (at
        this message, or at the next valid one if this one is refused).
        """
        sequence = info.get('publication_sequence_number', 0) if info else 0
        if not 0 < sequence < _SEQUENCE_UNSUPPORTED:
            self._sequence = None
            return
        previous, self._sequence = self._sequence, sequence
        if previous is None or sequence <= previous + 1:
            return   # in order, or a new publisher counting from 1 again
        if self._joy_subscription.get_publisher_count() != 1:
            return   # two publishers' numbers interleave: a jump is no loss
        missing = sequence - previous - 1
        self._lost_seen += missing
        self.joy_messages_lost = max(self._lost_reported, self._lost_seen)
        if self._start is not None and self._inputs:
            self._add_loss(self._inputs[-1][0], missing)
        else:
            self._warn_lost(missing)

    def _on_joy_lost(self, info):
        """The middleware reports /joy messages that never reached this node.

        A publisher whose history is keep_last drops the messages a starved subscriber
        has not acknowledged yet when its queue is full; no subscriber QoS can get them
        back. While the messages carry publication sequence numbers and /joy has one
        publisher, the jump in them places the loss exactly (``_note_sequence``); this
        report only counts, and says the loss when no jump has shown it yet. Without
        them: the lost messages were sent after the last message this node had taken when
        the previous loss was reported (reliable delivery is in order), so every update
        whose due time falls between that message and the next one taken may hold an
        older message than the one due: those are counted and said (throttled warning).
        """
        self._lost_reported += info.total_count_change
        self.joy_messages_lost = max(self._lost_reported, self._lost_seen)
        if self._sequence is not None and self._joy_subscription.get_publisher_count() == 1:
            if self._lost_reported > self._lost_seen:   # no jump has shown them (yet)
                self._warn_lost(info.total_count_change)
            return
        if self._start is not None and self._inputs:
            since = self._loss_checked_at if self._loss_checked_at is not None else 0.0
            self._add_loss(since, info.total_count_change)
            self._loss_checked_at = self._inputs[-1][0]
        elif self._finished_loss is not None:
            # Said after the demonstration they belong to ended (the message that ended
            # it came in before this report): its updates since the last report count.
            since, next_tick = self._finished_loss
            self._finished_loss = None
            self._lost_after = (since, info.total_count_change)
            self._count_updates_after_a_loss(next_tick + 0.5 / self._mapping.rate_hz)
            self._stale_updates = 0   # the next demonstration's summary starts clean
        else:
            self._warn_lost(info.total_count_change)

    def _add_loss(self, since, count):
        """Add ``count`` lost /joy to the gap under way, or open one after ``since`` (s)."""
        self._lost_after = (since, count) if self._lost_after is None \
            else (self._lost_after[0], self._lost_after[1] + count)

    def _warn_lost(self, count, consequence=''):
        """Say (throttled) that ``count`` /joy never reached this node, and what followed."""
        self._warn('lost', f'{count} /joy messages were lost before they reached this node '
                   f'(the publisher dropped them from its queue){consequence}')

    def _count_updates_after_a_loss(self, until):
        """Count and say the updates whose due time lies inside the gap of a loss."""
        since, lost = self._lost_after
        self._lost_after = None
        period = 1.0 / self._mapping.rate_hz
        hold = period / 2.0
        first = max(0, math.floor((since - hold) / period))
        updates = sum(1 for k in range(first, math.ceil((until - hold) / period) + 1)
                      if since < k * period + hold < until)
        self.updates_maybe_stale += updates
        self._stale_updates += updates
        self._warn_lost(lost, f': {updates} updates between {since:.3f} s and {until:.3f} s '
                        f'may hold an older message than the one due '
                        f'({self.updates_maybe_stale} in all)')

    def _take_joy(self, message, info):
        axes, buttons = tuple(message.axes), tuple(message.buttons)
        if len(axes) < self._mapping.min_axes or len(buttons) < self._mapping.min_buttons:
            self._warn(('size', len(axes), len(buttons)),
                       f'dropped /joy with {len(axes)} axes and {len(buttons)} buttons: the '
                       f'mapping needs {self._mapping.min_axes} axes and '
                       f'{self._mapping.min_buttons} buttons')
            return
        if not np.all(np.isfinite(axes)):
            self._warn('nan', 'dropped /joy with NaN or infinite axes')
            return
        if self._waiting_for_release:
            if buttons[self._mapping.end_button]:
                return   # the end press of the last demonstration is still held
            self._waiting_for_release = False
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        now, arrival = self._times_of(stamp, info)
        if self._start is None and is_idle_input(axes, buttons, self._mapping):
            # A joystick at rest starts nothing; the last such message is kept as the
            # demonstration's first input (its time is where the model starts recording).
            self._idle_before = (now, arrival, stamp, axes, buttons)
            return
        if self._start is None:
            self._start = now
            self._step_timer.reset()
            if self._idle_before is not None and now - self._idle_before[0] <= 1.0:
                idle_now, idle_arrival, idle_stamp, idle_axes, idle_buttons = self._idle_before
                self._start = idle_now
                self._timeline.time_of(idle_stamp, idle_arrival)   # the timeline's zero
                self._inputs.append((0.0, idle_axes, idle_buttons))
            self._scene_start.freeze()
            self._shown = (self._heuristic, self._path)
            self._cycle += 1
            self.get_logger().info('demonstration started')
        # The publisher's stamps keep the sender's timing (joy_replay: the recording's);
        # unstamped /joy, and stamps that jump, fall back to the arrival time.
        rejected = self._timeline.rejected
        at = self._timeline.time_of(stamp, arrival)
        if self._timeline.rejected > rejected:
            self._warn('stamp', f'/joy stamp {stamp:.3f} s {self._timeline.last_rejection}: '
                       'timed by its arrival instead')
        if self._inputs:
            at = max(at, self._inputs[-1][0])
        self._inputs.append((at, axes, buttons))
        if self._lost_after is not None:
            self._count_updates_after_a_loss(at)
        self._last_joy = now
        self._ahead = None

    def _on_box_pose(self, message):
        """Keep the measured box; while waiting for input the virtual scene moves to it."""
        pose = pose_xy_yaw(message.pose)
        if not np.all(np.isfinite(pose)):
            self.get_logger().warning('dropped /box/pose with NaN or infinite values',
                                      throttle_duration_sec=5.0)
            return
        if self._scene_start.measured(pose) and self._start is None:
            # nothing stepped the waiting model yet: it starts again from the new box
            self._heuristic = JoystickHeuristic(self._scene_start.start_scenario,
                                                self._mapping)
            self._shown = (self._heuristic, self._path)

    def _on_reset(self, request, response):
        """~/reset: drop the demonstration under way; the virtual scene starts again."""
        dropped = self._start is not None
        self._scene_start.reset()
        self._waiting_for_release = False
        self._reset()
        self._shown = (self._heuristic, self._path)
        self._cycle += 1
        box = self._scene_start.start_scenario.box.start
        where = ('the measured /box/pose' if self._scene_start.measured_box is not None
                 else "the scenario's start")
        response.success = True
        response.message = (f'virtual scene reset: box at ({box[0]:.3f}, {box[1]:.3f}, '
                            f'{box[2]:+.3f}) from {where}, following /box/pose until the '
                            'first input'
                            + ('; the demonstration under way was dropped' if dropped else ''))
        self.get_logger().info(response.message)
        return response

    def _warn(self, kind, text):
        held = self._throttle.due(kind)
        if held is not None:
            self.get_logger().warning(
                text + (f' ({held} more like it in the last {WARNING_PERIOD_S:g} s)'
                        if held else ''))

    def _step(self):
        """Run every update on the fixed grid whose input is known; end the demonstration.

        The update at t_k = k / rate_hz holds the last /joy sent by t_k (message times from
        the header stamps, relative to the first message), as the offline
        ``demonstration_from_joy_samples`` does with bag times; a message sent up to half a
        period after t_k still counts for it, so sender jitter on a /joy stream as regular
        as the updates (a recording) cannot move it to the next update. An update runs only
        once its input is final: a later message has arrived (nothing in transit can still
        change it) or the end press is in force; an idle timeout runs the updates up to the
        last message. So the demonstration depends on the messages alone: a slow executor
        or transport changes only when it comes out. While /joy is quiet for longer than
        ``input_latency_s`` the preview runs ahead holding the last input.
        """
        if self._start is None:
            self._step_timer.cancel()   # waiting: nothing to update until the first input
            return
        now = self._now()
        self._run_updates(self._input_is_final)
        if self._heuristic.finished:
            self._finish('end button')
            return
        if now - self._last_joy > self._idle_timeout:
            last_time = self._inputs[-1][0]
            self._run_updates(lambda tick, _: tick <= last_time + 1e-9)
            self._finish(f'no /joy for {self._idle_timeout:g} s')
            return
        shown = self._heuristic
        if now - self._last_joy > self._input_latency:
            shown = self._run_ahead(now - self._start - self._input_latency)
        self._path.append(tuple(shown.pusher_xy))
        self._shown = (shown, self._path)

    def _sim_time_s(self):
        """The simulated time (s) when the node runs on it and /clock has started, else None."""
        clock = self.get_clock()
        if not clock.ros_time_is_active:
            return None
        nanoseconds = clock.now().nanoseconds
        return nanoseconds * 1e-9 if nanoseconds > 0 else None

    def _now(self):
        """The time (s) the node measures timeouts on: simulated with use_sim_time, else
        monotonic; before the first /clock, the time of the last /joy taken."""
        if self.get_clock().ros_time_is_active:
            simulated = self._sim_time_s()
            return simulated if simulated is not None else (self._last_joy or 0.0)
        return time.monotonic()

    def _times_of(self, stamp, info):
        """(now for the timeouts, arrival for the stamp check), both s, of a /joy stamped
        ``stamp``. With use_sim_time both are the simulated time, the clock a replay's
        stamps are on (the system clock runs slower than they do at a rate above 1), and
        before the first /clock the message's own stamp stands for it; otherwise the
        monotonic clock and the middleware's reception time (system clock)."""
        if not self.get_clock().ros_time_is_active:
            return time.monotonic(), _arrival_s(info)
        simulated = self._sim_time_s()
        if simulated is None:
            simulated = stamp if stamp > 0.0 else (self._last_joy or 0.0)
        return simulated, simulated

    def _input_is_final(self, tick, hold):
        latest_time, _, latest_buttons = self._inputs[-1]
        if latest_time > tick + hold:
            return True
        return bool(latest_buttons[self._mapping.end_button])

    def _run_updates(self, may_run):
        """Step the model on the grid, each update with its held /joy, while ``may_run``."""
        period = 1.0 / self._mapping.rate_hz
        hold = period / 2.0
        while not self._heuristic.finished and may_run(self._next_tick, hold):
            tick = self._next_tick
            while len(self._inputs) > 1 and self._inputs[1][0] <= tick + hold:
                self._inputs.popleft()
            _, axes, buttons = self._inputs[0]
            self._heuristic.step(axes, buttons, tick)
            self._next_tick += period

    def _run_ahead(self, until):
        """A fork of the model stepped to ``until`` (s) with the last /joy, for the preview."""
        if self._ahead is None:
            self._ahead = [self._heuristic.forked(), self._next_tick]
        fork, tick = self._ahead
        _, axes, buttons = self._inputs[-1]
        while tick <= until and not fork.finished:
            fork.step(axes, buttons, tick)
            tick += 1.0 / self._mapping.rate_hz
        self._ahead[1] = tick
        return fork

    def _finish(self, why):
        heuristic, path = self._heuristic, self._path
        if self._lost_after is not None:   # said after the last message this one took
            self._count_updates_after_a_loss(self._next_tick + 0.5 / self._mapping.rate_hz)
        self._finished_loss = (self._loss_checked_at or 0.0, self._next_tick)
        stale = self._stale_updates
        self._waiting_for_release = heuristic.finished
        self._reset()
        self._shown = (heuristic, path)   # the preview keeps the finished scene
        if not heuristic.trigger_pressed_ever:
            self.get_logger().warning(f'demonstration ended ({why}) without a trigger press: '
                                      'the pusher never held the box; nothing published')
            return
        try:
            demonstration = heuristic.demonstration()
        except InputError as error:
            self.get_logger().warning(f'demonstration ended ({why}) but is unusable: {error}')
            return
        self._demonstration_publisher.publish(joint_trajectory_message(
            demonstration.to_joint_trajectory(), stamp=self.get_clock().now().to_msg(),
            frame_id=self._frame_id))
        self.demonstrations_published += 1
        where = self._save(demonstration)
        self.get_logger().info(
            f'demonstration ended ({why}): {len(demonstration.times)} samples, '
            f'{demonstration.times[-1]:.2f} s, {len(demonstration.contact_phases())} contact '
            'phases'
            + (f'; written to {where}' if where else '')
            + (f'; {stale} updates may hold an older /joy than the one due (lost on the way)'
               if stale else ''))

    def _save(self, demonstration):
        if self._output_dir is None:
            return None
        path = self._output_dir / f'demonstration_{time.strftime("%Y%m%d_%H%M%S")}_' \
            f'{self.demonstrations_published}.json'
        try:
            self._output_dir.mkdir(parents=True, exist_ok=True)
            save_demonstration(demonstration, path)
        except OSError as error:   # published already: a lost file must not stop the node
            self.get_logger().warning(f'demonstration not written to {path}: '
                                      f'{error.strerror or error}')
            return None
        return path

    def _publish_preview(self):
        heuristic, pusher_path = self._shown
        stamp = self.get_clock().now().to_msg()
        in_contact = heuristic.held_face is not None
        box = self._marker('box', Marker.CUBE, stamp)
        box.pose.position.x, box.pose.position.y = map(float, heuristic.box_pose[:2])
        box.pose.position.z = self._scenario.box.height / 2.0
        _set_orientation(box, float(heuristic.box_pose[2]))
        box.scale.x, box.scale.y = self._scenario.box.size
        box.scale.z = self._scenario.box.height
        box.color.r, box.color.g, box.color.b, box.color.a = 0.6, 0.4, 0.2, 0.9
        pusher = self._marker('pusher', Marker.CYLINDER, stamp)
        pusher.pose.position.x, pusher.pose.position.y = map(float, heuristic.pusher_xy)
        pusher.pose.position.z = self._scenario.box.height / 2.0
        pusher.pose.orientation.w = 1.0
        pusher.scale.x = pusher.scale.y = 2.0 * self._scenario.pusher.radius
        pusher.scale.z = self._scenario.box.height
        pusher.color.r, pusher.color.g, pusher.color.b, pusher.color.a = (
            (0.9, 0.1, 0.1, 1.0) if in_contact else (0.5, 0.5, 0.5, 1.0))
        contact = self._marker('contact', Marker.TEXT_VIEW_FACING, stamp)
        contact.text = 'in contact' if in_contact else 'free'
        contact.pose.position.x, contact.pose.position.y = map(float, heuristic.pusher_xy)
        contact.pose.position.z = self._scenario.box.height + 0.03
        contact.pose.orientation.w = 1.0
        contact.scale.z = 0.02
        contact.color.r = contact.color.g = contact.color.b = contact.color.a = 1.0
        path = self._marker('path', Marker.LINE_STRIP, stamp)
        path.pose.orientation.w = 1.0
        path.points = [Point(x=float(x), y=float(y), z=0.001) for x, y in pusher_path[::5]]
        path.scale.x = 0.002
        path.color.b, path.color.a = 1.0, 0.8
        cycle = self._marker('cycle', Marker.TEXT_VIEW_FACING, stamp)
        cycle.id = self._cycle
        cycle.text = 'demonstrating' if self._start is not None else 'waiting for input'
        cycle.pose.position.x, cycle.pose.position.y = map(float, self._scenario.goal.pose[:2])
        cycle.pose.position.z = self._scenario.box.height + 0.06
        cycle.pose.orientation.w = 1.0
        cycle.scale.z = 0.02
        cycle.color.r = cycle.color.g = cycle.color.b = cycle.color.a = 1.0
        self._preview_publisher.publish(
            MarkerArray(markers=[box, pusher, contact, path, cycle]))

    def _marker(self, namespace, kind, stamp):
        marker = Marker()
        marker.header.frame_id = self._frame_id
        marker.header.stamp = stamp
        marker.ns = namespace
        marker.id = 0
        marker.type = kind
        marker.action = Marker.ADD
        return marker


def _arrival_s(info):
    """When the middleware received a message (s, system clock), else the time now."""
    received = info.get('received_timestamp', 0) if info else 0
    return received * 1e-9 if received > 0 else time.time()


def _set_orientation(marker, yaw):
    q = yaw_quaternion(yaw)
    (marker.pose.orientation.x, marker.pose.orientation.y, marker.pose.orientation.z,
     marker.pose.orientation.w) = q


def main(args=None) -> int:
    """The heuristic_model executable: run the node; return the exit code."""
    return run_node('heuristic_model', HeuristicModelNode, args, executor=EXECUTOR)


if __name__ == '__main__':
    sys.exit(main())
