"""Planning pushes: the CasADi model against the NumPy one, conditions, the check, sa-plan."""

from dataclasses import asdict, replace
import json
import math
from pathlib import Path
import subprocess

import casadi as ca
import numpy as np
import pytest
from straight_push import STRAIGHT as SHORT_STRAIGHT
from straight_push import straight_reference
import yaml

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.joystick import (
    write_joy_session,
)
from shared_autonomy_planner.problems.pushing.check import check_plan, integrate_interval
from shared_autonomy_planner.problems.pushing.cli import load_operator_demonstration
from shared_autonomy_planner.problems.pushing.contact import FixedContacts, FreeContacts
from shared_autonomy_planner.problems.pushing.model import PushModel
from shared_autonomy_planner.problems.pushing.nlp import solver_choice
from shared_autonomy_planner.problems.pushing.physics import (
    body_twist,
    contact_jacobian,
    contact_point,
    face_gaps,
    FACE_TANGENTS,
    project_out_of_box,
    push_step,
    PushParams,
    rotation,
)
from shared_autonomy_planner.problems.pushing.planner import (
    _goal_blended,
    _reference,
    plan_push,
    PushPlanner,
    speed_retimed,
)
from shared_autonomy_planner.problems.pushing.scenario import (
    box_circle_distance,
    load_push_scenario,
)
from shared_autonomy_planner.problems.pushing.settings import (
    CheckSettings,
    load_push_settings,
    PushSettings,
    TimeLimitSettings,
)
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory

REPO = Path(__file__).resolve().parents[1]
FIG4 = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
SESSION = REPO / 'data' / 'sessions' / 'fig4_a'
# a short straight push with the pusher touching the -x face and one circle nearby
STRAIGHT = {
    'task': 'pushing', 'name': 'straight',
    'box': {'size': [0.09, 0.09], 'start': [0.40, 0.0, 0.0]},
    'pusher': {'radius': 0.008, 'start': [0.34, 0.0], 'max_speed': 0.1},
    'friction': {'pusher_box': 0.3, 'box_table': 0.35},
    'goal': {'pose': [0.46, 0.01, 0.0]},
    'workspace': {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]},
    'obstacles': [{'center': [0.45, 0.10], 'radius': 0.02}],
    'horizon': {'intervals': 12, 'duration': 2.0},
}


@pytest.fixture(scope='module')
def c4_plan(fig4_short, demonstration):
    return plan_push(fig4_short, demonstration, condition_from_name('C4'))


def test_casadi_model_equals_the_numpy_model_on_random_states():
    params = PushParams(half_size=(0.045, 0.06), limit_radius=0.04, mu_p=0.3,
                        pusher_radius=0.008)
    model = PushModel(params)
    rng = np.random.default_rng(3)
    for _ in range(20):
        box = rng.normal(0.0, [0.1, 0.1, 1.0])
        pusher = box[:2] + rng.normal(0.0, 0.08, 2)
        velocity, force = rng.normal(0.0, 0.05, 2), np.abs(rng.normal(0.0, 0.05, 2))
        gaps, coordinates = face_gaps(box, pusher, params)
        casadi_gaps, casadi_coordinates = model.face_gaps(box, pusher)
        np.testing.assert_allclose(np.array(casadi_gaps).ravel(), gaps, atol=1e-12)
        np.testing.assert_allclose(np.array(casadi_coordinates).ravel(), coordinates,
                                   atol=1e-12)
        for face in range(4):
            twist = body_twist(face, coordinates[face], force, params)
            np.testing.assert_allclose(
                np.array(model.body_twist[face](box, pusher, force)).ravel(), twist,
                atol=1e-12)
            jacobian = contact_jacobian(contact_point(face, coordinates[face], params))
            slip = FACE_TANGENTS[face] @ (rotation(box[2]).T @ velocity - jacobian @ twist)
            assert float(model.slip_velocity[face](box, pusher, velocity, twist)) == \
                pytest.approx(slip, abs=1e-12)
        world = np.array(model.world_twist(box, ca.DM([0.01, 0.02, 0.3]))).ravel()
        np.testing.assert_allclose(world[:2], rotation(box[2]) @ [0.01, 0.02], atol=1e-12)


def face_runs(faces):
    runs = []
    for face in faces:
        if face != NO_FACE and (not runs or runs[-1] != face):
            runs.append(int(face))
    return runs


