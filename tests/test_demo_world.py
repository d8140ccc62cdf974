"""scripts/demo.py with a world file and MuJoCo physics, as separate processes."""

import json
import subprocess
import sys

from ros_helpers import REPO_ROOT

from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

DEMO = REPO_ROOT / 'scripts' / 'demo.py'
SCENARIO = REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml'


def test_demo_runs_the_graph_in_a_world_under_mujoco(child_env, tmp_path):
    world = tmp_path / 'world.yaml'
    world.write_text('pose_noise: {position_m: 0.003, yaw_rad: 0.03}\npose_delay_s: 0.05\n'
                     'seed: 2\n')
    result = subprocess.run(
        [sys.executable, str(DEMO), '--condition', 'C4', '--world', str(world),
         '--physics', 'mujoco', '--out', str(tmp_path / 'out'), '--timeout', '180'],
        cwd=REPO_ROOT, env=child_env, capture_output=True, text=True, timeout=900)
    output = result.stdout + result.stderr
    assert 'demo summary' in result.stdout, output
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary['physics'] == 'mujoco' and summary['world'] == str(world.resolve())
    assert 'physics' in result.stdout and str(world.resolve()) in result.stdout
    assert summary['planner_status']['stage'] == 'done', output
    assert all(code == 0 for code in summary['exit_codes'].values()), summary['exit_codes']
    goal = load_push_scenario(SCENARIO).goal
    within = (summary['box_position_error_m'] <= goal.position_tolerance
              and summary['box_yaw_error_rad'] <= goal.yaw_tolerance)
    assert summary['reached_goal'] == within
    assert result.returncode == (0 if within else 1), output
    log = (tmp_path / 'out' / 'logs' / 'nextage_sim.log').read_text()
    assert 'physics mujoco' in log and 'pose noise 0.003 m' in log


def test_demo_refuses_a_bad_world_with_exit_code_2(child_env, tmp_path):
    world = tmp_path / 'world.yaml'
    world.write_text('box: {mass: -1}\n')
    for arguments, reason in ((['--world', str(world)], 'box.mass: expected a non-negative'),
                              (['--world', str(tmp_path / 'none.yaml')], 'no such world file')):
        result = subprocess.run([sys.executable, str(DEMO), *arguments, '--out',
                                 str(tmp_path)], cwd=REPO_ROOT, env=child_env,
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, result.stderr
        assert reason in result.stderr and len(result.stderr.strip().splitlines()) == 1
