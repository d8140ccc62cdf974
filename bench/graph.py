"""Latency of the node graph: end of the demonstration to the arm trajectory, C4 and C2.

Runs the graph as the demo does (nextage_sim, heuristic_model and planner as separate
processes with their config files), then replays the shipped fig4 session with joy_replay
``--runs`` times per condition. For each run it measures, at this process's subscribers:

- end of input: arrival of the session's last /joy message (the end-button press);
- the demonstration on /heuristic/demonstration;
- the arm trajectory on /arm_controller/joint_trajectory.

It reports p50 and p95 of end of input -> arm trajectory (the target: C4 p50 <= 0.5 s) and
its two parts, and the simulator's real-time factor (simulated time of /joint_states
stamps over wall time while the arm executes). Prints a table, writes
bench/results/graph.json.

With ``--fresh-starts N`` it instead starts the graph N times from nothing and replays the
session ``--replays`` times (2) into each: end of input -> the first arm trajectory of a
fresh planner (the target: <= 0.5 s), its solve time, how many problems and solvers that
first plan had to build (``built_for_plan``; the planner builds the operator session's
before it is ready), and the same figure for the later replays into the same graph: the
ratio first / later, measured minutes apart in one graph, is what the load cancels out of.
Between replays the world and the model are reset (``reset_cycle``), as an operator does.
``--execution mpc`` runs the planner's closed loop (the first arm trajectory is then its
approach). Writes bench/results/graph_fresh.json (``--output`` for elsewhere). Each run
also has the planner thread's CPU seconds of the plan and of the IK (``plan_cpu_s``,
``arm_cpu_s``), which the machine's load changes far less than their wall times.

With ``--execution mpc`` and warm runs the planner runs its closed loop at ``--mpc-rate``
with ``--mpc-solver``; as in every mode, the world and the model are reset before each
replay after the first, and each run also reports the loop's figures from the planner's
final status: the loop rate sustained, solve wall time p50 / p95, late and failed cycles,
re-plans, whether the push reached the goal (``done``) and the sim's box to the goal
(/task/status). Rows go to bench/results/graph_mpc.json (one per condition, solver and
rate; rows of other solvers and rates are kept).

    python bench/graph.py [--runs 10] [--conditions C4 C2]
    python bench/graph.py --fresh-starts 5 [--replays 2] --conditions C4 [--execution mpc]
                          [--timeout 600]
    python bench/graph.py --runs 10 --conditions C4 --execution mpc --mpc-solver rti \
        --mpc-rate 20 [--timeout 300] [--output FILE]
"""

import argparse
import json
from pathlib import Path
import statistics
import sys
import threading
import time

from machine import machine_description
import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
RESULTS = REPO_ROOT / 'bench' / 'results' / 'graph.json'
FRESH_RESULTS = REPO_ROOT / 'bench' / 'results' / 'graph_fresh.json'
MPC_RESULTS = REPO_ROOT / 'bench' / 'results' / 'graph_mpc.json'
DEFAULT_SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'


def percentile(values, q):
    return float(np.percentile(values, q)) if values else float('nan')