def test_c4_fixes_the_human_faces_and_gives_a_checked_plan(c4_plan, demonstration,
                                                          fig4_short):
    assert c4_plan.success, c4_plan.failure_reason
    assert c4_plan.check.passed and c4_plan.stats.converged
    assert face_runs(c4_plan.trajectory.face) == [1, 2]
    reference = _reference(demonstration, fig4_short, PushSettings())   # z_H at the knots
    np.testing.assert_array_equal(c4_plan.trajectory.in_contact[:-1],
                                  reference.in_contact[:-1])
    goal = np.array(fig4_short.goal.pose)
    assert np.linalg.norm(c4_plan.trajectory.box_pose[-1, :2] - goal[:2]) <= 0.01
    lower, upper = fig4_short.workspace.lower, fig4_short.workspace.upper
    assert np.all(c4_plan.trajectory.pusher_xy >= np.array(lower) - 1e-6)
    assert np.all(c4_plan.trajectory.pusher_xy <= np.array(upper) + 1e-6)


def test_a_human_reference_plans_as_its_demonstration(c4_plan, demonstration, fig4_short):
    """The demonstration read once (``human_reference``, as the repair ladder reads it for
    all its attempts) gives the plan the demonstration gives, bit for bit; one read for
    another horizon is refused."""
    planner = PushPlanner()
    human = planner.human_reference(fig4_short, demonstration)
    assert len(human.pattern) == fig4_short.horizon.intervals
    assert [face for face, _ in human.pattern] == c4_plan.trajectory.face[:-1].tolist()
    plan = planner.plan(fig4_short, human, condition_from_name('C4'))
    assert plan.iterations_per_step == c4_plan.iterations_per_step
    for name in ('pusher_xy', 'box_pose', 'pusher_velocity', 'face', 'mode', 'forces'):
        np.testing.assert_array_equal(getattr(plan.trajectory, name),
                                      getattr(c4_plan.trajectory, name))
    assert plan.check.to_dict() == c4_plan.check.to_dict()
    longer = replace(fig4_short, horizon=replace(fig4_short.horizon,
                                                 intervals=fig4_short.horizon.intervals + 1))
    with pytest.raises(InputError, match='human reference has 46 knots, the scenario 47'):
        planner.plan(longer, human, condition_from_name('C4'))


def _pushed_with_a_turn(scenario, final_yaw, knots=21):
    """A push of STRAIGHT's box 5 cm along +x on its -x face (face 2) whose yaw drifts
    linearly to ``final_yaw``; the pusher stays on the face's middle."""
    params = PushParams.from_scenario(scenario)
    fractions = np.linspace(0.0, 1.0, knots)
    box = np.column_stack([0.40 + 0.05 * fractions, np.zeros(knots), final_yaw * fractions])
    depth = params.face_depth(2) + params.pusher_radius
    pusher = np.array([box[k, :2] + rotation(box[k, 2]) @ np.array([-depth, 0.0])
                       for k in range(knots)])
    times = np.linspace(0.0, 2.0, knots)
    velocity = np.zeros((knots, 2))
    velocity[:-1] = np.diff(pusher, axis=0) / np.diff(times)[:, None]
    face = np.full(knots, 2)
    face[-1] = NO_FACE
    mode = np.full(knots, int(ContactMode.STICK))
    mode[-1] = int(ContactMode.NONE)
    trajectory = PushTrajectory(times=times, pusher_xy=pusher, box_pose=box,
                                pusher_velocity=velocity, face=face, mode=mode)
    return trajectory, params


def test_the_seed_takes_the_pusher_with_the_box_when_it_spreads_the_yaw_miss():
    scenario = load_push_scenario(STRAIGHT)
    settings = PushSettings()
    reference, params = _pushed_with_a_turn(scenario, final_yaw=-0.8)
    seed = _goal_blended(reference, scenario, settings)
    reach = settings.problem.goal_fraction * scenario.goal.yaw_tolerance
    assert abs(seed.box_pose[-1, 2] - scenario.goal.pose[2]) == pytest.approx(reach)
    # the pusher keeps its place on the face at every knot while the box turns back
    for k in range(len(seed.times) - 1):
        gaps, coordinates = face_gaps(seed.box_pose[k], seed.pusher_xy[k], params)
        assert abs(gaps[2]) < 1e-9 and abs(coordinates[2]) < 1e-9, k
    # shifted by the position miss alone (rigid_goal_blend false, the seed before) it
    # leaves the face by centimetres
    shifted = _goal_blended(reference, scenario, replace(
        settings, problem=replace(settings.problem, rigid_goal_blend=False)))
    np.testing.assert_array_equal(shifted.box_pose, seed.box_pose)
    ramp = np.linspace(0.0, 1.0, len(seed.times))[:, None]
    np.testing.assert_array_equal(shifted.pusher_xy, reference.pusher_xy + ramp * (
        seed.box_pose[-1, :2] - reference.box_pose[-1, :2]))
    _, coordinates = face_gaps(shifted.box_pose[-2], shifted.pusher_xy[-2], params)
    assert abs(coordinates[2]) > 0.02
    np.testing.assert_allclose(seed.pusher_velocity[:-1],
                               np.diff(seed.pusher_xy, axis=0) / np.diff(seed.times)[:, None])


