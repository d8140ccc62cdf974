"""make demo: the whole node graph on a shipped joystick session, as a user would run it.

Starts nextage_sim, heuristic_model and planner as separate processes, each with its
installed ``config/<node>.yaml`` as ``--params-file`` (what four terminals would do; see
shared_autonomy_planner.harness.graph_run), then replays
the scenario's recorded joystick session with joy_replay. It watches the topics, waits
until the simulated arm has finished the planned push, prints a summary, writes a PNG of
the executed push and stops every process it started, also on failure or Ctrl-C.

Exit code 0 when the box reached the goal within the scenario's tolerance, 1 when the
graph ran but the push did not get there (or a stage failed or timed out), 2 for bad input.

    python scripts/demo.py --condition C4 [--scenario FILE] [--session BAG] [--out DIR]
                           [--world FILE] [--physics model|mujoco]
                           [--execution open_loop|mpc]

``--world`` and ``--physics`` go to nextage_sim (docs/world.md): the cell then differs from
the planner's scenario; the verdict is on the true box (/task/status), never on /box/pose.
``--execution mpc`` makes the planner track its plan in its receding-horizon loop
(docs/closed-loop.md); the summary then adds the loop's figures.
"""

import argparse
from dataclasses import dataclass, field
import json
import math
from pathlib import Path
import signal
import sys
import threading
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
INSTALL_DIR = REPO_ROOT / 'ros2_ws' / 'install'
CONFIG_DIR = REPO_ROOT / 'config'
DEFAULT_SCENARIO = CONFIG_DIR / 'scenarios' / 'fig4_channel.yaml'
DEFAULT_OUT = REPO_ROOT / 'out' / 'demo'


def parse_arguments(argv):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--condition', default='C4', help='C1..C5 (default C4)')
    parser.add_argument('--solver', default='', help="override the planner's solver")
    parser.add_argument('--scenario', type=Path, default=DEFAULT_SCENARIO,
                        help='pushing scenario (default config/scenarios/fig4_channel.yaml)')
    parser.add_argument('--session', type=Path, default=None,
                        help="rosbag2 of /joy to replay (default: the scenario's session)")
    parser.add_argument('--out', type=Path, default=DEFAULT_OUT,
                        help='where the PNG, summary.json and node logs go (default out/demo)')
    parser.add_argument('--timeout', type=float, default=300.0,
                        help='s to wait for each stage before giving up (default 300)')
    parser.add_argument('--world', type=Path, default=None,
                        help="world file for nextage_sim (docs/world.md; default: the "
                             "scenario's world)")
    parser.add_argument('--physics', default='model', choices=('model', 'mujoco'),
                        help="nextage_sim's box physics (default model)")
    parser.add_argument('--execution', default='open_loop', choices=('open_loop', 'mpc'),
                        help="the planner's execution (default open_loop)")
    return parser.parse_args(argv)


def validated_inputs(arguments):
    """(condition name, scenario, session path); ``InputError`` with one line if bad."""
    from shared_autonomy_planner.conditions import condition_from_name
    from shared_autonomy_planner.errors import InputError
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    condition = condition_from_name(arguments.condition).name
    scenario = load_push_scenario(arguments.scenario)
    session = arguments.session or scenario.operator.session
    if session is None:
        raise InputError(f'{arguments.scenario}: no operator.session; pass --session')
    if not Path(session).exists():
        raise InputError(f'session {session}: no such bag')
    if arguments.timeout <= 0.0:
        raise InputError('--timeout must be positive')
    if arguments.world is not None:
        from pusher_sim.world import load_world

        load_world(arguments.world).scenario_for(scenario)   # refused here, not in the graph
    if not (INSTALL_DIR / 'setup.bash').exists():
        raise InputError('ros2_ws is not built: run `make demo` (it builds what is missing)')
    return condition, scenario, Path(session).resolve()


def main(argv=None):
    arguments = parse_arguments(sys.argv[1:] if argv is None else argv)
    from shared_autonomy_planner.errors import InputError

    try:
        condition, scenario, session = validated_inputs(arguments)
    except InputError as error:
        sys.stderr.write(f'demo: {error}\n')
        return 2
    arguments.out.mkdir(parents=True, exist_ok=True)
    (arguments.out / 'logs').mkdir(exist_ok=True)
    return run_demo(condition, scenario, session, arguments)