def run_condition(condition, scenario, session, runs, out_dir, timeout,
                  execution='open_loop', planner=()):
    """Start the graph under ``condition`` (the planner's ``execution`` and more
    ``planner`` overrides), replay ``runs`` times; per-run measurements. The world and the model
    are reset before each replay after the first."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from shared_autonomy_planner.harness.graph_run import (
        graph_commands,
        graph_environment,
        ProcessGroup,
        replay_command,
        reset_cycle,
        spin_until_shutdown,
    )
    from shared_autonomy_planner.harness.graph_watcher import GraphWatcher

    env = graph_environment()
    group = ProcessGroup(out_dir, cwd=REPO_ROOT)
    context = rclpy.context.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    watcher = GraphWatcher(context, scenario, name='graph_bench')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(watcher)
    spinner = threading.Thread(target=spin_until_shutdown, args=(executor, context), daemon=True)
    spinner.start()
    measurements = []
    try:
        commands = graph_commands(condition, str(scenario.source.resolve()), '',
                                  str(out_dir / 'demonstrations'),
                                  extra={'planner': (('execution', execution),
                                                     *planner)})
        for name, command in commands.items():
            group.start(name, command, env)
        wait_for(watcher.graph_connected, timeout, 'the graph to connect', group)
        for run in range(runs):
            if run:
                # a new cycle: the planner refuses a demonstration that starts far from
                # the measured box, and the last push left it at the goal (arm home too)
                reset_cycle(watcher, timeout)
            watcher.reset_run()
            replay = group.start('joy_replay', replay_command(str(session)), env)
            wait_for(lambda: watcher.demonstration is not None, timeout,
                     'the demonstration', group)
            wait_for(watcher.planner_finished, timeout, 'the planner', group)
            if watcher.first_arm_trajectory_time is not None or \
                    watcher.planner_result()['stage'] == 'done':
                wait_for(lambda: watcher.arm_trajectory is not None, timeout,
                         'the arm trajectory', group)
            replay.wait(timeout=timeout)
            measurements.append(measure(watcher))
            row = measurements[-1]
            if execution == 'mpc':
                row.update(loop_figures(watcher, scenario))
                print(f'  {condition} run {run + 1}/{runs}: {row["stage"]}, loop '
                      f'{row["loop_rate_hz"]:.1f} Hz, solve p50/p95 '
                      f'{row["loop_solve_p50_s"]:.3f}/{row["loop_solve_p95_s"]:.3f} s, late '
                      f'{row["late_cycles"]}, failed {row["failed_cycles"]}, re-plans '
                      f'{row["replan_events"]} ({row["replan_time_s"]:.2f} s), horizons '
                      f'{row["horizon_rate_hz"]:.1f} Hz, tracking '
                      f'{row["tracking_rate_hz"]:.1f} Hz, cycle p95/max '
                      f'{row["cycle_p95_s"]:.3f}/{row["cycle_max_s"]:.3f} s, box to goal '
                      f'{1000 * row["box_to_goal_m"]:.1f} mm {row["failure_reason"][:80]}',
                      flush=True)
                continue
            print(f'  {condition} run {run + 1}/{runs}: end of input -> arm trajectory '
                  f'{row["end_to_trajectory_s"]:.3f} s ({row["iterations"]} iterations)',
                  flush=True)
        rtf = real_time_factor(watcher, timeout, group)
    finally:
        group.stop_all()
        watcher.destroy_node()
        context.try_shutdown()
        spinner.join(timeout=2.0)
    return measurements, rtf


def wait_for(predicate, timeout, what, group):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        dead = group.failed_early()
        if dead:
            raise RuntimeError(f'{", ".join(dead)} exited while waiting for {what}')
        time.sleep(0.01)
    raise RuntimeError(f'timed out waiting for {what}')


def measure(watcher):
    values = watcher.planner_result()
    end = watcher.end_of_input_time
    first = watcher.first_arm_trajectory_time
    # the plan's own status (mpc: 'tracking', before the loop's) has its figures
    planned = next((v for _, _, v in reversed(watcher.planner_statuses)
                    if v.get('demonstration_stamp') == watcher.demonstration_stamp
                    and v.get('plan_time_s')), values)
    done = first is not None
    return {
        'stage': values.get('stage'),
        'built_for_plan': int(planned['built_for_plan']) if planned.get('built_for_plan')
        else None,
        'first_trajectory_s': first - end if done else float('nan'),
        'success': done,
        'failure_reason': values.get('failure_reason', ''),
        'iterations': int(planned['iterations']) if planned.get('iterations') else None,
        'solve_time_s': float(planned['solve_time_s']) if planned.get('solve_time_s')
        else None,
        'plan_push_time_s': float(planned['plan_time_s']) if done else None,
        'arm_ik_time_s': float(planned['arm_time_s']) if done else None,
        # the planner thread's CPU (a planner before decision 0041 reports none: nan)
        'plan_cpu_s': float(planned.get('plan_cpu_s') or 'nan') if done else None,
        'arm_cpu_s': float(planned.get('arm_cpu_s') or 'nan') if done else None,
        'planner_latency_s': float(planned.get('latency_s') or 'nan') if done else None,
        'end_to_demonstration_s': watcher.demonstration_time - end,
        'demonstration_to_trajectory_s': first - watcher.demonstration_time if done else None,
        'end_to_trajectory_s': first - end if done else float('nan'),
    }


def loop_figures(watcher, scenario):
    """The closed loop's figures of the planner's final status, and the sim's box (its
    /task/status truth) to the goal."""
    import math

    values = watcher.planner_result()

    def number(name):
        text = values.get(name, '')
        return float(text) if text not in ('', None) else float('nan')

    task = watcher.task_values
    goal = scenario.goal.pose
    box = (float(task['box_x']), float(task['box_y'])) if task.get('box_x') else None
    return {
        'reached': values.get('stage') == 'done',
        'loop_rate_hz': number('loop_rate_hz'),
        'loop_solve_p50_s': number('solve_p50_s'),
        'loop_solve_p95_s': number('solve_p95_s'),
        'late_cycles': int(number('late_cycles')) if values.get('late_cycles') else 0,
        'failed_cycles': int(number('failed_cycles')) if values.get('failed_cycles') else 0,
        'replan_events': int(number('replan_events')) if values.get('replan_events') else 0,
        # figures a planner before decision 0039 does not report: nan
        'horizon_rate_hz': number('horizon_rate_hz'),
        # the tracking periods over the time the arm did not hold (decision 0049)
        'tracking_rate_hz': number('tracking_rate_hz'),
        'cycle_p95_s': number('cycle_p95_s'),
        'cycle_max_s': number('cycle_max_s'),
        'hold_cycles': number('hold_cycles'),
        'skipped_cycles': number('skipped_cycles'),
        'replan_time_s': number('replan_time_s'),
        'replan_cpu_s': number('replan_cpu_s'),
        'replan_attempts': values.get('replan_attempts', ''),
        'events': values.get('events', ''),
        'box_to_goal_m': math.dist(box, goal[:2]) if box else float('nan'),
    }


def summarise_loop(condition, solver, rate, measurements):
    """One graph_mpc.json row: the loop's figures over the runs."""
    import os

    def values(name):
        return [m[name] for m in measurements if np.isfinite(m.get(name, float('nan')))]

    return {
        'condition': condition, 'mpc_solver': solver, 'mpc_rate_hz': rate,
        'runs': len(measurements),
        'reached': sum(m['reached'] for m in measurements),
        'loop_rate_hz_p50': percentile(values('loop_rate_hz'), 50),
        'loop_rate_hz_min': min(values('loop_rate_hz'), default=float('nan')),
        'loop_solve_p50_s_median': percentile(values('loop_solve_p50_s'), 50),
        'loop_solve_p95_s_median': percentile(values('loop_solve_p95_s'), 50),
        'late_cycles': sum(m['late_cycles'] for m in measurements),
        'failed_cycles': sum(m['failed_cycles'] for m in measurements),
        'replan_events': sum(m['replan_events'] for m in measurements),
        'box_to_goal_m_p50': percentile(values('box_to_goal_m'), 50),
        'horizon_rate_hz_p50': percentile(values('horizon_rate_hz'), 50),
        'horizon_rate_hz_min': min(values('horizon_rate_hz'), default=float('nan')),
        'tracking_rate_hz_p50': percentile(values('tracking_rate_hz'), 50),
        'tracking_rate_hz_min': min(values('tracking_rate_hz'), default=float('nan')),
        'cycle_p95_s_median': percentile(values('cycle_p95_s'), 50),
        'replan_time_s': sum(values('replan_time_s')),
        'load_average_1min_end': round(os.getloadavg()[0], 2),
        'measurements': measurements,
    }


