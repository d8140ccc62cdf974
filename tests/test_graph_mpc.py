"""The planner's closed loop (execution: mpc) through real DDS.

nextage_sim (model physics, with a world file) and the planner run as their installed
executables; the test publishes a demonstration on /heuristic/demonstration and watches
the graph (GraphWatcher). The scene is a short straight push of the -x face, the
demonstration the model's own push (tests/straight_push.py), so that a run
takes seconds.
"""

import math
import re
import threading
import time

import numpy as np
import pytest
from ros_helpers import REPO_ROOT
from straight_push import STRAIGHT, straight_reference
import yaml

from shared_autonomy_planner.problems.pushing.closed_loop import (
    PushWorld,
    run_open_loop,
    WorldSpec,
)
from shared_autonomy_planner.problems.pushing.planner import PushPlanner
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.trajectories import ContactMode, PushTrajectory

HALF_FRICTION_OFF = {'friction': {'pusher_box': 0.15}, 'box': {'start': [0.40, 0.01, 0.0]}}
RUN_TIMEOUT_S = 240.0
# 2 Hz: a period that the loop's solves keep on this shared 2-core machine under the load
# of parallel sessions (at 5 Hz, load average 15, solves of 0.23 s stopped a push as late;
# docs/closed-loop.md)
MPC_SLOW = (('mpc_rate', 2.0),)


class MpcGraph:
    """nextage_sim and the planner as processes, a watcher and a demonstration publisher.

    ``scenario``: a scenario document (written to a file) or the path of one; ``world``:
    nextage_sim's world document (None: the scenario itself); ``planner``: more
    ``(name, value)`` overrides of the planner (execution mpc unless one says otherwise).
    """

    def __init__(self, context, tmp_path, env, scenario, world=None, planner=()):
        from rclpy.executors import SingleThreadedExecutor
        from trajectory_msgs.msg import JointTrajectory

        from shared_autonomy_planner.harness.graph_run import (
            NodeCommand,
            ProcessGroup,
            spin_until_shutdown,
        )
        from shared_autonomy_planner.harness.graph_watcher import GraphWatcher

        if isinstance(scenario, dict):
            scenario_file = tmp_path / 'scenario.yaml'
            scenario_file.write_text(yaml.safe_dump(scenario))
        else:
            scenario_file = scenario
        sim = [('scenario', str(scenario_file))]
        if world is not None:
            world_file = tmp_path / 'world.yaml'
            world_file.write_text(yaml.safe_dump(world))
            sim.append(('world', str(world_file)))
        self.scenario = load_push_scenario(scenario_file)
        self.context = context
        self.group = ProcessGroup(tmp_path, cwd=REPO_ROOT)
        self.group.start('nextage_sim', NodeCommand('pusher_sim', 'nextage_sim',
                                                    overrides=tuple(sim)), env)
        self.group.start('planner', NodeCommand('shared_autonomy_planner', 'planner', overrides=(
            ('scenario', str(scenario_file)), ('condition', 'C4'), ('execution', 'mpc'),
            *planner)), env)
        self.watcher = GraphWatcher(context, self.scenario, name='mpc_watcher')
        self.publisher = self.watcher.create_publisher(JointTrajectory,
                                                       'heuristic/demonstration', 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.watcher)
        self._spinner = threading.Thread(target=spin_until_shutdown,
                                         args=(self.executor, context), daemon=True)
        self._spinner.start()

    def wait(self, predicate, timeout_s, what):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            dead = self.group.failed_early()
            if dead:
                logs = '\n'.join(self.group.log_tail(name, 30) for name in dead)
                raise AssertionError(f'{", ".join(dead)} exited waiting for {what}:\n{logs}')
            time.sleep(0.02)
        assert predicate(), f'timed out waiting for {what}:\n{self.group.log_tail("planner", 30)}'

    def connected(self):
        watcher = self.watcher
        planner_listens = self.publisher.get_subscription_count() >= 2   # planner, watcher
        sim_listens = any(info.node_name == 'nextage_sim' for info in
                          watcher.get_subscriptions_info_by_topic(
                              '/arm_controller/joint_trajectory'))
        return (planner_listens and sim_listens and watcher.robot_description is not None
                and watcher.planner_values.get('stage') in ('ready', 'tracking', 'done',
                                                            'failed')
                and len(watcher.box_poses) > 0)

    def demonstrate(self, demonstration):
        """Publish ``demonstration`` once the graph is connected."""
        from shared_autonomy_planner.nodes.messages import joint_trajectory_message

        # the planner builds its problems before it says ready: minutes under load
        self.wait(self.connected, 600.0, 'the graph to connect')
        self.watcher.reset_run()
        self.publisher.publish(joint_trajectory_message(
            demonstration.to_joint_trajectory(),
            stamp=self.watcher.get_clock().now().to_msg()))

    def statuses(self):
        """Every planner status of the latest demonstration, in arrival order."""
        stamp = self.watcher.demonstration_stamp
        return [values for _, _, values in list(self.watcher.planner_statuses)
                if stamp and values.get('demonstration_stamp') == stamp]

    def close(self):
        codes = self.group.stop_all()
        self.watcher.destroy_node()
        self.context.try_shutdown()
        self._spinner.join(timeout=5.0)
        return codes


