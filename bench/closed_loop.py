"""Closed loop against open loop on the world grid, and the MPC's solve times.

For each session and condition the plan is solved once on the session's nominal scenario
(``scenario_of``: a keyboard session's session.yaml names it; the scripted fig4_a and
fig4_b are fig4_channel's); C4 on a keyboard session (human_*) is planned with the
repair ladder as the planner node does (``plan_with_repair``). In every world of the
grid (``pusher_sim.world_grid.robustness_worlds``, the grid bench/world.py uses) and
under each physics (``model``: pusher_sim's ``BoxWorld``, the planner's quasi-static
model; ``mujoco``: ``MujocoBoxWorld``) the same plan is executed open loop and tracked
closed loop (``problems.pushing.tracking.PushTracker`` at ``--rate`` Hz), in the same
run, by the ROS-free loop of ``problems.pushing.closed_loop``. The world is the
simulator's box world with the grid world's pose sensor (noise, delay), kicks and centre
of mass (``SimWorld``); the tool tip is put where the pusher path says at the arm's
pushing height (no arm: no IK, no joint-speed limits, no approach from above).
``--solver`` is the loop's MPC solver (fatrop, the core's default, rti or ipopt). Then
the receding-horizon problem is solved with rti, fatrop and IPOPT on the same horizons
(plan knots with the box a few mm off, seeded from the reference), for the solve-time
percentiles and ratios.

Run from the repository root with env.sh sourced:

    python bench/closed_loop.py [--sessions fig4_a fig4_b] [--conditions C4 C2]
                                [--physics model mujoco] [--rate 10] [--jobs 2]
                                [--intervals 10] [--solver rti] [--output FILE]
                                [--worlds nominal friction_x0.5 ...] [--solve-samples 60]
                                [--rows FILE.partial.jsonl] [--replan-max-iter 1000]

The defaults run the whole grid. The JSON says which part a run covered.

Prints a table and writes bench/results/closed_loop.json.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
import datetime
import json
import math
import os
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine_description  # noqa: E402
from sessions import scenario_of, SCRIPTED_SESSIONS, SESSION_DIR  # noqa: E402
import yaml  # noqa: E402

from pusher_sim.box_world import BoxWorld  # noqa: E402
from pusher_sim.simulation import make_box_world  # noqa: E402
from pusher_sim.world import PoseSensor  # noqa: E402
from pusher_sim.world_grid import PHYSICS_BACKENDS, robustness_worlds  # noqa: E402
from shared_autonomy_planner.conditions import condition_from_name  # noqa: E402
from shared_autonomy_planner.errors import InputError  # noqa: E402
from shared_autonomy_planner.heuristics.joystick import (  # noqa: E402
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing.closed_loop import (  # noqa: E402
    run_closed_loop,
    run_open_loop,
)
from shared_autonomy_planner.problems.pushing.mpc import (  # noqa: E402
    MPC_SOLVERS,
    MpcSettings,
)
from shared_autonomy_planner.problems.pushing.planner import (  # noqa: E402
    plan_push,
    PushPlanner,
)
from shared_autonomy_planner.problems.pushing.repair import plan_with_repair  # noqa: E402
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402
from shared_autonomy_planner.problems.pushing.tracking import (  # noqa: E402
    percentile,
    PushTracker,
    ReplanAttempt,
    TrackingSettings,
)

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
RESULTS = REPO / 'bench' / 'results' / 'closed_loop.json'
ROBOT_CONFIG = REPO / 'config' / 'robot.yaml'
SESSIONS = ('fig4_a', 'fig4_b')
CONDITIONS = ('C4', 'C2')


class SimWorld:
    """A grid world as the simulator steps it, with the tool tip placed on the path.

    The box is pusher_sim's box world of ``physics`` (``make_box_world``) for the world's
    scenario (friction, size, start, centre of mass); the measured pose comes through the
    world's ``PoseSensor`` (noise, delay); its kicks are applied on the push's clock. The
    interface is ``problems.pushing.closed_loop.PushWorld``'s (what run_open_loop and
    run_closed_loop use).
    """

    def __init__(self, scenario, world, physics, tool_height, max_substep_s=0.002):
        self.scenario = scenario
        self.box = make_box_world(physics, world.scenario_for(scenario), world.com_offset,
                                  max_substep_s)
        self.sensor = PoseSensor(world)
        self.tool_height = float(tool_height)
        self.pusher_xy = np.array(scenario.pusher.start, dtype=float)
        self.time_s = 0.0
        self._pending = sorted(world.disturbances, key=lambda item: item.t)
        self.box.step(self._tool(), 0.0)
        self.sensor.record(0.0, self.box.box_pose)

    @property
    def box_pose(self) -> np.ndarray:
        """The true box pose (x, y, yaw)."""
        return self.box.box_pose

    def _tool(self):
        return np.array([*self.pusher_xy, self.tool_height])

    def measure(self) -> tuple:
        """The sensor's box pose (noise, delay) and the pusher position."""
        return self.sensor.measure(self.time_s), self.pusher_xy.copy()

    def step_to(self, target_xy, dt) -> None:
        """Move the tool tip in a straight line to ``target_xy`` over ``dt`` s."""
        if dt <= 0.0:
            return
        self.time_s += dt
        while self._pending and self._pending[0].t <= self.time_s:
            kick = self._pending.pop(0)
            pose = self.box.box_pose
            self.box.place((pose[0] + kick.dx, pose[1] + kick.dy,
                            math.remainder(pose[2] + kick.dyaw, math.tau)))
        self.pusher_xy = np.asarray(target_xy, dtype=float).copy()
        self.box.step(self._tool(), dt)
        self.sensor.record(self.time_s, self.box.box_pose)

    def goal_error(self) -> tuple:
        """(position m, |yaw| rad) of the true box to the goal."""
        error = self.box.goal_error()
        return error.position_m, abs(error.yaw_rad)

    def reached(self) -> bool:
        """The true box is within the goal tolerance."""
        return self.box.goal_error().reached


