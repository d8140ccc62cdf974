"""Closed-loop pushing: the receding-horizon problem, the tracker and the ROS-free loop."""

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest
from straight_push import ModelPush, STRAIGHT, straight_reference

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.closed_loop import (
    Kick,
    PushWorld,
    run_closed_loop,
    run_open_loop,
    WorldSpec,
)
from shared_autonomy_planner.problems.pushing.model import PushModel
from shared_autonomy_planner.problems.pushing.mpc import (
    HorizonReference,
    MpcSettings,
    PushMpc,
    Schedule,
)
from shared_autonomy_planner.problems.pushing.physics import (
    face_gaps,
    FACE_NORMALS,
    PushParams,
    to_box_frame,
)
from shared_autonomy_planner.problems.pushing.scenario import (
    box_circle_distances,
    load_push_scenario,
)
from shared_autonomy_planner.problems.pushing.tracking import PushTracker, TrackingSettings
from shared_autonomy_planner.trajectories import ContactMode

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def scenario():
    return load_push_scenario(STRAIGHT)


@pytest.fixture(scope='module')
def reference(scenario):
    return straight_reference(scenario)


def track_without_replans(tracker, world, cycles, period=0.1) -> None:
    """Run ``cycles`` loop cycles of ``period`` s: measure, solve (no re-plan), move the
    world's pusher along the horizon for one period."""
    now = 0.0
    for _ in range(cycles):
        box, pusher = world.measure()
        cycle = tracker.cycle(now, box, pusher, replan=False)
        assert cycle.ok, cycle.reason
        path, at = cycle.solution.pusher_xy, period / cycle.solution.dt
        world.step_to([np.interp(at, np.arange(len(path)), path[:, i]) for i in range(2)],
                      period)
        now += period


def test_face_as_input_functions_equal_the_fixed_face_ones():
    params = PushParams(half_size=(0.045, 0.06), limit_radius=0.04, mu_p=0.3,
                        pusher_radius=0.008)
    model = PushModel(params)
    rng = np.random.default_rng(5)
    for face in range(4):
        box = rng.normal(0.0, [0.1, 0.1, 1.0])
        pusher = box[:2] + rng.normal(0.0, 0.08, 2)
        force, velocity = np.abs(rng.normal(0.0, 0.05, 2)), rng.normal(0.0, 0.05, 2)
        twist = rng.normal(0.0, 0.05, 3)
        normal, depth = FACE_NORMALS[face], params.face_depth(face)
        np.testing.assert_allclose(np.array(model.twist_on(box, pusher, force, normal, depth)),
                                   np.array(model.body_twist[face](box, pusher, force)),
                                   atol=1e-14)
        assert float(model.slip_on(box, pusher, velocity, twist, normal, depth)) == \
            pytest.approx(float(model.slip_velocity[face](box, pusher, velocity, twist)),
                          abs=1e-14)
        gaps, _ = face_gaps(box, pusher, params)
        assert float(model.contact_on(box, pusher, normal, depth)[0]) == \
            pytest.approx(gaps[face], abs=1e-14)


def test_fatrop_and_ipopt_solve_the_same_horizon_to_the_same_point(scenario, reference):
    solutions = {}
    for solver in ('fatrop', 'ipopt'):
        tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver=solver, intervals=8))
        tracker.start(reference)
        cycle = tracker.cycle(0.0, reference.box_pose[1], reference.pusher_xy[1])
        assert cycle.ok, cycle.reason
        assert cycle.solution.stats.solver == solver
        solutions[solver] = cycle.solution
    fatrop, ipopt = solutions['fatrop'], solutions['ipopt']
    np.testing.assert_allclose(fatrop.pusher_xy, ipopt.pusher_xy, atol=2e-4)
    np.testing.assert_allclose(fatrop.box_pose, ipopt.box_pose, atol=2e-4)
    # the horizon pushes the -x face: the box moves +x as the reference does
    assert fatrop.box_pose[-1, 0] - fatrop.box_pose[0, 0] > 0.01


def test_rti_steps_reach_the_full_solves_horizon(scenario, reference):
    # two cycles, the second warm-started from the first shifted by one interval and
    # measured where the first predicted: the rti horizon (SQP steps, Gauss-Newton) and
    # fatrop's full solve (exact Hessian, to convergence) of the same horizons agree
    trackers = {solver: PushTracker(scenario, mpc_settings=MpcSettings(solver=solver,
                                                                       intervals=8))
                for solver in ('rti', 'fatrop')}
    cycles = {}
    for solver, tracker in trackers.items():
        tracker.start(reference)
        first = tracker.cycle(0.0, reference.box_pose[1], reference.pusher_xy[1])
        assert first.ok, first.reason
        cycles[solver] = [first]
    box, pusher = cycles['fatrop'][0].solution.box_pose[1], \
        cycles['fatrop'][0].solution.pusher_xy[1]
    for solver, tracker in trackers.items():
        second = tracker.cycle(cycles['fatrop'][0].solution.dt, box, pusher)
        assert second.ok, second.reason
        cycles[solver].append(second)
    steps = trackers['rti'].mpc.settings.sqp_steps
    for first_or_second in (0, 1):
        rti = cycles['rti'][first_or_second].solution
        full = cycles['fatrop'][first_or_second].solution
        assert rti.stats.solver == 'rti' and rti.stats.converged, rti.stats.status
        # both stop at tolerance 1e-4 where the cost is flat along the pusher: within
        # the model's 1 mm contact band of each other
        np.testing.assert_allclose(rti.pusher_xy, full.pusher_xy, atol=1e-3)
        np.testing.assert_allclose(rti.box_pose[:, :2], full.box_pose[:, :2], atol=5e-4)
        np.testing.assert_allclose(rti.box_pose[:, 2], full.box_pose[:, 2], atol=5e-3)
    # warm-started, the SQP steps alone were enough
    assert cycles['rti'][1].solution.stats.iterations <= steps
    assert f'{cycles["rti"][1].solution.stats.iterations} SQP steps' in \
        cycles['rti'][1].solution.stats.status


def test_an_rti_cycle_whose_cost_grew_is_solved_from_the_reference(scenario, reference):
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8, solver='rti',
                                                             rti_cost_floor=0.0))
    tracker.start(reference)
    first = tracker.cycle(0.0, reference.box_pose[1], reference.pusher_xy[1]).solution
    box, pusher = first.box_pose[1], first.pusher_xy[1]
    tracker.start(reference, 1.0)
    horizon = tracker.horizon_reference(box, pusher)
    warm = first.shifted(1.0)
    kept = tracker.mpc.solve(box, pusher, horizon, warm=warm)
    assert kept.stats.solver == 'rti' and kept.stats.converged, kept.stats.status
    assert 0.0 < kept.stats.cost <= 2.0 * warm.stats.cost
    # the same cycle after a previous one that cost nothing: its cost grew, so the steps
    # solve it again from the reference; both points cost the same, one is kept
    grown = tracker.mpc.solve(box, pusher, horizon,
                              warm=replace(warm, stats=replace(warm.stats, cost=0.0)))
    assert grown.stats.solver == 'rti' and grown.stats.converged, grown.stats.status
    assert 'grew from 0' in grown.stats.status or 'from the reference' in \
        grown.stats.status, grown.stats.status
    np.testing.assert_allclose(grown.box_pose[:, :2], kept.box_pose[:, :2], atol=5e-4)
    # with the reference steps allowed no more than one step, nothing but fatrop settles it
    strict = PushTracker(scenario, mpc_settings=MpcSettings(
        intervals=8, solver='rti', rti_cost_floor=0.0, sqp_steps=1, rti_max_steps=1,
        rti_violation=1e-12))
    strict.start(reference, 1.0)
    handed = strict.mpc.solve(box, pusher, horizon,
                              warm=replace(warm, stats=replace(warm.stats, cost=0.0)))
    assert handed.stats.solver == 'fatrop' and handed.stats.converged, handed.stats.status
    np.testing.assert_allclose(handed.box_pose[:, :2], kept.box_pose[:, :2], atol=5e-4)


