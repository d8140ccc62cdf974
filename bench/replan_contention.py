"""How much a re-plan solving beside the planner node's loop slows the loop's cycles: on a
thread of the loop's process (decision 0039) or in a worker process (decision 0040).

Without ROS, on the fig4_a C4 plan in fig4_channel: the loop solves one receding-horizon
problem (rti, the node's default) every 1 / ``--rate`` s from the plan's states, for
``--seconds`` s in each of three settings, in ``--rounds`` rounds alternating:

- ``alone``: nothing else runs in the process;
- ``thread``: a thread of this process solves the re-plan of the plan's second contact
  (``PushTracker.solve_replan``, its problem built before) again and again;
- ``process``: a ``ReplanWorker`` (its own process) solves the same re-plan again and again.

The CPU the re-plans ask for is the same in both; what differs is the interpreter: a
thread shares this process's Python lock. Per setting: the cycle's wall time p50 / p95 /
max and its CPU (``time.thread_time``) p50, and how many re-plans were solved meanwhile.
A ticker thread (a 5 ms sleep loop) also runs through one re-plan's IPOPT call on a
thread: its ticks show whether CasADi lets go of the lock inside the call. Wall times
depend on the machine's load (reported); compare the settings of one run.

Run from the repository root with env.sh sourced:

    python bench/replan_contention.py [--seconds 20] [--rounds 2] [--rate 20]
                                      [--output bench/results/replan_contention.json]
"""

import argparse
import datetime
import json
import os
from pathlib import Path
import sys
import threading
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import machine_description  # noqa: E402

