"""The operator's repeatable cycle through real DDS: demonstrate, plan, execute, reset.

heuristic_model's ~/reset (std_srvs/srv/Trigger) drops the demonstration under way and
puts the virtual box where /box/pose last measured it; until the first input that is not
idle the virtual box follows /box/pose, then it is frozen; idle /joy starts nothing. Three
cycles run in one graph (nextage_sim, heuristic_model, planner) without restarting a node;
nextage_sim's ~/reset puts the box back, so each cycle is planned and executed, whichever
of the two resets comes first.
"""

import math

import pytest
from ros_helpers import spin_until
from test_graph_integration import Graph, SCENARIO, SESSION, udp_transport_only  # noqa: F401
from test_graph_nodes import joy, parameters, Probe, push_left_face_script


def call_reset(executor, client):
    from std_srvs.srv import Trigger

    future = client.call_async(Trigger.Request())
    assert spin_until(executor, future.done, 30)
    return future.result()


def preview_box(previews):
    marker = next(m for m in previews[-1].markers if m.ns == 'box')
    return marker.pose.position.x, marker.pose.position.y


def test_idle_joy_starts_nothing_and_reset_moves_the_virtual_box(ros_context, ros_executor):
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import Joy
    from std_srvs.srv import Trigger
    from visualization_msgs.msg import MarkerArray

    from shared_autonomy_planner.nodes.heuristic_model_node import HeuristicModelNode

    node = HeuristicModelNode(context=ros_context, parameter_overrides=parameters(
        scenario=str(SCENARIO), output_dir='', idle_timeout_s=30.0))
    ros_executor.add_node(node)
    probe = Probe(ros_context, ros_executor)
    previews = probe.record(MarkerArray, '/heuristic/preview')
    publisher = probe.node.create_publisher(Joy, '/joy', 10)
    box_publisher = probe.node.create_publisher(PoseStamped, '/box/pose', 10)
    client = probe.node.create_client(Trigger, '/heuristic_model/reset')
    start = node._scenario.box.start
    try:
        assert spin_until(ros_executor, lambda: publisher.get_subscription_count() > 0, 30)
        assert spin_until(ros_executor, client.service_is_ready, 30)
        # A joystick at rest (and a stick inside the deadzone) starts no demonstration.
        for _ in range(20):
            publisher.publish(joy((0.0, 0.03, 0.0), (0, 0)))
            ros_executor.spin_once(timeout_sec=0.01)
        spin_until(ros_executor, lambda: False, 0.3)
        assert node._start is None
        # The first press does; a reset drops it, with no /box/pose: the scenario's start.
        publisher.publish(joy((0.0, 0.0, 0.0), (1, 0)))
        assert spin_until(ros_executor, lambda: node._start is not None, 30)
        publisher.publish(joy((-1.0, 0.0, 0.0), (1, 0)))
        assert spin_until(ros_executor, lambda: preview_box(previews)[1] < start[1] - 0.005
                          if previews else False, 30)
        answer = call_reset(ros_executor, client)
        assert answer.success and "scenario's start" in answer.message
        assert 'dropped' in answer.message
        assert node._start is None and node.demonstrations_published == 0
        assert spin_until(ros_executor, lambda: preview_box(previews) == pytest.approx(
            start[:2], abs=1e-9), 30)
        # Waiting for input, the virtual box follows each measured box pose at once ...
        measured = PoseStamped()
        measured.pose.position.x, measured.pose.position.y = 0.40, 0.02
        measured.pose.orientation.z, measured.pose.orientation.w = math.sin(0.05), math.cos(0.05)
        box_publisher.publish(measured)
        assert spin_until(ros_executor, lambda: preview_box(previews) == pytest.approx(
            (0.40, 0.02), abs=1e-9), 30)
        assert node._heuristic.box_pose == pytest.approx((0.40, 0.02, 0.1), abs=1e-9)
        # ... and a reset starts it there too.
        answer = call_reset(ros_executor, client)
        assert answer.success and 'measured /box/pose' in answer.message

        def cycle_marker():
            return next(m for m in previews[-1].markers if m.ns == 'cycle')

        # a start and two resets; the box stays where it was measured
        assert spin_until(ros_executor, lambda: cycle_marker().id == 3, 30)
        assert cycle_marker().text == 'waiting for input'
        assert preview_box(previews) == pytest.approx((0.40, 0.02), abs=1e-9)
        # The next demonstration drives that box; once it started, /box/pose (the arm
        # pushing the real box later) no longer moves the virtual scene.
        for t in (0.0, 0.3, 0.6, 0.9):
            publisher.publish(joy(*push_left_face_script(t)))
            spin_until(ros_executor, lambda: False, 0.02)
        assert spin_until(ros_executor, lambda: node._start is not None, 30)
        elsewhere = PoseStamped()
        elsewhere.pose.position.x, elsewhere.pose.position.y = 0.55, -0.10
        elsewhere.pose.orientation.w = 1.0
        box_publisher.publish(elsewhere)
        assert spin_until(ros_executor, lambda: node._scene_start.measured_box == pytest.approx(
            (0.55, -0.10, 0.0), abs=1e-9), 30)
        assert node._scene_start.start_scenario.box.start == pytest.approx((0.40, 0.02, 0.1))
        for t in (1.2, 1.4, 1.6):
            publisher.publish(joy(*push_left_face_script(t)))
            spin_until(ros_executor, lambda: False, 0.02)
        assert spin_until(ros_executor, lambda: node._start is None, 30)   # the end press
        # not following until the next reset: the model waits at the frozen start
        assert node._heuristic.box_pose == pytest.approx((0.40, 0.02, 0.1), abs=1e-9)
    finally:
        probe.node.destroy_node()
        node.destroy_node()


