"""Speed of the plan check and of the pushing model's step: this tree against a baseline.

The baseline is the package source of a git revision (default 8db8eac, the last commit
before the float fast paths of physics.py), exported to a temporary directory. Each round
runs one worker process per side, in alternating order (A/B, then B/A), each pinned to
one core with single-threaded BLAS, and each measures:

- ``check_plan`` on the frozen fig4_channel C4 plan (tests/data/push_reference.json), the
  same arrays on both sides: median seconds per call;
- ``push_step`` steps per second with the pusher pushing the box (sticking, on the +y
  face, as bench/sim.py's core step without the FK) and with the pusher free;
- ``plan_push`` for C4 on fig4_channel with session fig4_a: median wall time of repeated
  calls after a first one (which builds the CasADi problem), and the IPOPT share of it.

The machine is shared and noisy: the ratios of medians measured in the same run are the
figures to quote. Prints a table and writes bench/results/check_speed.json.

    python bench/check_speed.py [--baseline 8db8eac] [--rounds 4]
"""

import argparse
import io
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time

from machine import machine_description

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / 'bench' / 'results' / 'check_speed.json'
REFERENCE = REPO / 'tests' / 'data' / 'push_reference.json'
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO / 'data' / 'sessions' / 'fig4_a'
PACKAGES = ('shared_autonomy_planner', 'pusher_sim')
MEASURES = (   # key, label, unit, larger is better
    ('check_plan_s', 'check_plan, fig4 C4 plan (median)', 'ms', False),
    ('push_step_contact_per_s', 'push_step pushing (sticking)', 'steps/s', True),
    ('push_step_free_per_s', 'push_step free', 'steps/s', True),
    ('plan_push_s', 'plan_push C4 fig4_a (median)', 'ms', False),
    ('plan_push_ipopt_s', '  of which IPOPT', 'ms', False),
)


