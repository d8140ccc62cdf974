"""Where one cycle of the planner node's closed loop spends its time, piece by piece.

The node's loop (``execution: mpc``) does, every cycle: the FK of ``/joint_states`` (the
tool on the table), one ``PushTracker.cycle`` (progress, events, the horizon's reference,
the MPC's parameters and row bounds, the solve, unpacking), the IK of the horizon's pusher
path (``arm_motion_for_horizon``) and the ``JointTrajectory`` message. This script runs
that cycle without ROS on the fig4_a C4 plan in the model world (nominal), the pusher
following each horizon's path and the arm its IK, at ``--rate`` (the world waits for the
cycle: no late cycles here), and measures each piece's CPU time (``time.thread_time``)
per cycle: p50 / p95 over the cycles after the first, and the first cycle (cold) alone.

Run from the repository root with env.sh sourced:

    python bench/loop_profile.py [--rate 20] [--solver rti] [--cycles 120]
                                 [--record-horizons tests/data/loop_horizons.npz]

Prints a table and writes bench/results/loop_profile.json; ``--record-horizons`` also
writes every cycle's horizon IK input (the times, the pusher path, the arm's joints) to
an .npz, the recorded cycles on which tests/test_kinematics.py compares IK forms.
"""

import argparse
import datetime
import functools
import json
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
from shared_autonomy_planner.nodes.messages import joint_trajectory_message  # noqa: E402
from shared_autonomy_planner.problems.pushing.closed_loop import PushWorld  # noqa: E402
from shared_autonomy_planner.problems.pushing.mpc import MpcSettings  # noqa: E402
from shared_autonomy_planner.problems.pushing.planner import plan_push  # noqa: E402
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402
from shared_autonomy_planner.problems.pushing.tracking import (  # noqa: E402
    percentile,
    PushTracker,
)
from shared_autonomy_planner.push_execution import (  # noqa: E402
    arm_motion_for_horizon,
    kinematics_for_arm,
)
from shared_autonomy_planner.robot.arm_config import load_arm_config  # noqa: E402
from shared_autonomy_planner.trajectories import arm_joint_trajectory  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
URDF = REPO / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
ROBOT_CONFIG = REPO / 'ros2_ws' / 'src' / 'shared_autonomy_planner' / 'config' / 'robot.yaml'
RESULTS = REPO / 'bench' / 'results' / 'loop_profile.json'
# the tracker's and the MPC's pieces, timed where they are called (names as in the code)
TRACKER_PIECES = ('_learn_outside_face', 'face_shift', '_advance', '_tracking_error',
                  '_event', '_persistent', '_stall', 'horizon_reference')
MPC_PIECES = ('_parameters', '_row_bounds', '_guess', '_unpack')


class Timer:
    """CPU seconds per piece, per cycle."""

    def __init__(self):
        self.cycle = {}
        self.cycles = []

    def add(self, name, seconds):
        """Add ``seconds`` of CPU to ``name`` in the current cycle."""
        self.cycle[name] = self.cycle.get(name, 0.0) + seconds

    def wrap(self, owner, name, label=None):
        """Time every call of ``owner.name`` (an instance's bound method)."""
        method = getattr(owner, name)

        @functools.wraps(method)
        def timed(*args, **kwargs):
            started = time.thread_time()
            try:
                return method(*args, **kwargs)
            finally:
                self.add(label or name, time.thread_time() - started)
        setattr(owner, name, timed)

    def next_cycle(self):
        """Close the current cycle."""
        self.cycles.append(self.cycle)
        self.cycle = {}


def run(scenario, plan, kinematics, rate, cycles, solver, horizons=None):
    """The node's loop cycle ``cycles`` times; per-cycle CPU seconds of each piece.

    ``horizons``, a list, receives each cycle's horizon IK input (times, pusher path,
    joints by name)."""
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver=solver))
    timer = Timer()
    for name in TRACKER_PIECES:
        timer.wrap(tracker, name)
    for name in MPC_PIECES:
        timer.wrap(tracker.mpc, name)
    built = [tracker.mpc._problem]
    if tracker.mpc._full is not None:
        built.append(tracker.mpc._full)
    if tracker.mpc._fallback is not None:
        built.append(tracker.mpc._fallback)
    for problem in built:
        timer.wrap(problem, 'solve', 'solver calls (CasADi)')
    world = PushWorld(scenario)
    tracker.start(plan.trajectory)
    period = 1.0 / rate
    joints = dict(kinematics.home_positions)
    # the arm at the plan's first pusher point
    first = kinematics.solve_tool_path(plan.trajectory.pusher_xy[:1], np.array([0.0]), joints)
    joints.update(zip(first.joint_names, first.positions[0], strict=True))
    path = None
    for _ in range(cycles):
        total = time.thread_time()
        started = time.thread_time()
        kinematics.tool_in_table(joints)
        timer.add('FK of /joint_states', time.thread_time() - started)
        box, pusher = world.measure()
        started = time.thread_time()
        cycle = tracker.cycle(world.time_s, box, pusher)
        timer.add('tracker cycle (all)', time.thread_time() - started)
        if cycle.at_goal:
            timer.cycle = {}
            break
        if cycle.ok:
            solution = cycle.solution
            times = solution.dt * np.arange(len(solution.pusher_xy))
            if horizons is not None:
                horizons.append((times, np.array(solution.pusher_xy), dict(joints)))
            started = time.thread_time()
            motion = arm_motion_for_horizon(kinematics, times, solution.pusher_xy, joints)
            timer.add('horizon IK', time.thread_time() - started)
            started = time.thread_time()
            joint_trajectory_message(arm_joint_trajectory(
                motion.joint_names, motion.times, motion.positions, motion.velocities))
            timer.add('JointTrajectory message', time.thread_time() - started)
            path = (world.time_s + motion.times, solution.pusher_xy, motion)
        timer.add('node cycle (all)', time.thread_time() - total)
        timer.next_cycle()
        end = world.time_s + period
        while path is not None and world.time_s < end - 1e-9:
            t = min(world.time_s + 0.01, end)
            target = [np.interp(t, path[0], path[1][:, i]) for i in range(2)]
            world.step_to(target, t - world.time_s)
        if path is None:
            world.step_to(world.pusher_xy, period)
        else:
            # the arm where its trajectory is at the next cycle
            motion = path[2]
            at = world.time_s - path[0][0]
            joints.update({name: float(np.interp(at, motion.times, motion.positions[:, i]))
                           for i, name in enumerate(motion.joint_names)})
    return timer.cycles, tracker.record


