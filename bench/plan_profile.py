"""Where the planner node's time goes from a demonstration to the arm trajectory, piece
by piece, in one process: this tree against a baseline revision.

The node's worker does, for a demonstration under C4 (repair on): ``plan_with_repair``
(``PushPlanner.plan``: the shape and seed, ``PushNlp.solve``: the wall selection and
parameters, ``BuiltProblem.solve``: bounds and vectors around the CasADi solver call, then
the plan check ``check_plan``), the ``/planner/plan`` message, the arm motion
(``arm_motion_for_push``: IK of the whole path) and the ``/arm_controller/joint_trajectory``
message. This script does the same on ``data/sessions/fig4_a`` and the default scenario
(fig4_channel), with the problem built beforehand as the node's start-up does, and times
each piece by wrapping it: CPU seconds of the thread (``time.thread_time``, which counts
IPOPT too: the solve runs in the calling thread) and wall seconds. Of the solver call,
IPOPT's own statistics give the function evaluations (``t_proc_nlp_*`` and
``t_wall_nlp_*``); the rest of it
is the search direction (MUMPS) and IPOPT's own work.

Each round runs one worker process per side, in alternating order (A/B, then B/A), each
pinned to one core with single-threaded BLAS, as bench/check_speed.py does; a worker
plans ``--calls`` times after one warm-up plan and reports the median of each piece. The
machine is shared: the ratios of medians from the same run are the figures to quote.

    python bench/plan_profile.py [--baseline 40fda73] [--rounds 3] [--calls 5]

Prints a table and writes bench/results/plan_profile.json (``--output`` for elsewhere).
"""

import argparse
import datetime
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))
from check_speed import export_baseline  # noqa: E402
from machine import machine_description  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / 'bench' / 'results' / 'plan_profile.json'
SCENARIO = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO / 'data' / 'sessions' / 'fig4_a'
URDF = REPO / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
ROBOT_CONFIG = REPO / 'ros2_ws' / 'src' / 'shared_autonomy_planner' / 'config' / 'robot.yaml'
PACKAGES = ('shared_autonomy_planner', 'pusher_sim')
# the pieces as the table shows them; 'self' rows are a wrapper's time minus its parts
PIECES = (
    ('total', 'demonstration -> arm trajectory message (all)'),
    ('repair_self', 'plan_with_repair outside PushPlanner.plan'),
    ('plan_self', 'PushPlanner.plan: shape, seed, trajectory'),
    ('nlp_self', 'PushNlp.solve: walls, parameters'),
    ('problem_self', 'BuiltProblem.solve: vectors, bounds'),
    ('solver_call', 'CasADi solver call (IPOPT)'),
    ('solver_evaluations', '  of which function evaluations'),
    ('check_plan', 'check_plan'),
    ('plan_message', '/planner/plan message'),
    ('arm_motion', 'arm_motion_for_push (IK)'),
    ('arm_message', 'arm trajectory message'),
)
EVALUATIONS = ('nlp_f', 'nlp_g', 'nlp_grad_f', 'nlp_jac_g', 'nlp_hess_l', 'nlp_grad')


class Clock:
    """CPU and wall seconds per piece of one plan, wrappers nested."""

    def __init__(self):
        self.cpu, self.wall = {}, {}

    def add(self, name, cpu, wall):
        """Add a piece's seconds."""
        self.cpu[name] = self.cpu.get(name, 0.0) + cpu
        self.wall[name] = self.wall.get(name, 0.0) + wall

    def wrap(self, owner, attribute, name):
        """Time every call of ``owner.attribute`` (a function or method) as ``name``."""
        function = getattr(owner, attribute)

        def timed(*args, **kwargs):
            cpu, wall = time.thread_time(), time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.add(name, time.thread_time() - cpu, time.perf_counter() - wall)
        setattr(owner, attribute, timed)


class TimedSolver:
    """A CasADi solver Function whose calls a ``Clock`` times; the rest passes through."""

    def __init__(self, solver, clock):
        self._solver, self._clock = solver, clock

    def __call__(self, *args, **kwargs):
        """Call the solver, timed as 'solver_call'."""
        cpu, wall = time.thread_time(), time.perf_counter()
        try:
            return self._solver(*args, **kwargs)
        finally:
            self._clock.add('solver_call', time.thread_time() - cpu,
                            time.perf_counter() - wall)
            stats = self._solver.stats()
            self._clock.add('solver_evaluations',
                            sum(float(stats.get(f't_proc_{key}', 0.0)) for key in EVALUATIONS),
                            sum(float(stats.get(f't_wall_{key}', 0.0)) for key in EVALUATIONS))

    def __getattr__(self, name):
        return getattr(self._solver, name)


