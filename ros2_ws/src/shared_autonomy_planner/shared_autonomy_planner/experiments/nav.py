"""``sa-experiment nav``: the navigation-through-clutter study of the paper's Fig. 3.

Writes ``OUT/trials.jsonl`` (one row per trial and condition), ``OUT/worlds.jsonl`` (each
trial's scenario with the synthetic operator's clicks and the RRT* path),
``OUT/summary.json`` and ``OUT/fig3_iterations.png``. Each solve (trial x condition) is one
unit of work of experiments.runner.
"""

import functools
import json
from pathlib import Path
import time

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.experiments.executors import Call, LocalExecutor
from shared_autonomy_planner.experiments.runner import read_jsonl, record_unfinished, sorted_rows
from shared_autonomy_planner.problems.navigation.planner import NavigationPlanner
from shared_autonomy_planner.problems.navigation.scenario import scenario_to_mapping
from shared_autonomy_planner.problems.navigation.settings import (
    load_navigation_settings,
    navigation_settings_from_mapping,
    navigation_settings_to_mapping,
    NavigationSettings,
    paper_settings,
    SOLVERS,
)
from shared_autonomy_planner.problems.navigation.study import CONDITIONS, operator_rng, summarise
from shared_autonomy_planner.problems.navigation.synthetic_operator import synthetic_clicks
from shared_autonomy_planner.problems.navigation.worlds import make_world

# options that a resumed study takes from its study.json
RECORDED_OPTIONS = ('settings', 'paper_settings', 'solver', 'conditions')


def add_arguments(parser) -> None:
    """Add the navigation study's options to parser."""
    parser.add_argument('--settings', '--config', dest='settings', type=Path, default=None,
                        help='navigation settings YAML (sections as config/navigation.yaml)')
    parser.add_argument('--paper-settings', action='store_true',
                        help='the paper-like choices (config/navigation_paper.yaml)')
    parser.add_argument('--solver', choices=SOLVERS, default=None,
                        help='NLP solver (default: the settings default)')
    parser.add_argument('--conditions', default=None,
                        help='comma-separated conditions among C1, C2, C3 (default all)')
    parser.add_argument('--no-plot', action='store_true', help='skip the figure')


def study_config(args) -> NavigationSettings:
    """The configuration an invocation asks for."""
    base = paper_settings() if args.paper_settings else NavigationSettings()
    if args.settings is not None:
        return load_navigation_settings(args.settings, base)
    return base


def parse_conditions(text) -> tuple[str, ...]:
    """The condition names of --conditions text; InputError for others."""
    names = [name.strip().upper() for name in text.split(',') if name.strip()]
    if not names:
        raise InputError('--conditions: give at least one of C1, C2, C3')
    for name in names:
        condition = condition_from_name(name)
        if name not in CONDITIONS:
            raise InputError(f'--conditions: navigation runs C1, C2, C3, not {condition.name}')
    return tuple(names)


@functools.lru_cache(maxsize=4)
def _planner(config):
    return NavigationPlanner(config)


@functools.lru_cache(maxsize=8)
def _world(seed, trial, config):
    """World, clicked scenario and world record of one trial (cached per process)."""
    world = make_world(seed, trial, config.world)
    clicks = synthetic_clicks(world.rrt_path, world.scenario.lower, world.scenario.upper,
                              config.operator, operator_rng(seed, trial))
    scenario = world.scenario.with_waypoints(clicks)
    record = {'trial': trial, 'seed': seed, 'attempt': world.attempt,
              'scenario': scenario_to_mapping(scenario), 'rrt_path': world.rrt_path.tolist()}
    return scenario, record


def solve(job) -> dict:
    """One solve of the study, in a solve process: its row and its trial's world record."""
    config = job['settings']
    scenario, record = _world(job['seed'], job['trial'], config)
    started = time.perf_counter()
    plan = _planner(config).plan(scenario, condition_from_name(job['condition']),
                                 job['solver'])
    row = _row(job, scenario.obstacle_count)
    row.update({
        'solver': plan.stats.solver, 'success': plan.success,
        'converged': plan.stats.converged, 'verified': plan.check.passed,
        'failure_reason': plan.failure_reason, 'solver_status': plan.stats.status,
        'iterations': plan.stats.iterations, 'solve_time_s': plan.stats.solve_time_s,
        'wall_time_s': time.perf_counter() - started, 'cost': plan.stats.cost,
        'effort': plan.effort, 'obstacles_in_nlp': plan.obstacles_in_nlp,
        'corridor_refined': plan.corridor_refined, 'retried_cold': plan.retried_cold,
        'min_segment_clearance': _finite_or_none(plan.check.min_segment_clearance),
    })
    return {'row': row, 'world': record}


def _finite_or_none(value):
    return float(value) if value is not None and value == value and abs(value) != float('inf') \
        else None