def test_a_cost_that_grows_a_little_each_cycle_is_caught(scenario, reference):
    # the stalled point of decision 0018 in its slow form (the fig4_a start_1cm world at
    # 20 Hz: the cost grew 0.008 -> 10 over 30 cycles, each cycle less than twice the
    # last): the cost test measures against the lowest cost since the last cycle from
    # the reference too, not the previous cycle's alone
    settings = MpcSettings(intervals=8, solver='rti', rti_cost_floor=0.0)
    tracker = PushTracker(scenario, mpc_settings=settings)
    fresh = PushTracker(scenario, mpc_settings=settings).mpc
    mpc = tracker.mpc
    tracker.start(reference, 1.0)
    box, pusher = reference.box_pose[1], reference.pusher_xy[1]
    off = box + np.array([0.004, -0.004, 0.04])
    easy = mpc.solve(box, pusher, tracker.horizon_reference(box, pusher))   # the baseline
    horizon = tracker.horizon_reference(off, pusher)
    hard = fresh.solve(off, pusher, horizon)
    assert easy.stats.converged and hard.stats.converged
    assert hard.stats.cost > 2.0 * easy.stats.cost   # beyond the baseline's growth
    # a previous cycle that cost three quarters as much: within one cycle's growth
    warm = replace(hard, stats=replace(hard.stats, cost=0.75 * hard.stats.cost))
    checked = mpc.solve(off, pusher, horizon, warm=warm)
    assert checked.stats.solver == 'rti' and checked.stats.converged, checked.stats.status
    assert 'from the reference' in checked.stats.status or \
        'grew from' in checked.stats.status, checked.stats.status
    # without the low baseline (its own last cycle was this horizon) nothing grew
    unchecked = fresh.solve(off, pusher, horizon, warm=warm)
    assert unchecked.stats.converged and 'grew' not in unchecked.stats.status and \
        'from the reference' not in unchecked.stats.status, unchecked.stats.status
    np.testing.assert_allclose(checked.box_pose[:, :2], unchecked.box_pose[:, :2],
                               atol=5e-4)


def test_a_cold_rti_cycle_takes_more_steps_instead_of_fatrop(scenario, reference):
    # no warm start (a first cycle, after a failure or a re-plan), the box off the
    # reference: two SQP steps from the reference leave a row violated; more steps from
    # their iterate settle it (rti, no hand-over), near fatrop's full solve of the same
    # horizon; with no more steps allowed the cycle is handed to fatrop
    box = reference.box_pose[2] + np.array([0.003, -0.003, 0.03])
    pusher = reference.pusher_xy[2]
    solutions = {}
    for name, fields in (('steps', {'solver': 'rti'}),
                         ('at_once', {'solver': 'rti', 'rti_max_steps': 2}),
                         ('fatrop', {'solver': 'fatrop'})):
        tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8, **fields))
        tracker.start(reference, 2.0)
        horizon = tracker.horizon_reference(box, pusher)
        solutions[name] = tracker.mpc.solve(box, pusher, horizon)
    steps, at_once, full = solutions['steps'], solutions['at_once'], solutions['fatrop']
    assert full.stats.solver == 'fatrop' and full.stats.converged, full.stats.status
    assert at_once.stats.solver == 'fatrop', at_once.stats.status
    assert steps.stats.solver == 'rti' and steps.stats.converged, steps.stats.status
    assert 2 < steps.stats.iterations <= 6
    assert f'{steps.stats.iterations} SQP steps' in steps.stats.status
    np.testing.assert_allclose(steps.pusher_xy, full.pusher_xy, atol=1e-3)
    np.testing.assert_allclose(steps.box_pose[:, :2], full.box_pose[:, :2], atol=5e-4)


def test_the_horizon_predicts_what_the_model_world_does(scenario, reference):
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    cycle = tracker.cycle(0.0, reference.box_pose[3], reference.pusher_xy[3])
    solution = cycle.solution
    world = PushWorld(scenario)
    world.box_pose, world.pusher_xy = solution.box_pose[0].copy(), solution.pusher_xy[0].copy()
    for j in range(1, 5):
        for step in range(1, 21):
            share = step / 20
            world.step_to((1 - share) * solution.pusher_xy[j - 1] + share
                          * solution.pusher_xy[j], solution.dt / 20)
        np.testing.assert_allclose(world.box_pose[:2], solution.box_pose[j, :2], atol=5e-4)
        assert world.box_pose[2] == pytest.approx(solution.box_pose[j, 2], abs=5e-3)


def test_a_lagging_box_holds_the_progress_and_the_schedule(scenario, reference):
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=6))
    tracker.start(reference)
    # the box has not moved although the pusher went on: progress stays at the contact's
    # start instead of running with the clock
    for now in (0.0, 0.5, 1.0):
        tracker.cycle(now, reference.box_pose[2], reference.pusher_xy[2], replan=False)
    assert tracker.progress <= 3.0
    horizon = tracker.horizon_reference(reference.box_pose[2], reference.pusher_xy[2])
    assert list(horizon.schedule.face) == [2] * 6


def test_closed_loop_reaches_the_goal_where_open_loop_misses(scenario, reference):
    spec = WorldSpec(mu_p=0.15, box_offset=(0.0, 0.01, 0.0))
    open_loop = run_open_loop(PushWorld(scenario, spec), reference)
    assert not open_loop.reached
    tracker = PushTracker(scenario)
    closed = run_closed_loop(PushWorld(scenario, spec), tracker, reference, rate_hz=10.0)
    assert closed.reached, (closed.failure, closed.position_error_m, closed.events)
    assert closed.position_error_m < open_loop.position_error_m


def test_a_kick_is_an_event_and_the_push_recovers(scenario, reference):
    spec = WorldSpec(kicks=(Kick(time_s=1.5, dy=0.015, dyaw=0.1),))
    tracker = PushTracker(scenario)
    result = run_closed_loop(PushWorld(scenario, spec), tracker, reference, rate_hz=10.0)
    assert result.events and result.events[0].kind in ('tracking_error', 'lost_contact')
    assert result.events[0].replan in ('C4', 'C2')
    assert result.reached, (result.failure, result.position_error_m, result.events)


@pytest.fixture(scope='module')
def fig4_kicks():
    """The fig4 scenario, the fig4_a C4 plan and the grid's kicks world (kicks of 1 cm at
    5 s and 2 cm, 0.05 rad at 8 s: pusher_sim.world_grid) in the model world.

    The plan is the one the grid ran when the kick showed no event: planned from the
    demonstration time-scaled by one factor (``seed_speed_retime`` false, decision 0023)
    and its box as demonstrated (``seed_box_rollout`` off: that seed breaks the box rows
    by more than the threshold of decision 0033), so that the kicked state below is the
    one decision 0024 was made for."""
    from shared_autonomy_planner.conditions import condition_from_name
    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )
    from shared_autonomy_planner.problems.pushing.planner import plan_push
    from shared_autonomy_planner.problems.pushing.settings import PushSettings

    scenario = load_push_scenario(REPO / 'config' / 'scenarios' / 'fig4_channel.yaml')
    demonstration = demonstration_from_joy_samples(
        read_joy_samples(REPO / 'data' / 'sessions' / 'fig4_a'), scenario)
    settings = PushSettings()
    uniform = replace(settings, problem=replace(settings.problem, seed_speed_retime=False,
                                                seed_box_rollout='off'))
    plan = plan_push(scenario, demonstration, condition_from_name('C4'), settings=uniform)
    assert plan.success, plan.failure_reason
    spec = WorldSpec(kicks=(Kick(time_s=5.0, dx=0.01), Kick(time_s=8.0, dy=-0.02, dyaw=0.05)))
    return scenario, plan.trajectory, spec


def test_horizons_not_solved_after_a_kick_re_plan_before_the_push_fails(fig4_kicks):
    # after the first kick the pusher is back on the face within 0.2 s and the box 5 mm
    # off the reference: no event condition holds, but the horizons cannot be solved
    # from there. Without the solve_failed event (decision 0019's rules) 5 failed
    # solves end the push with no event; with it the push is re-planned after 2 and
    # reaches the goal. The drift event (decision 0042) sees this kick's box off the
    # path sideways at 5.9 s, before the horizons fail: it is off in the first two runs,
    # which show decision 0019's rule alone, and on in the third
    scenario, reference, spec = fig4_kicks
    blind = PushTracker(scenario, tracking=TrackingSettings(failed_solves=0, drift_m=0.0))
    failed = run_closed_loop(PushWorld(scenario, spec), blind, reference, rate_hz=10.0)
    assert not failed.reached and failed.events == [], (failed.failure, failed.events)
    assert 'mpc solve failed' in failed.failure and failed.failed_cycles == 5
    tracker = PushTracker(scenario, mpc=blind.mpc, tracking=TrackingSettings(drift_m=0.0))
    result = run_closed_loop(PushWorld(scenario, spec), tracker, reference, rate_hz=10.0)
    assert result.reached, (result.failure, result.position_error_m, result.events)
    first = result.events[0]
    assert first.kind == 'solve_failed' and first.replan in ('C4', 'C2'), result.events
    assert 5.0 < first.time_s < failed.duration_s
    assert result.failed_cycles < 5
    drifting = PushTracker(scenario, mpc=blind.mpc)
    caught = run_closed_loop(PushWorld(scenario, spec), drifting, reference, rate_hz=10.0)
    assert caught.reached, (caught.failure, caught.position_error_m, caught.events)
    assert caught.events[0].kind == 'drift' and caught.events[0].time_s < first.time_s


