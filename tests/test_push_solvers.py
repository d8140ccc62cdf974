"""Pushing on the problem builder: IPOPT and fatrop from one declaration, the planner's
built problems, mode-pattern overrides and the fixed-faces treatment."""

from pathlib import Path

import numpy as np
import pytest

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.joystick import (
    demonstration_from_joy_samples,
    read_joy_samples,
)
from shared_autonomy_planner.problems.pushing.planner import PushPlanner
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.trajectories import ContactMode

REPO = Path(__file__).resolve().parents[1]
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO / 'data' / 'sessions' / 'fig4_a'


@pytest.fixture(scope='module')
def planner():
    return PushPlanner()


@pytest.fixture(scope='module')
def c4_ipopt(planner, fig4_short, demonstration):
    return planner.plan(fig4_short, demonstration, condition_from_name('C4'), 'ipopt')


def _pattern(plan):
    trajectory = plan.trajectory
    return tuple((int(face), ContactMode(int(mode)))
                 for face, mode in zip(trajectory.face[:-1], trajectory.mode[:-1], strict=True))


def test_ipopt_and_fatrop_plan_the_same_c4_push():
    """fig4 with its 60 intervals and session fig4_a (at 45 intervals the two solvers end
    at different local optima that both pass the check)."""
    scenario = load_push_scenario(FIG4)
    demonstration = demonstration_from_joy_samples(read_joy_samples(SESSION), scenario)
    planner = PushPlanner()
    c4_ipopt = planner.plan(scenario, demonstration, condition_from_name('C4'), 'ipopt')
    fatrop = planner.plan(scenario, demonstration, condition_from_name('C4'), 'fatrop')
    assert c4_ipopt.success, c4_ipopt.failure_reason
    assert fatrop.success, fatrop.failure_reason
    assert (c4_ipopt.stats.solver, fatrop.stats.solver) == ('ipopt', 'fatrop')
    assert fatrop.stats.iterations > 0
    ours, theirs = fatrop.trajectory, c4_ipopt.trajectory
    np.testing.assert_allclose(ours.box_pose, theirs.box_pose, atol=1e-5)
    np.testing.assert_allclose(ours.pusher_xy, theirs.pusher_xy, atol=1e-5)
    assert fatrop.stats.cost == pytest.approx(c4_ipopt.stats.cost, rel=1e-4)
    np.testing.assert_array_equal(ours.face, theirs.face)


def test_the_planner_keeps_one_built_problem_per_shape(fig4_short, demonstration):
    planner = PushPlanner()
    first = planner.plan(fig4_short, demonstration, condition_from_name('C4'))
    second = planner.plan(fig4_short, demonstration, condition_from_name('C4'))
    assert planner.shapes_built == 1
    assert second.stats.iterations == first.stats.iterations
    np.testing.assert_array_equal(second.trajectory.box_pose, first.trajectory.box_pose)


def test_a_pattern_override_equal_to_z_h_plans_the_same_push(planner, fig4_short,
                                                             demonstration, c4_ipopt):
    again = planner.plan(fig4_short, demonstration, condition_from_name('C4'),
                         pattern=_pattern(c4_ipopt))
    assert again.stats.iterations == c4_ipopt.stats.iterations
    np.testing.assert_allclose(again.trajectory.box_pose, c4_ipopt.trajectory.box_pose,
                               atol=1e-12)


def test_a_modified_pattern_is_planned_as_given(planner, fig4_short, demonstration,
                                                c4_ipopt):
    pattern = list(_pattern(c4_ipopt))
    contact = [k for k, (face, _) in enumerate(pattern) if face >= 0]
    last = contact[-1]
    pattern[last] = (-1, ContactMode.NONE)     # the push ends one interval earlier
    plan = planner.plan(fig4_short, demonstration, condition_from_name('C4'),
                        pattern=tuple(pattern))
    assert plan.stats.converged, plan.stats.status
    assert _pattern(plan) == tuple(pattern)
    assert plan.trajectory.forces[last, 0] == 0.0


def test_fixed_faces_keep_the_faces_and_leave_stick_or_slide_to_the_solver(
        planner, fig4_short, demonstration, c4_ipopt):
    plan = planner.plan(fig4_short, demonstration, condition_from_name('C4'),
                        free_slip=True)
    assert plan.success, plan.failure_reason
    np.testing.assert_array_equal(plan.trajectory.face, c4_ipopt.trajectory.face)
    touching = plan.trajectory.face[:-1] >= 0
    assert np.all(plan.trajectory.mode[:-1][touching] != ContactMode.NONE)
    assert np.all(plan.trajectory.mode[:-1][~touching] == ContactMode.NONE)
    # inside the friction cone: |f_t| <= mu f_n
    mu = fig4_short.friction.pusher_box
    forces = plan.trajectory.forces[:-1][touching]
    assert np.all(np.abs(forces[:, 1]) <= mu * forces[:, 0] + 1e-6)


def test_bad_patterns_and_switches_raise_one_line_errors(planner, fig4_short, demonstration,
                                                         c4_ipopt):
    c4 = condition_from_name('C4')
    with pytest.raises(InputError, match='one \\(face, mode\\) per interval: 45, got 3'):
        planner.plan(fig4_short, demonstration, c4, pattern=((-1, 0),) * 3)
    with pytest.raises(InputError, match='interval 0: face 2 with mode none'):
        planner.plan(fig4_short, demonstration, c4, pattern=((2, 0),) * 45)
    with pytest.raises(InputError, match='face 0 to face 1 needs a free interval'):
        planner.plan(fig4_short, demonstration, c4,
                     pattern=((0, 1),) * 10 + ((1, 1),) * 35)
    with pytest.raises(InputError, match='needs fixed modes'):
        planner.plan(fig4_short, demonstration, condition_from_name('C2'),
                     pattern=_pattern(c4_ipopt))
    with pytest.raises(InputError, match='solved by ipopt or fatrop, not bonmin'):
        planner.plan(fig4_short, demonstration, c4, 'bonmin')