@pytest.mark.timeout(2400)
def test_three_cycles_in_one_graph_without_a_restart(udp_transport_only,  # noqa: F811
                                                     ros_context, tmp_path):
    """Each cycle: the fig4 session replayed, a plan, the arm's push, then a reset of the
    sim (/nextage_sim/reset puts the box back at the scenario's start) and of the
    heuristic model. After the first cycle the sim is reset first and the model starts
    from the box as measured; after the second the model is reset first (it starts from
    the pushed box at the goal, key_joy's ``r`` order), then the sim: the waiting model's
    virtual box follows the box the sim put back. Every cycle is planned and executed
    from the sim's start.
    """
    import rclpy
    from std_srvs.srv import Trigger

    # Each session ends with its end press; a long idle timeout keeps an executor starved
    # on a loaded machine from splitting a replay into several demonstrations.
    graph = Graph(ros_context, tmp_path, condition='C3', idle_timeout_s=120.0)
    watcher = graph.watcher
    probe = rclpy.create_node('cycle_probe', context=ros_context)
    graph.nodes.append(probe)
    graph.executor.add_node(probe)
    heuristic = graph.nodes[1]
    reset_model = probe.create_client(Trigger, '/heuristic_model/reset')
    reset_sim = probe.create_client(Trigger, '/nextage_sim/reset')
    stamps, executed = [], []
    try:
        # the planner says ready only after its start-up build (seconds to minutes here)
        assert graph.spin_until(watcher.graph_connected, 600), 'the graph did not connect'
        assert graph.spin_until(reset_model.service_is_ready, 30)
        assert graph.spin_until(reset_sim.service_is_ready, 30), 'no /nextage_sim/reset'
        for cycle in range(3):
            watcher.reset_run()
            replay = graph.replay()
            assert graph.spin_until(lambda r=replay: r.done.done(), 60), f'cycle {cycle}'
            assert graph.spin_until(lambda: watcher.demonstration is not None, 300)
            assert graph.spin_until(watcher.planner_finished, 900), (
                cycle, watcher.demonstration_stamp, watcher.planner_statuses[-2:])
            status = watcher.planner_result()
            stamps.append(status['demonstration_stamp'])
            assert status['stage'] == 'done', status
            assert graph.spin_until(watcher.execution_finished, 120), watcher.task_values
            executed.append(cycle)
            assert heuristic.demonstrations_published == cycle + 1
            assert watcher.demonstration.box_pose[0] == pytest.approx(
                graph.scenario.box.start, abs=2e-3), cycle
            if cycle == 1:
                # The model first, done before the sim's reset starts: it starts from the
                # box at the goal, then follows the box the sim puts back.
                future = reset_model.call_async(Trigger.Request())
                assert graph.spin_until(future.done, 30) and future.result().success
                assert math.dist(heuristic._scene_start.start_scenario.box.start[:2],
                                 graph.scenario.box.start[:2]) > 0.05, 'not at the goal'
                future = reset_sim.call_async(Trigger.Request())
                assert graph.spin_until(future.done, 30) and future.result().success
                assert graph.spin_until(lambda: math.dist(
                    heuristic._heuristic.box_pose[:2], graph.scenario.box.start[:2]) < 1e-3, 30)
                assert heuristic._start is None
                continue
            # Reset: the sim puts the box back, then the heuristic model starts from the
            # box as measured.
            future = reset_sim.call_async(Trigger.Request())
            assert graph.spin_until(future.done, 30) and future.result().success
            assert graph.spin_until(lambda: math.dist(
                watcher.box_poses[-1][1:3], graph.scenario.box.start[:2]) < 1e-3, 30)
            # The model resets to the box it has measured when the call comes: wait until
            # its own /box/pose subscription has the reset box too (the watcher's may be
            # served first by the executor).
            assert graph.spin_until(lambda: heuristic._scene_start.measured_box is not None and
                                    math.dist(heuristic._scene_start.measured_box[:2],
                                              graph.scenario.box.start[:2]) < 1e-3, 30)
            future = reset_model.call_async(Trigger.Request())
            assert graph.spin_until(future.done, 30) and future.result().success
            measured = watcher.box_poses[-1][1:]
            assert heuristic._heuristic.box_pose == pytest.approx(measured, abs=2e-3)
            assert heuristic._start is None
    finally:
        graph.close()
    assert len(set(stamps)) == 3, 'every cycle planned a demonstration of its own'
    assert executed == [0, 1, 2], 'every cycle was planned and executed'