def test_a_box_measured_inside_a_walls_margin_leaves_the_horizon_feasible(scenario):
    # the world left the box 0.5 mm from a wall circle: inside the rows' 1 mm margin, not
    # touching the wall. In a free part no contact moves it, so rows asking the box out
    # of the margin at the next knot made every horizon infeasible (the grid's start_1cm
    # after its first contact: rti accepted iterates off the measured start, fatrop and
    # IPOPT failed, and so did the re-plans; decision 0031). The rows ask no nearer than
    # now: each solver solves the horizon itself, the box stays, the pusher follows
    n, dt = 8, 0.15
    centers, radii = scenario.obstacle_arrays()
    margin = MpcSettings().clearance_margin
    half = np.array(scenario.box.size) / 2.0
    box = np.array([centers[0, 0], centers[0, 1] - radii[0] - half[1] - 0.5 * margin, 0.0])
    distance = box_circle_distances(box[None], half, centers)[0] - radii
    assert 0.0 < distance.min() < margin
    pusher = np.array([box[0] - half[0] - scenario.pusher.radius - 0.005, box[1]])
    velocity = np.tile([0.0, -0.02], (n, 1))
    pushers = pusher + dt * np.arange(n + 1)[:, None] * velocity[0]
    horizon = HorizonReference(dt=dt, box_pose=np.tile(box, (n + 1, 1)), pusher_xy=pushers,
                               pusher_velocity=velocity,
                               schedule=Schedule(np.full(n, -1), np.zeros(n, int)),
                               goal=np.array(scenario.goal.pose), goal_share=0.0)
    for solver in ('rti', 'fatrop', 'ipopt'):
        mpc = PushTracker(scenario, mpc_settings=MpcSettings(
            solver=solver, intervals=n, fallback_solver='')).mpc
        solution = mpc.solve(box, pusher, horizon)
        assert solution.stats.converged and solution.stats.solver == solver, \
            (solver, solution.stats.status)
        np.testing.assert_allclose(solution.box_pose, horizon.box_pose, atol=1e-6)
        np.testing.assert_allclose(solution.pusher_xy, pushers, atol=1e-3)
    # a measured state outside every margin keeps the schedule's bounds as they are
    away = box - np.array([0.0, 0.01, 0.0])
    parameters = mpc._parameters(np.concatenate([away, pusher]), horizon)
    bounds = mpc._row_bounds(horizon.schedule)
    assert mpc._wall_bounds(parameters, bounds) is bounds


def test_a_smaller_box_is_pushed_on_its_real_face(scenario, reference):
    # the real box is 9 mm smaller than the model's: on its face the pusher is 4.5 mm
    # inside the model's box; taken as being on the face the push reaches the goal,
    # backing out onto the model's face it stalls
    spec = WorldSpec(box_size=(0.081, 0.081))
    stalls = PushTracker(scenario, tracking=TrackingSettings(max_face_shift_m=1e-9))
    stalled = run_closed_loop(PushWorld(scenario, spec), stalls, reference, rate_hz=10.0)
    assert not stalled.reached
    tracker = PushTracker(scenario)
    result = run_closed_loop(PushWorld(scenario, spec), tracker, reference, rate_hz=10.0)
    assert result.reached, (result.failure, result.position_error_m, result.events)
    # the horizon's path is the real pusher's: it starts where the pusher is
    world = PushWorld(scenario, spec)
    world.box_pose = reference.box_pose[4].copy()
    world.pusher_xy = reference.pusher_xy[4] + np.array([0.0045, 0.0])
    tracker.start(reference, 4.0)
    box, pusher = world.measure()
    inside = -face_gaps(box, pusher, tracker.params)[0][2]   # the -x face, pushed here
    assert inside > 0.003
    np.testing.assert_allclose(tracker.face_shift(box, pusher), [-inside, 0.0], atol=1e-9)
    cycle = tracker.cycle(0.0, box, pusher, replan=False)
    np.testing.assert_allclose(cycle.solution.pusher_xy[0], pusher, atol=1e-6)


def test_bad_horizon_settings_are_one_line_errors(scenario):
    with pytest.raises(InputError, match='intervals'):
        MpcSettings(intervals=1)
    with pytest.raises(InputError, match='solver'):
        MpcSettings(solver='bonmin')
    with pytest.raises(InputError, match='sqp_steps'):
        MpcSettings(sqp_steps=0)
    with pytest.raises(InputError, match='rti_violation'):
        MpcSettings(rti_violation=float('nan'))
    with pytest.raises(InputError, match='rti_max_steps'):
        MpcSettings(sqp_steps=3, rti_max_steps=2)
    params = PushParams.from_scenario(scenario)
    mpc = PushMpc(params, scenario, MpcSettings(intervals=4, wall_slots=2))
    with pytest.raises(InputError, match='intervals'):
        mpc.solve(scenario.box.start, scenario.pusher.start,
                  replace_intervals(scenario, mpc))


def replace_intervals(scenario, mpc):
    """A horizon reference with one interval more than ``mpc`` has."""
    from shared_autonomy_planner.problems.pushing.mpc import HorizonReference, Schedule

    n = mpc.settings.intervals + 1
    return HorizonReference(dt=0.1, box_pose=np.zeros((n + 1, 3)),
                            pusher_xy=np.zeros((n + 1, 2)), pusher_velocity=np.zeros((n, 2)),
                            schedule=Schedule(-np.ones(n, dtype=int), np.zeros(n, dtype=int)),
                            goal=np.array(scenario.goal.pose))


def test_a_larger_box_is_pushed_on_its_real_face(scenario, reference):
    # the real box is 9 mm larger than the model's and 6 mm off: the pusher meets its face
    # 4.5 mm before the model's face and pushes it from there. Open loop misses; closed
    # loop learns the face outside the model's and reaches the goal; without that the
    # contact is "lost" at every re-plan until the re-plans run out
    spec = WorldSpec(box_size=(0.099, 0.099), box_offset=(0.0, 0.006, 0.0))
    open_loop = run_open_loop(PushWorld(scenario, spec), reference)
    assert not open_loop.reached
    tracker = PushTracker(scenario)
    result = run_closed_loop(PushWorld(scenario, spec), tracker, reference, rate_hz=10.0)
    assert result.reached, (result.failure, result.position_error_m, result.events)
    outside = [event for event in result.events if event.kind == 'face_outside']
    assert outside and outside[0].replan == 'face_shift'
    # the -x face (2) is pushed; the offset is the 4.5 mm plus the model's contact band
    assert 0.0045 <= tracker.face_offsets[2] <= 0.0065
    assert not any(event.kind == 'lost_contact' for event in result.events)
    blind = PushTracker(scenario, tracking=TrackingSettings(outside_min_m=1.0, max_replans=2))
    missed = run_closed_loop(PushWorld(scenario, spec), blind, reference, rate_hz=10.0)
    assert not missed.reached
    assert [event.kind for event in missed.events].count('lost_contact') >= 2
    # each re-plan starts from the same contact: the first builds its problem, a later
    # one that planned finds it built
    assert missed.events[0].built >= 1
    assert any(event.built == 0 and event.replan in ('C4', 'C2')
               for event in missed.events[1:])


def test_a_stalled_box_gives_a_stall_event(scenario, reference):
    # in the middle of the contact the box does not move although the pusher is on its
    # face: the progress holds (by design), so no tracking error; after stall_s the
    # stall event re-plans the rest of the push from where the box is
    box, pusher = reference.box_pose[4], reference.pusher_xy[4]
    tracker = PushTracker(scenario)
    tracker.start(reference, 4.0)
    settings = tracker.tracking
    event, now = None, 0.0
    while event is None and now < 3.0:
        cycle = tracker.cycle(now, box, pusher)
        event, now = cycle.event, now + 0.1
    assert event is not None and event.kind == 'stalled', event
    assert event.time_s >= settings.stall_s and 'progress' in event.detail
    assert event.replan in ('C4', 'C2') and cycle.ok, cycle.reason
    np.testing.assert_allclose(tracker.reference.box_pose[0], box, atol=1e-6)
    # with inward face shifts allowed, the stall first moves the model's face inwards
    shifting = PushTracker(scenario, tracking=TrackingSettings(max_stall_shift_m=0.004),
                           mpc=tracker.mpc)
    shifting.start(reference, 4.0)
    events = [shifting.cycle(0.1 * step, box, pusher).event for step in range(13)]
    shifts = [event for event in events if event is not None]
    assert [event.replan for event in shifts] == ['face_shift']
    assert shifting.face_offsets[2] == pytest.approx(-0.002)
    # horizons the executor did not carry out (the node: trajectories not published, late)
    # leave the pusher where it is: the box not moving is no stall
    idle = PushTracker(scenario, mpc=tracker.mpc)
    idle.start(reference, 4.0)
    cycles = [idle.cycle(0.1 * step, box, pusher, executed=step % 5 == 0)
              for step in range(20)]
    assert all(cycle.event is None for cycle in cycles)