def write_horizons(path, horizons, joint_names):
    """The recorded horizon IK inputs as one .npz: knots concatenated, ``starts`` the
    first knot of each cycle, ``joints`` (cycles, joints) in ``joint_names`` order."""
    lengths = [len(times) for times, _, _ in horizons]
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        path, times=np.concatenate([times for times, _, _ in horizons]),
        pusher_xy=np.concatenate([xy for _, xy, _ in horizons]),
        starts=np.concatenate([[0], np.cumsum(lengths)[:-1]]),
        joints=np.array([[joints[name] for name in joint_names] for _, _, joints in horizons]),
        joint_names=np.array(joint_names))


def main(argv=None):
    """Run the loop; print the table of pieces; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate', type=float, default=20.0)
    parser.add_argument('--solver', default='rti', choices=('rti', 'fatrop', 'ipopt'))
    parser.add_argument('--cycles', type=int, default=120)
    parser.add_argument('--output', type=Path, default=RESULTS)
    parser.add_argument('--record-horizons', type=Path, default=None,
                        help="write each cycle's horizon IK input to this .npz")
    options = parser.parse_args(argv)
    if options.cycles < 2 or not 0.0 < options.rate <= 200.0:
        print('loop_profile: --cycles must be >= 2 and --rate in (0, 200]', file=sys.stderr)
        return 2
    started = datetime.datetime.now(datetime.UTC)
    machine = machine_description()
    scenario = load_push_scenario(SCENARIO)
    demonstration = demonstration_from_joy_samples(
        read_joy_samples(REPO / 'data' / 'sessions' / 'fig4_a'), scenario)
    plan = plan_push(scenario, demonstration, condition_from_name('C4'))
    if not plan.success:
        print('loop_profile: the fig4_a C4 plan failed', file=sys.stderr)
        return 1
    kinematics = kinematics_for_arm(URDF.read_text(), load_arm_config(ROBOT_CONFIG, 'right'))
    horizons = [] if options.record_horizons is not None else None
    cycles, record = run(scenario, plan, kinematics, options.rate, options.cycles,
                         options.solver, horizons)
    if horizons:
        write_horizons(options.record_horizons, horizons, kinematics.joint_names)
    names = ['node cycle (all)', 'FK of /joint_states', 'tracker cycle (all)',
             *TRACKER_PIECES, *MPC_PIECES, 'solver calls (CasADi)', 'horizon IK',
             'JointTrajectory message']
    rows = {}
    print(f'{len(cycles)} cycles, {record.replans} re-plans, {record.failed_cycles} failed')
    print('| piece | CPU p50 / p95 ms (warm cycles) | first cycle ms |')
    print('|---|---|---|')
    for name in names:
        warm = [cycle.get(name, 0.0) for cycle in cycles[1:]]
        first = cycles[0].get(name, 0.0) if cycles else float('nan')
        rows[name] = {'p50_s': percentile(warm, 50), 'p95_s': percentile(warm, 95),
                      'first_s': first}
        print(f'| {name} | {1000 * rows[name]["p50_s"]:.2f} / {1000 * rows[name]["p95_s"]:.2f}'
              f' | {1000 * first:.2f} |')
    options.output.parent.mkdir(parents=True, exist_ok=True)
    options.output.write_text(json.dumps({
        'started_utc': started.isoformat(timespec='seconds'), 'machine': machine,
        'rate_hz': options.rate, 'solver': options.solver, 'cycles': len(cycles),
        'replans': record.replans, 'failed_cycles': record.failed_cycles,
        'pieces_cpu_s': rows}, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
