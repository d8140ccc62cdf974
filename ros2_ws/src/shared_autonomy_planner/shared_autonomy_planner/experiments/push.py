"""``sa-experiment push``: random scenes of the fig4 family, scripted-operator sessions.

Each trial draws a scene (box start, goal, gap between the two L-shaped walls) from the
trial's own seed, records a session with the scripted operator, turns it into a
demonstration through the joystick heuristic model, and plans under every requested
condition, one solve at a time (experiments.runner). C5 (bonmin) runs at a shorter
horizon, with C4 at that same horizon beside it for the wall-time ratio. Same
``--seed``, same scenes and sessions.

The operator-skill axis (``--operator-levels``): every trial is demonstrated again by
the noisier operator (heuristics/noisy_operator.py) at each level (0: the scripted
operator), with the same operator seed, and planned under every condition; the study
condition ``C4+repair`` is C4 with the repair ladder (problems/pushing/repair.py).
``--families`` cycles the trials through scene families (experiments/scene_families.py).
A condition of a level is named ``NAME/L<level>`` in the rows and the summary.
"""

from dataclasses import asdict, replace
import functools
import json
from pathlib import Path
import time
from types import SimpleNamespace

import numpy as np

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.experiments.executors import Call
from shared_autonomy_planner.experiments.runner import read_jsonl, record_unfinished, row_key
from shared_autonomy_planner.experiments.scene_families import FAMILIES
from shared_autonomy_planner.heuristics.joystick import demonstration_from_joy_samples
from shared_autonomy_planner.heuristics.noisy_operator import MAX_LEVEL, operator_for
from shared_autonomy_planner.problems.pushing.planner import PushPlanner
from shared_autonomy_planner.problems.pushing.repair import plan_with_repair
from shared_autonomy_planner.problems.pushing.scenario import Horizon, load_push_scenario
from shared_autonomy_planner.problems.pushing.settings import (
    load_push_settings,
    PushSettings,
)
from shared_autonomy_planner.settings_io import settings_from_mapping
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
    'C4+repair': ('C4', {}),     # C4, then the repair ladder when it fails
}
REPAIRED = 'C4+repair'
# human-seeded: seconds to a minute a solve; C1, C1+fixed, C5 take minutes up to their limits
DEFAULT_CONDITIONS = 'C2,C3,C4'
SKILL_CONDITIONS = 'C2,C3,C4,C4+repair'   # the default with --operator-levels
FAMILY_NAMES = ('fig4', *FAMILIES)
FIGURE_SCENES = 6        # trials drawn in trajectories.png
WALL_RADIUS = 0.01       # m
WALL_SPACING = 0.015     # m
WALL_X = 0.48            # m, mouth of the channel
CHANNEL_END_X = 0.58     # m


def add_arguments(parser) -> None:
    """Add the pushing study's options to parser."""
    parser.add_argument('--conditions', default=None,
                        help=f'comma-separated, of {", ".join(STUDY_CONDITIONS)} (default '
                        f'{DEFAULT_CONDITIONS}: 3 scenes take minutes; C1, C1+fixed and C5 '
                        'take minutes per solve, up to their time limits)')
    parser.add_argument('--c5-trials', type=int, default=None,
                        help='run C5 (bonmin, slow) on the first N trials only (default 5)')
    parser.add_argument('--c5-knots', type=int, default=None,
                        help='horizon of the C5 runs (default: study.c5_knots)')
    parser.add_argument('--settings', type=Path, default=None,
                        help='pushing settings YAML (default: built-in = config/pushing.yaml)')
    parser.add_argument('--operator-levels', default=None, metavar='L,L,...',
                        help='operator-skill axis: demonstrate every scene with the noisier '
                        f'operator at these levels (0 to {MAX_LEVEL}; 0 is the scripted '
                        'operator, higher levels make more slips, brushes, early contacts, '
                        'late releases, wrong first faces and short stops) and plan each '
                        f'under every condition (default conditions then {SKILL_CONDITIONS};'
                        ' C4+repair is C4 with the repair ladder); rows are NAME/L<level>')
    parser.add_argument('--families', default=None, metavar='F,F,...',
                        help=f'scene families the trials cycle through, of '
                        f'{", ".join(FAMILY_NAMES)} (default fig4)')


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


def family_of(trial, families=('fig4',)) -> str:
    """The scene family of ``trial``: the families in turn."""
    return families[trial % len(families)]


def _document(rng, trial, study, families):
    name = f'scene{trial:03d}'
    family = family_of(trial, families)
    return random_scene(rng, study, name) if family == 'fig4' else FAMILIES[family](rng, name)