@pytest.fixture
def mpc_graph(request, ros_context, tmp_path, child_env):
    scenario, world, planner = request.param
    graph = MpcGraph(ros_context, tmp_path, child_env, scenario, world, planner)
    try:
        yield graph
    finally:
        graph.close()


def box_goal_error(graph):
    """(m, rad) of the sim's box (its /task/status truth) to the goal."""
    values = graph.watcher.task_values
    goal = graph.scenario.goal.pose
    position = math.dist((float(values['box_x']), float(values['box_y'])), goal[:2])
    yaw = abs(math.remainder(float(values['box_yaw']) - goal[2], math.tau))
    return position, yaw


@pytest.mark.parametrize('mpc_graph', [(STRAIGHT, HALF_FRICTION_OFF, MPC_SLOW)],
                         indirect=True)
def test_half_friction_and_the_box_off_open_loop_misses_mpc_reaches(mpc_graph):
    graph = mpc_graph
    scenario = graph.scenario
    reference = straight_reference(scenario)
    # Open loop on the same world (its ROS-free counterpart): the plan from the scenario's
    # start, replayed, misses.
    from shared_autonomy_planner.conditions import condition_from_name

    plan = PushPlanner().plan(scenario, reference, condition_from_name('C4'))
    assert plan.success, plan.failure_reason
    spec = WorldSpec(mu_p=0.15, box_offset=(0.0, 0.01, 0.0))
    open_loop = run_open_loop(PushWorld(scenario, spec), plan.trajectory)
    assert not open_loop.reached, open_loop

    graph.demonstrate(reference)
    graph.wait(graph.watcher.planner_finished, RUN_TIMEOUT_S, 'the end of the push')
    result = graph.watcher.planner_result()
    assert result['stage'] == 'done', (result['failure_reason'], result['events'])
    assert result['execution'] == 'mpc'
    graph.wait(lambda: graph.watcher.task_values.get('box_x'), 10.0, '/task/status')
    time.sleep(0.5)   # the hold reaches the arm
    position, yaw = box_goal_error(graph)
    assert position <= scenario.goal.position_tolerance, (position, result)
    assert yaw <= scenario.goal.yaw_tolerance, (yaw, result)
    assert float(result['loop_rate_hz']) > 0.0
    assert np.isfinite(float(result['solve_p50_s']))
    # the loop's final status keeps the solver figures of the plan it tracked
    # (planned from the measured box, so not the in-process plan's figures)
    assert int(result['iterations']) > 0 and float(result['solve_time_s']) > 0.0, result
    # the executed scene covers the whole push (from the first arm trajectory, the
    # approach), not only the loop's last horizon: the box moved in it from its start
    executed_box = graph.watcher.executed_scene().executed_box
    assert np.linalg.norm(executed_box[-1, :2] - executed_box[0, :2]) > 0.05, executed_box[[0, -1]]