from shared_autonomy_planner.conditions import condition_from_name  # noqa: E402
from shared_autonomy_planner.heuristics.joystick import (  # noqa: E402
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing.mpc import MpcSettings  # noqa: E402
from shared_autonomy_planner.problems.pushing.planner import plan_push  # noqa: E402
from shared_autonomy_planner.problems.pushing.replan_worker import ReplanWorker  # noqa: E402
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402
from shared_autonomy_planner.problems.pushing.tracking import PushTracker  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
RESULTS = REPO / 'bench' / 'results' / 'replan_contention.json'


def loop_cycles(tracker, trajectory, seconds, period):
    """Solve a horizon every ``period`` s for ``seconds`` s from the plan's states: the
    cycles' wall and CPU times (s)."""
    wall, cpu = [], []
    end, k = time.monotonic() + seconds, 0
    while time.monotonic() < end:
        i = min(k % 40 + 5, len(trajectory.times) - 1)
        box, pusher = trajectory.box_pose[i], trajectory.pusher_xy[i]
        started, started_cpu = time.perf_counter(), time.thread_time()
        tracker.mpc.solve(box, pusher, tracker.horizon_reference(box, pusher))
        wall.append(time.perf_counter() - started)
        cpu.append(time.thread_time() - started_cpu)
        k += 1
        time.sleep(max(0.0, period - wall[-1]))
    return np.array(wall), np.array(cpu)


def replans_meanwhile(solve, request, run):
    """Run ``run()`` while ``solve(request)`` repeats on a thread; (run's value, solves)."""
    stop, count = threading.Event(), [0]

    def repeat():
        while not stop.is_set():
            solve(request)
            count[0] += 1
    thread = threading.Thread(target=repeat, daemon=True)
    thread.start()
    value = run()
    stop.set()
    thread.join()
    return value, count[0]


def ticker_through(solve, request):
    """Ticks of a 5 ms sleep loop during one ``solve(request)`` on this thread, the
    largest gap between them (s) and the solve's time (s)."""
    stop, gaps = threading.Event(), []

    def tick():
        last = time.perf_counter()
        while not stop.is_set():
            time.sleep(0.005)
            now = time.perf_counter()
            gaps.append(now - last)
            last = now
    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    time.sleep(0.1)
    gaps.clear()
    started = time.perf_counter()
    solve(request)
    took = time.perf_counter() - started
    stop.set()
    thread.join()
    return len(gaps), max(gaps, default=float('nan')), took


def figures(wall, cpu, solves):
    """The row of one setting."""
    return {'cycles': len(wall), 'wall_p50_s': float(np.median(wall)),
            'wall_p95_s': float(np.percentile(wall, 95)), 'wall_max_s': float(wall.max()),
            'cpu_p50_s': float(np.median(cpu)), 'replans_solved': solves}


def main() -> int:
    """Measure, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--rate', type=float, default=20.0)
    parser.add_argument('--output', type=Path, default=RESULTS)
    options = parser.parse_args()
    if options.seconds <= 0.0 or options.rounds < 1 or not 0.0 < options.rate <= 200.0:
        print('replan_contention: --seconds must be > 0, --rounds >= 1, --rate in (0, 200]',
              file=sys.stderr)
        return 2
    scenario = load_push_scenario(SCENARIO)
    demonstration = demonstration_from_joy_samples(
        read_joy_samples(REPO / 'data' / 'sessions' / 'fig4_a'), scenario)
    plan = plan_push(scenario, demonstration, condition_from_name('C4'))
    loop = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti'))
    loop.start(plan.trajectory)
    loop.mpc.prepare()
    replanner = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti'), mpc=loop.mpc)
    replanner.start(plan.trajectory)
    request = replanner.replan_shapes()[-1]
    replanner.solve_replan(request)   # built: the settings time solves, not a build
    worker = ReplanWorker(replanner.settings, replanner.tracking)
    worker.solve(request)
    ticks, gap, took = ticker_through(replanner.solve_replan, request)
    period = 1.0 / options.rate
    rows = []
    try:
        for round_ in range(options.rounds):
            def run():
                return loop_cycles(loop, plan.trajectory, options.seconds, period)
            rows.append({'round': round_ + 1, 'setting': 'alone', **figures(*run(), 0)})
            (wall, cpu), solves = replans_meanwhile(replanner.solve_replan, request, run)
            rows.append({'round': round_ + 1, 'setting': 'thread',
                         **figures(wall, cpu, solves)})
            (wall, cpu), solves = replans_meanwhile(worker.solve, request, run)
            rows.append({'round': round_ + 1, 'setting': 'process',
                         **figures(wall, cpu, solves)})
    finally:
        worker.close()
    load_end = round(os.getloadavg()[0], 2)
    print(f'ticker through one re-plan on a thread ({took:.2f} s): {ticks} ticks, largest '
          f'gap {gap:.3f} s')
    print(f'{"round":>5} {"setting":8} {"cycles":>6} {"wall p50":>9} {"p95":>7} {"max":>7} '
          f'{"cpu p50":>8} {"re-plans":>8}')
    for row in rows:
        print(f'{row["round"]:>5} {row["setting"]:8} {row["cycles"]:>6} '
              f'{row["wall_p50_s"]:9.4f} {row["wall_p95_s"]:7.3f} {row["wall_max_s"]:7.3f} '
              f'{row["cpu_p50_s"]:8.4f} {row["replans_solved"]:>8}')
    print(f'load average at the end: {load_end}')
    options.output.parent.mkdir(parents=True, exist_ok=True)
    options.output.write_text(json.dumps({
        'benchmark': 'replan_contention', 'machine': machine_description(),
        'note': "the loop's rti horizon solves (wall, s, under the machine's load) alone, "
                'with the same re-plan repeating on a thread of its process, and in a '
                'worker process; the ticker: a 5 ms sleep loop through one re-plan',
        'started_utc': datetime.datetime.now(datetime.UTC).isoformat(
            timespec='seconds'),
        'rate_hz': options.rate, 'seconds': options.seconds,
        'ticker': {'ticks': ticks, 'largest_gap_s': gap, 'replan_s': took},
        'rows': rows, 'load_average_1min_end': load_end}, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
