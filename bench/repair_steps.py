"""Where the repair ladder's iterations go: every step on every demonstration.

Run with the overlay sourced (``source env.sh``): ``python bench/repair_steps.py``.
Demonstrations are the study's (``sa-experiment push --operator-levels``): trials of
``--seed`` cycling through ``--families``, demonstrated by the noisier operator at each
of ``--levels`` (heuristics/noisy_operator.py). On each it plans, without stopping at
the first success, C4 as demonstrated, the pre-solve clean-up (problems/pushing/repair.py
``cleaned_pattern``: modes kept, and stick/slide free), every ladder step, and C2; it
records per step whether the plan was checked and its IPOPT iterations. That is what an
order of the ladder costs on these demonstrations (iterations until the first checked
plan), so the ladder's order can be chosen from it; the ladder itself is measured by
bench/repair.py and the study.

Prints a table (per step: checked plans, median iterations, median iterations when it
fails) and writes bench/results/repair_steps.json.
"""

import argparse
import json
from pathlib import Path
import sys
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
RESULTS = REPO_ROOT / 'bench' / 'results' / 'repair_steps.json'

from machine import machine_description  # noqa: E402
import numpy as np  # noqa: E402

from shared_autonomy_planner.conditions import condition_from_name  # noqa: E402
from shared_autonomy_planner.experiments.push import _scene, FAMILY_NAMES  # noqa: E402
from shared_autonomy_planner.problems.pushing.planner import PushPlanner  # noqa: E402
from shared_autonomy_planner.problems.pushing.repair import (  # noqa: E402
    _ladder,
    cleaned_pattern,
    contacts_of,
    RepairSettings,
)
from shared_autonomy_planner.problems.pushing.settings import PushSettings  # noqa: E402


def steps_of(scenario, demonstration, settings):
    """(label, pattern, free_slip, condition) of every step tried on a demonstration."""
    base = PushPlanner(settings).human_reference(scenario, demonstration).pattern
    runs = contacts_of(base)
    c4, c2 = condition_from_name('C4'), condition_from_name('C2')
    steps = [('as demonstrated', None, False, c4)]
    cleaned = cleaned_pattern(base, RepairSettings())
    if cleaned is not None:
        steps.append(('cleaned, modes kept', cleaned[0], False, c4))
        steps.append(('cleaned, stick/slide free', cleaned[1], True, c4))
    seen = set()
    for step, changed, pattern in _ladder(scenario, demonstration, base, runs,
                                          scenario.horizon.intervals, RepairSettings(),
                                          settings):
        if pattern in seen:
            continue
        seen.add(pattern)
        label = step if step != 'contacts shifted' else 'contacts shifted: ' + \
            changed.split(':')[0].removeprefix('contacts ')
        steps.append((label, pattern, True, c4))
    steps.append(('C2 from the demonstration', None, False, c2))
    return steps


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seed', type=int, default=100)
    parser.add_argument('--trials', type=int, default=4)
    parser.add_argument('--levels', default='2,3')
    parser.add_argument('--families', default='fig4,open,wall,longbox')
    parser.add_argument('--out', type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    families = tuple(args.families.split(','))
    assert all(name in FAMILY_NAMES for name in families), families
    levels = [float(level) for level in args.levels.split(',')]
    settings = PushSettings()
    planner = PushPlanner(settings)
    started = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())
    demos = []
    for level in levels:
        for trial in range(args.trials):
            scenario, demonstration, mistakes = _scene(args.seed, trial, settings.study,
                                                       level, families)
            entry = {'trial': trial, 'level': level, 'family': families[trial % len(families)],
                     'mistakes': mistakes, 'steps': []}
            for label, pattern, free_slip, condition in steps_of(scenario, demonstration,
                                                                 settings):
                plan = planner.plan(scenario, demonstration, condition, pattern=pattern,
                                    free_slip=free_slip, time_limit_s=120.0)
                entry['steps'].append({'step': label, 'success': plan.success,
                                       'iterations': plan.stats.iterations,
                                       'failure_reason': plan.failure_reason,
                                       'solve_time_s': plan.stats.solve_time_s})
                print(f'L{level:g} trial {trial} {entry["family"]:8s} {label:40s} '
                      f'{"checked" if plan.success else "failed ":8s} '
                      f'{plan.stats.iterations:5d}', file=sys.stderr, flush=True)
            demos.append(entry)
            write(args, started, levels, families, demos)   # a stopped run keeps its rows
    write(args, started, levels, families, demos)
    return 0


def write(args, started, levels, families, demos):
    """Print the per-step table of ``demos`` and write the JSON."""
    labels = list(dict.fromkeys(step['step'] for demo in demos for step in demo['steps']))
    table = []
    for label in labels:
        rows = [step for demo in demos for step in demo['steps'] if step['step'] == label]
        failed = [row['iterations'] for row in rows if not row['success']]
        table.append({'step': label, 'tried': len(rows),
                      'checked': sum(row['success'] for row in rows),
                      'median_iterations': float(np.median([r['iterations'] for r in rows])),
                      'median_iterations_failed': float(np.median(failed)) if failed
                      else None})
    print(f'{"step":40s} {"checked":>9s} {"median it":>10s} {"median it failed":>17s}')
    for row in table:
        failed = '-' if row['median_iterations_failed'] is None else \
            f'{row["median_iterations_failed"]:.0f}'
        print(f'{row["step"]:40s} {row["checked"]:>4d}/{row["tried"]:<4d} '
              f'{row["median_iterations"]:>10.0f} {failed:>17s}')
    args.out.write_text(json.dumps({
        'benchmark': 'repair_steps', 'date': started, 'machine': machine_description(),
        'seed': args.seed, 'trials': args.trials, 'levels': levels,
        'families': list(families), 'steps': table, 'demonstrations': demos},
        indent=2) + '\n')
    print(f'wrote {args.out}')


if __name__ == '__main__':
    sys.exit(main())
