"""Study throughput against the number of Dask workers: solves per second of one study.

Runs the same seeded navigation study (``sa-experiment nav``'s solves, every condition)
on a LocalCluster of 1, 2 and 4 single-threaded worker processes, and on the local
executor with as many solve processes, and reports solves per second over the whole
study (start-up of the workers' solve processes and the first build of each problem
shape included: that is what a user waits for). Every run's rows are compared with the
first one's, timing fields aside. Prints a table; writes bench/results/study_scaling.json.

    python bench/study_scaling.py [--trials 8] [--workers 1,2,4] [--seed 0]
"""

import argparse
import json
from pathlib import Path
import sys
import tempfile
import time

from machine import machine_description

from shared_autonomy_planner.experiments import nav
from shared_autonomy_planner.experiments.executors import DaskExecutor, LocalExecutor
from shared_autonomy_planner.experiments.runner import read_jsonl, row_key, run_study

RESULTS = Path(__file__).resolve().parent / 'results' / 'study_scaling.json'
TIMING = ('solve_time_s', 'wall_time_s')


def one_run(executor_name, workers, manifest):
    with tempfile.TemporaryDirectory(prefix='study_scaling_') as directory:
        started = time.perf_counter()
        executor = DaskExecutor(None, workers) if executor_name == 'dask' \
            else LocalExecutor(workers)
        ready = time.perf_counter() - started
        code, _ = run_study(nav, manifest, Path(directory), executor, progress=False)
        wall = time.perf_counter() - started
        rows = read_jsonl(Path(directory) / 'trials.jsonl')
    if code != 0:
        raise RuntimeError(f'{executor_name} x{workers}: the study did not finish')
    solve_times = sorted(row['solve_time_s'] for row in rows)
    return {
        'executor': executor_name, 'workers': workers, 'solves': len(rows),
        'wall_time_s': wall, 'cluster_start_s': ready,
        'solves_per_s': len(rows) / wall,
        'median_solve_time_s': solve_times[len(solve_times) // 2],
        'successes': sum(row['success'] for row in rows),
    }, {row_key(row): {k: v for k, v in row.items() if k not in TIMING} for row in rows}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--trials', type=int, default=8)
    parser.add_argument('--workers', default='1,2,4')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--executors', default='dask,local')
    args = parser.parse_args(argv)
    counts = [int(text) for text in args.workers.split(',')]
    manifest = {'study': 'nav', 'seed': args.seed, 'trials': args.trials,
                'conditions': ['C1', 'C2', 'C3'], 'solver': None, 'paper_settings': False,
                'plot': False, 'time_limit_s': None,
                'settings': nav.navigation_settings_to_mapping(nav.NavigationSettings())}
    runs, first_rows, identical = [], None, True
    machine = machine_description()
    print(f'{args.trials} trials x 3 conditions, seed {args.seed}; {machine["cpu"]}, '
          f'{machine["cores_visible"]} cores visible, load {machine["load_average_1min"]}')
    print(f'{"executor":>8} {"workers":>7} {"solves":>6} {"wall s":>8} {"solves/s":>9} '
          f'{"median solve s":>15} {"ok":>4}')
    for executor_name in args.executors.split(','):
        for workers in counts:
            run, rows = one_run(executor_name, workers, manifest)
            if first_rows is None:
                first_rows = rows
            run['rows_identical_to_first_run'] = rows == first_rows
            run['fields_differing_from_first_run'] = sorted(
                f'trial {key[0]} {key[1]}: {name}' for key in rows
                for name in rows[key] if rows[key][name] != first_rows.get(key, {}).get(name))
            identical &= run['rows_identical_to_first_run']
            runs.append(run)
            print(f'{executor_name:>8} {workers:7d} {run["solves"]:6d} '
                  f'{run["wall_time_s"]:8.1f} {run["solves_per_s"]:9.3f} '
                  f'{run["median_solve_time_s"]:15.3f} {run["successes"]:4d}', flush=True)
    result = {'date': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime()),
              'machine': machine, 'study': {k: manifest[k] for k in ('seed', 'trials',
                                                                     'conditions')},
              'runs': runs, 'rows_identical': identical}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + '\n')
    print(f'rows identical across runs: {identical}; written {RESULTS}')
    return 0 if identical else 1


if __name__ == '__main__':
    sys.exit(main())
