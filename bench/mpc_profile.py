"""Where one receding-horizon solve spends its time, and what the solver options change.

The fig4_a C4 plan is solved once; horizons are cut from it at random knots with the box
a few mm off (``--samples`` of them, the same for every variant). Each variant of the MPC
settings (the previous defaults, then one change at a time, then IPOPT) solves every
horizon twice: *cold* (seeded from the reference) and *warm* (seeded from the cold
solution shifted by one interval, from the state the cold solution predicts one interval
on: what the loop sees when the world does what the model says; from the reference when
the cold solve failed, as the loop does). Per variant: wall and
CPU time of ``PushMpc.solve`` (p50/p95/p99), iterations, failures, and where the time went
(CasADi's function evaluations: Hessian, constraint Jacobian, constraints, objective and
gradient; the solver's own linear algebra is the rest of the solver call, for rti the QP
solver's and the SQP's own work; Python around the call: parameter packing, bounds, seed,
unpacking). For the ``rti`` variants also how far their horizon is from the fatrop
full solve of the same horizon (box position and pusher, largest over the knots, for the
horizons both accepted, same intervals) and how many cycles ended with a solver call of
more than ``sqp_steps`` iterations ("continued": for rti, the cycles it handed to fatrop).
An rti variant's iterations are its SQP steps (more than ``sqp_steps`` when the iterate
still violated a row, up to ``rti_max_steps``), or the fatrop iterations of a cycle handed
over.

Run from the repository root with env.sh sourced:

    python bench/mpc_profile.py [--samples 40]

Prints a table and writes bench/results/mpc_profile.json.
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

from shared_autonomy_planner.conditions import condition_from_name  # noqa: E402
from shared_autonomy_planner.heuristics.joystick import (  # noqa: E402
    demonstration_from_joy_samples,
    read_joy_samples,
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
RESULTS = REPO / 'bench' / 'results' / 'mpc_profile.json'
# (name, MpcSettings fields) measured in this order; each against the same horizons
VARIANTS = (
    ("fatrop, tol 1e-4, 10 intervals, 8 wall slots (the core's default)",
     {'solver': 'fatrop'}),
    ('fatrop, 8 intervals', {'solver': 'fatrop', 'intervals': 8}),
    ('rti, 1 SQP step, hand-over at once', {'solver': 'rti', 'sqp_steps': 1,
                                            'rti_max_steps': 1}),
    ('rti, 2 SQP steps, hand-over at once (before 0025)', {'solver': 'rti',
                                                           'rti_max_steps': 2}),
    ("rti, 2 SQP steps, up to 6 (the planner's default)", {'solver': 'rti'}),
    ('rti, 2 SQP steps, up to 10', {'solver': 'rti', 'rti_max_steps': 10}),
    ('rti, 3 SQP steps, hand-over at once', {'solver': 'rti', 'sqp_steps': 3,
                                             'rti_max_steps': 3}),
    ('IPOPT, tol 1e-4', {'solver': 'ipopt'}),
)
REFERENCE_VARIANT = VARIANTS[0][0]   # the full solve the rti horizons are compared with
# CasADi's evaluations (sqpmethod: nlp_jac_fg is the constraint Jacobian and the gradient,
# nlp_fg the constraints and the objective of its line search)
_EVALUATIONS = ('nlp_hess_l', 'nlp_jac_g', 'nlp_g', 'nlp_f', 'nlp_grad_f', 'nlp_jac_fg',
                'nlp_fg')


def _figures(values):
    return {'p50': percentile(values, 50), 'p95': percentile(values, 95),
            'p99': percentile(values, 99)}


def measure(scenario, trajectory, samples, fields, reference=None):
    """Cold and warm solves of ``samples`` with ``MpcSettings(**fields)`` (no fallback);
    ``reference``: the solutions of the full-solve variant (``{seed: [solution]}``) to
    compare the horizons with."""
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(fallback_solver='', **fields))
    mpc = tracker.mpc
    out = {'build_s': mpc.build_time_s, 'solutions': {}}
    for seed in ('cold', 'warm'):
        walls, cpus, iterations, failures = [], [], [], 0
        solutions, box_gaps, pusher_gaps, continued = [], [], [], 0
        split = dict.fromkeys(_EVALUATIONS, 0.0)
        solver_total, python_total = 0.0, 0.0
        for progress, box, pusher in samples:
            tracker.start(trajectory, progress)
            horizon = tracker.horizon_reference(box, pusher)
            warm = None
            if seed == 'warm':
                first = mpc.solve(box, pusher, horizon)
                box, pusher = first.box_pose[1], first.pusher_xy[1]
                tracker.start(trajectory, min(progress + 1.0, len(trajectory.times) - 1.0))
                horizon = tracker.horizon_reference(box, pusher)
                # as the loop does: a failed solve leaves no warm start
                warm = first.shifted(1.0) if first.stats.converged else None
            wall, cpu = time.perf_counter(), time.thread_time()
            solution = mpc.solve(box, pusher, horizon, warm=warm)
            cpu, wall = time.thread_time() - cpu, time.perf_counter() - wall
            walls.append(wall)
            cpus.append(cpu)
            iterations.append(solution.stats.iterations)
            failures += not solution.stats.converged
            solutions.append(solution)
            continued += mpc.settings.solver == 'rti' and \
                mpc.last_solver_stats().get('iter_count', 0) > mpc.settings.sqp_steps
            stats = mpc.last_solver_stats()
            for name in _EVALUATIONS:
                split[name] += stats.get(f't_wall_{name}', 0.0)
            solver_total += solution.stats.solve_time_s
            python_total += wall - solution.stats.solve_time_s
            full = reference[seed][len(solutions) - 1] if reference else None
            if full is not None and full.stats.converged and solution.stats.converged \
                    and full.box_pose.shape == solution.box_pose.shape:
                box_gaps.append(float(np.max(np.linalg.norm(
                    solution.box_pose[:, :2] - full.box_pose[:, :2], axis=1))))
                pusher_gaps.append(float(np.max(np.linalg.norm(
                    solution.pusher_xy - full.pusher_xy, axis=1))))
        total = sum(walls)
        evaluation = sum(split.values())
        out['solutions'][seed] = solutions
        out[seed] = {
            'wall_s': _figures(walls), 'cpu_s': _figures(cpus),
            'iterations': _figures(iterations), 'failed': failures, 'samples': len(walls),
            'continued_to_convergence': int(continued),
            'from_full_solve_m': {'box': _figures(box_gaps), 'pusher': _figures(pusher_gaps),
                                  'compared': len(box_gaps)} if box_gaps else None,
            'share': {**{name: value / total for name, value in split.items()},
                      'solver_linear_algebra': (solver_total - evaluation) / total,
                      'python_around_the_call': python_total / total}}
    return out


def main(argv=None):
    """Measure every variant on the same horizons; print the table; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, default=40)
    parser.add_argument('--output', type=Path, default=RESULTS)
    options = parser.parse_args(argv)
    if options.samples < 1:
        print('mpc_profile: --samples must be >= 1', file=sys.stderr)
        return 2
    started = datetime.datetime.now(datetime.UTC)
    machine = machine_description()
    scenario = load_push_scenario(SCENARIO)
    demonstration = demonstration_from_joy_samples(
        read_joy_samples(REPO / 'data' / 'sessions' / 'fig4_a'), scenario)
    plan = plan_push(scenario, demonstration, condition_from_name('C4'))
    if not plan.success:
        print('mpc_profile: the fig4_a C4 plan failed', file=sys.stderr)
        return 1
    trajectory = plan.trajectory
    rng = np.random.default_rng(0)
    samples = []
    for _ in range(options.samples):
        index = int(rng.integers(0, plan.knots - 2))
        samples.append((float(index),
                        trajectory.box_pose[index] + rng.normal(0.0, [0.003, 0.003, 0.02]),
                        trajectory.pusher_xy[index]))
    results = {}
    full_solutions = None
    print('| variant | seed | wall p50 / p95 / p99 ms | CPU p50 / p95 / p99 ms | iterations '
          'p50 / p95 | failed | continued | from full solve, box ; pusher p50 / p99 mm | '
          'Hessian / Jacobian / rest of evaluations / solver / Python |')
    print('|---|---|---|---|---|---|---|---|---|')
    for name, fields in VARIANTS:
        figures = measure(scenario, trajectory, samples, fields,
                          None if name == REFERENCE_VARIANT else full_solutions)
        solutions = figures.pop('solutions')
        if name == REFERENCE_VARIANT:
            full_solutions = solutions
        results[name] = {'settings': fields, **figures}
        for seed in ('cold', 'warm'):
            row = figures[seed]
            share = row['share']
            jacobian = share['nlp_jac_g'] + share['nlp_jac_fg']
            rest = share['nlp_g'] + share['nlp_f'] + share['nlp_grad_f'] + share['nlp_fg']
            gaps = row['from_full_solve_m']
            gap_text = '-' if not gaps else (
                f"{1000 * gaps['box']['p50']:.2f} / {1000 * max(gaps['box']['p99'], 0):.1f}"
                f" ; {1000 * gaps['pusher']['p50']:.2f} / "
                f"{1000 * gaps['pusher']['p99']:.1f}")
            print(f"| {name} | {seed} | {1000 * row['wall_s']['p50']:.1f} / "
                  f"{1000 * row['wall_s']['p95']:.1f} / {1000 * row['wall_s']['p99']:.1f} | "
                  f"{1000 * row['cpu_s']['p50']:.1f} / {1000 * row['cpu_s']['p95']:.1f} / "
                  f"{1000 * row['cpu_s']['p99']:.1f} | "
                  f"{row['iterations']['p50']:.0f} / {row['iterations']['p95']:.0f} | "
                  f"{row['failed']}/{row['samples']} | {row['continued_to_convergence']} | "
                  f"{gap_text} | {100 * share['nlp_hess_l']:.0f} / "
                  f"{100 * jacobian:.0f} / {100 * rest:.0f} / "
                  f"{100 * share['solver_linear_algebra']:.0f} / "
                  f"{100 * share['python_around_the_call']:.0f} % |", flush=True)
    options.output.parent.mkdir(parents=True, exist_ok=True)
    options.output.write_text(json.dumps({
        'started_utc': started.isoformat(timespec='seconds'),
        'finished_utc': datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds'),
        'machine': dict(machine, load_average_1min_end=round(os.getloadavg()[0], 2)),
        'samples': options.samples, 'plan': 'fig4_a C4', 'variants': results},
        indent=1, default=str))
    return 0


if __name__ == '__main__':
    sys.exit(main())