def run_demo(condition, scenario, session, arguments):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from shared_autonomy_planner.harness.graph_run import (
        graph_environment,
        ProcessGroup,
        spin_until_shutdown,
    )
    from shared_autonomy_planner.harness.graph_watcher import GraphWatcher

    started = time.monotonic()
    env = graph_environment()
    group = ProcessGroup(arguments.out / 'logs', cwd=REPO_ROOT)
    context = rclpy.context.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    watcher = GraphWatcher(context, scenario)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(watcher)
    spinner = threading.Thread(target=spin_until_shutdown, args=(executor, context),
                               daemon=True)
    spinner.start()
    previous_term = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    outcome = DemoOutcome(condition=condition, physics=arguments.physics,
                          world=str(arguments.world.resolve()) if arguments.world else '')
    try:
        outcome = _drive(group, watcher, condition, scenario, session, arguments, env,
                         outcome)
    except KeyboardInterrupt:
        outcome.failure = 'interrupted'
    finally:
        codes = group.stop_all()
        signal.signal(signal.SIGTERM, previous_term)
        outcome.total_time_s = time.monotonic() - started
        outcome.exit_codes = codes
        try:
            _write_outputs(outcome, watcher, scenario, arguments.out)
        finally:
            watcher.destroy_node()
            context.try_shutdown()
            spinner.join(timeout=2.0)
    _print_summary(outcome, arguments.out)
    if outcome.failure and outcome.failure != 'interrupted':
        for name in group.processes:
            sys.stderr.write(f'--- last lines of {name}.log\n{group.log_tail(name)}\n')
    return 0 if outcome.reached_goal else 1


@dataclass
class DemoOutcome:
    condition: str
    physics: str = 'model'
    world: str = ''                 # the world file, '' for the scenario's own world
    failure: str = ''
    iterations: object = None
    solve_time_s: object = None
    planner_status: dict = field(default_factory=dict)
    box_position_error_m: float = math.nan
    box_yaw_error_rad: float = math.nan
    reached_goal: bool = False
    arm_duration_s: float = math.nan
    latency_s: float = math.nan
    total_time_s: float = math.nan
    exit_codes: dict = field(default_factory=dict)


def _drive(group, watcher, condition, scenario, session, arguments, env, outcome):
    """Start the graph, replay the session, wait for the arm; fill ``outcome``."""
    from shared_autonomy_planner.harness.graph_run import graph_commands, replay_command

    timeout = arguments.timeout
    sim_overrides = (('physics', arguments.physics),) + (
        (('world', str(arguments.world.resolve())),) if arguments.world else ())
    commands = graph_commands(condition, str(arguments.scenario.resolve()), arguments.solver,
                              str(arguments.out / 'demonstrations'),
                              {'nextage_sim': sim_overrides,
                               'planner': (('execution', arguments.execution),)})
    for name, command in commands.items():
        group.start(name, command, env)
    print(f'demo: started {", ".join(commands)}; waiting for the graph to connect')
    if not _wait(group, lambda: watcher.graph_connected(), timeout,
                 'the nodes to connect (subscribers on /joy, /heuristic/demonstration, '
                 '/arm_controller/joint_trajectory, and /robot_description)', outcome):
        return outcome
    print(f'demo: replaying {session}')
    group.start('joy_replay', replay_command(str(session)), env)
    if not _wait(group, lambda: watcher.demonstration is not None, timeout,
                 'the demonstration from heuristic_model', outcome):
        return outcome
    print(f'demo: demonstration of {watcher.demonstration.times[-1]:.1f} s received; '
          f'planning under {condition}')
    if not _wait(group, lambda: watcher.planner_finished(), timeout, 'the planner', outcome):
        return outcome
    status = watcher.planner_result()
    outcome.planner_status = dict(status)
    outcome.iterations = status.get('iterations')
    outcome.solve_time_s = status.get('solve_time_s')
    if status.get('stage') != 'done':
        outcome.failure = f'planner failed: {status.get("failure_reason", "?")}'
        return outcome
    if not _wait(group, lambda: watcher.arm_trajectory is not None, timeout,
                 'the arm trajectory', outcome):
        return outcome
    outcome.arm_duration_s = watcher.arm_duration_s
    outcome.latency_s = watcher.first_latency_s()
    if status.get('execution') == 'mpc':
        print(f"demo: the closed loop ended ({status.get('loop_rate_hz', '?')} Hz); "
              'waiting for the arm to settle')
    else:
        print(f'demo: arm trajectory of {outcome.arm_duration_s:.1f} s published; executing')
    if not _wait(group, lambda: watcher.execution_finished(), timeout + outcome.arm_duration_s,
                 'the simulated arm to finish', outcome):
        return outcome
    errors = _true_box_error(watcher)
    outcome.box_position_error_m, outcome.box_yaw_error_rad = errors
    outcome.reached_goal = (errors[0] <= scenario.goal.position_tolerance
                            and errors[1] <= scenario.goal.yaw_tolerance)
    if not outcome.reached_goal:
        outcome.failure = "the box did not reach the goal within the scenario's tolerance"
    return outcome