def unfit_worlds(scenario) -> dict:
    """The grid worlds (name -> why) that are not defined for ``scenario``: the world's
    box at its start overlaps the pusher's start (the scaled or moved box swallows the
    tool tip) or a wall."""
    unfit = {}
    for grid_world in robustness_worlds(scenario):
        box = BoxWorld(grid_world.world.scenario_for(scenario))
        overlap = box.tool_overlap(np.array([*scenario.pusher.start, 0.0]))
        if overlap > 0.0:
            unfit[grid_world.name] = (f'the pusher start is {1000 * overlap:.1f} mm inside '
                                      'the box at its start')
        elif box.wall_clearance() < 0.0:
            unfit[grid_world.name] = (f'the box starts {-1000 * box.wall_clearance():.1f} '
                                      'mm into a wall')
    return unfit


def plan_session(scenario, session, demonstration, condition):
    """(success, trajectory, repair summary or None) of ``condition`` on ``session``:
    C4 on a keyboard session through the repair ladder (the planner node's default),
    anything else with ``plan_push``."""
    if condition.name == 'C4' and session not in SCRIPTED_SESSIONS:
        result = plan_with_repair(scenario, demonstration, planner=PushPlanner())
        success = any(attempt.success for attempt in result.attempts)
        return success, result.plan, result.summary()
    plan = plan_push(scenario, demonstration, condition)
    return plan.success, plan, None


def tool_height() -> float:
    """The arm's pushing height above the table (config/robot.yaml's tool_height)."""
    return float(yaml.safe_load(ROBOT_CONFIG.read_text())['tool_height'])


def solve_times(samples, intervals):
    """Every MPC solver on the same horizons (seeded from the reference, no fallback);
    each sample is (scenario file, reference, progress, box, pusher)."""
    times = {}
    if not samples:
        return times
    for solver in MPC_SOLVERS:
        trackers = {path: PushTracker(load_push_scenario(path), mpc_settings=MpcSettings(
            solver=solver, fallback_solver='', intervals=intervals))
            for path in {sample[0] for sample in samples}}
        values, iterations, failures = [], [], 0
        for path, reference, progress, box, pusher in samples:
            tracker = trackers[path]
            tracker.start(reference, progress)
            horizon = tracker.horizon_reference(box, pusher)
            solution = tracker.mpc.solve(box, pusher, horizon)
            values.append(solution.stats.solve_time_s)
            iterations.append(solution.stats.iterations)
            failures += not solution.stats.converged
        times[solver] = {'p50_s': percentile(values, 50), 'p95_s': percentile(values, 95),
                         'p99_s': percentile(values, 99), 'failed': failures,
                         'iterations_p50': percentile(iterations, 50),
                         'samples': len(values)}
    return times