def test_an_approach_the_box_blocks_gives_a_stall_event(scenario, reference):
    # the grid's start_0.5cm world under MuJoCo (decision 0036): the box 5 mm off in x and
    # y (7 mm from the reference, inside the tracking bound), the reference's approach
    # ends inside it; the pusher stops on the face 5 mm from the contact point (so not
    # approached) and the progress stays in the free part. That is a stall too
    box = reference.box_pose[0] + [-0.005, 0.005, 0.0]
    params = PushParams.from_scenario(scenario)
    pusher = np.array([box[0] - params.half_size[0] - params.pusher_radius, 0.0])
    tracker = PushTracker(scenario)
    tracker.start(reference)
    event, now, cycles = None, 0.0, []
    while event is None and now < 3.0:
        cycle = tracker.cycle(now, box, pusher)
        cycles.append(cycle)
        event, now = cycle.event, now + 0.1
    assert event is not None and event.kind == 'stalled', event
    assert 'approaching' in event.detail and event.time_s >= tracker.tracking.stall_s
    assert all(c.tracking_error_m < tracker.tracking.tracking_position_m for c in cycles)
    assert event.replan in ('C4', 'C2') and cycle.ok, cycle.reason
    np.testing.assert_allclose(tracker.reference.box_pose[0], box, atol=1e-6)
    # horizons the executor did not carry out are no stall, in a free part either
    idle = PushTracker(scenario, mpc=tracker.mpc)
    idle.start(reference)
    assert all(idle.cycle(0.1 * step, box, pusher, executed=False).event is None
               for step in range(20))


@pytest.mark.parametrize('seed', [1, 2])
def test_pose_noise_fires_no_event_on_the_nominal_world(scenario, reference, seed):
    # 2 mm and 0.02 rad of noise on the measured pose (the grid's pose_noise): no event
    # fires and the push reaches the goal
    spec = WorldSpec(noise_position_m=0.002, noise_yaw_rad=0.02, seed=seed)
    tracker = PushTracker(scenario)
    result = run_closed_loop(PushWorld(scenario, spec), tracker, reference, rate_hz=10.0)
    assert result.reached, (result.failure, result.position_error_m, result.events)
    assert result.events == []
    assert 0.0005 < tracker.noise_m < 0.004   # the estimate sees the noise
    if seed == 1:
        # an event on one measurement and bounds blind to the noise: single noisy poses
        # fire events on the same world
        blind = PushTracker(scenario, tracking=TrackingSettings(event_cycles=1,
                                                                noise_factor=0.0))
        noisy = run_closed_loop(PushWorld(scenario, spec), blind, reference, rate_hz=10.0)
        assert noisy.events


@pytest.mark.parametrize('factor', [1.0, 0.0])
def test_one_noisy_pose_of_a_box_just_outside_the_goal_is_not_the_goal(scenario, reference,
                                                                      factor):
    # MuJoCo fig4_a C2 pose_noise: past the reference's end the box stood 10.3 mm from the
    # goal (tolerance 10 mm) and the loop ended on the first pose measured 9.4 mm from it.
    # The goal test keeps goal_noise_factor times the measured noise inside the tolerance
    # (decision 0052): a box at rest 10.3 mm off, measured 1 and 3 mm farther in turn
    # (noise estimate 1.2 mm), then once 9.4 mm off, is not done; 7 mm off it is
    tracker = PushTracker(scenario, tracking=TrackingSettings(goal_noise_factor=factor))
    tracker.start(reference, progress=len(reference.times) - 1)   # past the end
    goal = np.asarray(scenario.goal.pose, float)
    pusher = reference.pusher_xy[-1] - [0.0103, 0.0]
    for now, extra in enumerate([0.001, 0.003, 0.001, 0.003, 0.001]):
        measured = goal + [0.0103 + extra, 0.0, 0.0]
        assert not tracker.cycle(0.1 * now, measured, pusher, replan=False).at_goal
    # the median of both axes' second differences (4 mm in x, 0 in y): 2 mm
    assert tracker.noise_m == pytest.approx(0.002 / (0.6745 * math.sqrt(6.0)))
    assert tracker.at_goal(goal + [0.0094, 0.0, 0.0]) == (factor == 0.0)
    assert tracker.at_goal(goal + [0.007, 0.0, 0.0])


def test_cached_row_bounds_and_face_tables_are_those_of_the_schedule(scenario, reference):
    # the loop caches a schedule's row bounds and looks faces up in tables: the same
    # values as built per interval, the same horizon solved either way
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti', intervals=8))
    tracker.start(reference)
    mpc = tracker.mpc
    box, pusher = reference.box_pose[1], reference.pusher_xy[1]
    horizon = tracker.horizon_reference(box, pusher)
    schedule = horizon.schedule
    first = mpc._row_bounds(schedule)
    assert mpc._row_bounds(replace(schedule, face=schedule.face.copy(),
                                   mode=schedule.mode.copy())) is first
    built = mpc._built_row_bounds(np.asarray(schedule.face), np.asarray(schedule.mode))
    for name, (low, high) in built.items():
        np.testing.assert_array_equal(first[name][0], low)
        np.testing.assert_array_equal(first[name][1], high)
    with pytest.raises(ValueError):
        first['slip'][0][0] = 1.0   # shared between cycles: read-only
    free = replace(schedule, face=np.full_like(schedule.face, -1))
    assert mpc._row_bounds(free) is not first
    measured = np.concatenate([box, pusher])
    parameters = mpc._parameters(measured, horizon)
    for j, face in enumerate(np.asarray(schedule.face)):
        normal = FACE_NORMALS[face] if face >= 0 else (1.0, 0.0)
        np.testing.assert_array_equal(parameters['normal'][:, j], normal)
        assert parameters['depth'][j] == (mpc.params.face_depth(face) if face >= 0 else 0.0)
    cycle = tracker.cycle(0.0, box, pusher)
    assert cycle.ok, cycle.reason
    again = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti', intervals=8),
                        mpc=mpc)
    again.start(reference)
    np.testing.assert_allclose(again.cycle(0.0, box, pusher).solution.pusher_xy,
                               cycle.solution.pusher_xy, atol=1e-12)


def test_a_primed_first_cycle_is_warm_started_and_records_nothing_before_it(scenario,
                                                                             reference):
    # the node solves the first horizon during the approach (prime): the first cycle is
    # warm-started from it (the SQP steps of a warm cycle, not the cold cycle's), near the
    # cold first cycle's horizon
    box = reference.box_pose[0] + np.array([0.001, -0.001, 0.01])
    pusher = reference.pusher_xy[0]
    cycles = {}
    for primed in (False, True):
        tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti', intervals=8))
        with pytest.raises(InputError, match='no reference'):
            tracker.prime()
        tracker.start(reference)
        if primed:
            assert tracker.prime()
            assert tracker.record.solve_times_s == [] and tracker.record.failed_cycles == 0
        cycles[primed] = tracker.cycle(0.0, box, pusher)
        assert cycles[primed].ok, cycles[primed].reason
    cold, warm = cycles[False].solution, cycles[True].solution
    assert 'from the reference' not in warm.stats.status
    assert warm.stats.iterations <= MpcSettings().sqp_steps <= cold.stats.iterations
    np.testing.assert_allclose(warm.pusher_xy, cold.pusher_xy, atol=2e-3)
    np.testing.assert_allclose(warm.box_pose[:, :2], cold.box_pose[:, :2], atol=1e-3)


def two_face_reference(scenario, slide_m=0.0):
    """The model's own push of the straight box on face 2 (+x, 3 cm), a free move round
    its -x, +y corner, then a push on face 1 (-y, 3 cm): two contacts on two faces. With
    ``slide_m`` the approach reaches face 1 ``slide_m`` short of its centre and its last
    free interval slides along the face to the centre (fig4's approach to its face 2)."""
    push = ModelPush(scenario)
    (a, b), radius = push.params.half_size, push.params.pusher_radius
    band = 0.0009
    push.move(push.box[:2] + [-(a + radius + band), 0.0], 2)
    push.move(push.pusher + [0.03, 0.0], 6, 2, ContactMode.STICK)
    push.move(push.pusher + [-0.02, 0.0], 2)
    push.move(push.pusher + [0.0, b + radius + 0.02], 2)
    if slide_m:
        push.move(push.box[:2] + [-slide_m, b + radius + band], 1)
        push.move(push.box[:2] + [0.0, b + radius + band], 1)
    else:
        push.move(push.box[:2] + [0.0, b + radius + band], 2)
    push.move(push.pusher + [0.0, -0.03], 6, 1, ContactMode.STICK)
    return push.trajectory()