def _true_box_error(watcher):
    """(position m, |yaw| rad) of the true box to the goal: /task/status, not /box/pose
    (which a world file may make noisy and late)."""
    values = watcher.task_values or {}
    try:
        return (float(values['goal_position_error_m']),
                abs(float(values['goal_yaw_error_rad'])))
    except (KeyError, ValueError):
        return watcher.box_error_to_goal()


def _wait(group, predicate, timeout, what, outcome):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        dead = group.failed_early()
        if dead:
            outcome.failure = f'{", ".join(dead)} exited while waiting for {what}'
            return False
        time.sleep(0.05)
    outcome.failure = f'timed out after {timeout:.0f} s waiting for {what}'
    return False


def _write_outputs(outcome, watcher, scenario, out_dir):
    from shared_autonomy_planner.plots.scene_view import render_scene_png, scene_geometry

    state = watcher.executed_scene(title=_figure_title(outcome))
    render_scene_png(out_dir / 'executed_push.png', scene_geometry(scenario), state)
    summary = dict(outcome.__dict__.items())
    summary['png'] = str(out_dir / 'executed_push.png')
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2, default=str) + '\n')


def _figure_title(outcome):
    verdict = 'goal reached' if outcome.reached_goal else (outcome.failure or 'not reached')
    return (f'{outcome.condition}: {outcome.iterations} iterations, '
            f'box error {outcome.box_position_error_m * 1000:.1f} mm / '
            f'{math.degrees(outcome.box_yaw_error_rad):.1f} deg; {verdict}')


def _print_summary(outcome, out_dir):
    status = outcome.planner_status or {}
    rows = [
        ('condition', outcome.condition),
        ('physics', outcome.physics),
        ('world', outcome.world or "the scenario's"),
        ('iterations', outcome.iterations),
        ('solve time (s)', outcome.solve_time_s),
        ('demonstration -> arm trajectory (s)', f'{outcome.latency_s:.3f}'),
        ('arm trajectory duration (s)', f'{outcome.arm_duration_s:.2f}'
         if status.get('execution') != 'mpc' else "the loop's horizons"),
        ('final box error to goal (mm)', f'{outcome.box_position_error_m * 1000:.1f}'),
        ('final box yaw error (deg)', f'{math.degrees(outcome.box_yaw_error_rad):.2f}'),
        ('goal reached within tolerance', 'yes' if outcome.reached_goal else 'no'),
        ('total time (s)', f'{outcome.total_time_s:.1f}'),
        ('executed push (PNG)', out_dir / 'executed_push.png'),
    ]
    if status.get('execution') == 'mpc':
        rows[1:1] = [('execution', 'mpc'),
                     ('loop rate (Hz)', status.get('loop_rate_hz', '')),
                     ('mpc solve p50 / p95 (s)',
                      f"{status.get('solve_p50_s', '')} / {status.get('solve_p95_s', '')}"),
                     ('late / failed cycles',
                      f"{status.get('late_cycles', '')} / {status.get('failed_cycles', '')}"),
                     ('re-plan events', status.get('events', '') or 'none')]
    if outcome.failure:
        rows.append(('failure', outcome.failure))
    width = max(len(name) for name, _ in rows)
    print('\ndemo summary')
    for name, value in rows:
        print(f'  {name:<{width}}  {value}')


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt


if __name__ == '__main__':
    sys.exit(main())