def _row(job, obstacles):
    return {'trial': job['trial'], 'seed': job['seed'], 'condition': job['condition'],
            'solver': job['solver'] or job['settings'].solver.default_solver,
            'obstacles': obstacles, 'time_limit_s': job['time_limit_s'], 'success': False,
            'converged': False, 'verified': False, 'failure_reason': None,
            'solver_status': None, 'iterations': -1, 'solve_time_s': None,
            'wall_time_s': None, 'cost': None, 'effort': None, 'obstacles_in_nlp': None,
            'corridor_refined': None, 'retried_cold': None, 'min_segment_clearance': None}


def manifest_config(manifest) -> NavigationSettings:
    """The NavigationSettings a manifest records."""
    return navigation_settings_from_mapping(manifest['settings'], where='study.json settings')


def _jobs(manifest, config):
    for trial in range(manifest['trials']):
        for name in manifest['conditions']:
            limit = manifest['time_limit_s']
            if limit is None:
                limit = config.time_limits.for_condition(condition_from_name(name))
            yield {'seed': manifest['seed'], 'trial': trial, 'condition': name,
                   'solver': manifest['solver'], 'settings': config,
                   'time_limit_s': float(limit)}


def calls(manifest) -> list[tuple[tuple[int, str], Call]]:
    """Every solve of the study, in study order: ``[((trial, condition), Call)]``."""
    config = manifest_config(manifest)
    return [((job['trial'], job['condition']),
             Call(__name__, 'solve', job, job['time_limit_s']))
            for job in _jobs(manifest, config)]


def record(manifest, key, outcome) -> tuple[dict, dict]:
    """The row (and world record) of a finished, stopped or failed solve."""
    if outcome.ok:
        return outcome.result['row'], {'worlds.jsonl': outcome.result['world']}
    config = manifest_config(manifest)
    job = next(job for job in _jobs(manifest, config)
               if (job['trial'], job['condition']) == key)
    scenario, world = _world(job['seed'], job['trial'], config)
    row = _row(job, scenario.obstacle_count)
    record_unfinished(row, outcome)
    return row, {'worlds.jsonl': world}


def write_outputs(directory, manifest, rows) -> None:
    """worlds.jsonl (one per trial, in order), summary.json and the figure."""
    directory = Path(directory)
    worlds = {}
    for item in read_jsonl(directory / 'worlds.jsonl'):
        worlds.setdefault(item['trial'], item)
    write_jsonl(directory / 'worlds.jsonl', [worlds[trial] for trial in sorted(worlds)])
    config = manifest_config(manifest)
    summary = {
        'study': 'nav', 'seed': manifest['seed'], 'trials': manifest['trials'],
        'solves': len(rows), 'solver': manifest['solver'] or config.solver.default_solver,
        'paper_settings': manifest['paper_settings'],
        'conditions': summarise(rows), 'settings': navigation_settings_to_mapping(config),
    }
    (directory / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    if rows and manifest.get('plot', True):
        from shared_autonomy_planner.plots.nav import plot_iterations_figure
        plot_iterations_figure(rows, summary['conditions'], directory / 'fig3_iterations.png')


def new_manifest(args) -> dict:
    """What ``sa-experiment nav`` with ``args`` is asked to run."""
    config = study_config(args)
    conditions = parse_conditions(args.conditions or ','.join(CONDITIONS))
    return {'study': 'nav', 'seed': args.seed, 'trials': args.trials,
            'conditions': list(conditions), 'solver': args.solver,
            'paper_settings': bool(args.paper_settings), 'plot': not args.no_plot,
            'time_limit_s': args.time_limit, 'settings': navigation_settings_to_mapping(config)}


def write_jsonl(path, items) -> None:
    """Write items to path, one JSON object per line."""
    with open(path, 'w') as stream:
        for item in items:
            stream.write(json.dumps(item) + '\n')


def run_study(config, seed, trials, conditions, solver=None, jobs=1, progress=True,
              time_limit_s=None) -> tuple[list[dict], list[dict]]:
    """Rows and world records of ``trials`` trials, in study order (no files written)."""
    from tqdm import tqdm

    manifest = {'study': 'nav', 'seed': seed, 'trials': trials,
                'conditions': list(conditions), 'solver': solver,
                'time_limit_s': time_limit_s, 'settings': navigation_settings_to_mapping(config)}
    planned = calls(manifest)
    executor = LocalExecutor(jobs)
    rows, worlds = [], {}
    try:
        with tqdm(total=len(planned), desc=f'nav seed {seed}', unit='solve',
                  disable=not progress) as bar:
            for index, outcome in executor.run([call for _, call in planned]):
                row, extras = record(manifest, planned[index][0], outcome)
                rows.append(row)
                worlds.setdefault(row['trial'], extras['worlds.jsonl'])
                bar.update()
    finally:
        executor.close()
    return (sorted_rows(rows, [key for key, _ in planned]),
            [worlds[trial] for trial in sorted(worlds)])