# The approach takes 2 s from the first arm trajectory (the disturbance clock's start:
# push_start_s, the travel's 1 s minimum and the 1 s descent), then the loop cycles at
# 0, 0.5, 1.0, ... s (2 Hz) and the contact starts 0.4 s into it. The kick comes half a
# period off those cycles, 0.75 s into the loop: the cycle of 1.0 s sees it (one that
# comes up to 0.25 s earlier or 0.75 s later is seen at 0.5 s or 1.5 s), so which cycle
# re-plans does not depend on DDS or scheduling timing, and the re-plan is of the whole
# contact from the kicked box (C4: 9-39 iterations for kicks 0.3-1.45 s into the
# ROS-free loop at 2 Hz). At 3.5 s the kick fell on the cycle of 1.5 s and was seen half
# a period later: the box, pushed on, 3 cm from the reference's end and 17 mm sideways,
# is the last contact's push to the end, which C4 cannot plan and C2 plans from some of
# those states only (docs/closed-loop.md, "The kick test's timing"; a CI run failed it).
KICK_WORLD = {'disturbances': [{'t': 2.75, 'dx': 0.0, 'dy': 0.015, 'dyaw': 0.1}]}


@pytest.mark.parametrize('mpc_graph', [(STRAIGHT, KICK_WORLD, MPC_SLOW)], indirect=True)
def test_a_kick_during_the_push_is_reported_as_a_replan_and_recovered(mpc_graph):
    from trajectory_msgs.msg import JointTrajectory

    graph = mpc_graph
    scenario = graph.scenario
    arm = []   # points of each /arm_controller/joint_trajectory, in arrival order
    graph.watcher.create_subscription(JointTrajectory, 'arm_controller/joint_trajectory',
                                      lambda message: arm.append(len(message.points)), 10)
    graph.demonstrate(straight_reference(scenario))
    graph.wait(graph.watcher.planner_finished, RUN_TIMEOUT_S, 'the end of the push')
    result = graph.watcher.planner_result()
    assert result['stage'] == 'done', (result['failure_reason'], result['events'],
                                       result.get('replan_attempts'))
    # the kick is seen as an event and the rest of the push is planned again
    assert int(result['replan_events']) >= 1, result
    first = result['events'].split('; ')[0]
    assert first.split(' at ')[0] in ('tracking_error', 'lost_contact'), result['events']
    # with the human's modes: C4 re-plans the whole contact from a box kicked this early
    assert first.endswith(': C4'), (result['events'], result.get('replan_attempts'))
    # a tracking status during the loop said so too
    assert any(int(values.get('replan_events') or 0) >= 1 for values in graph.statuses()
               if values.get('stage') == 'tracking')
    # the re-plan was solved off the loop (decision 0039): each event says how long its
    # re-plan took, one that outlasted the loop's periods had the loop cycle on while the
    # arm held, and horizons came again after the hold. This one finds its problem built
    # ahead (the first contact's, at the loop's start) and takes about 0.1 s, under the
    # 0.5 s period, so no cycle need come during it (the kick at 3.5 s had a push to the
    # end to build, a C4 to fail and a C2: 3.5-9 s)
    replan_s = float(result['replan_time_s'])
    assert replan_s > 0.0, result
    period = 1.0 / dict(MPC_SLOW)['mpc_rate']
    assert int(result['hold_cycles']) >= 1 or replan_s <= 2.0 * period, result
    # the tracking periods' rate leaves the hold out, and each re-plan says what each
    # condition it tried did (decision 0049)
    assert float(result['tracking_rate_hz']) > 0.0, result
    assert float(result['replan_cpu_s']) > 0.0, result
    assert re.match(r'(tracking_error|lost_contact) at \d+\.\d s: C4 \d+ it ',
                    result['replan_attempts']), result['replan_attempts']
    took = re.search(r'\), (\d+\.\d+) s: C[24]$', first)
    assert took and float(took.group(1)) > 0.0, result['events']
    holds = [index for index, points in enumerate(arm) if points == 1]
    assert holds and any(points > 1 for points in arm[holds[0] + 1:]), arm
    time.sleep(0.5)
    position, yaw = box_goal_error(graph)
    assert position <= scenario.goal.position_tolerance, (position, result)
    assert yaw <= scenario.goal.yaw_tolerance, (yaw, result)


