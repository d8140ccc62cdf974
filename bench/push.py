"""Pushing benchmark: the issue-5 targets on fig4_channel, C5's horizon scan, random scenes,
and fatrop against IPOPT on fig4's C4.

Run from the repository root with env.sh sourced:

    python bench/push.py [--trials 50] [--jobs 2] [--c1-trials 50] [--c5-limit 60]
    python bench/push.py --only solvers      # fatrop / IPOPT on fig4_a C4 alone, minutes

Prints tables and writes bench/results/push.json (and the study's trials, summary and
figures under bench/results/push_study/); ``--only SECTION`` runs one section and writes
bench/results/push_SECTION.json instead. Times are wall-clock on a shared machine:
compare ratios measured in the same run.
"""

import argparse
from dataclasses import replace
import datetime
import json
from pathlib import Path
import statistics
import sys
import time
from types import SimpleNamespace

from machine import machine_description
import numpy as np

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.experiments import push as study
from shared_autonomy_planner.experiments.executors import LocalExecutor
from shared_autonomy_planner.experiments.runner import run_study
from shared_autonomy_planner.heuristics.joystick import (
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.heuristics.scripted_operator import ScriptedOperator
from shared_autonomy_planner.problems.pushing.planner import plan_push, PushPlanner
from shared_autonomy_planner.problems.pushing.scenario import Horizon, load_push_scenario
from shared_autonomy_planner.problems.pushing.settings import PushSettings, TimeLimitSettings

REPO = Path(__file__).resolve().parents[1]
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSIONS = ('fig4_a', 'fig4_b')
FIG4_CONDITIONS = ('C1', 'C2', 'C3', 'C4', 'C4+reg', 'C1+fixed')
C4_REPEATS = 5
SECTIONS = ('fig4', 'solvers', 'c5', 'random')
STRAIGHT = {
    'task': 'pushing', 'name': 'straight',
    'box': {'size': [0.09, 0.09], 'start': [0.40, 0.0, 0.0]},
    'pusher': {'radius': 0.008, 'start': [0.34, 0.0], 'max_speed': 0.1},
    'friction': {'pusher_box': 0.3, 'box_table': 0.35},
    'goal': {'pose': [0.46, 0.0, 0.0]},
    'workspace': {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]},
    'obstacles': [{'center': [0.45, 0.10], 'radius': 0.02}],
    'horizon': {'intervals': 12, 'duration': 3.0},
}


def condition(name):
    preset, switches = study.STUDY_CONDITIONS[name]
    return condition_from_name(preset, **switches)


def fig4_block():
    scenario = load_push_scenario(FIG4)
    rows = []
    planner = PushPlanner()
    for session in SESSIONS:
        demonstration = demonstration_from_joy_samples(
            read_joy_samples(REPO / 'data' / 'sessions' / session), scenario)
        for name in FIG4_CONDITIONS:
            started = time.perf_counter()
            plan = planner.plan(scenario, demonstration, condition(name))
            wall = time.perf_counter() - started
            times = [plan.stats.solve_time_s]
            if name == 'C4':   # the NLP is built now: time repeated solves of it
                times += [planner.plan(scenario, demonstration, condition(name)).stats
                          .solve_time_s for _ in range(C4_REPEATS - 1)]
            rows.append({'session': session, 'condition': name, 'success': plan.success,
                         'failure_reason': plan.failure_reason,
                         'iterations': plan.stats.iterations,
                         'iterations_per_step': list(plan.iterations_per_step),
                         'median_solve_time_s': statistics.median(times),
                         'first_call_wall_time_s': wall})
            print(f'  fig4 {session} {name:9s} ok={plan.success!s:5s} '
                  f'it={plan.stats.iterations:5d} t={statistics.median(times):6.2f} s',
                  flush=True)
    return rows


