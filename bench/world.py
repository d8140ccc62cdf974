"""Open-loop robustness: the fig4 plans executed in worlds that differ from the planner's.

For each session (fig4_a, fig4_b) and condition (C4, C2) the plan is solved once on the
nominal fig4_channel scenario, turned into the arm trajectory the planner node would
publish, and executed open loop in the ROS-free simulation loop
(``pusher_sim.execution.execute_arm_motion``) in every world of the grid
(``pusher_sim.world_grid.robustness_worlds``), under both physics (``model``: the planner's
own quasi-static model, ``mujoco``: MuJoCo's contact dynamics). Success: the true box ends
within the scenario's tolerance. A few runs go through the node graph as well
(``scripts/demo.py --world FILE --physics P``), to show the loop and the graph agree.

Run from the repository root with env.sh sourced:

    python bench/world.py [--jobs 2] [--graph-runs 2] [--physics model mujoco]

Prints a table per physics and writes bench/results/world.json.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import datetime
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from machine import machine_description
import yaml

from pusher_sim.execution import (
    arm_motion_of_plan,
    cell_kinematics,
    execute_arm_motion,
)
from pusher_sim.world import world_document
from pusher_sim.world_grid import PHYSICS_BACKENDS, robustness_worlds
from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.heuristics.joystick import (
    demonstration_from_joy_samples,
    read_joy_session,
)
from shared_autonomy_planner.problems.pushing.planner import plan_push
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / 'bench' / 'results' / 'world.json'
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
ROBOT_CONFIG = REPO / 'config' / 'robot.yaml'
DEMO = REPO / 'scripts' / 'demo.py'
SESSIONS = ('fig4_a', 'fig4_b')
CONDITIONS = ('C4', 'C2')
# (condition, world, physics) of the node-graph runs; session fig4_a (the scenario's own)
GRAPH_RUNS = (('C4', 'nominal', 'mujoco'), ('C4', 'friction_x0.5', 'model'),
              ('C4', 'kicks', 'mujoco'), ('C2', 'nominal', 'model'))

_worker = {}


def _init_worker():
    _worker['scenario'] = load_push_scenario(FIG4)
    _worker['kinematics'] = cell_kinematics(ROBOT_CONFIG)


def _execute(task):
    """One (plan, world, physics) run in a worker: the result's summary."""
    plan_key, motion, world_name, world, physics = task
    started = time.perf_counter()
    result = execute_arm_motion(_worker['kinematics'], _worker['scenario'], motion,
                                world=world, physics=physics)
    row = {'plan': plan_key, 'world': world_name, **result.summary(),
           'wall_time_s': round(time.perf_counter() - started, 2)}
    return row


def make_plans(scenario, kinematics, sessions, conditions):
    """Per 'session condition': the plan's figures and its arm motion."""
    plans = {}
    for session in sessions:
        demonstration = demonstration_from_joy_samples(
            read_joy_session(REPO / 'data' / 'sessions' / session), scenario)
        for name in conditions:
            plan = plan_push(scenario, demonstration, condition_from_name(name))
            key = f'{session} {name}'
            motion = arm_motion_of_plan(kinematics, plan) if plan.success else None
            plans[key] = {'success': plan.success, 'iterations': plan.stats.iterations,
                          'failure_reason': plan.failure_reason, 'motion': motion,
                          'arm_duration_s': float(motion.times[-1]) if motion else None}
            print(f'  plan {key}: ok={plan.success} it={plan.stats.iterations}', flush=True)
    return plans


