"""Benchmark of the C4 repair ladder on imperfect demonstrations, beside the paper's C4.

Run with the overlay sourced (``source env.sh``): ``python bench/repair.py``. For every
shipped session of the noisy keyboard operator (data/sessions/human_*, recorded through
key_joy on a pseudo-terminal; docs/sessions.md) it plans C4 with the repair ladder
(problems/pushing/repair.py). The ladder's first attempt is C4 with z_H as demonstrated,
i.e. the paper's C4 (``sa-plan --no-repair``), so both come from one run; a session
without any contact gets its own plain C4 solve. Reported per session and overall:
checked success of C4 without and with repair, the iterations of the plan kept, the
iterations of every attempt together (what the repair costs), and the step that gave
the plan.

Prints a table and writes bench/results/repair.json. ``--only NAME ...`` limits the
sessions, ``--time-limit S`` stops starting new ones after S seconds, ``--out FILE``
writes elsewhere (a run on a few sessions beside the full one). ``--shift-seed`` plans
with ``problem.rigid_goal_blend`` false: the human seed as it was before the goal miss
moved the pusher with the box (docs/repair.md), for a before / after comparison.
``--uniform-time`` plans with ``problem.seed_speed_retime`` false: the demonstration's
samples all time-scaled by one factor onto the horizon, as before the speed retime.
``--box-rollout MODE`` plans with ``problem.seed_box_rollout`` MODE (off, rolled,
rolled_blended, rolled_anchored: the C4 seed's box rolled out by the NLP's model;
docs/repair.md); ``--shift-seed`` and ``--uniform-time`` turn it off unless it is given.
"""

import argparse
from dataclasses import replace
import json
from pathlib import Path
import sys
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
RESULTS = REPO_ROOT / 'bench' / 'results' / 'repair.json'

from machine import machine_description  # noqa: E402
import numpy as np  # noqa: E402
from sessions import scenario_of, SESSION_DIR, session_note  # noqa: E402

from shared_autonomy_planner.conditions import condition_from_name  # noqa: E402
from shared_autonomy_planner.problems.pushing.cli import (  # noqa: E402
    load_operator_demonstration,
)
from shared_autonomy_planner.problems.pushing.planner import (  # noqa: E402
    plan_push,
    PushPlanner,
)
from shared_autonomy_planner.problems.pushing.repair import plan_with_repair  # noqa: E402
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402
from shared_autonomy_planner.problems.pushing.settings import (  # noqa: E402
    PushSettings,
    ROLLOUTS,
)


def sessions(only):
    """The keyboard sessions (``only``: those named, all when empty) as (directory, the
    facts of its session.yaml)."""
    for path in sorted(SESSION_DIR.glob('human_*')):
        if only and path.name not in only:
            continue
        yield path, session_note(path.name)


def settings_of(shift_seed, uniform_time=False, box_rollout=None) -> PushSettings:
    """The planner's settings: the defaults, or with the goal miss shifted only, or with
    the demonstration time-scaled by one factor (no speed retime), or with the C4 seed's
    box rollout ``box_rollout`` (None: the default, or off with ``shift_seed`` or
    ``uniform_time``, which reproduce the seeds from before the rollout)."""
    settings = PushSettings()
    if box_rollout is None and (shift_seed or uniform_time):
        box_rollout = 'off'
    if box_rollout is not None:
        settings = replace(settings, problem=replace(settings.problem,
                                                     seed_box_rollout=box_rollout))
    if shift_seed:
        settings = replace(settings, problem=replace(settings.problem, rigid_goal_blend=False))
    if uniform_time:
        settings = replace(settings, problem=replace(settings.problem,
                                                     seed_speed_retime=False))
    return settings


