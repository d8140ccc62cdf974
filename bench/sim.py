"""Speed of the simulated cell: physics plus FK steps per second, IK time per waypoint.

Pinned to one core (and single-threaded BLAS), it measures on the shipped Nextage
description with config/robot.yaml's right arm and the fig4_channel scene:

- core step: forward kinematics of the tool plus one ``push_step`` with the tool pushing
  the box (the box in contact at every step); target at least 1,000 steps per second;
- simulator step: what nextage_sim does per 100 Hz tick (tracking with velocity clamping,
  FK, the box world's substeps of at most 2 ms), while pushing; its real-time factor;
- MuJoCo physics (``physics: mujoco``): one 100 Hz tick of the MuJoCo box world (five 2 ms
  substeps) with the tool pushing the box, and the whole simulator tick with it; target
  real time with room to spare (real-time factor well above 1 at 100 Hz);
- IK per waypoint: the warm-started tool-path IK along a pushing path of the scene's kind
  (one waypoint after the other, each timed); target median at most 1 ms; and cold solves
  from home over the whole pushing area, for comparison.

Timings on a shared machine are noisy: compare ratios measured in one run. Prints a table
and writes bench/results/sim.json.

    python bench/sim.py [--repeats 5]
"""

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('OMP_NUM_THREADS', '1')

import argparse  # noqa: E402 - BLAS threads are set before numpy loads
import datetime  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from machine import machine_description  # noqa: E402
import numpy as np  # noqa: E402

from pusher_sim.arm_trajectory import validate_arm_trajectory  # noqa: E402
from pusher_sim.mujoco_world import MujocoBoxWorld  # noqa: E402
from pusher_sim.simulation import NextageSimulation  # noqa: E402
from shared_autonomy_planner.problems.pushing.physics import (  # noqa: E402
    push_step,
    PushParams,
)
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario  # noqa: E402
from shared_autonomy_planner.robot.arm_config import load_arm_config  # noqa: E402
from shared_autonomy_planner.robot.kinematics import RobotKinematics  # noqa: E402
from shared_autonomy_planner.trajectories import JointTrajectoryLists  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]
RESULTS = REPO_ROOT / 'bench' / 'results' / 'sim.json'
URDF = REPO_ROOT / 'ros2_ws' / 'src' / 'pusher_sim' / 'urdf' / 'nextage.urdf'
SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'
ROBOT_CONFIG = REPO_ROOT / 'config' / 'robot.yaml'


def pushing_path(scenario, height, spacing=0.002, raised=0.10):
    """Down behind the box's +y face, push it along -y, then lift: (N, 3) table points."""
    x, y = scenario.box.start[:2]
    behind = y + scenario.box.size[1] / 2 + scenario.pusher.radius + 0.01
    corners = np.array([(x, behind, height + raised), (x, behind, height),
                        (x, behind - 0.08, height), (x, behind - 0.08, height + raised)])
    points = [corners[0]]
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        count = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        points += [a + (b - a) * (i / count) for i in range(1, count + 1)]
    return np.array(points)


def time_core_steps(kinematics, scenario, steps):
    """FK of the tool + one push_step, the tool in contact: seconds per step."""
    params = PushParams.from_scenario(scenario)
    q = kinematics.joint_vector(kinematics.home_positions)
    box = np.array(scenario.box.start, dtype=float)
    pusher = box[:2] + (0.0, params.half_size[1] + params.pusher_radius)   # on the +y face
    velocity = np.array([0.0, -0.05])
    contacts = 0
    start = time.perf_counter()
    for _ in range(steps):
        kinematics.tool_in_table_from_vector(q)
        result = push_step(box, pusher, velocity, 0.002, params)
        box, pusher = result.box_pose, result.pusher_xy
        contacts += result.in_contact
    elapsed = time.perf_counter() - start
    return elapsed / steps, contacts


def time_mujoco_ticks(scenario, ticks, dt=0.01):
    """MujocoBoxWorld steps of ``dt`` (2 ms substeps), the tool pushing the box along -y:
    seconds per tick, share of ticks in contact."""
    world = MujocoBoxWorld(scenario, max_substep_s=0.002)
    x, y, _ = scenario.box.start
    behind = y + scenario.box.size[1] / 2 + scenario.pusher.radius + 0.002
    tool = np.array([x, behind, 0.02])
    world.step(tool, 0.0)
    contacts = 0
    start = time.perf_counter()
    for tick in range(ticks):
        tool[1] = behind - 0.02 * dt * (tick + 1)    # 2 cm/s: the box stays in reach
        contacts += world.step(tool, dt).in_contact
    elapsed = time.perf_counter() - start
    return elapsed / ticks, contacts / ticks