def test_a_face_found_outside_moves_every_face_still_to_come(scenario):
    # fig4_b's box 1 cm larger (docs/closed-loop.md): face 2's offset was learned, the
    # approach to the next contact's face 1 ended inside the larger box and turned it.
    # Found on one face, the offset is taken for every face not found yet (a box larger
    # all round), and a free part's pusher is shifted by its next face's offset
    reference = two_face_reference(scenario)
    params = PushParams.from_scenario(scenario)
    a, radius = params.half_size[0], params.pusher_radius
    assert list(reference.face[[1, 2, 7, 8, 13, 14, 19]]) == [-1, 2, 2, -1, -1, 1, 1]
    tracker = PushTracker(scenario)
    tracker.start(reference, 3.0)
    gap = 0.005   # the real face 2 is 5 mm outside the model's: the pusher pushes there
    now = 0.0
    for step in range(5):
        box = reference.box_pose[3] + [0.001 * step, 0.0, 0.0]
        tracker.cycle(now, box, box[:2] + [-(a + radius + gap), 0.0], replan=False)
        now += 0.1
    np.testing.assert_allclose(tracker.face_offsets, [gap] * 4, atol=2e-4)
    assert list(tracker.assumed_faces) == [True, True, False, True]
    # on to the free move before face 1: the pusher is shifted by face 1's offset, so the
    # approach ends on the real face 1, not 5 mm inside the real box
    for knot in (5.0, 7.0, 9.0, 11.0):
        box = reference.box_pose[int(knot)]
        pusher = reference.pusher_xy[int(knot)] + (
            [-tracker.face_offsets[2], 0.0] if knot < 8 else [0.0, 0.0])
        tracker.cycle(now, box, pusher, replan=False)
        now += 0.1
    assert 8.0 <= tracker.progress < 13.0, tracker.progress
    box, pusher = reference.box_pose[11], reference.pusher_xy[11]
    np.testing.assert_allclose(tracker.face_shift(box, pusher),
                               [0.0, -tracker.face_offsets[1]], atol=1e-9)
    # on face 1 the box does not move while the pusher is held where the assumed real
    # face would be: a stall, and the assumed offset is dropped (no re-plan)
    box = reference.box_pose[15]
    pusher = reference.pusher_xy[15] + [0.0, tracker.face_offsets[1]]
    events = []
    for _ in range(30):
        cycle = tracker.cycle(now, box, pusher, replan=False)
        events += [cycle.event] if cycle.event is not None else []
        now += 0.1
    assert events and events[0].kind == 'stalled' and events[0].replan == 'face_shift', events
    assert 'assumed' in events[0].detail
    assert tracker.face_offsets[1] == 0.0 and not tracker.assumed_faces[1]
    assert tracker.face_offsets[2] == pytest.approx(gap, abs=2e-4)


def test_a_pusher_already_at_the_next_contact_pushes_instead_of_waiting(scenario):
    # fig4_a C4 in the grid's size_x0.9 world (docs/closed-loop.md, decision 0030): the
    # box 6 mm short of the reference after the first push, the pusher on the next face
    # at its contact point. In the world frame the nearest knot is still in the free
    # approach (the reference pusher is the lagging box's 6 mm away); its horizon starts
    # with a free interval, in which the pusher, already where the contact needs it,
    # waits (or backs off), and the next cycle finds the same progress. The approach
    # is done when the pusher is on the face at the contact point: the push goes on
    reference = two_face_reference(scenario, slide_m=0.01)
    params = PushParams.from_scenario(scenario)
    b, radius = params.half_size[1], params.pusher_radius
    assert list(reference.face[12:15]) == [-1, -1, 1]
    np.testing.assert_allclose(reference.box_pose[13], reference.box_pose[8], atol=1e-9)

    def push(tracking):
        """(m the box moved, the progress) after 1.5 s of the loop from that state."""
        tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti'),
                              tracking=tracking)
        world = PushWorld(scenario)
        world.box_pose = reference.box_pose[13] + [-0.006, 0.0, 0.0]
        # on face 1, 1 mm from the contact point
        world.pusher_xy = world.box_pose[:2] + [-0.001, b + radius + 0.0005]
        tracker.start(reference, 12.0)
        start = world.box_pose.copy()
        track_without_replans(tracker, world, cycles=15)
        return math.dist(world.box_pose[:2], start[:2]), tracker.progress

    pushed, progress = push(TrackingSettings())
    assert pushed > 0.003 and progress >= 13.5, (pushed, progress)
    # with approach_done_m of 0.1 mm the pusher, 1 mm from the contact point, has not
    # approached (and with waiting_m 0 neither where the horizon waits, decision 0035):
    # the progress stays in the free part and the box is never pushed
    held, held_progress = push(TrackingSettings(approach_done_m=1e-4, waiting_m=0.0))
    assert held < 0.001 and held_progress < 13.5, (held, held_progress)


def test_a_pusher_the_horizon_holds_where_it_starts_the_contact_pushes(scenario):
    # fig4_a C4 in the grid's start_1.5cm world (docs/closed-loop.md, decision 0035): after
    # the first push the box is turned 0.1 rad from the re-planned reference, the pusher
    # on the next face 11 mm from the reference's contact point. The horizon starts that
    # contact where the pusher already is (to turn the box back) and holds it there in
    # its free first interval; the nearest knot stays in the free approach, cycle after
    # cycle, until the time limit. A pusher where the last horizon starts the contact has
    # approached: the push goes on
    reference = two_face_reference(scenario, slide_m=0.01)
    params = PushParams.from_scenario(scenario)
    b, radius = params.half_size[1], params.pusher_radius
    assert list(reference.face[12:15]) == [-1, -1, 1]

    def push(tracking):
        """(m the box moved, the progress) after 2 s of the loop from that state."""
        tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti'),
                              tracking=tracking)
        world = PushWorld(scenario)
        turn = 0.1
        world.box_pose = reference.box_pose[14] + [0.0, 0.0, turn]
        # on face 1 (in the contact rows' band), 11 mm from the reference's contact point
        world.pusher_xy = world.box_pose[:2] + np.array(
            [[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]]) @ [
            -0.011, b + radius + 0.0005]
        _, planned = face_gaps(reference.box_pose[14], reference.pusher_xy[14], params)
        _, found = face_gaps(world.box_pose, world.pusher_xy, params)
        assert abs(found[1] - planned[1]) > tracking.approach_done_m + 0.005
        tracker.start(reference, 12.0)
        start = world.box_pose.copy()
        track_without_replans(tracker, world, cycles=20)
        return math.dist(world.box_pose[:2], start[:2]), tracker.progress

    pushed, progress = push(TrackingSettings())
    assert pushed > 0.01 and progress >= 15.0, (pushed, progress)
    # with waiting_m 0 (the rule off; the tracker before decision 0035) the held pusher
    # has not approached: the progress stays in the free part, the box is hardly moved
    held, held_progress = push(TrackingSettings(waiting_m=0.0))
    assert held < 0.005 and held_progress < 14.0, (held, held_progress)


def test_a_re_plan_near_the_end_pushes_the_box_to_the_references_end(scenario):
    # fig4_a C4 friction_x0.75 and friction_x0.5, fig4_b C4 pose_noise (docs/closed-loop.md):
    # re-plans with the progress at the reference's end and the box ~1 cm short of it. The
    # rest of the motion replayed the last contact's whole length from the measured box,
    # past the goal (and fig4's walls), and the re-plan was infeasible. Near the end the
    # last contact pushes the measured box to the reference's end instead
    reference = two_face_reference(scenario)
    tracker = PushTracker(scenario)
    tracker.start(reference, 20.0)
    end = reference.box_pose[20]
    knots = tracker.tracking.reapproach_knots
    box = end + [0.001, 0.008, 0.02]   # 8 mm short of the end of the push on face 1 (-y)
    pusher = box[:2] + [0.0, 0.03]
    remaining = tracker._remaining_motion(box, pusher)
    np.testing.assert_allclose(remaining.box_pose[knots], box, atol=1e-12)
    np.testing.assert_allclose(remaining.box_pose[-1], end, atol=1e-3)
    assert np.min(remaining.box_pose[:, 1]) > end[1] - 1e-3   # never past the end
    contact = np.flatnonzero(remaining.face >= 0)
    assert set(remaining.face[contact]) == {1} and len(contact) >= 4
    assert contact[0] == knots and np.all(np.diff(contact) == 1)
    assert set(remaining.mode[contact]) == {int(reference.mode[19])}
    # the pusher on the reference's contact point, in the box frame, all along the push
    params = PushParams.from_scenario(scenario)
    planned = face_gaps(reference.box_pose[20], reference.pusher_xy[20], params)
    for k in contact:
        gaps, coordinates = face_gaps(remaining.box_pose[k], remaining.pusher_xy[k], params)
        assert gaps[1] == pytest.approx(planned[0][1], abs=1e-9)
        assert coordinates[1] == pytest.approx(planned[1][1], abs=1e-9)
    speed = np.linalg.norm(remaining.pusher_velocity[contact], axis=1)
    assert np.max(speed) <= tracker.tracking.end_push_speed * scenario.pusher.max_speed + 1e-9
    # mid-push, and early in the last contact, the rest is the reference moved rigidly
    # onto the measured box from the start of the contact, as before
    for progress, first in ((4.0, 2), (16.0, 14)):
        tracker.start(reference, progress)
        shift = np.array([0.002, -0.001, 0.0])
        box = reference.box_pose[int(progress)] + shift
        remaining = tracker._remaining_motion(box, reference.pusher_xy[int(progress)])
        moved = reference.box_pose[first:] + (box - reference.box_pose[first])
        np.testing.assert_allclose(remaining.box_pose[knots:], moved, atol=1e-12)
        np.testing.assert_allclose(remaining.pusher_xy[knots:],
                                   reference.pusher_xy[first:] + (moved - reference.box_pose[
                                       first:])[:, :2], atol=1e-12)
        np.testing.assert_array_equal(remaining.face[knots:], reference.face[first:])