def test_the_seed_without_a_yaw_miss_is_the_plain_shift_bit_for_bit():
    scenario = load_push_scenario(STRAIGHT)
    settings = PushSettings()
    reference, _ = _pushed_with_a_turn(scenario, final_yaw=0.01)
    seed = _goal_blended(reference, scenario, settings)
    miss = seed.box_pose[-1] - reference.box_pose[-1]
    assert miss[2] == 0.0 and np.linalg.norm(miss[:2]) > 0.005
    ramp = np.linspace(0.0, 1.0, len(seed.times))[:, None]
    np.testing.assert_array_equal(seed.pusher_xy, np.clip(
        reference.pusher_xy + ramp * miss[:2], scenario.workspace.lower,
        scenario.workspace.upper))


def test_the_check_rejects_a_plan_whose_box_does_not_follow_the_pusher(c4_plan, fig4_short):
    params = PushParams.from_scenario(fig4_short)
    moved = c4_plan.trajectory.box_pose.copy()
    moved[10:, 1] += 0.005    # the box jumps sideways with nothing pushing it
    plan = replace(c4_plan.trajectory, box_pose=moved)
    report = check_plan(fig4_short, params, plan, CheckSettings())
    assert not report.passed
    assert 'box_step_position' in report.failure


def test_the_check_rejects_a_pusher_inside_a_wall(c4_plan, fig4_short):
    params = PushParams.from_scenario(fig4_short)
    wall = np.array(fig4_short.obstacles[0].center)
    pusher = c4_plan.trajectory.pusher_xy.copy()
    pusher[-1] = wall
    plan = replace(c4_plan.trajectory, pusher_xy=pusher)
    report = check_plan(fig4_short, params, plan, CheckSettings())
    assert not report.passed
    failing = {item.name for item in report.items if not item.passed}
    assert 'pusher_wall_overlap' in failing


def simulator_rollout(box_pose, pusher_xy, duration, substeps, params):
    """The simulator's way (pusher_sim box world): plain push_step substeps along each
    straight pusher segment, the pusher projected out of the box."""
    box = np.array(box_pose, dtype=float)
    dt = duration / (len(pusher_xy) - 1)
    for start, end in zip(pusher_xy[:-1], pusher_xy[1:], strict=True):
        velocity = (end - start) / dt
        for index in range(substeps):
            pusher = project_out_of_box(box, start + velocity * (index * dt / substeps), params)
            box = push_step(box, pusher, velocity, dt / substeps, params).box_pose
    return box


def test_fine_integration_starts_the_push_where_the_pusher_enters_the_contact_band():
    scenario = load_push_scenario(STRAIGHT)
    params = PushParams.from_scenario(scenario)
    box = np.array(scenario.box.start)
    # from 3 mm off the -x face, 6 mm towards it, 1 cm off centre: push_step pushes from
    # the contact band on (1 mm), so the box moves more than the 3 mm of overlap
    start = box[:2] + [-(0.045 + 0.008 + 0.003), 0.01]
    end = start + [0.006, 0.0]
    reference = simulator_rollout(box, np.array([start, end]), 0.15, 3000, params)
    fine, faces = integrate_interval(box, start, end, 0.15, 1024, params)
    assert faces == {-1, 2}
    np.testing.assert_allclose(fine, reference, atol=3e-5)
    assert reference[0] - box[0] > 0.0035
    assert abs(reference[2]) > 0.01     # pushed off-centre: it turns
    # the check's 16 substeps: push_step converges at first order; this sharp turn is
    # about the worst a plan shows, and stays well inside the step tolerances
    coarse, _ = integrate_interval(box, start, end, 0.15, 16, params)
    assert np.linalg.norm(coarse[:2] - reference[:2]) < 0.5 * CheckSettings().step_position_tol
    assert abs(coarse[2] - reference[2]) < 0.5 * CheckSettings().step_yaw_tol