def worker(arguments):
    """Plan fig4_a C4 as the node does, pieces timed; print the medians as JSON."""
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    import shared_autonomy_planner
    from shared_autonomy_planner.conditions import condition_from_name
    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.nodes.messages import joint_trajectory_message
    from shared_autonomy_planner.problems.pushing import planner as planner_module
    from shared_autonomy_planner.problems.pushing.nlp import PushNlp
    from shared_autonomy_planner.problems.pushing.repair import plan_with_repair
    from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
    from shared_autonomy_planner.push_execution import (
        arm_motion_for_push,
        ArmMotionSettings,
        kinematics_for_arm,
    )
    from shared_autonomy_planner.robot.arm_config import load_arm_config
    from shared_autonomy_planner.solvers.problem import BuiltProblem
    from shared_autonomy_planner.trajectories import arm_joint_trajectory

    scenario = load_push_scenario(SCENARIO)
    demonstration = demonstration_from_joy_samples(read_joy_samples(SESSION),
                                                   scenario).starting_at_zero()
    condition = condition_from_name('C4')
    planner = planner_module.PushPlanner()
    started = time.perf_counter()
    planner.prepare(scenario, demonstration, condition)
    build_s = time.perf_counter() - started
    kinematics = kinematics_for_arm(URDF.read_text(), load_arm_config(ROBOT_CONFIG, 'right'))
    joints = dict(kinematics.home_positions)
    settings = ArmMotionSettings()

    clock = Clock()
    clock.wrap(planner_module.PushPlanner, 'plan', 'plan')
    clock.wrap(PushNlp, 'solve', 'nlp')
    clock.wrap(BuiltProblem, 'solve', 'problem')
    clock.wrap(planner_module, 'check_plan', 'check_plan')
    choose = BuiltProblem._solver
    BuiltProblem._solver = lambda self, *args: TimedSolver(choose(self, *args), clock)

    def one_plan():
        clock.cpu, clock.wall = {}, {}
        cpu, wall = time.thread_time(), time.perf_counter()
        repaired = plan_with_repair(scenario, demonstration, condition=condition,
                                    planner=planner)
        clock.add('repair', time.thread_time() - cpu, time.perf_counter() - wall)
        plan = repaired.plan
        for name, build in (
                ('plan_message', lambda: joint_trajectory_message(
                    plan.trajectory.to_joint_trajectory(), frame_id='table')),
                ('arm_motion', lambda: arm_motion_for_push(kinematics, plan.trajectory,
                                                           joints, settings))):
            piece_cpu, piece_wall = time.thread_time(), time.perf_counter()
            motion = build()
            clock.add(name, time.thread_time() - piece_cpu, time.perf_counter() - piece_wall)
        piece_cpu, piece_wall = time.thread_time(), time.perf_counter()
        joint_trajectory_message(arm_joint_trajectory(motion.joint_names, motion.times,
                                                      motion.positions, motion.velocities))
        clock.add('arm_message', time.thread_time() - piece_cpu,
                  time.perf_counter() - piece_wall)
        clock.add('total', time.thread_time() - cpu, time.perf_counter() - wall)
        pieces = {}
        for kind, seconds in (('cpu', clock.cpu), ('wall', clock.wall)):
            own = dict(seconds)
            own['repair_self'] = seconds['repair'] - seconds['plan']
            own['plan_self'] = seconds['plan'] - seconds['nlp'] - seconds['check_plan']
            own['nlp_self'] = seconds['nlp'] - seconds['problem']
            own['problem_self'] = seconds['problem'] - seconds['solver_call']
            pieces[kind] = {key: own[key] for key, _ in PIECES}
        return pieces, plan

    one_plan()   # warm-up: first calls into the built solver and the IK
    runs = []
    for _ in range(arguments.calls):
        pieces, plan = one_plan()
        runs.append(pieces)
    medians = {kind: {key: statistics.median(run[kind][key] for run in runs)
                      for key, _ in PIECES} for kind in ('cpu', 'wall')}
    json.dump({
        'imported_from': str(Path(shared_autonomy_planner.__file__).parent),
        'build_s': build_s, 'iterations': plan.stats.iterations, 'cost': plan.stats.cost,
        'success': plan.success, 'check_passed': plan.check.passed,
        'check': {item.name: item.value for item in plan.check.items},
        'medians': medians}, sys.stdout)
    return 0