def test_a_re_plan_near_the_end_that_one_push_cannot_make_corrects_on_another_face(
        scenario):
    # human_fig4_c C4 kicks (docs/decisions/0047): kicked 2 cm sideways next to the goal,
    # the box needs a push the last contact's face cannot give; the end push's re-plan
    # failed under C4 and C2 and the push with it. A correction re-plan pushes on the
    # face that points to the goal (here face 0, -x, for a box 15 mm past the end in +x),
    # then on the last contact's face (1) to the end
    from shared_autonomy_planner.problems.pushing.planner import PushPlanner
    from shared_autonomy_planner.problems.pushing.tracking import solve_replan

    reference = two_face_reference(scenario)
    end = reference.box_pose[20]
    ending = replace(scenario, goal=replace(scenario.goal,
                                            pose=tuple(float(v) for v in end)))
    box = end + [0.015, 0.0, 0.0]
    pusher = reference.pusher_xy[20] + [0.015, 0.0]

    def request(tracking, progress=20.0):
        tracker = PushTracker(ending, tracking=tracking)
        tracker.start(reference, progress)
        return tracker, tracker._replan_request(0.0, 'tracking_error', 'kicked', box, pusher)

    # on (decision 0047's 5 knots; off by default since decision 0050), with the whole
    # goal tolerance: within end_goal_fraction's 0.6 of it C2 solves this end push
    # (decision 0053)
    correcting = TrackingSettings(correction_knots=5, end_goal_fraction=1.0)
    tracker, asked = request(correcting)
    knots, reapproach = tracker.tracking.correction_knots, tracker.tracking.reapproach_knots
    assert len(asked.corrections) == 1
    correction_scenario, motion = asked.corrections[0]
    assert correction_scenario.horizon.intervals == len(motion.times) - 1
    faces = np.asarray(motion.face)
    assert list(faces[:reapproach]) == [-1] * reapproach
    assert list(faces[reapproach:reapproach + knots]) == [0] * knots
    assert list(faces[-knots - 1:-1]) == [1] * knots and faces[-1] < 0
    planner = PushPlanner()
    result = solve_replan(planner, tracker.tracking, asked)
    assert result.outcome == 'correction', result.outcome
    final = result.plan.trajectory.box_pose[-1]
    assert math.dist(final[:2], end[:2]) <= ending.goal.position_tolerance
    # off (correction_knots 0), or earlier in the reference, there is no correction, and
    # the end push's re-plan fails under C4 and C2
    off, refused = request(TrackingSettings(correction_knots=0, end_goal_fraction=1.0))
    assert refused.corrections == ()
    assert solve_replan(planner, off.tracking, refused).outcome == 'failed'
    assert request(correcting, progress=4.0)[1].corrections == ()
    assert request(TrackingSettings())[1].corrections == ()
    # fig4_b C2 friction_x0.5: C2 solved the drift's re-plan with a push on the last face
    # that half the friction could not follow; with correction_second (off by default)
    # the correction comes before C2. 8 mm past the end: C4 fails, C2 and the
    # correction solve
    box = end + [0.008, 0.0, 0.0]
    pusher = reference.pusher_xy[20] + [0.008, 0.0]
    second, near = request(replace(correcting, correction_second=True))
    assert solve_replan(planner, second.tracking, near).outcome == 'correction'
    last, near = request(correcting)
    assert solve_replan(planner, last.tracking, near).outcome == 'C2'


def test_a_face_found_inside_moves_every_face_still_to_come(scenario):
    # the held-out sessions in the grid's size_x0.9 (docs/decisions/0043): on a box
    # smaller than the model's the pusher pushes face 2 inside the model's box (face_shift
    # moves it out for that cycle), and a re-approach to the next face ended on the
    # model's face, outside the real one, where the horizon's contact pushed nothing and
    # every re-plan stalled again. Found inside on one face in 3 cycles, the offset is
    # kept, every face not found yet is assumed inside by the same scale, and the free
    # part's pusher is shifted so that the approach ends on the real face
    reference = two_face_reference(scenario)
    params = PushParams.from_scenario(scenario)
    a, radius = params.half_size[0], params.pusher_radius
    inside = 0.004   # the real face 2 is 4 mm inside the model's: the pusher pushes there

    def learn(tracking):
        tracker = PushTracker(scenario, tracking=tracking)
        tracker.start(reference, 3.0)
        events, now = [], 0.0
        for step in range(5):
            box = reference.box_pose[3] + [0.001 * step, 0.0, 0.0]
            cycle = tracker.cycle(now, box, box[:2] + [-(a + radius - inside), 0.0],
                                  replan=False)
            events += [cycle.event] if cycle.event is not None else []
            now += 0.1
        return tracker, events

    tracker, events = learn(TrackingSettings())
    assert [event.kind for event in events] == ['face_inside'], events
    assert events[0].replan == 'face_shift' and tracker.record.replans == 0
    np.testing.assert_allclose(tracker.face_offsets, [-inside] * 4, atol=2e-4)
    assert list(tracker.assumed_faces) == [True, True, False, True]
    # in the free move before face 1 the model sees the pusher shifted out by face 1's
    # offset: the approach that ends on the model's face ends on the real face 1
    now = 0.5
    for knot in (5, 7, 9, 11):
        pusher = reference.pusher_xy[knot] + ([inside, 0.0] if knot < 8 else [0.0, 0.0])
        tracker.cycle(now, reference.box_pose[knot], pusher, replan=False)
        now += 0.1
    box, pusher = reference.box_pose[11], reference.pusher_xy[11]
    assert 8.0 <= tracker.progress < 13.0, tracker.progress
    np.testing.assert_allclose(tracker.face_shift(box, pusher), [0.0, inside], atol=2e-4)
    # a stall on the face assumed inside does not drop its offset (that is for a face
    # assumed outside, a box larger all round)
    box, pusher = reference.box_pose[15], reference.pusher_xy[15] + [0.0, -inside]
    stalls = []
    for _ in range(20):
        cycle = tracker.cycle(now, box, pusher, replan=False)
        stalls += [cycle.event] if cycle.event is not None else []
        now += 0.1
    assert tracker.face_offsets[1] < -0.003, (tracker.face_offsets, stalls)
    # without it (inside_cycles 0) nothing is kept: the approach ends on the model's face
    off, events = learn(TrackingSettings(inside_cycles=0))
    assert not events and not np.any(off.face_offsets)
    np.testing.assert_allclose(off.face_shift(reference.box_pose[11],
                                              reference.pusher_xy[11]), [0.0, 0.0])
    # a noisy pusher inside by less than inside_min_m is no smaller box
    _, events = learn(TrackingSettings(inside_min_m=0.005))
    assert not events


def stall_request(scenario, trajectory, knot, tracking):
    """The re-plan request of a tracker started on ``trajectory`` at ``knot`` whose box
    and pusher stay at that knot's until it says stalled."""
    tracker = PushTracker(scenario, tracking=tracking)
    tracker.start(trajectory, float(knot))
    box, pusher = trajectory.box_pose[knot], trajectory.pusher_xy[knot]
    for step in range(40):
        cycle = tracker.cycle(0.1 * step, box, pusher, defer_replan=True)
        if cycle.replan is not None:
            return cycle.replan
    raise AssertionError('no stall')


def test_a_stall_in_the_middle_of_a_contact_re_plans_from_the_progress(scenario,
                                                                       reference):
    # human_fig4_b in size_x0.9 (docs/decisions/0043): the smaller box turned faster than
    # the model, its yaw ran a knot ahead of its position, the horizon waited and the
    # progress stalled in the middle of the contact. The re-plan replayed the whole
    # contact from its start on the measured box, pushed and turned the box the
    # contact's length again and stalled again; from the progress it pushes the rest
    box = reference.box_pose[4]
    faces = np.asarray(reference.face)
    first = int(np.flatnonzero(faces >= 0)[0])
    assert first < 4 and faces[4] == faces[first]
    intervals = len(reference.times) - 1

    request = stall_request(scenario, reference, 4, TrackingSettings())
    assert request.kind == 'stalled'
    reapproach = TrackingSettings().reapproach_knots
    assert len(request.remaining.times) - 1 == reapproach + intervals - 4
    np.testing.assert_allclose(request.remaining.box_pose[reapproach], box, atol=1e-9)
    replay = stall_request(scenario, reference, 4,
                           TrackingSettings(stall_replan_from_progress=False))
    assert len(replay.remaining.times) - 1 == reapproach + intervals - first


