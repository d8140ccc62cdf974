"""``sa-experiment push``: random scenes of the fig4 family, scripted-operator sessions.

Each trial draws a scene (box start, goal, gap between the two L-shaped walls) from the
trial's own seed, records a session with the scripted operator, turns it into a
demonstration through the joystick heuristic model, and plans under every requested
condition. C5 (bonmin) runs at a shorter horizon, with C4 at that same horizon beside it
for the wall-time ratio. Same ``--seed``, same scenes and sessions.
"""

from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
import json
from pathlib import Path
import time

import numpy as np

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
from shared_autonomy_planner.heuristics.scripted_operator import ScriptedOperator
from shared_autonomy_planner.problems.pushing.planner import PushPlanner
from shared_autonomy_planner.problems.pushing.scenario import Horizon, load_push_scenario
from shared_autonomy_planner.problems.pushing.settings import load_push_settings, PushSettings
from shared_autonomy_planner.trajectories import NO_FACE

# study condition name -> (preset, switch overrides); the extra combinations of issue 5
STUDY_CONDITIONS = {
    'C1': ('C1', {}),
    'C2': ('C2', {}),
    'C3': ('C3', {}),
    'C4': ('C4', {}),
    'C4+reg': ('C4', {'regularise': True}),
    'C1+fixed': ('C1', {'modes': 'fixed'}),
    'C5': ('C5', {}),
}
DEFAULT_CONDITIONS = 'C1,C2,C3,C4,C4+reg,C1+fixed,C5'
WALL_RADIUS = 0.01       # m
WALL_SPACING = 0.015     # m
WALL_X = 0.48            # m, mouth of the channel
CHANNEL_END_X = 0.58     # m


def add_arguments(parser) -> None:
    parser.add_argument('--conditions', default=DEFAULT_CONDITIONS,
                        help=f'comma-separated, of {", ".join(STUDY_CONDITIONS)}')
    parser.add_argument('--c5-trials', type=int, default=5,
                        help='run C5 (bonmin, slow) on the first N trials only')
    parser.add_argument('--c5-knots', type=int, default=None,
                        help='horizon of the C5 runs (default: study.c5_knots)')
    parser.add_argument('--settings', type=Path, default=None,
                        help='pushing settings YAML (default: built-in = config/pushing.yaml)')


def random_scene(rng, study, name) -> dict:
    """A scene document of the fig4 family drawn from ``rng``."""
    box_x = rng.uniform(*study.box_start_x)
    box_y = rng.uniform(*study.box_start_y)
    goal_x = rng.uniform(*study.goal_x)
    goal_y = rng.uniform(*study.goal_y)
    gap = rng.uniform(*study.gap_width)
    upper = goal_y + gap / 2.0 + WALL_RADIUS
    lower = goal_y - gap / 2.0 - WALL_RADIUS
    return {
        'task': 'pushing', 'name': name,
        'box': {'size': [0.09, 0.09], 'height': 0.065, 'mass': 1.0,
                'start': [box_x, box_y, 0.0]},
        'pusher': {'radius': 0.008, 'start': [box_x, box_y + 0.07], 'max_speed': 0.1},
        'friction': {'pusher_box': 0.3, 'box_table': 0.35},
        'goal': {'pose': [goal_x, goal_y, 0.0], 'tolerance': {'position': 0.01, 'yaw': 0.1}},
        'workspace': {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]},
        'walls': [
            {'points': [[WALL_X, 0.10], [WALL_X, upper], [CHANNEL_END_X, upper]],
             'radius': WALL_RADIUS, 'spacing': WALL_SPACING},
            {'points': [[WALL_X, -0.21], [WALL_X, lower], [CHANNEL_END_X, lower]],
             'radius': WALL_RADIUS, 'spacing': WALL_SPACING},
        ],
        'horizon': {'intervals': 60, 'duration': 9.0},
    }


def _init_worker(settings):
    global _worker_planner
    _worker_planner = PushPlanner(settings)


def _trial(job):
    return run_trial(job, _worker_planner)


def run_trial(job, planner: PushPlanner | None = None) -> tuple:
    """One scene, every condition; rows for trials.jsonl and the plans for figures.

    ``planner`` (one with the job's settings) keeps the problems it builds for the next
    trials; without one the trial plans with a planner of its own.
    """
    trial, seed, conditions, settings, c5_trials, c5_knots = job
    planner = planner or PushPlanner(settings)
    rng = np.random.default_rng([seed, trial])
    scenario = load_push_scenario(random_scene(rng, settings.study, f'scene{trial:03d}'))
    samples, _ = ScriptedOperator(scenario, seed=int(rng.integers(1 << 31))).record()
    demonstration = demonstration_from_joy_samples(samples, scenario)
    rows, plans = [], {}
    travel = float(np.linalg.norm(np.subtract(scenario.goal.pose[:2],
                                              scenario.box.start[:2])))
    for name in conditions:
        runs = [(name, scenario)]
        if name == 'C5':
            if trial >= c5_trials:
                continue
            short = replace(scenario, horizon=Horizon(c5_knots, scenario.horizon.duration))
            runs = [('C5', short), (f'C4@{c5_knots}', short)]
        for run_name, run_scenario in runs:
            preset, switches = STUDY_CONDITIONS['C4' if run_name.startswith('C4@')
                                                else run_name]
            condition = condition_from_name(preset, **switches)
            started = time.perf_counter()
            plan = planner.plan(run_scenario, demonstration, condition)
            wall = time.perf_counter() - started
            rows.append({
                'trial': trial, 'seed': seed, 'condition': run_name,
                'intervals': run_scenario.horizon.intervals, 'success': plan.success,
                'converged': plan.stats.converged, 'failure_reason': plan.failure_reason,
                'solver_status': plan.stats.status, 'iterations': plan.stats.iterations,
                'solve_time_s': plan.stats.solve_time_s, 'wall_time_s': wall,
                'cost': plan.stats.cost, 'travel_m': travel,
                'gap_m': _gap(scenario), 'faces': _face_sequence(plan.trajectory.face),
                'demo_faces': _face_sequence(demonstration.resampled(61).face),
                'goal_position_error': plan.check.value('goal_position_error'),
            })
            plans[run_name] = plan
    return scenario, rows, plans