def mpc_runs(arguments, scenario, session, out_dir):
    """Warm mpc runs: the loop's table, bench/results/graph_mpc.json."""
    import datetime
    import os

    from shared_autonomy_planner.conditions import condition_from_name

    rows = []
    planner = (('mpc_solver', arguments.mpc_solver), ('mpc_rate', arguments.mpc_rate))
    for name in arguments.conditions:
        condition = condition_from_name(name).name
        started = datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')
        print(f'{condition} (mpc, {arguments.mpc_solver} at {arguments.mpc_rate:g} Hz): '
              f'{arguments.runs} replays, load average {os.getloadavg()[0]:.1f}', flush=True)
        measurements, _ = run_condition(condition, scenario, session, arguments.runs,
                                        out_dir, arguments.timeout, 'mpc', planner)
        row = summarise_loop(condition, arguments.mpc_solver, arguments.mpc_rate,
                             measurements)
        row['started_utc'] = started
        rows.append(row)
    print(f'\n{"condition":<9} {"solver":<7} {"rate":>5} {"reached":>8} {"loop Hz p50":>11} '
          f'{"min":>6} {"solve p50":>9} {"p95":>7} {"late":>5} {"failed":>6} {"replans":>7} '
          f'{"to goal mm":>10} {"horizons Hz":>11} {"min":>6} {"cycle p95":>9} '
          f'{"replan s":>8}')
    for row in rows:
        print(f'{row["condition"]:<9} {row["mpc_solver"]:<7} {row["mpc_rate_hz"]:>5g} '
              f'{row["reached"]:>4}/{row["runs"]:<3} {row["loop_rate_hz_p50"]:>11.1f} '
              f'{row["loop_rate_hz_min"]:>6.1f} {row["loop_solve_p50_s_median"]:>9.3f} '
              f'{row["loop_solve_p95_s_median"]:>7.3f} {row["late_cycles"]:>5} '
              f'{row["failed_cycles"]:>6} {row["replan_events"]:>7} '
              f'{1000 * row["box_to_goal_m_p50"]:>10.1f} {row["horizon_rate_hz_p50"]:>11.1f} '
              f'{row["horizon_rate_hz_min"]:>6.1f} {row["cycle_p95_s_median"]:>9.3f} '
              f'{row["replan_time_s"]:>8.2f}')
    write_rows(arguments.output or MPC_RESULTS, 'graph_mpc',
               "warm graph runs with the planner's closed loop; the world and the model "
               "reset before each replay; loop figures from the planner's final status "
               "(solve times wall, s, under the machine's load)",
               session, rows, ('condition', 'mpc_solver', 'mpc_rate_hz'))
    return 0