def time_simulator_steps(kinematics, scenario, points, speed=0.05, physics='model'):
    """A whole push in nextage_sim's steps (100 Hz): seconds per step, contact steps."""
    start_positions = dict(kinematics.home_positions)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    times = 1.0 + np.concatenate([[0.0], np.cumsum(steps) / speed])
    solution = kinematics.solve_tool_path(points[:, :2], times, start_positions,
                                          heights=points[:, 2])
    lists = JointTrajectoryLists(
        joint_names=solution.joint_names, times=tuple(times),
        positions=tuple(tuple(row) for row in solution.positions), velocities=())
    limits = {name: (kinematics.lower_limits[name], kinematics.upper_limits[name])
              for name in kinematics.joint_names}
    trajectory = validate_arm_trajectory(lists, ((),) * len(times), ((),) * len(times),
                                         0.0, 0.0, limits)
    sim = NextageSimulation(kinematics, scenario, start_positions, physics=physics)
    sim.accept(trajectory)
    dt = 0.01
    count = int(np.ceil((times[-1] + 0.5) / dt))
    durations, in_contact = [], []
    for index in range(1, count + 1):
        begin = time.perf_counter()
        step = sim.step(index * dt, dt)
        durations.append(time.perf_counter() - begin)
        in_contact.append(step.box.in_contact)
    moved = float(np.linalg.norm(sim.box.box_pose[:2] - np.array(scenario.box.start[:2])))
    return np.array(durations), np.array(in_contact), moved


def time_ik_waypoints(kinematics, points):
    """Warm-started IK along the path, one waypoint at a time: seconds per waypoint."""
    current = dict(kinematics.home_positions)
    durations, iterations = [], []
    for index, point in enumerate(points):
        begin = time.perf_counter()
        solution = kinematics.solve_tool_path(point[None, :2], [0.0], current,
                                              heights=[point[2]])
        durations.append(time.perf_counter() - begin)
        iterations.append(int(solution.iterations[0]))
        current.update(zip(solution.joint_names, solution.positions[0], strict=True))
        if index == 0:   # the first waypoint comes from home, not from a neighbour
            durations.pop()
            iterations.pop()
    return durations, iterations


def time_ik_path(kinematics, points):
    """One solve_tool_path call over the whole path: seconds per waypoint."""
    times = np.arange(len(points)) * 0.04
    begin = time.perf_counter()
    kinematics.solve_tool_path(points[:, :2], times, dict(kinematics.home_positions),
                               heights=points[:, 2])
    return (time.perf_counter() - begin) / len(points)