_trackers = {}   # per worker process: one built PushTracker serves every world


def run_task(task):
    """Open and closed loop of one plan in one world of the grid under one physics."""
    (session, condition, physics, trajectory, world_name, rate, intervals, solver,
     scenario_path, replan_max_iter) = task
    scenario = load_push_scenario(scenario_path)
    key = (intervals, solver, str(scenario_path), replan_max_iter)
    if key not in _trackers:
        _trackers[key] = PushTracker(
            scenario, mpc_settings=MpcSettings(intervals=intervals, solver=solver),
            tracking=TrackingSettings(replan_max_iter=replan_max_iter))
    tracker = _trackers[key]
    grid_world = next(w for w in robustness_worlds(scenario) if w.name == world_name)
    world, height = grid_world.world, tool_height()
    opened = run_open_loop(SimWorld(scenario, world, physics, height), trajectory)
    tick = time.perf_counter()
    closed = run_closed_loop(SimWorld(scenario, world, physics, height), tracker,
                             trajectory, rate_hz=rate)
    wall = time.perf_counter() - tick
    times = closed.solve_times_s
    row = {'session': session, 'condition': condition, 'physics': physics,
           'world': grid_world.name,
           'open_reached': opened.reached,
           'open_error_mm': 1000 * opened.position_error_m,
           'open_yaw_rad': opened.yaw_error_rad,
           'mpc_reached': closed.reached,
           'mpc_error_mm': 1000 * closed.position_error_m,
           'mpc_yaw_rad': closed.yaw_error_rad, 'mpc_failure': closed.failure,
           'events': [f'{e.kind}@{e.time_s:.1f}s:{e.replan}' for e in closed.events],
           'replan_time_s': [e.replan_time_s for e in closed.events],
           'replan_built': [e.built for e in closed.events],
           'replan_cpu_s': [e.replan_cpu_s for e in closed.events],
           # per event, each condition tried: iterations, solver and attempt wall s, ...
           'replan_attempts': [[asdict(attempt) for attempt in e.replan_attempts]
                               for e in closed.events],
           'duration_s': closed.duration_s,
           # the pusher-box friction the re-plans planned with at the end (decision 0051)
           'replan_friction': tracker.friction,
           'cycles': len(times), 'failed_cycles': closed.failed_cycles,
           'fallback_cycles': closed.fallback_cycles,
           'solve_p50_s': percentile(times, 50), 'solve_p95_s': percentile(times, 95),
           'solve_p99_s': percentile(times, 99), 'solve_times_s': list(times),
           'wall_s': wall,
           'finished_utc': datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds'),
           'load_average_1min': round(os.getloadavg()[0], 2)}
    print(f"{session} {condition} {physics:6s} {grid_world.name:14s} open "
          f"{'ok ' if opened.reached else 'MISS'} {row['open_error_mm']:6.1f} mm"
          f" | mpc {'ok ' if closed.reached else 'MISS'} "
          f"{row['mpc_error_mm']:6.1f} mm, {len(closed.events)} re-plans, "
          f"p50 {1000 * row['solve_p50_s']:.0f} ms p95 {1000 * row['solve_p95_s']:.0f}"
          f" ms {closed.failure}", flush=True)
    return row


