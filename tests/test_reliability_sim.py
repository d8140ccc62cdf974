"""Issue 14 item 2: no trajectory can put a non-finite value into nextage_sim's state."""
# ruff: noqa: F811 - the fixtures of test_sim_core and test_sim_node, used by name

import math

import numpy as np
import pytest
from test_sim_core import arm_limits, lists, scenario  # noqa: F401
from test_sim_node import harness, kinematics, scene_file, trajectory_message  # noqa: F401

from pusher_sim.arm_trajectory import validate_arm_trajectory
from pusher_sim.simulation import NextageSimulation
from shared_autonomy_planner.errors import InputError


def test_point_velocities_above_the_joint_limit_are_refused(kinematics):
    chest = kinematics.home_positions['CHEST_JOINT0']
    content = lists(names=('CHEST_JOINT0',), times=(2.0, 4.0),
                    positions=((chest + 0.1,), (chest + 0.2,)),
                    velocities=((1e308,), (0.0,)))
    with pytest.raises(InputError, match=r'point 0: joint CHEST_JOINT0 velocity 1e\+308 rad/s '
                                         r'is above its limit'):
        validate_arm_trajectory(content, ((),) * 2, ((),) * 2, 0.0, 0.0,
                                arm_limits(kinematics), dict(kinematics.velocity_limits))


def test_a_reference_that_overflows_is_abandoned_and_the_state_stays_finite(kinematics,
                                                                             scenario):
    sim = NextageSimulation(kinematics, scenario, kinematics.home_positions)
    home = sim.positions
    chest = kinematics.home_positions['CHEST_JOINT0']
    # Within every limit, but velocity x segment duration overflows the cubic spline.
    content = lists(names=('CHEST_JOINT0',), times=(1.5e308, 1.6e308),
                    positions=((chest + 0.1,), (chest + 0.1,)), velocities=((1.5,), (0.0,)))
    sim.accept(validate_arm_trajectory(content, ((),) * 2, ((),) * 2, 0.0, 0.0,
                                       arm_limits(kinematics),
                                       dict(kinematics.velocity_limits)))
    states = []
    for index in range(1, 50):
        step = sim.step(index * 0.01, 0.01)
        states.append(step.trajectory_state)
        assert np.all(np.isfinite(step.positions)) and np.all(np.isfinite(step.velocities))
        assert np.all(np.isfinite(step.tool_in_table))
    assert states[-1] == 'aborted' and 'not finite' in sim.aborted
    np.testing.assert_allclose(sim.positions, home)


def test_huge_velocities_are_refused_and_later_trajectories_still_finish(harness,
                                                                        kinematics):
    chest = kinematics.home_positions['CHEST_JOINT0']
    warnings = len(harness.received['warnings'])
    harness.send(trajectory_message(['CHEST_JOINT0'], [2.0, 4.0],
                                    [[chest + 0.1], [chest + 0.2]],
                                    velocities=[[1e308], [0.0]]))
    assert harness.spin_until(lambda: len(harness.received['warnings']) > warnings)
    warning = harness.received['warnings'][-1]
    assert warning.startswith('rejected trajectory: ') and 'above its limit' in warning
    flowing = len(harness.received['joint_states'])
    assert harness.spin_until(lambda: len(harness.received['joint_states']) >= flowing + 50)
    for message in harness.received['joint_states']:
        assert all(math.isfinite(v) for v in (*message.position, *message.velocity))
    assert math.isfinite(float(harness.status()['tool_height_m']))
    harness.run_to_done(trajectory_message(['CHEST_JOINT0'], [0.5], [[chest + 0.05]]))
    assert harness.positions()['CHEST_JOINT0'] == pytest.approx(chest + 0.05, abs=1e-9)