def test_the_c4_plan_is_what_the_simulator_would_execute(c4_plan, fig4_short):
    params = PushParams.from_scenario(fig4_short)
    executed = simulator_rollout(c4_plan.trajectory.box_pose[0], c4_plan.trajectory.pusher_xy,
                                 fig4_short.horizon.duration, 64, params)
    planned = c4_plan.trajectory.box_pose[-1]
    assert np.linalg.norm(executed[:2] - planned[:2]) <= 5e-4
    assert abs(executed[2] - planned[2]) <= 5e-3
    goal = np.array(fig4_short.goal.pose)
    assert np.linalg.norm(executed[:2] - goal[:2]) <= fig4_short.goal.position_tolerance
    assert abs(executed[2] - goal[2]) <= fig4_short.goal.yaw_tolerance
    # the check's rollout (16 substeps) against this one (64): within the tolerance of
    # planned against executed above (half the check's per-step yaw tolerance)
    rollout_yaw = c4_plan.check.value('rollout_goal_yaw_error')
    assert rollout_yaw == pytest.approx(abs(executed[2] - goal[2]), abs=5e-3)


def test_the_check_decides_the_goal_on_the_executed_push(c4_plan, fig4_short):
    params = PushParams.from_scenario(fig4_short)
    planned = c4_plan.trajectory
    resting = np.repeat(planned.pusher_xy[:1], len(planned.pusher_xy), axis=0)
    # the box arrives, but the pusher never moves: nothing pushes it there
    plan = replace(planned, pusher_xy=resting,
                   pusher_velocity=np.zeros_like(planned.pusher_velocity))
    report = check_plan(fig4_short, params, plan, CheckSettings())
    failing = {item.name for item in report.items if not item.passed}
    assert 'rollout_goal_position_error' in failing
    assert 'goal_position_error' not in failing
    start_miss = np.linalg.norm(np.array(fig4_short.box.start[:2])
                                - np.array(fig4_short.goal.pose[:2]))
    assert report.value('rollout_goal_position_error') == pytest.approx(start_miss)


def test_c3_from_the_human_seed_with_free_modes_gives_a_checked_plan(fig4_short,
                                                                   demonstration):
    plan = plan_push(fig4_short, demonstration, condition_from_name('C3'))
    assert plan.success, plan.failure_reason
    assert face_runs(plan.trajectory.face) == [1, 2]


def test_c2_from_the_human_seed_alone_gives_a_checked_plan(fig4_short, demonstration):
    # free modes, no regulariser: IPOPT starts at the seed (warm start point, slip split
    # of the seed) and must still find the human's change of face by itself
    plan = plan_push(fig4_short, demonstration, condition_from_name('C2'))
    assert plan.success, plan.failure_reason
    assert plan.iterations_per_step[0] > 0
    assert face_runs(plan.trajectory.face) == [1, 2]


def test_c1_contact_implicit_from_a_straight_line_finds_the_push():
    scenario = load_push_scenario(STRAIGHT)
    plan = plan_push(scenario, None, condition_from_name('C1'))
    assert plan.success, plan.failure_reason
    assert len(plan.iterations_per_step) > 1       # the homotopy ran
    assert face_runs(plan.trajectory.face) == [2]   # pushed from behind, on the -x face
    assert plan.trajectory.box_pose[-1, 0] > 0.45


def test_c5_is_solved_by_bonmin_and_reports_honestly_under_its_time_limit():
    scenario = load_push_scenario({**STRAIGHT, 'horizon': {'intervals': 3, 'duration': 1.5}})
    settings = PushSettings(time_limits=TimeLimitSettings(c5=5.0))
    plan = plan_push(scenario, None, condition_from_name('C5'), settings=settings)
    assert plan.stats.solver == 'bonmin'
    assert plan.success == (plan.stats.converged and plan.check.passed)
    if not plan.success:
        assert plan.failure_reason


def test_conditions_that_need_a_demonstration_say_so():
    scenario = load_push_scenario(STRAIGHT)
    with pytest.raises(InputError, match='needs a demonstration'):
        plan_push(scenario, None, condition_from_name('C4'))
    with pytest.raises(InputError, match='bonmin'):
        plan_push(scenario, None, condition_from_name('C5'), solver='ipopt')