@functools.lru_cache(maxsize=8)
def _scene(seed, trial, study, level=0.0, families=('fig4',)):
    """Scenario, demonstration and the operator's mistakes of one trial at operator
    ``level`` (0: the scripted operator); cached per process."""
    rng = np.random.default_rng([seed, trial])
    scenario = load_push_scenario(_document(rng, trial, study, families))
    operator = operator_for(scenario, level, seed=int(rng.integers(1 << 31)))
    samples, _ = operator.record()
    mistakes = [kind for _, kind in getattr(operator, 'mistakes', [])]
    return scenario, demonstration_from_joy_samples(samples, scenario), mistakes


def _scene_only(seed, trial, study, families=('fig4',)):
    """The scenario of one trial without its session (what a row needs when it has no plan)."""
    rng = np.random.default_rng([seed, trial])
    return load_push_scenario(_document(rng, trial, study, families))


def split_name(name) -> tuple[str, float]:
    """``(condition, operator level)`` of a run name: ``C4+repair/L2`` -> ('C4+repair', 2.0);
    a name without a level is the scripted operator's (level 0)."""
    base, _, level = name.partition('/L')
    return base, float(level) if level else 0.0


def _preset(name):
    """Preset and switch overrides of the study condition ``name``."""
    name = split_name(name)[0]
    return STUDY_CONDITIONS['C4' if name.startswith('C4@') else name]


def _run_of(name, scenario, c5_knots):
    """Condition and scenario of the study condition ``name`` (``C4@K``: C4 at K knots)."""
    preset, switches = _preset(name)
    if name == 'C5' or name.startswith('C4@'):
        scenario = replace(scenario, horizon=Horizon(c5_knots, scenario.horizon.duration))
    return condition_from_name(preset, **switches), scenario


def solve(job) -> dict:
    """One solve of the study, in a solve process: its row and (figure scenes) its plan."""
    settings = job['settings']
    base, level = split_name(job['condition'])
    families = tuple(job.get('families', ('fig4',)))
    scenario, demonstration, mistakes = _scene(job['seed'], job['trial'], settings.study,
                                               level, families)
    condition, run_scenario = _run_of(job['condition'], scenario, job['c5_knots'])
    started = time.perf_counter()
    repair = {}
    if base == REPAIRED:
        repaired = plan_with_repair(run_scenario, demonstration, condition=condition,
                                    planner=_planner(settings),
                                    time_limit_s=job['time_limit_s'])
        plan = repaired.plan
        kept = next((attempt for attempt in repaired.attempts if attempt.success), None)
        repair = {'repair_step': None if kept is None else kept.step,
                  'repair_attempts': [{'step': a.step, 'success': a.success,
                                       'iterations': a.iterations,
                                       'solve_time_s': a.solve_time_s}
                                      for a in repaired.attempts],
                  'kept_iterations': plan.stats.iterations}
    else:
        plan = _planner(settings).plan(run_scenario, demonstration, condition,
                                       time_limit_s=job['time_limit_s'])
    wall = time.perf_counter() - started
    row = _row(job, scenario, run_scenario.horizon.intervals)
    row.update({
        'success': plan.success, 'converged': plan.stats.converged,
        'failure_reason': plan.failure_reason, 'solver_status': plan.stats.status,
        'iterations': plan.stats.iterations, 'solve_time_s': plan.stats.solve_time_s,
        'wall_time_s': wall, 'cost': plan.stats.cost,
        'faces': _face_sequence(plan.trajectory.face),
        'demo_faces': _face_sequence(demonstration.resampled(61).face),
        'goal_position_error': plan.check.value('goal_position_error'),
    })
    if 'operator_levels' in job:
        row.update({'operator_level': level, 'operator_mistakes': mistakes})
    if base == REPAIRED:
        # the ladder's cost is every attempt: iterations and solve time summed
        row.update(repair)
        row['iterations'] = repaired.total_iterations
        row['solve_time_s'] = repaired.total_solve_time_s
    drawn = None
    if job['figure']:
        drawn = {'trial': job['trial'], 'condition': job['condition'],
                 'success': plan.success, 'iterations': plan.stats.iterations,
                 'box_pose': plan.trajectory.box_pose.tolist(),
                 'pusher_xy': plan.trajectory.pusher_xy.tolist(),
                 'mode': plan.trajectory.mode.tolist(), 'face': plan.trajectory.face.tolist()}
    return {'row': row, 'plan': drawn}


@functools.lru_cache(maxsize=2)
def _planner(settings):
    """The solve process's planner for ``settings``: it keeps the problems it builds for
    the process's next solves."""
    return PushPlanner(settings)