def write_rows(path, benchmark, note, session, rows, key):
    """Write ``rows`` to ``path`` with the machine's description, keeping the rows of an
    earlier run whose ``key`` fields (a tuple of names) no new row has."""
    previous = json.loads(path.read_text()) if path.exists() else {}
    new = {tuple(row[name] for name in key) for row in rows}
    kept = [row for row in previous.get('conditions', [])
            if tuple(row.get(name) for name in key) not in new]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({
        'benchmark': benchmark,
        'machine': machine_description(),
        'note': note,
        'session': str(session.relative_to(REPO_ROOT)),
        'conditions': kept + rows,
    }, indent=2) + '\n')
    print(f'\nwrote {path}')


def real_time_factor(watcher, timeout, group):
    """(simulated / wall time, /joint_states rate in Hz) while the last trajectory runs.

    The sim steps on its clock, so the factor is 1 unless steps are dropped or stalled;
    the message rate shows whether it keeps its nominal 100 Hz under the graph's load.
    """
    if watcher.arm_trajectory_time is None:
        return float('nan'), float('nan')
    watcher.joint_state_stamps.clear()
    wait_for(lambda: len(watcher.joint_state_stamps) >= 300, timeout,
             '300 /joint_states messages', group)
    stamps = list(watcher.joint_state_stamps)
    (wall_start, sim_start), (wall_end, sim_end) = stamps[0], stamps[-1]
    wall = wall_end - wall_start
    return (sim_end - sim_start) / wall, (len(stamps) - 1) / wall