def time_ik_cold(kinematics, height):
    """IK from home to each point of a 2 cm grid of the pushing area: seconds per solve."""
    durations = []
    for x in np.linspace(0.31, 0.59, 15):
        for y in np.linspace(-0.21, 0.17, 20):
            begin = time.perf_counter()
            kinematics.solve_tool_path([[x, y]], [0.0], dict(kinematics.home_positions),
                                       heights=[height])
            durations.append(time.perf_counter() - begin)
    return durations


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5, help='repetitions of each timing')
    parser.add_argument('--core-steps', type=int, default=5000,
                        help='FK + push_step steps per repetition')
    parser.add_argument('--mujoco-ticks', type=int, default=500,
                        help='MuJoCo 100 Hz ticks per repetition')
    parser.add_argument('--out', type=Path, default=RESULTS, help='JSON file to write')
    arguments = parser.parse_args()
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    config = load_arm_config(ROBOT_CONFIG, 'right')
    kinematics = RobotKinematics.from_urdf_file(URDF, config)
    scenario = load_push_scenario(SCENARIO)
    points = pushing_path(scenario, config.tool_height)

    core, simulator, pushing, ik_waypoint, ik_path, ik_cold = [], [], [], [], [], []
    mujoco_tick, mujoco_simulator, mujoco_pushing = [], [], []
    mujoco_contact_share = 0.0
    contacts = sim_contacts = 0
    moved = 0.0
    iterations = []
    for _ in range(arguments.repeats):
        per_step, contacts = time_core_steps(kinematics, scenario, arguments.core_steps)
        core.append(per_step)
        durations, in_contact, moved = time_simulator_steps(kinematics, scenario, points)
        simulator.append(float(durations.mean()))
        pushing.append(float(np.median(durations[in_contact])))
        sim_contacts = int(in_contact.sum())
        per_tick, mujoco_contact_share = time_mujoco_ticks(scenario, arguments.mujoco_ticks)
        mujoco_tick.append(per_tick)
        durations_mj, in_contact_mj, _ = time_simulator_steps(kinematics, scenario, points,
                                                              physics='mujoco')
        mujoco_simulator.append(float(durations_mj.mean()))
        mujoco_pushing.append(float(np.median(durations_mj[in_contact_mj])))
        durations, iterations = time_ik_waypoints(kinematics, points)
        ik_waypoint.extend(durations)
        ik_path.append(time_ik_path(kinematics, points))
        ik_cold.extend(time_ik_cold(kinematics, config.tool_height))

    core_rate = 1.0 / statistics.median(core)
    sim_rate = 1.0 / statistics.median(simulator)
    pushing_rate = 1.0 / statistics.median(pushing)
    mujoco_tick_rate = 1.0 / statistics.median(mujoco_tick)
    mujoco_sim_rate = 1.0 / statistics.median(mujoco_simulator)
    mujoco_pushing_rate = 1.0 / statistics.median(mujoco_pushing)
    results = {
        'date_utc': datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds'),
        'machine': machine_description(),
        'pinned_to_one_core': hasattr(os, 'sched_setaffinity'),
        'repeats': arguments.repeats,
        'core_step': {
            'what': 'tool FK + one push_step, tool pushing the box',
            'steps_per_s': core_rate, 'target_steps_per_s': 1000,
            'steps_in_contact_share': contacts / arguments.core_steps},
        'simulator_step': {
            'what': 'nextage_sim tick: tracking + FK + box substeps (<= 2 ms) at dt 0.01 s',
            'steps_per_s': sim_rate, 'real_time_factor_at_100_hz': sim_rate / 100.0,
            'steps_per_s_while_pushing': pushing_rate,
            'steps': len(durations), 'steps_in_contact': sim_contacts, 'box_moved_m': moved},
        'mujoco_tick': {
            'what': 'MujocoBoxWorld.step of 0.01 s (five 2 ms substeps), tool pushing',
            'ticks_per_s': mujoco_tick_rate, 'substeps_per_s': 5 * mujoco_tick_rate,
            'real_time_factor_at_100_hz': mujoco_tick_rate / 100.0,
            'ticks_in_contact_share': mujoco_contact_share,
            'target_real_time_factor': '> 1 with room to spare'},
        'mujoco_simulator_step': {
            'what': 'nextage_sim tick with physics mujoco: tracking + FK + MuJoCo substeps',
            'steps_per_s': mujoco_sim_rate,
            'real_time_factor_at_100_hz': mujoco_sim_rate / 100.0,
            'steps_per_s_while_pushing': mujoco_pushing_rate},
        'ik_per_waypoint': {
            'what': 'warm-started tool-path IK, 2 mm apart along a push with approach',
            'waypoints': len(ik_waypoint), 'median_ms': 1e3 * statistics.median(ik_waypoint),
            'p95_ms': 1e3 * float(np.percentile(ik_waypoint, 95)),
            'median_iterations': statistics.median(iterations),
            'max_iterations': max(iterations), 'target_median_ms': 1.0,
            'whole_path_call_ms_per_waypoint': 1e3 * statistics.median(ik_path)},
        'ik_cold_from_home': {
            'what': 'IK from home to each point of a 2 cm grid of the pushing area',
            'solves': len(ik_cold), 'median_ms': 1e3 * statistics.median(ik_cold),
            'p95_ms': 1e3 * float(np.percentile(ik_cold, 95))},
    }
    rows = [
        ('core step (FK + push_step, in contact)', f'{core_rate:,.0f} steps/s', '>= 1,000'),
        ('simulator tick, whole push (mean)', f'{sim_rate:,.0f} steps/s',
         f'RTF {sim_rate / 100.0:.0f} at 100 Hz'),
        ('simulator tick while pushing (median)', f'{pushing_rate:,.0f} steps/s', ''),
        ('MuJoCo tick, 5 x 2 ms substeps, pushing', f'{mujoco_tick_rate:,.0f} ticks/s',
         f'RTF {mujoco_tick_rate / 100.0:.1f} at 100 Hz (> 1)'),
        ('simulator tick, mujoco, whole push (mean)', f'{mujoco_sim_rate:,.0f} steps/s',
         f'RTF {mujoco_sim_rate / 100.0:.1f} at 100 Hz'),
        ('simulator tick, mujoco, while pushing', f'{mujoco_pushing_rate:,.0f} steps/s', ''),
        ('IK per waypoint, warm-started (median)',
         f'{results["ik_per_waypoint"]["median_ms"]:.3f} ms', '<= 1 ms'),
        ('IK per waypoint, warm-started (p95)', f'{results["ik_per_waypoint"]["p95_ms"]:.3f} ms',
         ''),
        ('IK whole-path call, per waypoint',
         f'{results["ik_per_waypoint"]["whole_path_call_ms_per_waypoint"]:.3f} ms', ''),
        ('IK cold from home (median)', f'{results["ik_cold_from_home"]["median_ms"]:.3f} ms',
         ''),
    ]
    width = max(len(row[0]) for row in rows)
    print(f'{"measure".ljust(width)}  {"value":>16}  target')
    for name, value, target in rows:
        print(f'{name.ljust(width)}  {value:>16}  {target}')
    print(f'machine: {results["machine"]["cpu"]}, one core, {arguments.repeats} repeats')
    arguments.out.parent.mkdir(parents=True, exist_ok=True)
    arguments.out.write_text(json.dumps(results, indent=2) + '\n')
    print(f'wrote {arguments.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