# A kick that throws the box out of the workspace in the middle of the push: the rest of
# the push cannot be planned again.
THROWN_OUT = {'disturbances': [{'t': 3.5, 'dx': 0.0, 'dy': -0.25, 'dyaw': 0.0}]}


@pytest.mark.parametrize('mpc_graph', [(STRAIGHT, THROWN_OUT, MPC_SLOW)], indirect=True)
def test_a_push_made_infeasible_fails_with_a_reason_and_joint_states_flow(mpc_graph):
    graph = mpc_graph
    graph.demonstrate(straight_reference(graph.scenario))
    graph.wait(graph.watcher.planner_finished, RUN_TIMEOUT_S, 'the end of the push')
    result = graph.watcher.planner_result()
    assert result['stage'] == 'failed' and result['success'] == 'false', result
    assert result['execution'] == 'mpc'
    assert 'the re-plan failed' in result['failure_reason'], result
    assert result['events'].endswith(': failed'), result['events']
    # the sim goes on: /joint_states keeps coming after the failure
    count = graph.watcher.joint_state_count
    graph.wait(lambda: graph.watcher.joint_state_count >= count + 50, 30.0,
               '/joint_states after the failure')
    assert not graph.group.failed_early()


FIG4 = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'


@pytest.mark.parametrize('mpc_graph', [(FIG4, None, (('execution', 'open_loop'),)),
                                       (FIG4, None, (('execution', 'mpc'),))],
                         ids=['open_loop', 'mpc'], indirect=True)
def test_the_first_demonstration_finds_its_problem_built_at_start_up(mpc_graph):
    from shared_autonomy_planner.problems.pushing.cli import load_operator_demonstration

    graph = mpc_graph
    scenario = graph.scenario
    session = load_operator_demonstration(scenario)
    graph.demonstrate(session)
    ready = [values for _, _, values in graph.watcher.planner_statuses
             if values.get('stage') == 'ready']
    # the C4 problem and its solvers (the seed's, the wall reselection's)
    assert int(ready[0]['built_at_start']) >= 2, ready[0]
    assert 'the C4 problem of the operator demonstration' in ready[0]['prebuilt'], ready[0]
    # the first demonstration is the operator's session: its plan builds nothing
    def published():
        return [values for values in graph.statuses()
                if values.get('stage') in ('tracking', 'done', 'failed')]

    graph.wait(published, RUN_TIMEOUT_S, 'the plan of the first demonstration')
    first = published()[0]
    assert first['stage'] in ('tracking', 'done'), first
    assert first['built_for_plan'] == '0', first
    # a demonstration with another contact pattern is a shape of its own, built when it
    # comes: one slide where the session sticks
    mode = session.mode.copy()
    contact = int(np.flatnonzero(session.face >= 0)[len(session.face) // 10])
    mode[contact:] = np.where(session.face[contact:] >= 0, int(ContactMode.SLIDE_POS),
                              mode[contact:])
    other = PushTrajectory(times=session.times, pusher_xy=session.pusher_xy,
                           box_pose=session.box_pose, pusher_velocity=session.pusher_velocity,
                           face=session.face, mode=mode)
    graph.demonstrate(other)
    graph.wait(published, RUN_TIMEOUT_S, 'the plan of the second demonstration')
    assert int(published()[0]['built_for_plan']) >= 1, published()[0]
