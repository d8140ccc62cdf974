"""nextage_sim with a world file through real DDS: MuJoCo physics, reset, kicks, perception."""

import numpy as np
import pytest
from test_sim_node import (
    box_xy_yaw,
    Harness,
    PUSH_HEIGHT,
    ROBOT_CONFIG,
    run_executable,
    SMALL_SCENE,
    stamp_of,
    tool_path_message,
    trajectory_message,
    URDF,
    WAIT_S,
)
import yaml

from shared_autonomy_planner.robot.arm_config import load_arm_config
from shared_autonomy_planner.robot.kinematics import RobotKinematics

WORLD_START = (0.45, 0.01, 0.0)


@pytest.fixture(scope='module')
def kinematics():
    return RobotKinematics.from_urdf_file(URDF, load_arm_config(ROBOT_CONFIG, 'right'))


def write(path, document):
    path.write_text(yaml.safe_dump(document))
    return path


def seconds(stamp):
    return stamp[0] + stamp[1] * 1e-9


@pytest.fixture
def world_harness(request, ros_context, ros_executor, tmp_path):
    """nextage_sim on the one-box scene with the world and physics of the test's param."""
    from rclpy.parameter import Parameter

    physics, world = request.param
    scene = write(tmp_path / 'one_box.yaml', SMALL_SCENE)
    world_file = write(tmp_path / 'world.yaml', world)
    harness = Harness(ros_context, ros_executor, scene, extra_parameters=[
        Parameter('physics', value=physics), Parameter('world', value=str(world_file))])
    harness.wait_connected()
    try:
        yield harness
    finally:
        harness.close()


def reset(harness):
    from std_srvs.srv import Trigger

    client = harness.probe.create_client(Trigger, 'nextage_sim/reset')
    assert harness.spin_until(client.service_is_ready)
    future = client.call_async(Trigger.Request())
    assert harness.spin_until(future.done)
    return future.result()


MUJOCO_WORLD = ('mujoco', {'friction': {'pusher_box': 0.2, 'box_table': 0.3},
                           'box': {'start': list(WORLD_START), 'mass': 1.2}})


@pytest.mark.parametrize('world_harness', [MUJOCO_WORLD], indirect=True)
def test_mujoco_world_box_moves_when_the_tool_pushes_it_and_reset_restores_it(
        world_harness, kinematics):
    harness = world_harness
    status = harness.status()
    assert status['physics'] == 'mujoco'
    assert float(status['box_x']) == pytest.approx(WORLD_START[0], abs=1e-4)
    assert float(status['box_y']) == pytest.approx(WORLD_START[1], abs=1e-4)
    home = dict(kinematics.home_positions)
    first_box = len(harness.received['box'])
    y = WORLD_START[1]
    push, _ = tool_path_message(kinematics, home, [
        (0.36, y, 0.10), (0.36, y, PUSH_HEIGHT), (0.44, y, PUSH_HEIGHT), (0.44, y, 0.10)],
        speed=0.05)
    harness.run_to_done(push)
    boxes = np.array([box_xy_yaw(m) for m in harness.received['box'][first_box:]])
    assert np.allclose(boxes[0], WORLD_START, atol=1e-4)    # untouched before the push
    moved = boxes[-1] - np.array(WORLD_START)
    assert moved[0] > 0.02                                  # pushed along +x
    assert abs(moved[1]) < 0.005 and abs(moved[2]) < 0.05  # a centred push: straight
    assert harness.spin_until(lambda: float(harness.status()['box_x']) ==
                              pytest.approx(boxes[-1][0], abs=1e-4))
    assert harness.status()['physics_problems'] == '0'
    # A trajectory running when reset is asked is stopped first.
    running, _ = tool_path_message(kinematics, home, [(0.40, -0.05, 0.10),
                                                      (0.40, -0.10, 0.10)], speed=0.02)
    harness.send(running)
    assert harness.spin_until(lambda: harness.status()['trajectory_state'] == 'tracking')
    answer = reset(harness)
    assert answer.success
    assert answer.message.startswith('stopped the running trajectory, box back at its '
                                     'start (0.450, 0.010, 0.000), arm at home')
    assert harness.spin_until(lambda: harness.status()['trajectory_state'] == 'idle')
    status = harness.status()
    assert float(status['box_x']) == pytest.approx(WORLD_START[0], abs=1e-4)
    assert float(status['box_y']) == pytest.approx(WORLD_START[1], abs=1e-4)
    positions = harness.positions()
    assert all(positions[name] == pytest.approx(home[name], abs=1e-9) for name in home)