def _gap(scenario):
    walls = [c.center[1] for c in scenario.obstacles if c.center[0] > WALL_X + 0.03]
    return float(max(walls) - min(walls) - 2 * WALL_RADIUS) if walls else float('nan')


def _face_sequence(faces):
    sequence = []
    for face in faces:
        if face != NO_FACE and (not sequence or sequence[-1] != int(face)):
            sequence.append(int(face))
    return sequence


def summarise(rows) -> dict:
    """Per condition: success rate, iteration and time statistics, a line fit of
    iterations against the box's travel, and (C5) the wall-time ratio to C4."""
    summary = {}
    names = list(dict.fromkeys(row['condition'] for row in rows))
    for name in names:
        selected = [row for row in rows if row['condition'] == name]
        iterations = np.array([row['iterations'] for row in selected], dtype=float)
        times = np.array([row['solve_time_s'] for row in selected])
        travel = np.array([row['travel_m'] for row in selected])
        fit = {'m': None, 'c': None, 'rho': None}
        if len(selected) >= 2 and np.ptp(travel) > 0:
            slope, intercept = np.polyfit(travel, iterations, 1)
            residual = iterations - (slope * travel + intercept)
            fit = {'m': float(slope), 'c': float(intercept), 'rho': float(residual @ residual)}
        summary[name] = {
            'trials': len(selected),
            'success_rate': float(np.mean([row['success'] for row in selected])),
            'converged_rate': float(np.mean([row['converged'] for row in selected])),
            'median_iterations': float(np.median(iterations)),
            'q25_iterations': float(np.percentile(iterations, 25)),
            'q75_iterations': float(np.percentile(iterations, 75)),
            'median_solve_time_s': float(np.median(times)),
            'max_solve_time_s': float(np.max(times)),
            'fit_iterations_vs_travel_m': fit,
        }
    c4_short = next((name for name in names if name.startswith('C4@')), None)
    if 'C5' in summary and c4_short:
        by_trial = {row['trial']: row for row in rows if row['condition'] == c4_short}
        ratios = [row['wall_time_s'] / by_trial[row['trial']]['wall_time_s']
                  for row in rows if row['condition'] == 'C5' and row['converged']
                  and row['trial'] in by_trial]
        summary['C5']['finished'] = len(ratios)
        summary['C5']['median_wall_time_ratio_to_c4'] = (float(np.median(ratios))
                                                         if ratios else None)
    return summary


def run(args) -> int:
    settings = load_push_settings(args.settings) if args.settings else PushSettings()
    conditions = [name.strip() for name in args.conditions.split(',') if name.strip()]
    unknown = [name for name in conditions if name not in STUDY_CONDITIONS]
    if unknown:
        raise InputError(f'unknown study conditions {unknown}; known: '
                         f'{", ".join(STUDY_CONDITIONS)}')
    c5_knots = args.c5_knots or settings.study.c5_knots
    if c5_knots < 2:
        raise InputError(f'--c5-knots must be at least 2, got {c5_knots}')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(trial, args.seed, conditions, settings, args.c5_trials, c5_knots)
            for trial in range(args.trials)]
    from tqdm import tqdm

    rows, figure_scenes = [], []
    with (out / 'trials.jsonl').open('w') as trials_file:
        results = _results(jobs, args.jobs)
        for scenario, trial_rows, plans in tqdm(results, total=len(jobs), desc='push trials',
                                                unit='scene'):
            for row in trial_rows:
                trials_file.write(json.dumps(row) + '\n')
            trials_file.flush()
            rows.extend(trial_rows)
            if len(figure_scenes) < 6:
                name = 'C4' if 'C4' in plans else next(iter(plans), None)
                if name is not None:
                    figure_scenes.append((scenario, name, plans[name]))
    summary = summarise(rows)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    from shared_autonomy_planner.plots.push import plot_iterations, plot_study_trajectories
    if figure_scenes:
        plot_study_trajectories(figure_scenes, out / 'trajectories.png')
    plot_iterations(summary, out / 'iterations.png',
                    title=f'Pushing, {args.trials} random scenes (seed {args.seed})')
    return 0


def _results(jobs, workers):
    if not jobs:
        return
    settings = jobs[0][3]
    if workers <= 1:
        planner = PushPlanner(settings)
        yield from (run_trial(job, planner) for job in jobs)
        return
    with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker,
                             initargs=(settings,)) as executor:
        yield from executor.map(_trial, jobs)