def run_grid(tasks, jobs, partial, rows) -> None:
    """Run ``tasks`` on ``jobs`` processes into ``rows``; each finished row is also
    appended to ``partial`` (removed at the end), should the run be stopped."""
    partial.parent.mkdir(parents=True, exist_ok=True)
    with partial.open('w') as rows_so_far:
        def keep(row):
            rows.append(row)
            rows_so_far.write(json.dumps(row, default=str) + '\n')
            rows_so_far.flush()

        if jobs == 1:
            for task in tasks:
                keep(run_task(task))
        else:
            with ProcessPoolExecutor(jobs) as pool:
                for row in pool.map(run_task, tasks):
                    keep(row)
    partial.unlink()


def covered(rows, known, sessions=SESSIONS, conditions=CONDITIONS) -> dict:
    """Which part of the grid of ``sessions`` x ``conditions`` x physics ``rows``
    cover: the worlds run per plan and physics."""
    parts = {}
    for row in rows:
        parts.setdefault(f"{row['session']} {row['condition']} {row['physics']}",
                         []).append(row['world'])
    whole = len(sessions) * len(conditions) * len(PHYSICS_BACKENDS)
    return {'worlds_by_plan_and_physics': parts, 'runs': len(rows),
            'grid_runs': whole * len(known),
            'full_grid': len(parts) == whole and all(sorted(worlds) == sorted(known)
                                                     for worlds in parts.values())}


def replan_figures(rows, longest=8) -> dict:
    """The re-plans of ``rows`` (events that planned, not face shifts): p50 / p95 / max
    of their wall and CPU s and of their solver iterations (every condition tried), how
    many fell back to C2 or failed, and the ``longest`` of them with each attempt."""
    replans = []
    for row in rows:
        for index, event in enumerate(row['events']):
            if event.endswith(':face_shift'):
                continue
            attempts = (row.get('replan_attempts') or [[]] * len(row['events']))[index]
            replans.append({
                'run': f"{row['session']} {row['condition']} {row['physics']} "
                       f"{row['world']}", 'event': event,
                'wall_s': row['replan_time_s'][index],
                'cpu_s': (row.get('replan_cpu_s') or [math.nan] * len(row['events']))[index],
                'built': row['replan_built'][index],
                'iterations': sum(max(a['iterations'], 0) for a in attempts)
                if attempts else math.nan,
                'attempts': attempts})
    outcomes = [event['event'].rsplit(':', 1)[1] for event in replans]

    def spread(key):
        values = [event[key] for event in replans if math.isfinite(event[key])]
        return {'p50': percentile(values, 50), 'p95': percentile(values, 95),
                'max': max(values, default=math.nan)}

    return {'replans': len(replans), 'wall_s': spread('wall_s'), 'cpu_s': spread('cpu_s'),
            'iterations': spread('iterations'),
            'solved_by': {name: outcomes.count(name) for name in sorted(set(outcomes))},
            'with_builds': sum(event['built'] > 0 for event in replans),
            'longest': sorted(replans, key=lambda event: -event['wall_s'])[:longest]}


def print_replans(figures) -> None:
    """The re-plan figures as a table and the longest re-plans, one line each."""
    print(f"\nre-plans: {figures['replans']} (solved by {figures['solved_by']}; "
          f"{figures['with_builds']} built a problem)")
    print('| re-plan | p50 | p95 | max |')
    print('|---|---|---|---|')
    for key, what in (('wall_s', 'wall s'), ('cpu_s', 'CPU s'),
                      ('iterations', 'iterations (all conditions tried)')):
        values = figures[key]
        print(f"| {what} | {values['p50']:.2f} | {values['p95']:.2f} | {values['max']:.2f} |")
    for event in figures['longest']:
        tried = '; '.join(ReplanAttempt(**attempt).summary() for attempt in event['attempts'])
        print(f"  {event['wall_s']:6.1f} s ({event['cpu_s']:.1f} s CPU) {event['run']} "
              f"{event['event']}: {tried}")


def _rate(rows, key):
    return f'{sum(row[key] for row in rows)}/{len(rows)}'