def test_a_stall_in_a_contact_with_nothing_left_to_push_re_plans_from_its_end(scenario):
    # human_fig4_b in friction_x0.5 (docs/decisions/0047): the box turned past the plan
    # on face 1, and each stall re-plan left a few knots of face 1 in which the box does
    # not move; the horizon held the pusher on the face, the progress (which follows the
    # box) could not pass them, and the loop stalled there five times until the re-plan
    # limit. A stall in a contact whose rest moves the reference's box less than
    # stall_done_m re-plans from that contact's end: the re-approach goes to the next
    from shared_autonomy_planner.trajectories import PushTrajectory

    reference = two_face_reference(scenario)
    faces = np.asarray(reference.face)
    assert list(faces[2:8]) == [2] * 6 and faces[8] < 0 and faces[14] == 1
    # face 2's contact (intervals 2..7) holds the box still from knot 5 on
    boxes, pushers = reference.box_pose.copy(), reference.pusher_xy.copy()
    boxes[6:9], pushers[6:9] = boxes[5], pushers[5]
    velocity = reference.pusher_velocity.copy()
    velocity[5:8] = 0.0
    held = PushTrajectory(times=reference.times, pusher_xy=pushers, box_pose=boxes,
                          pusher_velocity=velocity, face=reference.face,
                          mode=reference.mode)
    reapproach = TrackingSettings().reapproach_knots

    request = stall_request(scenario, held, 5, TrackingSettings())
    assert request.kind == 'stalled'
    remaining = np.asarray(request.remaining.face)
    # no face 2 left: the re-approach, the free move after face 2, then face 1
    assert not np.any(remaining == 2), remaining
    assert np.all(remaining[:reapproach + 6] < 0) and remaining[reapproach + 6] == 1
    # off, the re-plan keeps the rest of face 2 (three knots holding the box)
    kept = np.asarray(stall_request(scenario, held, 5,
                                    TrackingSettings(stall_done_m=0.0)).remaining.face)
    assert list(kept[reapproach:reapproach + 3]) == [2, 2, 2], kept
    # a contact whose rest still moves the box keeps it
    moving = np.asarray(stall_request(scenario, reference, 5,
                                      TrackingSettings()).remaining.face)
    assert list(moving[reapproach:reapproach + 3]) == [2, 2, 2], moving


def test_a_box_drifting_sideways_in_the_last_contact_re_plans_early(scenario):
    # fig4_b C4 pose_noise (docs/decisions/0042): the last push moves the box on its
    # friction cone's edge; a pose measured off makes it slide, and the box drifts
    # sideways off the reference's path, within the tracking bound until the face that
    # could correct it is under the channel's wall. A drift past drift_m in the last
    # contact re-plans from the measured box; along the path, or in an earlier contact,
    # the same offset is no drift
    reference = two_face_reference(scenario)
    tracker = PushTracker(scenario)
    settings = tracker.tracking
    assert 0.0 < settings.drift_m < settings.tracking_position_m

    def cycles(tracker, progress, offset, count=5):
        tracker.start(reference, progress)
        at = int(progress)
        box = reference.box_pose[at] + offset
        pusher = reference.pusher_xy[at] + offset[:2]
        # deferred: the cycle hands the re-plan over instead of solving it (the node's way)
        return tracker, [tracker.cycle(0.1 * step, box, pusher, defer_replan=True)
                         for step in range(count)]

    # face 1 pushes -y in the last contact (knots 14..20): 6 mm in x is sideways
    sideways = np.array([0.006, 0.0, 0.0])
    assert tracker.lateral_drift_m(reference.box_pose[16] + sideways) == 0.0  # no reference
    tracker.start(reference, 5.0)   # the first contact: not the last
    assert tracker.lateral_drift_m(reference.box_pose[5] + [0.0, 0.006, 0.0]) == 0.0
    tracker.start(reference, 16.0)
    assert tracker.lateral_drift_m(reference.box_pose[16] + sideways) == \
        pytest.approx(0.006, abs=2e-4)
    assert tracker.lateral_drift_m(reference.box_pose[16] + [0.0, 0.006, 0.0]) < 2e-4
    tracker, found = cycles(tracker, 16.0, sideways, settings.event_cycles)
    asked = [cycle.replan for cycle in found if cycle.replan is not None]
    assert [request.kind for request in asked] == ['drift'], found
    assert found[-1].replan is asked[0] and all(cycle.ok for cycle in found[:-1])
    assert asked[0].time_s == pytest.approx(0.1 * (settings.event_cycles - 1))
    assert 'sideways' in asked[0].detail and asked[0].allowed
    assert all(cycle.tracking_error_m < settings.tracking_position_m for cycle in found)
    np.testing.assert_allclose(asked[0].scenario.box.start,
                               reference.box_pose[16] + sideways, atol=1e-9)
    assert set(asked[0].remaining.face[asked[0].remaining.face >= 0]) == {1}
    # the same offset along the push (a box lagging), in the first contact (face 2, +x:
    # 6 mm in y is sideways there), or with drift_m 0: no event
    for progress, offset, tracking in (
            (16.0, np.array([0.0, 0.006, 0.0]), settings),
            (5.0, np.array([0.0, 0.006, 0.0]), settings),
            (16.0, sideways, replace(settings, drift_m=0.0))):
        other = PushTracker(scenario, tracking=tracking, mpc=tracker.mpc)
        _, found = cycles(other, progress, offset)
        assert all(cycle.ok and cycle.replan is None and cycle.event is None
                   for cycle in found), (progress, offset, tracking)
    with pytest.raises(InputError, match='drift_m'):
        TrackingSettings(drift_m=-0.001)


def test_a_drifts_failed_re_plan_keeps_the_reference(scenario):
    # a drift is within the tracking bounds: when no plan is found from it the reference
    # is kept and tracked on, as after a stall, rather than ending the push
    from shared_autonomy_planner.problems.pushing.tracking import ReplanResult

    reference = two_face_reference(scenario)
    tracker = PushTracker(scenario)
    tracker.start(reference, 16.0)
    box = reference.box_pose[16] + [0.006, 0.0, 0.0]
    request = tracker._replan_request(1.0, 'drift', 'box 6 mm off', box,
                                      reference.pusher_xy[16] + [0.006, 0.0])
    event = tracker.finish_replan(ReplanResult(request=request, outcome='failed', plan=None,
                                               time_s=0.1, built=0))
    assert event.kind == 'drift' and event.replan == 'kept'
    assert tracker.reference is reference and tracker.progress == 16.0
    # and the same drift does not ask again on that reference (fig4_b C2 friction_x0.5:
    # five kept drifts 0.3 s apart used up the re-plans and failed the push)
    found = [tracker.cycle(1.1 + 0.1 * step, box, reference.pusher_xy[16] + [0.006, 0.0],
                           defer_replan=True) for step in range(5)]
    assert all(cycle.replan is None and cycle.event is None for cycle in found), found
    assert tracker.lateral_drift_m(box) > tracker.tracking.drift_m


def retreat_reference(scenario):
    """The model's own push of the straight box on face 1 (-y, 3 cm, at its centre), a
    free retreat that slides along face 1 at the contact band to the -x, +y corner and
    down along face 2, then a push on face 2 (+x, 3 cm): fig4's shape, whose free moves
    run along a face just pushed."""
    push = ModelPush(scenario)
    (a, b), radius = push.params.half_size, push.params.pusher_radius
    band = 0.0009
    push.move(push.pusher + [0.0, b + radius + 0.02], 4)
    push.move(push.box[:2] + [0.0, b + radius + 0.02], 3)
    push.move(push.box[:2] + [0.0, b + radius + band], 1)
    push.move(push.pusher + [0.0, -0.03], 6, 1, ContactMode.STICK)
    push.move(push.box[:2] + [-(a + radius + band), b + radius + band], 3)
    push.move(push.box[:2] + [-(a + radius + band), 0.0], 3)
    push.move(push.pusher + [0.03, 0.0], 6, 2, ContactMode.STICK)
    return push.trajectory()