def graph_run(condition, world_name, world, physics, timeout_s):
    """scripts/demo.py with the world as a file: its summary.json plus the exit code."""
    with tempfile.TemporaryDirectory(prefix='bench_world_') as directory:
        directory = Path(directory)
        world_file = directory / f'{world_name}.yaml'
        world_file.write_text(yaml.safe_dump(world_document(world)))
        started = time.monotonic()
        result = subprocess.run(
            [sys.executable, str(DEMO), '--condition', condition, '--world', str(world_file),
             '--physics', physics, '--out', str(directory / 'out'), '--timeout',
             str(timeout_s)], cwd=REPO, capture_output=True, text=True,
            timeout=10 * timeout_s)
        summary_path = directory / 'out' / 'summary.json'
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return {'plan': f'fig4_a {condition}', 'world': world_name, 'physics': physics,
            'exit_code': result.returncode, 'reached': summary.get('reached_goal'),
            'position_error_m': summary.get('box_position_error_m'),
            'yaw_error_rad': summary.get('box_yaw_error_rad'),
            'failure': summary.get('failure', result.stderr.strip()[-300:]),
            'wall_time_s': round(time.monotonic() - started, 1)}


def cell(row):
    if row is None:
        return 'no plan'
    return (f'{1000 * row["position_error_m"]:5.1f} mm {math.degrees(row["yaw_error_rad"]):+6.1f}'
            f' deg {"ok" if row["reached"] else "--"}')


def print_tables(rows, plans, worlds, physics_list):
    keys = list(plans)
    by = {(row['plan'], row['world'], row['physics']): row for row in rows}
    for physics in physics_list:
        print(f'\nopen loop, physics {physics}: final box error to goal (ok: within tolerance)')
        header = f'  {"world":16s} ' + ' '.join(f'{key:>26s}' for key in keys)
        print(header)
        for item in worlds:
            print(f'  {item.name:16s} ' + ' '.join(
                f'{cell(by.get((key, item.name, physics))):>26s}' for key in keys))
        reached = sum(1 for row in rows if row['physics'] == physics and row['reached'])
        total = sum(1 for row in rows if row['physics'] == physics)
        print(f'  reached {reached}/{total}')