def run_worker(source, arguments):
    """One worker process on the packages under ``source``: its figures as a dict."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1', OMP_NUM_THREADS='1')
    env['PYTHONPATH'] = os.pathsep.join([str(source / package) for package in PACKAGES]
                                        + [env.get('PYTHONPATH', '')])
    result = subprocess.run([sys.executable, __file__, '--worker', '--calls',
                             str(arguments.calls)], check=True, capture_output=True,
                            text=True, env=env)
    measured = json.loads(result.stdout)
    expected = source / 'shared_autonomy_planner' / 'shared_autonomy_planner'
    if Path(measured['imported_from']).resolve() != expected.resolve():
        raise RuntimeError(f'worker imported {measured["imported_from"]}, not {expected}')
    return measured


def main(argv=None):
    """Run the rounds, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--baseline', default='40fda73', help='git revision to compare with')
    parser.add_argument('--rounds', type=int, default=3, help='A/B rounds (one worker each)')
    parser.add_argument('--calls', type=int, default=5, help='timed plans per worker')
    parser.add_argument('--output', type=Path, default=RESULTS)
    parser.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    arguments = parser.parse_args(argv)
    if arguments.rounds < 1 or arguments.calls < 1:
        print('plan_profile: --rounds and --calls must be >= 1', file=sys.stderr)
        return 2
    if arguments.worker:
        return worker(arguments)
    started = datetime.datetime.now(datetime.UTC)
    loads = [os.getloadavg()[0]]
    sides = {'this tree': REPO / 'ros2_ws' / 'src'}
    rounds = {'baseline': [], 'this tree': []}
    with tempfile.TemporaryDirectory() as directory:
        try:
            sides['baseline'] = export_baseline(arguments.baseline, directory)
        except subprocess.CalledProcessError:
            print(f'plan_profile: no revision {arguments.baseline!r} in this repository',
                  file=sys.stderr)
            return 2
        for index in range(arguments.rounds):
            order = ('baseline', 'this tree') if index % 2 == 0 else ('this tree', 'baseline')
            for name in order:
                rounds[name].append(run_worker(sides[name], arguments))
                loads.append(os.getloadavg()[0])
                print(f'round {index + 1}/{arguments.rounds}: {name} done', file=sys.stderr)
    medians = {name: {kind: {key: statistics.median(run['medians'][kind][key]
                                                    for run in runs)
                             for key, _ in PIECES} for kind in ('cpu', 'wall')}
               for name, runs in rounds.items()}
    same_plan = all(run['iterations'] == rounds['baseline'][0]['iterations']
                    and run['check'] == rounds['baseline'][0]['check']
                    for runs in rounds.values() for run in runs)
    print(f'fig4_a C4, baseline {arguments.baseline} vs this tree, {arguments.rounds} rounds '
          f'x {arguments.calls} plans, load average {min(loads):.1f}-{max(loads):.1f}; '
          f'same iterations and check figures on both sides: {same_plan}')
    print('| piece | baseline CPU ms | this tree CPU ms | ratio | baseline wall ms | '
          'this tree wall ms |')
    print('|---|---|---|---|---|---|')
    rows = []
    for key, label in PIECES:
        before, after = medians['baseline']['cpu'][key], medians['this tree']['cpu'][key]
        ratio = after / before if before > 0 else float('nan')
        rows.append({'piece': key, 'what': label.strip(), 'baseline_cpu_s': before,
                     'this_tree_cpu_s': after, 'ratio_cpu': ratio,
                     'baseline_wall_s': medians['baseline']['wall'][key],
                     'this_tree_wall_s': medians['this tree']['wall'][key]})
        print(f'| {label} | {1e3 * before:.1f} | {1e3 * after:.1f} | {ratio:.2f} | '
              f'{1e3 * rows[-1]["baseline_wall_s"]:.1f} | '
              f'{1e3 * rows[-1]["this_tree_wall_s"]:.1f} |')
    iterations = {name: [run['iterations'] for run in runs] for name, runs in rounds.items()}
    print(f'IPOPT iterations: {iterations}')
    arguments.output.parent.mkdir(parents=True, exist_ok=True)
    arguments.output.write_text(json.dumps({
        'started_utc': started.isoformat(timespec='seconds'), 'machine': machine_description(),
        'load_average_1min': {'min': min(loads), 'max': max(loads)},
        'baseline_revision': arguments.baseline, 'rounds': arguments.rounds,
        'calls': arguments.calls, 'pinned_to_one_core': hasattr(os, 'sched_setaffinity'),
        'same_plan': same_plan, 'pieces': rows, 'iterations': iterations,
        'runs': rounds}, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
