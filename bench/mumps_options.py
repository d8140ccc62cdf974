"""IPOPT's MUMPS options of the pushing planner against IPOPT's defaults, case by case.

The pushing NLP's IPOPT runs with ``solver.mumps_permuting_scaling`` and
``solver.mumps_scaling`` (settings.py; decision 0037). This script plans every pushing
case twice in one process pinned to one core with single-threaded BLAS, once with IPOPT's
defaults (7 and 77) and once with the settings' values, alternating which goes first case
by case: fig4_a and fig4_b under C1, C2, C3, C4, C4+reg and C1+fixed (bench/push.py's
fig4 conditions), and every keyboard session (data/sessions/human_*: the other scenes)
through the C4 repair ladder as bench/repair.py runs it. Each case is planned once
beforehand (the problems built, as the node's start-up does), then ``--calls`` times per
side; it reports per case the iterations, success, the largest difference of the two
plans' pusher paths and the median CPU seconds of a plan on each side.

    python bench/mumps_options.py [--calls 3] [--skip-c1] [--only fig4_a:C4 ...]

Prints a table and writes bench/results/mumps_options.json (``--output`` elsewhere).
The machine is shared: the CPU ratio of the two sides, measured in the same run, is the
figure to quote.
"""

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('OMP_NUM_THREADS', '1')

import argparse  # noqa: E402
from dataclasses import replace  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from machine import machine_description  # noqa: E402
import numpy as np  # noqa: E402
from sessions import scenario_of  # noqa: E402