def _row(job, scenario, intervals):
    """The fields of a row that do not depend on the solve."""
    travel = float(np.linalg.norm(np.subtract(scenario.goal.pose[:2],
                                              scenario.box.start[:2])))
    row = {'trial': job['trial'], 'seed': job['seed'], 'condition': job['condition'],
           'intervals': intervals, 'time_limit_s': job['time_limit_s'], 'success': False,
           'converged': False, 'failure_reason': None, 'solver_status': None,
           'iterations': -1, 'solve_time_s': None, 'wall_time_s': None, 'cost': None,
           'travel_m': travel, 'gap_m': _gap(scenario), 'faces': [], 'demo_faces': None,
           'goal_position_error': None}
    if 'families' in job:
        row['family'] = family_of(job['trial'], tuple(job['families']))
    if 'operator_levels' in job:
        row.update({'operator_level': split_name(job['condition'])[1],
                    'operator_mistakes': None})
    if split_name(job['condition'])[0] == REPAIRED:
        row.update({'repair_step': None, 'repair_attempts': [], 'kept_iterations': -1})
    return row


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
        # a solve stopped at its limit has no iteration count (-1)
        counted = [row for row in selected if row['iterations'] >= 0] or \
            [{**row, 'iterations': 0} for row in selected]
        iterations = np.array([row['iterations'] for row in counted], dtype=float)
        times = np.array([row['solve_time_s'] for row in selected])
        travel = np.array([row['travel_m'] for row in counted])
        fit = {'m': None, 'c': None, 'rho': None}
        if len(counted) >= 2 and np.ptp(travel) > 0:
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
            'time_limited': sum(row.get('failure_reason') == 'time_limit' for row in selected),
        }
        base, level = split_name(name)
        if any('operator_level' in row for row in selected):
            summary[name].update({'condition': base, 'operator_level': level})
        if base == REPAIRED:
            steps = {}
            for row in selected:
                step = row.get('repair_step') or 'none (no plan)'
                steps[step] = steps.get(step, 0) + 1
            summary[name]['repair_steps'] = steps
            kept = [row['kept_iterations'] for row in selected
                    if row.get('kept_iterations', -1) >= 0]
            summary[name]['median_kept_iterations'] = float(np.median(kept)) if kept \
                else None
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


def study_settings(manifest) -> PushSettings:
    """The PushSettings a manifest records."""
    return settings_from_mapping(manifest['settings'], PushSettings(), 'study.json settings')


def figure_condition(conditions) -> str:
    """The condition whose plans are drawn: C4 when it runs, else the first."""
    return 'C4' if 'C4' in conditions else conditions[0]


def run_names(manifest) -> list[str]:
    """The study's conditions as run names: ``NAME/L<level>`` per operator level when the
    study has the operator axis, level by level, else the conditions themselves."""
    levels = manifest.get('operator_levels')
    if not levels:
        return list(manifest['conditions'])
    return [f'{name}/L{level:g}' for level in levels for name in manifest['conditions']]


def calls(manifest) -> list[tuple[tuple[int, str], Call]]:
    """Every solve of the study, in study order: ``[((trial, condition), Call)]``."""
    settings = study_settings(manifest)
    conditions = run_names(manifest)
    drawn = figure_condition(conditions)
    axis = {key: manifest[key] for key in ('families', 'operator_levels')
            if manifest.get(key)}
    work = []
    for trial in range(manifest['trials']):
        for name in conditions:
            names = [name]
            if name == 'C5':
                if trial >= manifest['c5_trials']:
                    continue
                names = ['C5', f'C4@{manifest["c5_knots"]}']
            for run_name in names:
                preset, switches = _preset(run_name)
                condition = condition_from_name(preset, **switches)
                limit = manifest['time_limit_s']
                if limit is None:
                    limit = settings.time_limits.for_condition(condition)
                job = {'seed': manifest['seed'], 'trial': trial, 'condition': run_name,
                       'c5_knots': manifest['c5_knots'], 'settings': settings,
                       'time_limit_s': float(limit),
                       'figure': trial < FIGURE_SCENES and run_name == drawn, **axis}
                work.append(((trial, run_name), Call(__name__, 'solve', job, float(limit))))
    return work


def record(manifest, key, outcome) -> tuple[dict, dict]:
    """The row (and side records) of a finished, stopped or failed solve."""
    if outcome.ok:
        result = outcome.result
        return result['row'], ({'plans.jsonl': result['plan']} if result['plan'] else {})
    trial, name = key
    settings = study_settings(manifest)
    families = tuple(manifest.get('families') or ('fig4',))
    scenario = _scene_only(manifest['seed'], trial, settings.study, families)
    intervals = manifest['c5_knots'] if name == 'C5' or name.startswith('C4@') \
        else scenario.horizon.intervals
    limit = next(call.time_limit_s for k, call in calls(manifest) if k == key)
    axis = {key_: manifest[key_] for key_ in ('families', 'operator_levels')
            if manifest.get(key_)}
    row = _row({'trial': trial, 'seed': manifest['seed'], 'condition': name,
                'time_limit_s': limit, **axis}, scenario, intervals)
    record_unfinished(row, outcome)
    return row, {}


