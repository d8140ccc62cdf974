"""Issue 14 item 6: nextage_sim's per-step conversions hold memory flat."""

import numpy as np
import pinocchio as pin
import pytest

from shared_autonomy_planner.robot.rotations import quaternion_from_matrix


def _resident_bytes():
    with open('/proc/self/statm') as statm:
        return int(statm.read().split()[1]) * 4096


def _random_rotations(count, seed=0):
    rng = np.random.default_rng(seed)
    rotations = [pin.Quaternion(*q).normalized().toRotationMatrix()
                 for q in rng.normal(size=(count, 4))]
    # Half turns about each axis: the branches where the trace is -1.
    rotations += [np.diag(d) for d in ((1.0, -1.0, -1.0), (-1.0, 1.0, -1.0),
                                       (-1.0, -1.0, 1.0))]
    return rotations


def test_quaternion_matches_pinocchio_up_to_sign():
    for rotation in _random_rotations(500):
        x, y, z, w = quaternion_from_matrix(rotation)
        assert w >= 0.0
        back = pin.Quaternion(w, x, y, z).toRotationMatrix()
        np.testing.assert_allclose(back, rotation, atol=1e-12)


def test_quaternion_refuses_non_finite_matrices():
    with pytest.raises(ValueError, match='finite 3x3'):
        quaternion_from_matrix(np.full((3, 3), np.nan))


def test_pose_conversion_of_the_sim_node_does_not_leak():
    from pusher_sim.nextage_sim_node import _quaternion

    rotation = _random_rotations(1)[0]
    for _ in range(2000):
        _quaternion(rotation)
    before = _resident_bytes()
    calls = 200_000          # over half an hour of /pusher/pose at 100 Hz
    for _ in range(calls):
        _quaternion(rotation)
    grown = _resident_bytes() - before
    # pin.Quaternion(matrix) kept about 80 bytes per call: 16 MB here.
    assert grown < 2_000_000, f'{grown} bytes after {calls} conversions'