from shared_autonomy_planner.conditions import condition_from_name  # noqa: E402
from shared_autonomy_planner.experiments import push as study  # noqa: E402
from shared_autonomy_planner.heuristics.joystick import (  # noqa: E402
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing.cli import (  # noqa: E402
    load_operator_demonstration,
)
from shared_autonomy_planner.problems.pushing.planner import PushPlanner  # noqa: E402
from shared_autonomy_planner.problems.pushing.repair import plan_with_repair  # noqa: E402
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402
from shared_autonomy_planner.problems.pushing.settings import PushSettings  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / 'bench' / 'results' / 'mumps_options.json'
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
FIG4_SESSIONS = ('fig4_a', 'fig4_b')
FIG4_CONDITIONS = ('C1', 'C2', 'C3', 'C4', 'C4+reg', 'C1+fixed')
IPOPT_DEFAULTS = {'mumps_permuting_scaling': 7, 'mumps_scaling': 77}


def sides() -> dict:
    """The two settings compared: IPOPT's MUMPS defaults and the planner's settings."""
    chosen = PushSettings()
    default = replace(chosen, solver=replace(chosen.solver, **IPOPT_DEFAULTS))
    return {'ipopt_defaults': default, 'settings': chosen}


def cases(skip_c1: bool, only) -> list:
    """(name, scenario, demonstration, condition or None for the repair ladder)."""
    found = []
    scenario = load_push_scenario(FIG4)
    for session in FIG4_SESSIONS:
        demonstration = demonstration_from_joy_samples(
            read_joy_samples(REPO / 'data' / 'sessions' / session), scenario)
        for name in FIG4_CONDITIONS:
            if skip_c1 and name == 'C1':
                continue
            preset, switches = study.STUDY_CONDITIONS[name]
            found.append((f'{session}:{name}', scenario, demonstration,
                          condition_from_name(preset, **switches)))
    for path in sorted((REPO / 'data' / 'sessions').glob('human_*')):
        keyboard = load_push_scenario(scenario_of(path.name))
        found.append((f'{path.name}:repair', keyboard,
                      load_operator_demonstration(keyboard, path), None))
    if not only:
        return found
    named = {case[0]: case for case in found}
    unknown = [name for name in only if name not in named]
    if unknown:
        raise SystemExit(f'mumps_options: unknown case {unknown[0]!r}')
    return [named[name] for name in only]


def plan_once(planner, scenario, demonstration, condition):
    """One plan of a case: (plan, CPU s of this process, attempts' iterations)."""
    started = time.process_time()
    if condition is None:
        result = plan_with_repair(scenario, demonstration, planner=planner)
        plan = result.plan
        iterations = result.total_iterations
    else:
        plan = planner.plan(scenario, demonstration, condition)
        iterations = int(plan.stats.iterations)
    return plan, time.process_time() - started, iterations


def run_case(index, case, planners, calls) -> dict:
    """Both sides of one case, alternating their order by ``index``; the JSON row."""
    name, scenario, demonstration, condition = case
    order = list(planners) if index % 2 == 0 else list(reversed(planners))
    plans, cpu, iterations = {}, {side: [] for side in planners}, {}
    for side in order:   # the warm-up plan builds the problems
        plan_once(planners[side], scenario, demonstration, condition)
    for _ in range(calls):
        for side in order:
            plan, seconds, count = plan_once(planners[side], scenario, demonstration,
                                             condition)
            plans[side], iterations[side] = plan, count
            cpu[side].append(seconds)
    first, second = (plans[side] for side in planners)
    if first.trajectory.pusher_xy.shape == second.trajectory.pusher_xy.shape:
        difference = float(np.max(np.abs(first.trajectory.pusher_xy
                                          - second.trajectory.pusher_xy)))
    else:
        difference = float('inf')
    return {'case': name, 'first': order[0],
            **{side: {'iterations': iterations[side], 'success': bool(plans[side].success),
                      'cpu_s_median': round(statistics.median(cpu[side]), 4)}
               for side in planners},
            'pusher_path_difference_m': difference}


def main() -> int:
    """Run the comparison, print the table and write the results file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--calls', type=int, default=3)
    parser.add_argument('--skip-c1', action='store_true', help='leave out C1 (slow)')
    parser.add_argument('--only', nargs='*', default=None,
                        help='case names in the order to run them, e.g. fig4_a:C4')
    parser.add_argument('--output', type=Path, default=RESULTS)
    options = parser.parse_args()
    if options.calls < 1:
        print('--calls must be at least 1', file=sys.stderr)
        return 2
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    started = datetime.datetime.now(datetime.UTC)
    load_before = os.getloadavg()
    planners = {side: PushPlanner(settings) for side, settings in sides().items()}
    rows = []
    print(f'{"case":24} {"iter def":>8} {"iter set":>8} {"ok":>5} {"diff mm":>9} '
          f'{"cpu def":>8} {"cpu set":>8} {"ratio":>6}')
    for index, case in enumerate(cases(options.skip_c1, options.only)):
        row = run_case(index, case, planners, options.calls)
        rows.append(row)
        default, chosen = row['ipopt_defaults'], row['settings']
        ok = f'{"y" if default["success"] else "n"}/{"y" if chosen["success"] else "n"}'
        print(f'{row["case"]:24} {default["iterations"]:8d} {chosen["iterations"]:8d} '
              f'{ok:>5} {1e3 * row["pusher_path_difference_m"]:9.4f} '
              f'{default["cpu_s_median"]:8.3f} {chosen["cpu_s_median"]:8.3f} '
              f'{chosen["cpu_s_median"] / default["cpu_s_median"]:6.2f}', flush=True)
        write(options.output, started, load_before, options.calls, rows)
    summary = write(options.output, started, load_before, options.calls, rows)
    print(json.dumps(summary, indent=1))
    print(f'wrote {options.output}')
    return 0


def write(output, started, load_before, calls, rows) -> dict:
    """Write the results file with the rows so far (a long run keeps what it finished);
    the summary."""
    total = {side: sum(row[side]['cpu_s_median'] for row in rows)
             for side in ('ipopt_defaults', 'settings')}
    summary = {
        'cases': len(rows),
        'same_iterations': sum(row['ipopt_defaults']['iterations']
                               == row['settings']['iterations'] for row in rows),
        'fewer_iterations': sum(row['settings']['iterations']
                                < row['ipopt_defaults']['iterations'] for row in rows),
        'same_success': sum(row['ipopt_defaults']['success'] == row['settings']['success']
                            for row in rows),
        'largest_pusher_path_difference_m': max(row['pusher_path_difference_m']
                                                for row in rows),
        'cpu_s_sum': {side: round(value, 3) for side, value in total.items()},
        'cpu_ratio_settings_over_defaults': round(total['settings']
                                                  / total['ipopt_defaults'], 3),
    }
    document = {
        'benchmark': 'mumps_options', 'machine': machine_description(),
        'started_utc': started.isoformat(timespec='seconds'),
        'load_average_before': [round(value, 2) for value in load_before],
        'load_average_now': [round(value, 2) for value in os.getloadavg()],
        'calls': calls, 'ipopt_defaults': IPOPT_DEFAULTS,
        'settings': {key: getattr(PushSettings().solver, key) for key in IPOPT_DEFAULTS},
        'summary': summary, 'rows': rows}
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(document, indent=1) + '\n')
    return summary


if __name__ == '__main__':
    sys.exit(main())
