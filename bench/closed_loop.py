"""Closed loop against open loop on the world grid, and the MPC's solve times.

For each session and condition the plan is solved once on the nominal fig4_channel
scenario; in every world of the grid (``pusher_sim.world_grid.robustness_worlds``, the
grid bench/world.py uses) the same plan is executed open loop and tracked closed loop
(``problems.pushing.tracking.PushTracker`` at ``--rate`` Hz), in the same run, by the
ROS-free loop of ``problems.pushing.closed_loop`` with the model physics. What that loop
does not model of a grid world: the centre-of-mass offset and the pose delay (the rows
say so). Then the receding-horizon problem is solved with fatrop and with IPOPT on the
same horizons (measured states of the runs), for the solve-time percentiles and ratio.

Run from the repository root with env.sh sourced:

    python bench/closed_loop.py [--sessions fig4_a] [--conditions C4] [--rate 10]
                                [--worlds nominal friction_x0.5 ...] [--solve-samples 60]

Prints a table and writes bench/results/closed_loop.json.
"""

import argparse
import datetime
import json
import os
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine_description  # noqa: E402

from pusher_sim.world_grid import robustness_worlds  # noqa: E402
from shared_autonomy_planner.conditions import condition_from_name  # noqa: E402
from shared_autonomy_planner.heuristics.joystick import (  # noqa: E402
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing.closed_loop import (  # noqa: E402
    Kick,
    PushWorld,
    run_closed_loop,
    run_open_loop,
    WorldSpec,
)
from shared_autonomy_planner.problems.pushing.mpc import MpcSettings  # noqa: E402
from shared_autonomy_planner.problems.pushing.planner import plan_push  # noqa: E402
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402
from shared_autonomy_planner.problems.pushing.tracking import (  # noqa: E402
    percentile,
    PushTracker,
)

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
RESULTS = REPO / 'bench' / 'results' / 'closed_loop.json'


def world_spec(world, scenario):
    """The ROS-free loop's ``WorldSpec`` of a grid ``World``; and what it leaves out."""
    start = np.array(world.box_start if world.box_start is not None else scenario.box.start)
    left_out = []
    if any(world.com_offset):
        left_out.append('com offset')
    if world.pose_delay_s:
        left_out.append('pose delay')
    spec = WorldSpec(mu_p=world.pusher_box_friction, box_size=world.box_size,
                     box_offset=tuple(start - np.array(scenario.box.start)),
                     kicks=tuple(Kick(d.t, d.dx, d.dy, d.dyaw) for d in world.disturbances),
                     noise_position_m=world.position_noise_m,
                     noise_yaw_rad=world.yaw_noise_rad, seed=world.seed)
    return spec, left_out


def solve_times(scenario, samples):
    """fatrop and IPOPT on the same horizons: measured states of the runs."""
    times = {}
    for solver in ('fatrop', 'ipopt'):
        tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver=solver,
                                                                 fallback_solver=''))
        values, failures = [], 0
        for reference, progress, box, pusher in samples:
            tracker.start(reference, progress)
            horizon = tracker.horizon_reference(box, pusher)
            solution = tracker.mpc.solve(box, pusher, horizon)
            values.append(solution.stats.solve_time_s)
            failures += not solution.stats.converged
        times[solver] = {'p50_s': percentile(values, 50), 'p95_s': percentile(values, 95),
                         'p99_s': percentile(values, 99), 'failed': failures,
                         'samples': len(values)}
    return times


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sessions', nargs='+', default=['fig4_a'])
    parser.add_argument('--conditions', nargs='+', default=['C4'])
    parser.add_argument('--rate', type=float, default=10.0)
    parser.add_argument('--worlds', nargs='*', default=None)
    parser.add_argument('--solve-samples', type=int, default=60)
    options = parser.parse_args(argv)
    started = datetime.datetime.now(datetime.UTC)
    machine = machine_description()
    scenario = load_push_scenario(SCENARIO)
    grid = [w for w in robustness_worlds(scenario)
            if options.worlds is None or w.name in options.worlds]
    rows, samples = [], []
    rng = np.random.default_rng(0)
    for session in options.sessions:
        demonstration = demonstration_from_joy_samples(
            read_joy_samples(REPO / 'data' / 'sessions' / session), scenario)
        for name in options.conditions:
            plan = plan_push(scenario, demonstration, condition_from_name(name))
            print(f'plan {session} {name}: ok={plan.success}', flush=True)
            if not plan.success:
                continue
            tracker = PushTracker(scenario)
            for grid_world in grid:
                spec, left_out = world_spec(grid_world.world, scenario)
                opened = run_open_loop(PushWorld(scenario, spec), plan.trajectory)
                tick = time.perf_counter()
                closed = run_closed_loop(PushWorld(scenario, spec), tracker, plan.trajectory,
                                         rate_hz=options.rate)
                wall = time.perf_counter() - tick
                row = {'session': session, 'condition': name, 'world': grid_world.name,
                       'left_out': left_out,
                       'open_reached': opened.reached,
                       'open_error_mm': 1000 * opened.position_error_m,
                       'open_yaw_rad': opened.yaw_error_rad,
                       'mpc_reached': closed.reached,
                       'mpc_error_mm': 1000 * closed.position_error_m,
                       'mpc_yaw_rad': closed.yaw_error_rad, 'mpc_failure': closed.failure,
                       'events': [f'{e.kind}@{e.time_s:.1f}s:{e.replan}'
                                  for e in closed.events],
                       'cycles': len(closed.solve_times_s),
                       'failed_cycles': closed.failed_cycles,
                       'fallback_cycles': closed.fallback_cycles,
                       'solve_p50_s': percentile(closed.solve_times_s, 50),
                       'solve_p95_s': percentile(closed.solve_times_s, 95),
                       'wall_s': wall}
                rows.append(row)
                print(f"{session} {name} {grid_world.name:14s} open "
                      f"{'ok ' if opened.reached else 'MISS'} {row['open_error_mm']:6.1f} mm"
                      f" | mpc {'ok ' if closed.reached else 'MISS'} "
                      f"{row['mpc_error_mm']:6.1f} mm, {len(closed.events)} re-plans, "
                      f"p50 {1000 * row['solve_p50_s']:.0f} ms", flush=True)
            # horizons near the plan, with the box a few mm off, for the solver comparison
            for _ in range(options.solve_samples):
                index = int(rng.integers(0, plan.knots - 2))
                offset = rng.normal(0.0, [0.003, 0.003, 0.02])
                trajectory = plan.trajectory
                samples.append((trajectory, float(index), trajectory.box_pose[index] + offset,
                                trajectory.pusher_xy[index]))
    solves = solve_times(scenario, samples[:options.solve_samples])
    opened = sum(row['open_reached'] for row in rows)
    closed = sum(row['mpc_reached'] for row in rows)
    print(f'\nopen loop reached {opened}/{len(rows)}, closed loop {closed}/{len(rows)}')
    for solver, figures in solves.items():
        print(f"{solver}: p50 {1000 * figures['p50_s']:.1f} ms, p95 "
              f"{1000 * figures['p95_s']:.1f} ms, p99 {1000 * figures['p99_s']:.1f} ms, "
              f"failed {figures['failed']}/{figures['samples']}")
    ratio = solves['fatrop']['p50_s'] / solves['ipopt']['p50_s']
    print(f'fatrop/IPOPT p50 ratio {ratio:.2f}')
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        'started_utc': started.isoformat(timespec='seconds'),
        'finished_utc': datetime.datetime.now(datetime.UTC).isoformat(
            timespec='seconds'),
        'machine': dict(machine, load_average_1min_end=round(os.getloadavg()[0], 2)),
        'rate_hz': options.rate, 'mpc': MpcSettings().__dict__,
        'rows': rows, 'open_reached': opened, 'mpc_reached': closed,
        'solve_times': solves, 'fatrop_ipopt_p50_ratio': ratio}, indent=1, default=str))
    return 0


if __name__ == '__main__':
    sys.exit(main())