def test_free_moves_keep_clear_of_a_face_found_outside(scenario):
    # MuJoCo's size_x1.1 (docs/decisions/0045 and 0048): face 1 found 4.5 mm outside the
    # model's, the free retreat after its push slides along the model's face 1, inside
    # the real box, and turns it. A free knot keeps the pusher outside every face found
    # outside the model's (and found_face_clearance_m beyond it), and the progress moves
    # on along the free part with a pusher kept there
    reference = retreat_reference(scenario)
    params = PushParams.from_scenario(scenario)
    (a, b), radius = params.half_size, params.pusher_radius
    assert list(reference.face[[7, 8, 13, 14, 19, 20, 25]]) == [-1, 1, 1, -1, -1, 2, 2]
    gap = 0.005   # the real face 1 is 5 mm outside the model's: the pusher pushes there

    def retreat(tracking):
        """(the least clearance, m, of the horizons' free pushers from the real face 1
        along its length, the progress) after the face is learned and 10 cycles of the
        free part with the box at rest."""
        tracker = PushTracker(scenario, mpc_settings=MpcSettings(solver='rti'),
                              tracking=tracking)
        tracker.start(reference, 11.5)
        now = 0.0
        for step in range(5):
            box = reference.box_pose[12] + [0.0, -0.001 * step, 0.0]
            tracker.cycle(now, box, box[:2] + [0.0, b + radius + gap], replan=False)
            now += 0.1
        np.testing.assert_allclose(tracker.face_offsets, [gap] * 4, atol=2e-4)
        box = reference.box_pose[14]
        pusher = box[:2] + [0.0, b + radius + gap]
        least = math.inf
        for _ in range(10):
            cycle = tracker.cycle(now, box, pusher, replan=False)
            assert cycle.ok, cycle.reason
            path = cycle.solution.pusher_xy
            local = np.array([to_box_frame(knot, point) for knot, point in
                              zip(cycle.solution.box_pose, path, strict=True)])
            along = (np.abs(local[:, 0]) <= a) & (local[:, 1] > 0.0)   # over face 1
            along[0] = False   # the measured pusher
            if np.any(along):
                least = min(least, float(np.min(local[along, 1] - (b + gap + radius))))
            pusher = np.array([np.interp(0.1 / cycle.solution.dt, np.arange(len(path)),
                                         path[:, i]) for i in range(2)])
            now += 0.1
        return least, tracker.progress

    least, progress = retreat(TrackingSettings())
    assert least >= TrackingSettings().found_face_clearance_m - 5e-4, least
    assert progress >= 18.0, progress
    # the model's box only: the free pushers run inside the real face 1
    least, _ = retreat(TrackingSettings(free_clear_of_found_faces=False))
    assert least < -0.003, least



def off_centre_reference(scenario):
    """The straight box pushed 10 cm along +x on face 2 in 8 intervals, 20 mm off its
    centre, sticking: the model's friction (0.3) holds it (|f_t| / f_n 0.28 at the
    start), half of it does not."""
    push = ModelPush(scenario)
    (a, _), radius = push.params.half_size, push.params.pusher_radius
    push.move(push.box[:2] + [-(a + radius + 0.0009), -0.02], 2)
    push.move(push.pusher + [0.1, 0.0], 8, 2, ContactMode.STICK)
    return push.trajectory()


def replay_and_learn(tracker, reference, world, cycles, defer_replan=False):
    """The reference's pusher path replayed in ``world`` (open loop) at 10 Hz, a tracker
    cycle (no re-plan solved) at each: the last cycle's result."""
    tracker.start(reference)
    now = 0.0
    for _ in range(cycles):
        box, pusher = world.measure()
        cycle = tracker.cycle(now, box, pusher, replan=defer_replan,
                              defer_replan=defer_replan)
        if cycle.replan is not None:
            return cycle
        now += 0.1
        world.step_to([np.interp(now, reference.times, reference.pusher_xy[:, i])
                       for i in range(2)], 0.1)
    return cycle


def test_a_pusher_sliding_where_the_reference_sticks_lowers_the_re_plans_friction(
        scenario):
    # MuJoCo's friction_x0.5 (docs/decisions/0051): the plan sticks 12 mm off face 1's
    # centre, the tool slides to 4 mm, and every re-plan with the model's friction asked
    # for the same stick again; the slide and the box's motion give the real friction.
    # This push slides 1.2 mm per 0.2 s at half the friction, under the default slip_m;
    # the floor is lowered so that the estimate, not the floor, is what is checked
    reference = off_centre_reference(scenario)
    tracking = TrackingSettings(slip_m=0.0005, friction_floor=0.25)
    lowered = PushTracker(scenario, tracking=tracking)
    replay_and_learn(lowered, reference, PushWorld(scenario, WorldSpec(mu_p=0.15)), 9)
    assert lowered.friction == pytest.approx(0.15, abs=0.01), lowered.friction
    # the model's friction: the box turns, the pusher's coordinate on the face moves,
    # but it does not slide
    for mu, settings in ((None, tracking), (0.15, replace(tracking, slip_m=0.0))):
        kept = PushTracker(scenario, tracking=settings)
        replay_and_learn(kept, reference, PushWorld(scenario, WorldSpec(mu_p=mu)), 9)
        assert kept.friction == 0.3, (mu, kept.friction)
    # the first lowering re-plans at once (a 'slip' event), and plans with it
    tracker = PushTracker(scenario, tracking=tracking)
    cycle = replay_and_learn(tracker, reference, PushWorld(scenario, WorldSpec(mu_p=0.15)),
                             9, defer_replan=True)
    assert cycle.replan is not None and cycle.replan.kind == 'slip', cycle
    assert cycle.replan.scenario.friction.pusher_box == tracker.friction < 0.2
    off = PushTracker(scenario, tracking=replace(tracking, slip_replan=False))
    cycle = replay_and_learn(off, reference, PushWorld(scenario, WorldSpec(mu_p=0.15)), 9,
                             defer_replan=True)
    assert cycle.replan is None and off.friction < 0.2, (cycle.replan, off.friction)


def test_a_re_plan_in_the_last_contact_can_aim_nearer_the_goal(scenario, reference):
    # MuJoCo's fig4_a C2 friction_x0.75 and fig4_a C4 size_x1.1 (docs/decisions/0053):
    # the drift re-plans of the last push planned to the corner of the NLP's goal box,
    # 7 mm from the goal; the world's last push fell 3-7 mm short of the plan and the box
    # stopped 10.1-10.4 mm off, past the reference's end, where no push on that face gets
    # nearer. With end_goal_fraction (off by default) a re-plan in the last contact plans
    # within that fraction of the tolerance
    from shared_autonomy_planner.problems.pushing.planner import PushPlanner
    from shared_autonomy_planner.problems.pushing.tracking import solve_replan

    tolerance = scenario.goal.position_tolerance
    progress = 12
    assert list(reference.face[progress:-1]) == [2] * 4   # the last (and only) contact
    # the box 5.5 mm beside the reference, the pusher on its face 2
    box = reference.box_pose[progress] + [0.0, 0.0055, 0.0]
    pusher = reference.pusher_xy[progress] + [0.0, 0.0055]

    def replan(tracking, at=progress):
        tracker = PushTracker(scenario, tracking=tracking)
        tracker.start(reference, float(at))
        request = tracker._replan_request(0.0, 'drift', 'beside the path', box, pusher)
        return request, solve_replan(PushPlanner(), tracking, request)

    request, result = replan(TrackingSettings(end_goal_fraction=0.6))
    assert request.scenario.goal.position_tolerance == pytest.approx(0.6 * tolerance)
    assert result.outcome == 'C4', [attempt.summary() for attempt in result.attempts]
    final = result.plan.trajectory.box_pose[-1]
    goal = np.asarray(scenario.goal.pose)
    # within the NLP's goal box of the tighter tolerance (0.7 of it per axis / sqrt 2)
    assert np.all(np.abs(final[:2] - goal[:2]) <= 0.7 * 0.6 * tolerance / math.sqrt(2) + 1e-5)
    # with the whole tolerance the plan ends at its goal box's edge, 4.9 mm beside
    whole, planned = replan(TrackingSettings(end_goal_fraction=1.0))
    assert whole.scenario.goal.position_tolerance == tolerance
    assert planned.outcome == 'C4'
    assert abs(planned.plan.trajectory.box_pose[-1, 1] - goal[1]) > 0.004
    # a box already 4.5 mm past the end and beside it cannot be pushed back into the
    # tighter goal box: C4 fails there, and C4 on the whole tolerance (the request's
    # whole_goal) keeps it where it is (C4 alone here: C2 takes 1000 iterations to fail)
    past = np.asarray(scenario.goal.pose) + [0.0045, 0.0045, 0.0]
    only_c4 = TrackingSettings(replan_conditions=('C4',), end_goal_fraction=0.6)
    tracker = PushTracker(scenario, tracking=only_c4)
    tracker.start(reference, 14.0)
    request = tracker._replan_request(0.0, 'stalled', 'past the end', past,
                                      reference.pusher_xy[14] + past[:2]
                                      - reference.box_pose[14, :2])
    assert request.whole_goal.goal.position_tolerance == tolerance
    result = solve_replan(PushPlanner(), only_c4, request)
    assert [attempt.outcome == 'ok' for attempt in result.attempts] == [False, True]
    assert result.outcome == 'C4'
    assert request.whole_goal is not None and whole.whole_goal is None
    # earlier in the reference (a contact follows) the re-plan keeps the whole tolerance
    two = two_face_reference(scenario)
    tracker = PushTracker(scenario, tracking=TrackingSettings(end_goal_fraction=0.6))
    tracker.start(two, 4.0)
    early = tracker._replan_request(0.0, 'drift', 'early', two.box_pose[4], two.pusher_xy[4])
    assert early.scenario.goal.position_tolerance == tolerance and early.whole_goal is None
    with pytest.raises(InputError, match='end_goal_fraction'):
        TrackingSettings(end_goal_fraction=0.0)
    # off by default (1: the whole tolerance; docs/decisions/0053)
    default = PushTracker(scenario)
    default.start(reference, float(progress))
    asked = default._replan_request(0.0, 'drift', 'beside the path', box, pusher)
    assert asked.scenario.goal.position_tolerance == tolerance and asked.whole_goal is None