def sa_plan(*args, env):
    return subprocess.run(['sa-plan', *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=300)


def test_sa_plan_prints_the_pushing_json(tmp_path, child_env):
    document = yaml.safe_load(FIG4.read_text())
    document['horizon']['intervals'] = 45
    document['operator'] = {'session': str(SESSION)}
    path = tmp_path / 'fig4_45.yaml'
    path.write_text(yaml.safe_dump(document))
    result = sa_plan(path, '--condition', 'C4', '--json', '--plot', tmp_path / 'c4.png',
                     env=child_env)
    assert result.returncode == 0, result.stderr
    plan = json.loads(result.stdout)
    for key in ('task', 'condition', 'solver', 'success', 'solver_status', 'iterations',
                'solve_time_s', 'cost', 'dt', 'states', 'controls', 'modes', 'box_pose',
                'pusher_xy', 'faces'):
        assert key in plan
    assert plan['task'] == 'pushing' and plan['success'] and plan['condition'] == 'C4'
    assert len(plan['states']) == 46 and len(plan['controls']) == 45
    assert set(plan['modes']) <= {'none', 'stick', 'slide_pos', 'slide_neg'}
    assert (tmp_path / 'c4.png').stat().st_size > 10_000


def bad_scene(tmp_path, change):
    document = yaml.safe_load(FIG4.read_text())
    document['operator'] = {'session': str(SESSION)}
    change(document)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize(('change', 'message'), [
    (lambda d: d['goal'].update(pose=[0.48, 0.05, 0.0]), 'inside wall'),
    (lambda d: d['box'].update(size=[0.0, 0.09]), 'box.size must be positive'),
    (lambda d: d['friction'].update(pusher_box=-0.3), 'must not be negative'),
    (lambda d: d['operator'].update(session='/nonexistent/bag'), 'no such session'),
])
def test_sa_plan_exits_2_with_one_line_on_bad_input(tmp_path, child_env, change, message):
    result = sa_plan(bad_scene(tmp_path, change), '--condition', 'C4', env=child_env)
    assert result.returncode == 2
    assert message in result.stderr and result.stderr.count('\n') == 1
    assert result.stdout == ''


def test_sa_plan_exits_2_on_a_session_without_trigger_presses(tmp_path, child_env):
    samples = [(i / 50, (-0.5, 0.0, 0.0), (0, 0)) for i in range(60)] + [
        (1.2, (0.0, 0.0, 0.0), (0, 1))]
    write_joy_session(tmp_path / 'no_trigger', samples)
    path = bad_scene(tmp_path, lambda d: d['operator'].update(
        session=str(tmp_path / 'no_trigger')))
    result = sa_plan(path, '--condition', 'C2', env=child_env)
    assert result.returncode == 2
    assert 'no trigger presses' in result.stderr


def test_c4_from_a_human_seed_starts_its_constraint_multipliers_at_zero():
    """Fixed modes from a human seed: IPOPT gets constr_mult_init_max from the settings
    (0: no least-squares multiplier estimate at the infeasible seed; decision 0029); the
    free modes' warm start point and the other start profiles do not."""
    pattern = ((NO_FACE, ContactMode.NONE),) * 3 + ((1, ContactMode.STICK),) * 3
    solver = PushSettings().solver
    fixed = solver_choice('ipopt', FixedContacts(pattern), solver)
    assert fixed.starts['seed']['ipopt']['constr_mult_init_max'] == 0.0
    assert 'constr_mult_init_max' not in fixed.starts['step']['ipopt']
    assert 'constr_mult_init_max' not in fixed.starts['cold']['ipopt']
    estimated = solver_choice('ipopt', FixedContacts(pattern),
                              replace(solver, warm_constr_mult_init_max=1000.0))
    assert estimated.starts['seed']['ipopt']['constr_mult_init_max'] == 1000.0
    free = solver_choice('ipopt', FreeContacts(), solver)
    assert 'constr_mult_init_max' not in free.starts['seed']['ipopt']
    assert free.starts['seed']['ipopt']['warm_start_init_point'] == 'yes'


def test_c4_from_a_human_seed_ends_its_barrier_problems_at_the_setting(fig4_short,
                                                                      demonstration):
    """Fixed modes from a human seed: IPOPT's barrier_tol_factor comes from
    ``solver.warm_barrier_tol_factor`` (decision 0046), and only in that start profile;
    a looser one changes the solve (fewer or as many iterations) and keeps the plan checked
    and within 0.1 mm of the other."""
    pattern = ((NO_FACE, ContactMode.NONE),) * 3 + ((1, ContactMode.STICK),) * 3
    solver = PushSettings().solver
    fixed = solver_choice('ipopt', FixedContacts(pattern), solver)
    assert fixed.starts['seed']['ipopt']['barrier_tol_factor'] == solver.warm_barrier_tol_factor
    assert 'barrier_tol_factor' not in fixed.starts['step']['ipopt']
    assert 'barrier_tol_factor' not in fixed.starts['cold']['ipopt']
    assert 'barrier_tol_factor' not in \
        solver_choice('ipopt', FreeContacts(), solver).starts['seed']['ipopt']
    plans = [plan_push(fig4_short, demonstration, condition_from_name('C4'),
                       settings=replace(PushSettings(), solver=replace(
                           solver, warm_barrier_tol_factor=factor)))
             for factor in (10.0, 1000.0)]
    assert all(plan.success for plan in plans), [plan.failure_reason for plan in plans]
    assert plans[1].stats.iterations <= plans[0].stats.iterations
    assert plans[1].stats.cost != plans[0].stats.cost   # the option reaches IPOPT
    np.testing.assert_allclose(plans[1].trajectory.pusher_xy, plans[0].trajectory.pusher_xy,
                               atol=1e-4)
    np.testing.assert_array_equal(plans[1].trajectory.face, plans[0].trajectory.face)


def test_ipopt_gets_the_mumps_settings_and_plans_c4_as_with_its_defaults(fig4_short,
                                                                         demonstration):
    """IPOPT's MUMPS runs without its permuting scaling and scaling (decision 0037): the
    options come from the settings, and fig4_a's C4 plan is the one IPOPT's defaults (7,
    77) give, in the same iterations."""
    solver = PushSettings().solver
    pattern = ((NO_FACE, ContactMode.NONE),) * 3 + ((1, ContactMode.STICK),) * 3
    options = solver_choice('ipopt', FixedContacts(pattern), solver).options['ipopt']
    assert (options['mumps_permuting_scaling'], options['mumps_scaling']) == (0, 0)
    defaults = replace(PushSettings(), solver=replace(solver, mumps_permuting_scaling=7,
                                                      mumps_scaling=77))
    ours = plan_push(fig4_short, demonstration, condition_from_name('C4'))
    theirs = plan_push(fig4_short, demonstration, condition_from_name('C4'),
                       settings=defaults)
    assert ours.success and theirs.success, (ours.failure_reason, theirs.failure_reason)
    assert ours.stats.iterations == theirs.stats.iterations
    np.testing.assert_allclose(ours.trajectory.pusher_xy, theirs.trajectory.pusher_xy,
                               atol=1e-6)
    np.testing.assert_array_equal(ours.trajectory.face, theirs.trajectory.face)


def test_a_mumps_setting_outside_its_choices_is_refused(tmp_path):
    path = tmp_path / 'settings.yaml'
    path.write_text('solver: {mumps_scaling: 5}\n')
    with pytest.raises(InputError, match='solver.mumps_scaling: expected one of 0, 1, 3'):
        load_push_settings(path)


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_c4_on_a_wall_session_plans_with_zero_initial_multipliers():
    """human_wall_b (keyboard, around_wall): with the least-squares estimate (IPOPT's
    default) and without it (the default now) C4 gives a checked plan with the same
    faces, and the two solves differ (the setting reaches IPOPT)."""
    scenario = load_push_scenario(REPO / 'config' / 'scenarios' / 'around_wall.yaml')
    demonstration = load_operator_demonstration(scenario,
                                                REPO / 'data' / 'sessions' / 'human_wall_b')
    plans = []
    for largest in (0.0, 1000.0):
        base = PushSettings()
        settings = replace(base, solver=replace(base.solver,
                                                warm_constr_mult_init_max=largest))
        plans.append(plan_push(scenario, demonstration, condition_from_name('C4'),
                               settings=settings))
        assert plans[-1].success, (largest, plans[-1].failure_reason)
    assert face_runs(plans[0].trajectory.face) == face_runs(plans[1].trajectory.face)
    assert plans[0].stats.iterations != plans[1].stats.iterations   # the option is used


def test_config_pushing_yaml_holds_the_built_in_defaults():
    loaded = asdict(load_push_settings(REPO / 'config' / 'pushing.yaml'))
    defaults = asdict(PushSettings())
    differing = [(group, key, loaded[group][key], value)
                 for group, values in defaults.items() for key, value in values.items()
                 if loaded[group][key] != value]
    assert differing == []


def test_unknown_settings_are_refused(tmp_path):
    path = tmp_path / 'settings.yaml'
    path.write_text('solver: {ipopt_tolerance: 1.0e-6}\n')
    with pytest.raises(InputError, match='unknown key solver.ipopt_tolerance'):
        load_push_settings(path)
    for fraction in (0.0, 1.5):
        path.write_text(f'problem: {{seed_speed_fraction: {fraction}}}\n')
        with pytest.raises(InputError, match=r'seed_speed_fraction must be in \(0, 1\]'):
            load_push_settings(path)


def _snapping_demonstration(scenario):
    """A 3 s demonstration (the horizon is 2 s) that pauses, then snaps 20 mm onto the
    -x face in one 0.1 s sample (0.2 m/s) and pushes at 0.05 m/s."""
    times = np.round(np.arange(31) * 0.1, 10)
    x = np.empty(31)
    x[:6] = 0.30 + 0.005 * np.arange(6)          # 0.05 m/s towards the box
    x[6:12] = x[5]                                # a pause of 0.6 s
    x[12] = x[11] + 0.02                          # the snap onto the face
    x[13:] = x[12] + 0.005 * np.arange(1, 19)
    pusher = np.column_stack([x, np.zeros(31)])
    box = np.tile(scenario.box.start, (31, 1))
    box[12:, 0] += x[12:] - x[12]                 # pushed from the snap on
    velocity = np.zeros((31, 2))
    velocity[:-1] = np.diff(pusher, axis=0) / 0.1
    face = np.full(31, NO_FACE)
    mode = np.full(31, int(ContactMode.NONE))
    face[12:-1], mode[12:-1] = 0, int(ContactMode.STICK)
    return PushTrajectory(times=times, pusher_xy=pusher, box_pose=box,
                          pusher_velocity=velocity, face=face, mode=mode)


def test_the_retimed_seed_keeps_the_pusher_within_its_speed_limit_across_a_snap():
    scenario = load_push_scenario(STRAIGHT)
    settings = PushSettings()
    demonstration = _snapping_demonstration(scenario)
    limit = scenario.pusher.max_speed
    reference = _reference(demonstration, scenario, settings)
    speeds = np.linalg.norm(reference.pusher_velocity[:-1], axis=1)
    assert speeds.max() <= settings.problem.seed_speed_fraction * limit * (1.0 + 1e-9)
    np.testing.assert_allclose(reference.times, np.linspace(0.0, 2.0, 13))
    np.testing.assert_allclose(reference.pusher_xy[[0, -1]], demonstration.pusher_xy[[0, -1]])
    np.testing.assert_allclose(reference.pusher_xy[1:], reference.pusher_xy[:-1]
                               + reference.pusher_velocity[:-1] * scenario.horizon.dt)
    # the snap is spread over knots at the limit, the contact begins after it
    first_contact = int(np.argmax(reference.face[:-1] != NO_FACE))
    assert reference.pusher_xy[first_contact, 0] > demonstration.pusher_xy[11, 0]
    assert np.all(reference.face[first_contact:-1] == 0)
    assert np.all(reference.face[:first_contact] == NO_FACE)
    # the seed from it, with the goal miss spread over the motion, keeps within the limit
    seed = _goal_blended(reference, scenario, settings)
    assert np.linalg.norm(seed.box_pose[-1, :2] - reference.box_pose[-1, :2]) > 0.005
    assert np.linalg.norm(seed.pusher_velocity[:-1], axis=1).max() <= limit
    # one time scale for every sample (seed_speed_retime false) goes over the limit
    uniform = _reference(demonstration, scenario, replace(
        settings, problem=replace(settings.problem, seed_speed_retime=False)))
    assert np.linalg.norm(uniform.pusher_velocity[:-1], axis=1).max() > 1.3 * limit


def test_a_demonstration_within_the_speed_limit_is_scaled_by_one_factor_bit_for_bit():
    scenario = load_push_scenario(STRAIGHT)
    slow = _snapping_demonstration(scenario)
    slow = replace(slow, times=slow.times * 3.0)      # 9 s, the snap at 0.067 m/s
    longer = replace(scenario, horizon=replace(scenario.horizon, duration=9.0))
    assert speed_retimed(slow, 9.0, scenario.pusher.max_speed) is None
    np.testing.assert_array_equal(
        _reference(slow, longer, PushSettings()).pusher_xy,
        slow.resampled(longer.horizon.knots, duration=9.0).pusher_xy)
    # onto the 2 s horizon one factor would take the snap to 0.3 m/s: it is retimed
    assert speed_retimed(slow, 2.0, scenario.pusher.max_speed) is not None


@pytest.mark.parametrize('lift', [0.0, 0.0015])
def test_a_plan_from_a_box_inside_a_walls_margin_comes_no_nearer_to_the_wall(lift):
    # a re-plan starts from the measured box, and a box the world left touching a wall
    # (the held-out start_1cm: 0.5 mm into a channel corner's circle, the NLP's margin
    # 1 mm beyond it) is inside the wall rows' margin. The re-plan's free re-approach holds
    # the box there for its first knots, so rows asking it out of the margin made every
    # such re-plan infeasible (decision 0044). Here a circle 0.5 mm above the box's top
    # face at the start, or, the box measured 1.5 mm higher, 1 mm into it (beyond the
    # check's 0.5 mm tolerance; the check counts only the overlap beyond the start's; a
    # scenario file may not start so, a re-plan's scenario does): the plan comes no
    # nearer to it than the start, and is checked
    half = 0.045
    wall = {'center': [0.40, half + 0.010 + 0.0005], 'radius': 0.010}
    scenario = load_push_scenario({**SHORT_STRAIGHT, 'obstacles': [wall]})
    start = (scenario.box.start[0], scenario.box.start[1] + lift, scenario.box.start[2])
    scenario = replace(scenario, box=replace(scenario.box, start=start))
    margin = PushSettings().problem.clearance_margin
    distance = box_circle_distance(scenario.box.start, [half, half], wall['center']) \
        - wall['radius']
    assert distance == pytest.approx(0.0005 - lift) and distance < margin
    plan = PushPlanner().plan(scenario, straight_reference(scenario), condition_from_name('C4'))
    assert plan.success, plan.failure_reason
    boxes = plan.trajectory.box_pose
    # the free approach holds the box at its start, inside the margin (a bound of 0 on
    # those knots' rows had no feasible point), and the push keeps the start's distance
    np.testing.assert_allclose(boxes[1], scenario.box.start, atol=1e-6)
    nearest = min(box_circle_distance(box, [half, half], wall['center'])
                  for box in boxes) - wall['radius']
    assert nearest > distance - 1e-4
    assert math.dist(boxes[-1][:2], scenario.goal.pose[:2]) <= scenario.goal.position_tolerance


def test_a_plan_from_a_pusher_measured_inside_the_box_is_checked_after_its_start():
    # a re-plan starts from the measured box and pusher; under pose noise the box can be
    # measured a mm into the pusher that touches it (MuJoCo fig4_b C2 pose_noise: 1.1 mm,
    # its first re-plan solved under C4 and C2 and both were refused by the check's
    # pusher_box_overlap at knot 0, which no plan can change). The check counts the
    # pusher in the box after the start only (decision 0052)
    scenario = load_push_scenario(SHORT_STRAIGHT)
    params = PushParams.from_scenario(scenario)
    touching = scenario.box.start[0] - params.half_size[0] - params.pusher_radius
    inside = (touching + 0.001, scenario.pusher.start[1])
    scenario = replace(scenario, pusher=replace(scenario.pusher, start=inside))
    plan = PushPlanner().plan(scenario, straight_reference(scenario), condition_from_name('C4'))
    assert plan.stats.converged
    assert plan.success, plan.failure_reason
    start = plan.trajectory
    assert params.pusher_radius - box_circle_distance(
        start.box_pose[0], params.half_size, start.pusher_xy[0]) == pytest.approx(0.001)
    assert plan.check.value('pusher_box_overlap') <= CheckSettings().clearance_tol
    # the same pusher 1 mm inside the box at a later knot is still refused
    pusher = plan.trajectory.pusher_xy.copy()
    pusher[1] = inside
    report = check_plan(scenario, params, replace(plan.trajectory, pusher_xy=pusher),
                        CheckSettings())
    assert not report.passed
    assert report.value('pusher_box_overlap') == pytest.approx(0.001, abs=1e-6)