def main(argv=None):
    """Run the grid part the options choose; print the table; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sessions', nargs='+', default=list(SESSIONS))
    parser.add_argument('--conditions', nargs='+', default=list(CONDITIONS))
    parser.add_argument('--physics', nargs='+', default=list(PHYSICS_BACKENDS),
                        choices=PHYSICS_BACKENDS)
    parser.add_argument('--rate', type=float, default=10.0)
    parser.add_argument('--worlds', nargs='*', default=None)
    parser.add_argument('--solve-samples', type=int, default=60)
    parser.add_argument('--jobs', type=int, default=1)
    parser.add_argument('--intervals', type=int, default=MpcSettings().intervals,
                        help='MPC horizon intervals')
    parser.add_argument('--solver', default=MpcSettings().solver,
                        help=f'MPC solver of the loop: {", ".join(MPC_SOLVERS)}')
    parser.add_argument('--replan-max-iter', type=int,
                        default=TrackingSettings().replan_max_iter,
                        help="IPOPT iterations at most per solver call of a re-plan (0: the "
                             "planner's ipopt_max_iter; decision 0049)")
    parser.add_argument('--output', type=Path, default=RESULTS)
    parser.add_argument('--rows', type=Path, default=None,
                        help='summarise the rows of an earlier run (its .partial.jsonl, '
                             "kept when a run is stopped) instead of running; the JSON's "
                             "start, end and load are then the summary's, the rows' own")
    options = parser.parse_args(argv)
    if not math.isfinite(options.rate) or options.rate <= 0.0 or options.jobs < 1 or \
            options.replan_max_iter < 0:
        print('closed_loop: --rate must be positive, --jobs >= 1 and --replan-max-iter >= 0',
              file=sys.stderr)
        return 2
    try:
        MpcSettings(intervals=options.intervals, solver=options.solver)
    except InputError as error:
        print(f'closed_loop: {error}', file=sys.stderr)
        return 2
    try:
        scenarios = {session: scenario_of(session) for session in options.sessions}
        for name in options.conditions:
            condition_from_name(name)
    except InputError as error:
        print(f'closed_loop: {error}', file=sys.stderr)
        return 2
    started = datetime.datetime.now(datetime.UTC)
    machine = machine_description()
    known = [w.name for w in robustness_worlds(load_push_scenario(SCENARIO))]
    unknown = set(options.worlds or ()) - set(known)
    if unknown:
        print(f'closed_loop: unknown world {sorted(unknown)[0]!r}; known: {", ".join(known)}',
              file=sys.stderr)
        return 2
    tasks, samples, plans, repairs = [], [], {}, {}
    skipped = {session: unfit_worlds(load_push_scenario(path))
               for session, path in scenarios.items()}
    skipped = {session: unfit for session, unfit in skipped.items() if unfit}
    for session, unfit in skipped.items():
        for world, why in unfit.items():
            print(f'skip {session} {world}: {why}', flush=True)
    rng = np.random.default_rng(0)
    for session in options.sessions if options.rows is None else ():
        scenario = load_push_scenario(scenarios[session])
        demonstration = demonstration_from_joy_samples(
            read_joy_samples(SESSION_DIR / session), scenario)
        for name in options.conditions:
            success, plan, repair = plan_session(scenario, session, demonstration,
                                                 condition_from_name(name))
            plans[f'{session} {name}'] = success
            if repair is not None:
                repairs[f'{session} {name}'] = repair
            print(f'plan {session} {name} ({scenario.name}): ok={success}'
                  + (f'; {repair}' if repair else ''), flush=True)
            if not success:
                continue
            for physics in options.physics:
                tasks += [(session, name, physics, plan.trajectory, world, options.rate,
                           options.intervals, options.solver, scenarios[session],
                           options.replan_max_iter)
                          for world in (options.worlds or known)
                          if world not in skipped.get(session, {})]
            # horizons near the plan, with the box a few mm off, for the solver comparison
            for _ in range(options.solve_samples):
                index = int(rng.integers(0, plan.knots - 2))
                offset = rng.normal(0.0, [0.003, 0.003, 0.02])
                trajectory = plan.trajectory
                samples.append((scenarios[session], trajectory, float(index),
                                trajectory.box_pose[index] + offset,
                                trajectory.pusher_xy[index]))
    rows = []
    if options.rows is not None:
        rows = [json.loads(line) for line in options.rows.read_text().splitlines() if line]
        rows = [row for row in rows if row['world'] not in skipped.get(row['session'], {})]
    if options.rows is None:
        run_grid(tasks, options.jobs, options.output.with_suffix('.partial.jsonl'), rows)
    rng.shuffle(samples)
    solves = solve_times(samples[:options.solve_samples], options.intervals)
    print(f"\nopen loop reached {_rate(rows, 'open_reached')}, closed loop "
          f"{_rate(rows, 'mpc_reached')}")
    print('| physics | session | condition | open loop reached | closed loop reached | '
          're-plans | loop solve p50 / p95 / p99 |')
    print('|---|---|---|---|---|---|---|')
    groups = {}
    for row in rows:
        groups.setdefault((row['physics'], row['session'], row['condition']), []).append(row)
    for (physics, session, name), group in groups.items():
        times = [t for row in group for t in row['solve_times_s']]
        print(f"| {physics} | {session} | {name} | {_rate(group, 'open_reached')} | "
              f"{_rate(group, 'mpc_reached')} | {sum(len(r['events']) for r in group)} | "
              f"{1000 * percentile(times, 50):.0f} / {1000 * percentile(times, 95):.0f} / "
              f"{1000 * percentile(times, 99):.0f} ms |")
    for solver, figures in solves.items():
        print(f"{solver}: p50 {1000 * figures['p50_s']:.1f} ms, p95 "
              f"{1000 * figures['p95_s']:.1f} ms, p99 {1000 * figures['p99_s']:.1f} ms, "
              f"failed {figures['failed']}/{figures['samples']}, iterations p50 "
              f"{figures['iterations_p50']:.0f}")
    ratios = {f'p{q}': solves['fatrop'][f'p{q}_s'] / solves['ipopt'][f'p{q}_s']
              for q in (50, 95, 99)} if solves else {}
    print('fatrop/IPOPT ratio ' + ', '.join(f'{k} {v:.2f}' for k, v in ratios.items()))
    rti_ratios = {f'p{q}': solves['rti'][f'p{q}_s'] / solves['fatrop'][f'p{q}_s']
                  for q in (50, 95, 99)} if solves else {}
    print('rti/fatrop ratio ' + ', '.join(f'{k} {v:.2f}' for k, v in rti_ratios.items()))
    replans = replan_figures(rows)
    print_replans(replans)
    all_times = [t for row in rows for t in row['solve_times_s']]
    options.output.parent.mkdir(parents=True, exist_ok=True)
    options.output.write_text(json.dumps({
        'started_utc': started.isoformat(timespec='seconds'),
        'finished_utc': datetime.datetime.now(datetime.UTC).isoformat(
            timespec='seconds'),
        'machine': dict(machine, load_average_1min_end=round(os.getloadavg()[0], 2)),
        'covers': covered(rows, known, options.sessions, options.conditions),
        'summarised_from': str(options.rows) if options.rows else None,
        'plans': plans, 'rate_hz': options.rate,
        'scenarios': {session: str(path.relative_to(REPO))
                      for session, path in scenarios.items()},
        'repairs': repairs, 'skipped_worlds': skipped,
        'mpc': MpcSettings(intervals=options.intervals, solver=options.solver).__dict__,
        'replan_max_iter': options.replan_max_iter,
        'world': 'SimWorld: pusher_sim box world, pose sensor, kicks; tool on the path at '
                 'the pushing height, no arm',
        'rows': [{k: v for k, v in row.items() if k != 'solve_times_s'} for row in rows],
        'open_reached': sum(row['open_reached'] for row in rows),
        'mpc_reached': sum(row['mpc_reached'] for row in rows), 'worlds_run': len(rows),
        'loop_solve_p50_s': percentile(all_times, 50),
        'loop_solve_p95_s': percentile(all_times, 95),
        'loop_solve_p99_s': percentile(all_times, 99),
        'replans': replans,
        'solve_times': solves, 'fatrop_ipopt_ratio': ratios, 'rti_fatrop_ratio': rti_ratios,
        'fatrop_ipopt_p50_ratio': ratios.get('p50')}, indent=1, default=str))
    return 0


if __name__ == '__main__':
    sys.exit(main())