KICK = {'t': 1.0, 'dx': 0.02, 'dy': 0.0, 'dyaw': 0.0}
SEEN_WORLD = ('model', {'pose_noise': {'position_m': 0.002, 'yaw_rad': 0.02},
                        'pose_delay_s': 0.2, 'disturbances': [KICK], 'seed': 3})


@pytest.mark.parametrize('world_harness', [SEEN_WORLD], indirect=True)
def test_a_kick_comes_at_its_time_and_box_pose_shows_noise_and_delay(world_harness,
                                                                     kinematics):
    from rcl_interfaces.msg import Log

    harness = world_harness
    followed = []
    harness.probe.create_subscription(
        Log, 'rosout', lambda m: followed.append(seconds((m.stamp.sec, m.stamp.nanosec)))
        if m.name == 'nextage_sim' and m.msg.startswith('following') else None, 100)
    start = np.array(SMALL_SCENE['box']['start'])
    assert harness.spin_until(lambda: len(harness.received['box']) >= 150)
    quiet = np.array([box_xy_yaw(m) for m in harness.received['box']])
    # Before any trajectory there is no disturbance clock: the box stays, /box/pose scatters.
    np.testing.assert_allclose(np.std(quiet, axis=0), (0.002, 0.002, 0.02), rtol=0.35)
    np.testing.assert_allclose(np.mean(quiet, axis=0), start, atol=0.002)
    assert float(harness.status()['box_x']) == pytest.approx(start[0], abs=1e-9)
    names = list(kinematics.joint_names[:1])
    home = [kinematics.home_positions[names[0]]]
    first_status = len(harness.received['status'])
    first_box = len(harness.received['box'])
    harness.send(trajectory_message(names, [3.0], [home]))
    assert harness.spin_until(
        lambda: followed and float(harness.status()['box_x']) > start[0] + 0.015)
    # /box/pose lags the truth by its delay: wait until it shows the kick too
    assert harness.spin_until(lambda: any(
        m.pose.position.x > start[0] + 0.012 for m in harness.received['box'][first_box:]))
    statuses = [(seconds(stamp_of(m)), float({p.key: p.value for p in m.status[0].values}
                                              ['box_x']))
                for m in harness.received['status'][first_status:]]
    before = max(t for t, x in statuses if x == pytest.approx(start[0], abs=1e-9))
    after = min(t for t, x in statuses if x == pytest.approx(start[0] + 0.02, abs=1e-9))
    # The truth jumps 1 s after the trajectory was accepted ...
    assert before - 0.02 <= followed[0] + KICK['t'] <= after + 0.02
    # ... and /box/pose shows it 0.2 s later (6 sigma of the noise above the old pose).
    seen = next(seconds(stamp_of(m)) for m in harness.received['box'][first_box:]
                if m.pose.position.x > start[0] + 0.012)
    assert before + 0.2 - 0.02 <= seen <= after + 0.2 + 0.02


@pytest.mark.parametrize(('world', 'arguments', 'message'), [
    ('friction: {pusher_box: -0.1}\n', [], 'friction.pusher_box: expected a non-negative'),
    ('box: {sizes: [0.1, 0.1]}\n', [], 'unknown key box.sizes'),
    ('disturbances: [{t: 1, dx: fast}]\n', [], 'disturbances[0].dx: expected a finite'),
    ('', ['-p', 'physics:=bullet'], 'parameter physics must be one of model, mujoco'),
])
def test_a_bad_world_file_or_physics_exits_2_with_one_line(child_env, tmp_path, world,
                                                          arguments, message):
    path = tmp_path / 'world.yaml'
    path.write_text(world)
    child = run_executable(['--ros-args', '--params-file', 'config/nextage_sim.yaml',
                            '-p', f'world:={path}', *arguments], child_env)
    _, errors = child.communicate(timeout=WAIT_S)
    assert child.returncode == 2, errors
    assert message in errors
    assert len(errors.strip().splitlines()) == 1, errors
