"""``sa-experiment nav``: the navigation-through-clutter study of the paper's Fig. 3.

Writes ``OUT/trials.jsonl`` (one row per trial and condition), ``OUT/worlds.jsonl`` (each
trial's scenario with the synthetic operator's clicks and the RRT* path),
``OUT/summary.json`` and ``OUT/fig3_iterations.png``.
"""

import json
import multiprocessing
from pathlib import Path
import time

from tqdm import tqdm

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.navigation.planner import NavigationPlanner
from shared_autonomy_planner.problems.navigation.settings import (
    load_navigation_settings,
    navigation_settings_to_mapping,
    NavigationSettings,
    paper_settings,
    SOLVERS,
)
from shared_autonomy_planner.problems.navigation.study import CONDITIONS, run_trial, summarise

_worker_planner = None   # one planner per worker process, so each shape is built once there


def add_arguments(parser):
    parser.add_argument('--settings', '--config', dest='settings', type=Path, default=None,
                        help='navigation settings YAML (sections as config/navigation.yaml)')
    parser.add_argument('--paper-settings', action='store_true',
                        help='the paper-like choices (config/navigation_paper.yaml)')
    parser.add_argument('--solver', choices=SOLVERS, default=None,
                        help='NLP solver (default: the config default)')
    parser.add_argument('--conditions', default=','.join(CONDITIONS),
                        help='comma-separated conditions among C1, C2, C3')
    parser.add_argument('--no-plot', action='store_true', help='skip the figure')


def study_config(args):
    """The configuration an invocation asks for."""
    base = paper_settings() if args.paper_settings else NavigationSettings()
    if args.settings is not None:
        return load_navigation_settings(args.settings, base)
    return base


def parse_conditions(text):
    names = [name.strip().upper() for name in text.split(',') if name.strip()]
    if not names:
        raise InputError('--conditions: give at least one of C1, C2, C3')
    for name in names:
        condition = condition_from_name(name)
        if name not in CONDITIONS:
            raise InputError(f'--conditions: navigation runs C1, C2, C3, not {condition.name}')
    return tuple(names)


def _init_worker(config):
    global _worker_planner
    _worker_planner = NavigationPlanner(config)


def _trial(job):
    seed, trial, conditions, solver = job
    return run_trial(_worker_planner, seed, trial, conditions, solver)


def run_study(config, seed, trials, conditions, solver=None, jobs=1, progress=True):
    """Rows and world records of ``trials`` trials, in trial order."""
    work = [(seed, trial, conditions, solver) for trial in range(trials)]
    bar = tqdm(total=trials, desc=f'nav seed {seed}', unit='trial', disable=not progress)
    results = []
    if jobs == 1:
        _init_worker(config)
        for job in work:
            results.append(_trial(job))
            bar.update()
    else:
        context = multiprocessing.get_context('spawn')
        with context.Pool(jobs, initializer=_init_worker, initargs=(config,)) as pool:
            for result in pool.imap(_trial, work):
                results.append(result)
                bar.update()
    bar.close()
    rows = [row for trial_rows, _ in results for row in trial_rows]
    records = [record for _, record in results]
    return rows, records


def write_jsonl(path, items):
    with open(path, 'w') as stream:
        for item in items:
            stream.write(json.dumps(item) + '\n')


def run(args):
    config = study_config(args)
    conditions = parse_conditions(args.conditions)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    rows, records = run_study(config, args.seed, args.trials, conditions, args.solver,
                              args.jobs)
    wall_time = time.perf_counter() - started
    summary = {
        'study': 'nav', 'seed': args.seed, 'trials': args.trials, 'jobs': args.jobs,
        'solver': args.solver or config.solver.default_solver,
        'paper_settings': bool(args.paper_settings), 'wall_time_s': wall_time,
        'conditions': summarise(rows), 'settings': navigation_settings_to_mapping(config),
    }
    write_jsonl(out / 'trials.jsonl', rows)
    write_jsonl(out / 'worlds.jsonl', records)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    if not args.no_plot:
        from shared_autonomy_planner.plots.nav import plot_iterations_figure
        plot_iterations_figure(rows, summary['conditions'], out / 'fig3_iterations.png')
    return 0