def run_one(path, note, settings):
    """Plan one session with the ladder (and plain C4 when the ladder's first attempt is
    not it); the row of the JSON."""
    scenario = load_push_scenario(scenario_of(path.name))
    demonstration = load_operator_demonstration(scenario, path)
    started = time.perf_counter()
    result = plan_with_repair(scenario, demonstration, planner=PushPlanner(settings))
    wall = time.perf_counter() - started
    first = result.attempts[0]
    if first.step == 'as demonstrated':
        plain = {'success': first.success, 'iterations': first.iterations,
                 'failure_reason': first.failure_reason}
    else:
        plan = plan_push(scenario, demonstration, condition_from_name('C4'),
                         settings=settings)
        plain = {'success': plan.success, 'iterations': plan.stats.iterations,
                 'failure_reason': plan.failure_reason}
    return {
        'session': path.name, 'scenario': scenario.name, 'flaws': note.get('flaws'),
        'c4_no_repair': plain,
        'c4_repair': {'success': result.plan.success,
                      'iterations_kept': int(result.plan.stats.iterations),
                      'iterations_total': result.total_iterations,
                      'solve_time_total_s': round(result.total_solve_time_s, 3),
                      'step': result.repaired_by or ('as demonstrated' if result.plan.success
                                                     else None),
                      'summary': result.summary(),
                      'attempts': [attempt.to_dict() for attempt in result.attempts]},
        'wall_time_s': round(wall, 1)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--only', nargs='*', default=None)
    parser.add_argument('--time-limit', type=float, default=None)
    parser.add_argument('--shift-seed', action='store_true',
                        help='the human seed before the rigid goal blend (comparison)')
    parser.add_argument('--uniform-time', action='store_true',
                        help='the human seed before the speed retime (comparison)')
    parser.add_argument('--box-rollout', choices=ROLLOUTS,
                        default=None, help='problem.seed_box_rollout (default: the '
                        "settings' default)")
    parser.add_argument('--out', type=Path, default=RESULTS,
                        help='JSON to write (default bench/results/repair.json)')
    arguments = parser.parse_args()
    started = time.monotonic()
    rows = []
    for path, note in sessions(arguments.only):
        if arguments.time_limit and time.monotonic() - started > arguments.time_limit:
            print(f'time limit: {path.name} and later not run', file=sys.stderr)
            break
        settings = settings_of(arguments.shift_seed, arguments.uniform_time,
                               arguments.box_rollout)
        row = run_one(path, note, settings)
        rows.append(row)
        print(f'{row["session"]:20s} no repair {str(row["c4_no_repair"]["success"]):5s} '
              f'repair {str(row["c4_repair"]["success"]):5s} '
              f'{row["c4_repair"]["iterations_total"]:4d} it  {row["c4_repair"]["step"]}',
              flush=True)
    if not rows:
        return 1
    plain = [row['c4_no_repair']['success'] for row in rows]
    repaired = [row['c4_repair']['success'] for row in rows]
    total = [row['c4_repair']['iterations_total'] for row in rows
             if row['c4_repair']['success']]
    plain_iterations = [row['c4_no_repair']['iterations'] for row in rows
                        if row['c4_no_repair']['success']]
    summary = {
        'sessions': len(rows),
        'c4_no_repair_success_rate': float(np.mean(plain)),
        'c4_no_repair_median_iterations': float(np.median(plain_iterations))
        if plain_iterations else None,
        'c4_repair_success_rate': float(np.mean(repaired)),
        'c4_repair_median_iterations_total': float(np.median(total)) if total else None,
        'steps': {step: sum(row['c4_repair']['step'] == step for row in rows)
                  for step in sorted({str(row['c4_repair']['step']) for row in rows})},
    }
    print(f'\n{"":34s} {"checked":>8s} {"median iterations":>18s}')
    print(f'{"C4 without repair (paper)":34s} {sum(plain):3d}/{len(rows):<4d} '
          f'{summary["c4_no_repair_median_iterations"]!s:>18s}')
    print(f'{"C4 with repair (all attempts)":34s} {sum(repaired):3d}/{len(rows):<4d} '
          f'{summary["c4_repair_median_iterations_total"]!s:>18s}')
    print(f'steps that gave the plan: {summary["steps"]}')
    out = arguments.out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        'benchmark': 'C4 repair ladder on imperfect demonstrations',
        'date': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime()),
        'machine': machine_description(),
        'seed': ('goal miss shifted only' if arguments.shift_seed else 'rigid goal blend')
        + (', one time scale' if arguments.uniform_time else ', speed retime')
        + f', box rollout {settings.problem.seed_box_rollout} when the seed breaks a '
        f'box row by over {settings.problem.seed_box_rollout_defect}',
        'summary': summary, 'sessions': rows},
        indent=2) + '\n')
    print(f'written to {out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