def markdown_tables(document) -> str:
    """The open-loop grid of a world.json document as Markdown, one table per physics."""
    runs = document['runs']
    plans = list(document['plans'])
    by = {(row['plan'], row['world'], row['physics']): row for row in runs}
    lines = []
    for physics in document['success']:
        lines += [f'Physics `{physics}`: final box error to goal, position and yaw '
                  '(ok: within tolerance)', '',
                  '| world | ' + ' | '.join(plans) + ' |',
                  '|---|' + '---|' * len(plans)]
        for world in document['worlds']:
            cells = [' '.join(cell(by.get((key, world['name'], physics))).split())
                     .replace('--', 'missed') for key in plans]
            lines.append(f'| {world["description"]} | ' + ' | '.join(cells) + ' |')
        total = {key: sum(1 for row in runs if row['physics'] == physics
                          and row['plan'] == key) for key in plans}
        lines.append('| **reached** | ' + ' | '.join(
            f'{document["success"][physics][key]}/{total[key]}' for key in plans) + ' |')
        lines.append('')
    return '\n'.join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--jobs', type=int, default=1, help='worker processes for the grid')
    parser.add_argument('--physics', nargs='+', default=list(PHYSICS_BACKENDS),
                        choices=PHYSICS_BACKENDS)
    parser.add_argument('--worlds', nargs='+', default=None, help='grid worlds by name')
    parser.add_argument('--sessions', nargs='+', default=list(SESSIONS))
    parser.add_argument('--conditions', nargs='+', default=list(CONDITIONS))
    parser.add_argument('--graph-runs', type=int, default=len(GRAPH_RUNS),
                        help=f'how many of the node-graph runs to do (0..{len(GRAPH_RUNS)})')
    parser.add_argument('--graph-timeout', type=float, default=300.0)
    parser.add_argument('--out', type=Path, default=RESULTS)
    parser.add_argument('--markdown', type=Path, default=None,
                        help='print the tables of an existing world.json as Markdown, '
                             'run nothing')
    arguments = parser.parse_args(argv)
    if arguments.markdown is not None:
        print(markdown_tables(json.loads(arguments.markdown.read_text())))
        return 0
    started = datetime.datetime.now(datetime.UTC)
    machine = machine_description()
    scenario = load_push_scenario(FIG4)
    kinematics = cell_kinematics(ROBOT_CONFIG)
    worlds = robustness_worlds(scenario)
    if arguments.worlds:
        unknown = set(arguments.worlds) - {item.name for item in worlds}
        if unknown:
            parser.error(f'unknown worlds: {", ".join(sorted(unknown))}')
        worlds = tuple(item for item in worlds if item.name in arguments.worlds)
    print('planning on the nominal scenario', flush=True)
    plans = make_plans(scenario, kinematics, arguments.sessions, arguments.conditions)
    tasks = [(key, plan['motion'], item.name, item.world, physics)
             for key, plan in plans.items() if plan['motion'] is not None
             for item in worlds for physics in arguments.physics]
    print(f'executing {len(tasks)} runs open loop ({arguments.jobs} job(s))', flush=True)
    rows = []
    if arguments.jobs > 1:
        with ProcessPoolExecutor(arguments.jobs, initializer=_init_worker) as pool:
            for row in pool.map(_execute, tasks):
                rows.append(row)
                print(f'  {row["plan"]} {row["world"]:16s} {row["physics"]:6s} {cell(row)}',
                      flush=True)
    else:
        _worker.update(scenario=scenario, kinematics=kinematics)
        for task in tasks:
            row = _execute(task)
            rows.append(row)
            print(f'  {row["plan"]} {row["world"]:16s} {row["physics"]:6s} {cell(row)}',
                  flush=True)
    by_name = {item.name: item.world for item in robustness_worlds(scenario)}
    graph = []
    for condition, world_name, physics in GRAPH_RUNS[:max(0, arguments.graph_runs)]:
        print(f'node graph: {condition} {world_name} {physics}', flush=True)
        run = graph_run(condition, world_name, by_name[world_name], physics,
                        arguments.graph_timeout)
        graph.append(run)
        print(f'  exit {run["exit_code"]}, reached {run["reached"]}, '
              f'{run["position_error_m"]} m', flush=True)
    print_tables(rows, plans, worlds, arguments.physics)
    if graph:
        print('\nnode graph (scripts/demo.py --world FILE --physics P), session fig4_a')
        loop = {(row['plan'], row['world'], row['physics']): row for row in rows}
        for run in graph:
            twin = loop.get((run['plan'], run['world'], run['physics']))
            error = run['position_error_m']
            print(f'  {run["plan"]} {run["world"]:16s} {run["physics"]:6s} exit '
                  f'{run["exit_code"]}: '
                  f'{"%.1f mm" % (1000 * error) if error is not None else run["failure"]}'
                  f'  (loop: {cell(twin) if twin else "-"})')
    document = {
        'benchmark': 'world', 'started_utc': started.isoformat(timespec='seconds'),
        'date_utc': datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds'),
        'finished_utc': datetime.datetime.now(datetime.UTC).isoformat(
            timespec='seconds'),
        'machine': dict(machine, load_average_1min_end=round(os.getloadavg()[0], 2)),
        'scenario': str(FIG4.relative_to(REPO)),
        'tolerance': {'position_m': scenario.goal.position_tolerance,
                      'yaw_rad': scenario.goal.yaw_tolerance},
        'plans': {key: {name: value for name, value in plan.items() if name != 'motion'}
                  for key, plan in plans.items()},
        'worlds': [{'name': item.name, 'description': item.description,
                    'world_file': world_document(item.world)} for item in worlds],
        'runs': rows,
        'success': {physics: {key: sum(1 for row in rows if row['physics'] == physics
                                       and row['plan'] == key and row['reached'])
                              for key in plans} for physics in arguments.physics},
        'graph_runs': graph,
    }
    arguments.out.parent.mkdir(parents=True, exist_ok=True)
    arguments.out.write_text(json.dumps(document, indent=2) + '\n')
    print(f'\nwrote {arguments.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