def solver_block():
    """fig4_a C4 by IPOPT and by fatrop from the same declaration: the median solve time
    of C4_REPEATS solves of each built problem, their ratio, and how far the plans differ."""
    scenario = load_push_scenario(FIG4)
    demonstration = demonstration_from_joy_samples(
        read_joy_samples(REPO / 'data' / 'sessions' / SESSIONS[0]), scenario)
    planner = PushPlanner()
    result = {'session': SESSIONS[0], 'condition': 'C4'}
    plans = {}
    for solver in ('ipopt', 'fatrop'):
        runs = [planner.plan(scenario, demonstration, condition('C4'), solver)
                for _ in range(C4_REPEATS)]
        plans[solver] = runs[0]
        result[solver] = {'success': runs[0].success, 'iterations': runs[0].stats.iterations,
                          'status': runs[0].stats.status, 'cost': runs[0].stats.cost,
                          'median_solve_time_s': statistics.median(
                              run.stats.solve_time_s for run in runs)}
        print(f'  fig4 {SESSIONS[0]} C4 {solver:6s} ok={runs[0].success!s:5s} '
              f'it={runs[0].stats.iterations:4d} '
              f't={result[solver]["median_solve_time_s"]:6.3f} s', flush=True)
    result['fatrop_over_ipopt_time'] = (result['fatrop']['median_solve_time_s']
                                        / result['ipopt']['median_solve_time_s'])
    result['max_box_pose_difference'] = float(np.max(np.abs(
        plans['fatrop'].box_pose - plans['ipopt'].box_pose)))
    print(f'  fatrop/IPOPT time ratio: {result["fatrop_over_ipopt_time"]:.3f}', flush=True)
    return result


def c5_scan(limit_s):
    """C5 (bonmin) and C4 at growing horizons on a straight push and on fig4."""
    settings = PushSettings(time_limits=TimeLimitSettings(c5=limit_s))
    rows = []
    scenes = (('straight', load_push_scenario(STRAIGHT), (3, 4, 5, 6, 8)),
              ('fig4_channel', load_push_scenario(FIG4), (6, 10)))
    for scene_name, scenario, horizons in scenes:
        samples, _ = ScriptedOperator(scenario, seed=1).record()
        demonstration = demonstration_from_joy_samples(samples, scenario)
        for intervals in horizons:
            short = replace(scenario, horizon=Horizon(intervals, scenario.horizon.duration))
            started = time.perf_counter()
            c5 = plan_push(short, None, condition('C5'), settings=settings)
            c5_wall = time.perf_counter() - started
            started = time.perf_counter()
            c4 = plan_push(short, demonstration, condition('C4'), settings=settings)
            c4_wall = time.perf_counter() - started
            finished = c5.stats.converged
            rows.append({'scene': scene_name, 'intervals': intervals, 'c5_finished': finished,
                         'c5_success': c5.success, 'c5_status': c5.stats.status,
                         'c5_wall_time_s': c5_wall, 'c4_success': c4.success,
                         'c4_wall_time_s': c4_wall,
                         'wall_time_ratio_c5_to_c4': c5_wall / c4_wall if finished else None})
            print(f'  C5 {scene_name:12s} K={intervals:2d} finished={finished!s:5s} '
                  f'{c5.stats.status:16s} {c5_wall:7.1f} s | C4 ok={c4.success!s:5s} '
                  f'{c4_wall:5.2f} s', flush=True)
            if not finished:
                break
    return rows


def random_block(trials, jobs, c1_trials, c5_trials, limit_s):
    out = REPO / 'bench' / 'results' / 'push_study'
    names = 'C2,C3,C4,C4+reg,C1+fixed' + (',C5' if c5_trials else '')
    args = SimpleNamespace(trials=trials, seed=0, out=out, jobs=jobs, conditions=names,
                           c5_trials=c5_trials, c5_knots=None, settings=None)
    settings_path = out / 'bench_settings.yaml'
    out.mkdir(parents=True, exist_ok=True)
    settings_path.write_text(f'time_limits: {{c5: {limit_s}}}\n')
    args.settings = settings_path
    _run(args)
    summary = json.loads((out / 'summary.json').read_text())
    if c1_trials:
        c1_out = out / 'c1'
        _run(SimpleNamespace(trials=c1_trials, seed=0, out=c1_out, jobs=jobs,
                             conditions='C1', c5_trials=0, c5_knots=None, settings=None))
        summary.update(json.loads((c1_out / 'summary.json').read_text()))
        from shared_autonomy_planner.plots.push import plot_iterations
        plot_iterations(summary, out / 'iterations.png',
                        title=f'Pushing, {trials} random scenes (C1: first {c1_trials})')
    return summary