def summarise(condition, measurements, rtf):
    done = [m for m in measurements if m['success']]
    end_to_trajectory = [m['end_to_trajectory_s'] for m in done]
    end_to_demo = [m['end_to_demonstration_s'] for m in measurements]
    demo_to_trajectory = [m['demonstration_to_trajectory_s'] for m in done]
    return {
        'condition': condition,
        'runs': len(measurements),
        'successes': len(done),
        'end_to_trajectory_p50_s': percentile(end_to_trajectory, 50),
        'end_to_trajectory_p95_s': percentile(end_to_trajectory, 95),
        'end_to_demonstration_p50_s': percentile(end_to_demo, 50),
        'demonstration_to_trajectory_p50_s': percentile(demo_to_trajectory, 50),
        'solve_time_p50_s': percentile([m['solve_time_s'] for m in done], 50),
        'plan_push_time_p50_s': percentile([m['plan_push_time_s'] for m in done], 50),
        'arm_ik_time_p50_s': percentile([m['arm_ik_time_s'] for m in done], 50),
        'iterations_median': (statistics.median([m['iterations'] for m in done])
                              if done else None),
        'sim_real_time_factor': rtf[0],
        'joint_states_rate_hz': rtf[1],
        'measurements': measurements,
    }


def fresh_starts(arguments, scenario, session, out_dir):
    """Start the graph ``--fresh-starts`` times per condition, one replay each; print the
    table of end of input -> first arm trajectory, write bench/results/graph_fresh.json."""
    import os

    from shared_autonomy_planner.conditions import condition_from_name

    rows = []
    for name in arguments.conditions:
        condition = condition_from_name(name).name
        firsts, laters, ratios = [], [], []
        for start in range(arguments.fresh_starts):
            print(f'{condition} ({arguments.execution}): fresh start {start + 1}/'
                  f'{arguments.fresh_starts}, load average {os.getloadavg()[0]:.1f}',
                  flush=True)
            runs, _ = run_condition(condition, scenario, session, arguments.replays, out_dir,
                                    arguments.timeout, arguments.execution)
            for run in runs:
                run['load_average_1min'] = os.getloadavg()[0]
            firsts.append(runs[0])
            laters += runs[1:]
            later = [m['first_trajectory_s'] for m in runs[1:] if m['success']]
            if runs[0]['success'] and later:
                # same graph, same minute: the load cancels out of this ratio
                ratios.append(runs[0]['first_trajectory_s'] / statistics.median(later))
        first = [m['first_trajectory_s'] for m in firsts if m['success']]
        later = [m['first_trajectory_s'] for m in laters if m['success']]
        rows.append({
            'condition': condition, 'execution': arguments.execution,
            'fresh_starts': len(firsts), 'successes': len(first),
            'replays_per_start': arguments.replays,
            'first_trajectory_p50_s': percentile(first, 50),
            'first_trajectory_p95_s': percentile(first, 95),
            'later_trajectory_p50_s': percentile(later, 50),
            'first_over_later_p50': percentile(ratios, 50),
            'solve_time_p50_s': percentile(
                [m['solve_time_s'] for m in firsts if m['success']], 50),
            'plan_push_time_p50_s': percentile(
                [m['plan_push_time_s'] for m in firsts if m['success']], 50),
            'built_for_plan_max': max((m['built_for_plan'] for m in firsts
                                       if m['built_for_plan'] is not None), default=None),
            'load_average_1min': [m['load_average_1min'] for m in firsts],
            'measurements': firsts,
            'later_measurements': laters,
        })
    print(f'\n{"condition":<9} {"execution":<9} {"ok/starts":>9} {"first traj p50":>14} '
          f'{"p95":>7} {"later p50":>9} {"first/later":>11} {"solve p50":>9} {"plan p50":>8} '
          f'{"built":>5}')
    for row in rows:
        print(f'{row["condition"]:<9} {row["execution"]:<9} '
              f'{row["successes"]:>4}/{row["fresh_starts"]:<4} '
              f'{row["first_trajectory_p50_s"]:>14.3f} {row["first_trajectory_p95_s"]:>7.3f} '
              f'{row["later_trajectory_p50_s"]:>9.3f} {row["first_over_later_p50"]:>11.2f} '
              f'{row["solve_time_p50_s"]:>9.3f} '
              f'{row["plan_push_time_p50_s"]:>8.3f} {row["built_for_plan_max"]!s:>5}')
    write_rows(arguments.output or FRESH_RESULTS, 'graph_fresh',
               "each start is a new graph (nextage_sim, heuristic_model, planner); times "
               "in s at this process's subscribers, end of input -> first arm trajectory",
               session, rows, ('condition', 'execution'))
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=10, help='replays per condition (>= 10)')
    parser.add_argument('--conditions', nargs='+', default=['C4', 'C2'])
    parser.add_argument('--timeout', type=float, default=120.0)
    parser.add_argument('--fresh-starts', type=int, default=0,
                        help='start the graph this many times (0: warm runs)')
    parser.add_argument('--replays', type=int, default=2,
                        help='with --fresh-starts: replays into each fresh graph (the first '
                             'is the fresh plan, the others its warm comparison)')
    parser.add_argument('--execution', choices=('open_loop', 'mpc'), default='open_loop')
    parser.add_argument('--mpc-solver', choices=('fatrop', 'rti', 'ipopt'), default='fatrop',
                        help="the planner's mpc_solver (warm mpc runs)")
    parser.add_argument('--mpc-rate', type=float, default=20.0,
                        help="the planner's mpc_rate, Hz (warm mpc runs)")
    parser.add_argument('--output', type=Path, default=None,
                        help='fresh starts and warm mpc runs: the JSON to write (default '
                             'bench/results/graph_fresh.json or graph_mpc.json), and its '
                             'logs beside it')
    arguments = parser.parse_args(argv)
    if arguments.runs < 1 or arguments.replays < 1 or arguments.fresh_starts < 0 \
            or not 0.0 < arguments.mpc_rate <= 200.0:
        parser.error('--runs and --replays must be at least 1, --fresh-starts at least 0, '
                     '--mpc-rate in (0, 200]')
    from shared_autonomy_planner.conditions import condition_from_name
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

    scenario = load_push_scenario(DEFAULT_SCENARIO)
    session = scenario.operator.session.resolve()
    out_dir = REPO_ROOT / 'out' / 'bench_graph' if arguments.output is None else \
        arguments.output.parent / f'{arguments.output.stem}_logs'
    out_dir.mkdir(parents=True, exist_ok=True)
    if arguments.fresh_starts:
        return fresh_starts(arguments, scenario, session, out_dir)
    if arguments.execution == 'mpc':
        return mpc_runs(arguments, scenario, session, out_dir)
    rows = []
    for name in arguments.conditions:
        condition = condition_from_name(name).name
        print(f'{condition}: {arguments.runs} replays of {session.name}', flush=True)
        measurements, rtf = run_condition(condition, scenario, session, arguments.runs,
                                          out_dir, arguments.timeout)
        rows.append(summarise(condition, measurements, rtf))
    header = (f'{"condition":<9} {"ok/runs":>7} {"end->traj p50":>13} {"p95":>7} '
              f'{"end->demo p50":>13} {"demo->traj p50":>14} {"solve p50":>9} '
              f'{"plan_push p50":>13} {"IK p50":>6} {"iters":>5} {"sim RTF":>7} {"js Hz":>6}')
    print('\n' + header)
    for row in rows:
        print(f'{row["condition"]:<9} {row["successes"]:>3}/{row["runs"]:<3} '
              f'{row["end_to_trajectory_p50_s"]:>13.3f} {row["end_to_trajectory_p95_s"]:>7.3f} '
              f'{row["end_to_demonstration_p50_s"]:>13.3f} '
              f'{row["demonstration_to_trajectory_p50_s"]:>14.3f} '
              f'{row["solve_time_p50_s"]:>9.3f} {row["plan_push_time_p50_s"]:>13.3f} '
              f'{row["arm_ik_time_p50_s"]:>6.3f} {row["iterations_median"]!s:>5} '
              f'{row["sim_real_time_factor"]:>7.3f} {row["joint_states_rate_hz"]:>6.1f}')
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        'benchmark': 'graph',
        'machine': machine_description(),
        'note': "all processes share this machine; times in s at this process's subscribers",
        'session': str(session.relative_to(REPO_ROOT)),
        'conditions': rows,
    }, indent=2) + '\n')
    print(f'\nwrote {RESULTS.relative_to(REPO_ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