def write_outputs(directory, manifest, rows) -> None:
    """summary.json, trajectories.png and iterations.png from the rows there are."""
    directory = Path(directory)
    summary = summarise(rows)
    (directory / 'summary.json').write_text(json.dumps(summary, indent=2))
    if not rows:
        return
    from shared_autonomy_planner.plots.push import plot_iterations, plot_study_trajectories
    settings = study_settings(manifest)
    drawn = {}
    for item in read_jsonl(directory / 'plans.jsonl'):
        drawn.setdefault(row_key(item), item)
    scenes = []
    for key in sorted(drawn)[:FIGURE_SCENES]:
        item = drawn[key]
        # what draw_trajectory reads of a plan's PushTrajectory, as plans.jsonl keeps it
        drawn_trajectory = SimpleNamespace(**{name: np.array(item[name]) for name in (
            'box_pose', 'pusher_xy', 'mode', 'face')})
        plan = SimpleNamespace(
            success=item['success'], stats=SimpleNamespace(iterations=item['iterations']),
            trajectory=drawn_trajectory)
        scenes.append((_scene_only(manifest['seed'], key[0], settings.study,
                                   tuple(manifest.get('families') or ('fig4',))),
                       key[1], plan))
    if scenes:
        plot_study_trajectories(scenes, directory / 'trajectories.png')
    trials = len({row['trial'] for row in rows})
    if not any(entry['median_iterations'] > 0 for entry in summary.values()):
        return   # no condition with an iteration count (all C5, or all stopped at the limit)
    plot_iterations(summary, directory / 'iterations.png',
                    title=f'Pushing, {trials} random scenes (seed {manifest["seed"]})')
    if manifest.get('operator_levels'):
        from shared_autonomy_planner.plots.push import plot_operator_levels
        families = ', '.join(manifest.get('families') or ('fig4',))
        plot_operator_levels(summary, directory / 'operator_levels.png',
                             title=f'Operator skill: {trials} scenes ({families}), '
                             f'seed {manifest["seed"]}')


def new_manifest(args) -> dict:
    """What ``sa-experiment push`` with ``args`` is asked to run."""
    settings = load_push_settings(args.settings) if args.settings else PushSettings()
    levels = _levels(getattr(args, 'operator_levels', None))
    families = _families(getattr(args, 'families', None))
    default = SKILL_CONDITIONS if levels else DEFAULT_CONDITIONS
    conditions = [name.strip() for name in (args.conditions or default).split(',')
                  if name.strip()]
    unknown = [name for name in conditions if name not in STUDY_CONDITIONS]
    if unknown:
        raise InputError(f'unknown study conditions {unknown}; known: '
                         f'{", ".join(STUDY_CONDITIONS)}')
    if not conditions:
        raise InputError('--conditions: give at least one condition')
    c5_knots = args.c5_knots or settings.study.c5_knots
    if c5_knots < 2:
        raise InputError(f'--c5-knots must be at least 2, got {c5_knots}')
    c5_trials = 5 if args.c5_trials is None else args.c5_trials
    if c5_trials < 0:
        raise InputError(f'--c5-trials must be non-negative, got {c5_trials}')
    if levels and 'C5' in conditions:
        raise InputError('--operator-levels: C5 runs on its own horizon; leave it out')
    manifest = {'study': 'push', 'seed': args.seed, 'trials': args.trials,
                'conditions': conditions, 'c5_trials': c5_trials, 'c5_knots': c5_knots,
                'time_limit_s': args.time_limit, 'settings': asdict(settings)}
    if levels:
        manifest['operator_levels'] = levels
    if families:
        manifest['families'] = families
    return manifest


def _levels(text):
    """The operator levels of ``--operator-levels`` (None when not given)."""
    if text is None:
        return None
    try:
        levels = [float(part) for part in text.split(',') if part.strip()]
    except ValueError:
        raise InputError(f'--operator-levels: numbers 0 to {MAX_LEVEL} separated by '
                         f'commas, got {text!r}') from None
    bad = [level for level in levels if not 0.0 <= level <= MAX_LEVEL]
    if not levels or bad or len(set(levels)) != len(levels):
        raise InputError(f'--operator-levels: distinct levels within 0 to {MAX_LEVEL}, '
                         f'got {text!r}')
    return levels


def _families(text):
    """The scene families of ``--families`` (None when not given)."""
    if text is None:
        return None
    families = [part.strip() for part in text.split(',') if part.strip()]
    unknown = [name for name in families if name not in FAMILY_NAMES]
    if not families or unknown:
        raise InputError(f'--families: of {", ".join(FAMILY_NAMES)}, got {text!r}')
    return families


# options that a resumed study takes from its study.json
RECORDED_OPTIONS = ('conditions', 'c5_trials', 'c5_knots', 'settings', 'operator_levels',
                    'families')