def _run(args):
    """The study ``sa-experiment push`` runs with these options, in a fresh directory."""
    for name in ('trials.jsonl', 'plans.jsonl', 'study.json'):
        (Path(args.out) / name).unlink(missing_ok=True)
    args = SimpleNamespace(time_limit=None, **vars(args))
    run_study(study, study.new_manifest(args), Path(args.out), LocalExecutor(args.jobs),
              progress=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--trials', type=int, default=50)
    parser.add_argument('--c1-trials', type=int, default=50)
    parser.add_argument('--c5-trials', type=int, default=3)
    parser.add_argument('--c5-limit', type=float, default=60.0)
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--skip-random', action='store_true')
    parser.add_argument('--skip-fig4', action='store_true')
    parser.add_argument('--only', choices=SECTIONS, default=None,
                        help='run this section alone (written to push_SECTION.json)')
    args = parser.parse_args(argv)
    machine = dict(machine_description(),
                   date_utc=datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds'))

    def wanted(section):
        return args.only == section if args.only else not getattr(args, f'skip_{section}',
                                                                  False)

    fig4, scan, summary, solvers = [], [], None, None
    if wanted('fig4'):
        print('fig4_channel with the shipped sessions:', flush=True)
        fig4 = fig4_block()
    if wanted('solvers'):
        print('fatrop against IPOPT, fig4 C4:', flush=True)
        solvers = solver_block()
    if wanted('c5'):
        print('C5 horizon scan:', flush=True)
        scan = c5_scan(args.c5_limit)
    if wanted('random'):
        print(f'{args.trials} random scenes:', flush=True)
        summary = random_block(args.trials, args.jobs, args.c1_trials, args.c5_trials,
                               args.c5_limit)
    targets = evaluate(fig4, summary)
    print_tables(fig4, scan, summary, targets)
    results = {'machine': machine, 'fig4': fig4, 'solvers': solvers, 'c5_scan': scan,
               'random_summary': summary, 'targets': targets}
    name = f'push_{args.only}.json' if args.only else 'push.json'
    path = REPO / 'bench' / 'results' / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(results, indent=2))
    print(f'wrote {path}')
    return 0


def evaluate(fig4, summary):
    def rows(name):
        return [row for row in fig4 if row['condition'] == name]

    if not fig4:
        return {}
    targets = {
        'fig4_C1_to_C4_checked': all(row['success'] for name in ('C1', 'C2', 'C3', 'C4')
                                     for row in rows(name)),
        'fig4_C2_iterations_le_100': max(row['iterations'] for row in rows('C2')) <= 100,
        'fig4_C4_iterations_le_30': max(row['iterations'] for row in rows('C4')) <= 30,
        'fig4_C4_median_solve_lt_1s': max(row['median_solve_time_s']
                                          for row in rows('C4')) < 1.0,
    }
    if summary:
        targets['random_C4_success_ge_95pct'] = summary['C4']['success_rate'] >= 0.95
    return targets


def print_tables(fig4, scan, summary, targets):
    print('\n| scene | session | condition | checked plan | iterations | solve time (s) |')
    print('|---|---|---|---|---|---|')
    for row in fig4:
        print(f'| fig4_channel | {row["session"]} | {row["condition"]} | {row["success"]} | '
              f'{row["iterations"]} | {row["median_solve_time_s"]:.2f} |')
    print('\n| C5 scene | intervals | bonmin finished | C5 wall (s) | C4 wall (s) | ratio |')
    print('|---|---|---|---|---|---|')
    for row in scan:
        ratio = row['wall_time_ratio_c5_to_c4']
        print(f'| {row["scene"]} | {row["intervals"]} | {row["c5_finished"]} | '
              f'{row["c5_wall_time_s"]:.1f} | {row["c4_wall_time_s"]:.2f} | '
              f'{"-" if ratio is None else f"{ratio:.0f}x"} |')
    if summary:
        print('\n| condition | scenes | success | median iterations | median solve (s) |')
        print('|---|---|---|---|---|')
        for name, entry in summary.items():
            print(f'| {name} | {entry["trials"]} | {100 * entry["success_rate"]:.0f} % | '
                  f'{entry["median_iterations"]:.0f} | {entry["median_solve_time_s"]:.2f} |')
    print('\ntargets:', ', '.join(f'{key}={value}' for key, value in targets.items()))


if __name__ == '__main__':
    sys.exit(main())