def export_baseline(revision, directory):
    """The packages' sources at ``revision`` under ``directory``; returns the src path."""
    paths = [f'ros2_ws/src/{package}' for package in PACKAGES]
    archive = subprocess.run(['git', '-C', str(REPO), 'archive', '--format=tar', revision,
                              *paths], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(directory, filter='data')
    return Path(directory) / 'ros2_ws' / 'src'


def run_worker(source, arguments):
    """One worker process on the packages under ``source``: its measures as a dict."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1', OMP_NUM_THREADS='1')
    env['PYTHONPATH'] = os.pathsep.join([str(source / package) for package in PACKAGES]
                                        + [env.get('PYTHONPATH', '')])
    command = [sys.executable, __file__, '--worker', '--check-calls',
               str(arguments.check_calls), '--steps', str(arguments.steps),
               '--plan-calls', str(arguments.plan_calls)]
    result = subprocess.run(command, check=True, capture_output=True, text=True, env=env)
    measured = json.loads(result.stdout)
    expected = source / 'shared_autonomy_planner' / 'shared_autonomy_planner'
    if Path(measured['imported_from']).resolve() != expected.resolve():
        raise RuntimeError(f'worker imported {measured["imported_from"]}, not {expected}')
    return measured


def worker(arguments):
    """Measure the packages on sys.path (set by run_worker); print them as JSON."""
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    from types import SimpleNamespace

    import numpy as np

    import shared_autonomy_planner
    from shared_autonomy_planner.conditions import condition_from_name
    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.problems.pushing.check import check_plan
    from shared_autonomy_planner.problems.pushing.physics import push_step, PushParams
    try:   # a planner keeps its built problem; trees before it had a module cache
        from shared_autonomy_planner.problems.pushing.planner import PushPlanner
        plan_push = PushPlanner().plan
    except ImportError:
        from shared_autonomy_planner.problems.pushing.planner import plan_push
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
    from shared_autonomy_planner.problems.pushing.settings import CheckSettings

    scenario = load_push_scenario(FIG4)
    params = PushParams.from_scenario(scenario)
    frozen = next(case for case in json.loads(REFERENCE.read_text())['check_plan']
                  if case['name'] == 'c4')
    arrays = frozen['plan']
    try:
        from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory
    except ImportError:   # a baseline from before PushTrajectory: check_plan read loose arrays
        plan = SimpleNamespace(**{key: np.array(value) for key, value in arrays.items()})
    else:
        face = np.array(arrays['face'])
        plan = PushTrajectory.from_intervals(
            times=np.linspace(0.0, scenario.horizon.duration, len(face) + 1),
            pusher_xy=arrays['pusher_xy'], box_pose=arrays['box_pose'],
            pusher_velocity=arrays['pusher_velocity'], face=face,
            mode=np.where(face == NO_FACE, ContactMode.NONE, ContactMode.STICK),
            forces=arrays['forces'])
    check_plan(scenario, params, plan, CheckSettings())
    check_times = []
    for _ in range(arguments.check_calls):
        begin = time.perf_counter()
        report = check_plan(scenario, params, plan, CheckSettings())
        check_times.append(time.perf_counter() - begin)

    def steps_per_second(pusher_offset):
        box = np.array(scenario.box.start, dtype=float)
        pusher = box[:2] + pusher_offset
        velocity = np.array([0.0, -0.05])
        contacts = 0
        begin = time.perf_counter()
        for _ in range(arguments.steps):
            result = push_step(box, pusher, velocity, 0.002, params)
            box, pusher = result.box_pose, result.pusher_xy
            contacts += result.in_contact
        return arguments.steps / (time.perf_counter() - begin), contacts / arguments.steps

    touching = np.array([0.0, params.half_size[1] + params.pusher_radius])   # on the +y face
    contact_rate, contact_share = steps_per_second(touching)
    free_rate, free_share = steps_per_second(touching + [0.0, 0.5])

    demonstration = demonstration_from_joy_samples(read_joy_samples(SESSION), scenario)
    condition = condition_from_name('C4')
    plan_push(scenario, demonstration, condition)   # builds the problem
    plan_times, ipopt_times = [], []
    for _ in range(arguments.plan_calls):
        begin = time.perf_counter()
        planned = plan_push(scenario, demonstration, condition)
        plan_times.append(time.perf_counter() - begin)
        ipopt_times.append(planned.stats.solve_time_s)
    json.dump({
        'imported_from': str(Path(shared_autonomy_planner.__file__).parent),
        'check_plan_s': statistics.median(check_times), 'check_passed': report.passed,
        'push_step_contact_per_s': contact_rate, 'contact_share': contact_share,
        'push_step_free_per_s': free_rate, 'free_contact_share': free_share,
        'plan_push_s': statistics.median(plan_times),
        'plan_push_ipopt_s': statistics.median(ipopt_times), 'plan_success': planned.success,
    }, sys.stdout)
    return 0


def shown(value, unit):
    return f'{1e3 * value:,.2f} ms' if unit == 'ms' else f'{value:,.0f} {unit}'


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--baseline', default='8db8eac', help='git revision to compare with')
    parser.add_argument('--rounds', type=int, default=4, help='A/B rounds (one worker each)')
    parser.add_argument('--check-calls', type=int, default=20, help='check_plan calls')
    parser.add_argument('--steps', type=int, default=20000, help='push_step steps per mode')
    parser.add_argument('--plan-calls', type=int, default=5, help='timed plan_push calls')
    parser.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    arguments = parser.parse_args()
    if arguments.worker:
        return worker(arguments)
    sides = {'this tree': REPO / 'ros2_ws' / 'src'}
    rounds = {name: [] for name in ('baseline', 'this tree')}
    with tempfile.TemporaryDirectory() as directory:
        sides['baseline'] = export_baseline(arguments.baseline, directory)
        for index in range(arguments.rounds):
            order = ('baseline', 'this tree') if index % 2 == 0 else ('this tree', 'baseline')
            for name in order:
                rounds[name].append(run_worker(sides[name], arguments))
                print(f'round {index + 1}/{arguments.rounds}: {name} done', file=sys.stderr)
    medians = {name: {key: statistics.median(r[key] for r in runs) for key, *_ in MEASURES}
               for name, runs in rounds.items()}
    rows = []
    for key, label, _, larger_better in MEASURES:
        before, after = medians['baseline'][key], medians['this tree'][key]
        speedup = after / before if larger_better else before / after
        per_round = [(a[key] / b[key] if larger_better else b[key] / a[key])
                     for a, b in zip(rounds['this tree'], rounds['baseline'], strict=True)]
        rows.append({'measure': key, 'what': label.strip(), 'baseline': before,
                     'this_tree': after, 'speedup': speedup,
                     'speedup_per_round': per_round})
    results = {
        'machine': machine_description(), 'baseline_revision': arguments.baseline,
        'pinned_to_one_core': hasattr(os, 'sched_setaffinity'), 'rounds': arguments.rounds,
        'check_calls': arguments.check_calls, 'steps': arguments.steps,
        'plan_calls': arguments.plan_calls, 'measures': rows,
        'runs': rounds,
    }
    width = max(len(label) for _, label, *_ in MEASURES)
    print(f'{"measure".ljust(width)}  {"baseline":>16}  {"this tree":>16}  speed-up '
          '(per round)')
    for (_, label, unit, _), row in zip(MEASURES, rows, strict=True):
        spread = ', '.join(f'{ratio:.2f}' for ratio in row['speedup_per_round'])
        print(f'{label.ljust(width)}  {shown(row["baseline"], unit):>16}  '
              f'{shown(row["this_tree"], unit):>16}  {row["speedup"]:.2f}x ({spread})')
    print(f'baseline {arguments.baseline}; machine: {results["machine"]["cpu"]}, one core per '
          f'worker, {arguments.rounds} alternating rounds')
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + '\n')
    print(f'wrote {RESULTS.relative_to(REPO)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
