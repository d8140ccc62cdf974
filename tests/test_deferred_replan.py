"""A re-plan deferred off the control loop (decision 0039): the cycle that finds the event
asks for it and solves no horizon, ``solve_replan`` solves it (here on another thread),
``finish_replan`` hands its plan over; the outcome is the one of the re-plan solved in
the cycle."""

import os
import threading

import numpy as np
import pytest
from straight_push import STRAIGHT, straight_reference

from shared_autonomy_planner.errors import InputError, SolveError
from shared_autonomy_planner.problems.pushing.mpc import MpcSettings
from shared_autonomy_planner.problems.pushing.replan_worker import ReplanWorker
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.problems.pushing.tracking import (
    PushTracker,
    TrackingSettings,
)


@pytest.fixture(scope='module')
def scenario():
    return load_push_scenario(STRAIGHT)


@pytest.fixture(scope='module')
def reference(scenario):
    return straight_reference(scenario)


def kicked(reference, knot=4):
    """The reference's box at ``knot`` moved 15 mm sideways, its pusher where it was."""
    box = reference.box_pose[knot].copy()
    box[1] += 0.015
    return box, reference.pusher_xy[knot].copy()


def test_a_deferred_replan_is_asked_for_solved_elsewhere_and_handed_over(scenario,
                                                                         reference):
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    box, pusher = kicked(reference)
    # the first cycle on a reference fires a tracking error at once
    asked = tracker.cycle(0.0, box, pusher, defer_replan=True)
    request = asked.replan
    assert request is not None and request.kind == 'tracking_error', asked
    assert asked.solution is None and not asked.ok and asked.event is None
    # nothing is recorded or changed before the hand-over
    assert tracker.record.events == [] and tracker.reference is reference
    np.testing.assert_allclose(request.scenario.box.start, box)
    np.testing.assert_allclose(request.remaining.box_pose[0], box)

    results = []
    worker = threading.Thread(target=lambda: results.append(tracker.solve_replan(request)))
    worker.start()
    worker.join()
    result = results[0]
    assert result.outcome in ('C4', 'C2') and result.plan is not None, result.outcome
    assert result.time_s > 0.0
    assert tracker.record.events == []   # solving touches no tracking state
    event = tracker.finish_replan(result)
    assert event.kind == 'tracking_error' and event.replan == result.outcome
    assert tracker.record.events == [event] and tracker.record.replans == 1
    assert tracker.reference is result.plan.trajectory and tracker.progress == 0.0
    # the next cycle, from the state the re-plan started at, tracks the new plan
    after = tracker.cycle(0.05, box, pusher, defer_replan=True)
    assert after.ok and after.replan is None and after.solution is not None, after.reason


def test_a_replans_attempts_say_what_each_condition_did(scenario, reference):
    # decision 0049: each condition tried, with its iterations and times, and the CPU
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    box, pusher = kicked(reference)
    result = tracker.solve_replan(tracker.cycle(0.0, box, pusher, defer_replan=True).replan)
    assert result.outcome == 'C4', [attempt.summary() for attempt in result.attempts]
    (attempt,) = result.attempts
    assert attempt.condition == 'C4' and attempt.outcome == 'ok'
    assert attempt.iterations == result.plan.stats.iterations > 0
    assert 0.0 < attempt.solve_s <= attempt.wall_s <= result.time_s
    assert attempt.built == result.built > 0 and result.cpu_s > 0.0
    event = tracker.finish_replan(result)
    assert event.replan_attempts == result.attempts and event.replan_cpu_s == result.cpu_s


def capped_request(scenario, reference, cap, mpc=None):
    """A tracker whose re-plans stop at ``cap`` IPOPT iterations, and its kick's request."""
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8), mpc=mpc,
                          tracking=TrackingSettings(replan_max_iter=cap))
    tracker.start(reference)
    box, pusher = kicked(reference)
    return tracker, tracker.cycle(0.0, box, pusher, defer_replan=True).replan


def test_a_replan_stops_at_its_iteration_cap_and_goes_on_to_c2(scenario, reference):
    # decision 0049: a re-plan that has not converged in replan_max_iter iterations stops
    # there (in this process and in the worker's) and the next condition is tried
    uncapped, request = capped_request(scenario, reference, 0)
    assert uncapped.planner.settings.solver.ipopt_max_iter == \
        uncapped.settings.solver.ipopt_max_iter
    full = uncapped.solve_replan(request)
    needed = full.attempts[0].iterations
    assert full.outcome == 'C4' and needed >= 4, [a.summary() for a in full.attempts]
    cap = needed // 2
    tracker, request = capped_request(scenario, reference, cap, mpc=uncapped.mpc)
    assert tracker.planner.settings.solver.ipopt_max_iter == cap
    here = tracker.solve_replan(request)
    first = here.attempts[0]
    assert first.condition == 'C4' and 'Maximum_Iterations_Exceeded' in first.outcome, \
        first.summary()
    calls = 1 + tracker.settings.problem.wall_reselections
    assert cap <= first.iterations <= cap * calls
    # a failed C2 in the last contact goes on to its corrections (decision 0047)
    assert [attempt.condition for attempt in here.attempts][:2] == ['C4', 'C2']
    assert {attempt.condition for attempt in here.attempts[2:]} <= {'correction'}
    assert here.outcome in ('C2', 'correction', 'failed')
    worker = ReplanWorker(tracker.settings, tracker.tracking)
    try:
        there = worker.solve(request)
    finally:
        worker.close()
    assert [(a.condition, a.outcome, a.iterations) for a in there.attempts] == \
        [(a.condition, a.outcome, a.iterations) for a in here.attempts]
    with pytest.raises(InputError, match='replan_max_iter'):
        TrackingSettings(replan_max_iter=-1)


def test_the_cycle_that_solves_its_replan_gives_the_same_outcome(scenario, reference):
    box, pusher = kicked(reference)
    inline = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    inline.start(reference)
    solved = inline.cycle(0.0, box, pusher)
    assert solved.replan is None and solved.event is not None and solved.ok, solved.reason
    deferred = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8), mpc=inline.mpc)
    deferred.start(reference)
    event = deferred.finish_replan(deferred.solve_replan(
        deferred.cycle(0.0, box, pusher, defer_replan=True).replan))
    assert (event.kind, event.replan) == (solved.event.kind, solved.event.replan)
    np.testing.assert_allclose(deferred.reference.box_pose, inline.reference.box_pose,
                               atol=1e-6)


def test_a_failed_deferred_replan_of_a_kick_ends_the_push(scenario, reference):
    # the box thrown out of the workspace: no plan of the rest exists
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    box = reference.box_pose[4].copy()
    box[1] -= 0.25
    request = tracker.cycle(0.0, box, reference.pusher_xy[4], defer_replan=True).replan
    assert request is not None
    event = tracker.finish_replan(tracker.solve_replan(request))
    assert event.replan == 'failed' and tracker.reference is reference


def test_a_plan_handed_over_after_the_box_moved_on_is_stale_and_dropped(scenario,
                                                                       reference):
    # the executor tracked the reference while the re-plan was solved: the box went on
    # 1 cm meanwhile, so the plan from where it was asked for is dropped
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    box, pusher = kicked(reference)
    result = tracker.solve_replan(tracker.cycle(0.0, box, pusher, defer_replan=True).replan)
    assert result.plan is not None, result.outcome
    moved = box + np.array([0.01, 0.0, 0.0])
    event = tracker.finish_replan(result, moved)
    assert event.replan == 'stale' and tracker.reference is reference
    assert tracker.record.replans == 1
    # a box still where the re-plan started takes the plan
    still = tracker.finish_replan(result, box + np.array([0.002, 0.0, 0.0]))
    assert still.replan == result.outcome and tracker.reference is result.plan.trajectory


def test_a_replan_in_a_contact_prepared_ahead_builds_nothing(scenario, reference):
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    shapes = tracker.replan_shapes()
    assert [request.detail for request in shapes] == ['contact at 2']   # one contact
    assert tracker.progress == 0.0
    assert tracker.prepare_replan(shapes[0]) > 0
    # a kick in the contact: its re-plan (from another state) finds the shape built
    box, pusher = kicked(reference)
    result = tracker.solve_replan(tracker.cycle(0.0, box, pusher, defer_replan=True).replan)
    assert result.outcome == 'C4' and result.built == 0, (result.outcome, result.built)


def test_a_replan_solved_in_the_worker_process_is_the_one_solved_here(scenario, reference):
    # decision 0040: the node's re-plans are solved in a persistent process of their own
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    box, pusher = kicked(reference)
    request = tracker.cycle(0.0, box, pusher, defer_replan=True).replan
    here = tracker.solve_replan(request)
    worker = ReplanWorker(tracker.settings, tracker.tracking)
    try:
        assert worker.pid != os.getpid() and worker.is_alive()
        # the contact's shape is built there once: the re-plan then builds nothing
        assert worker.prepare(tracker.replan_shapes()[0]) > 0
        there = worker.solve(request)
        assert there.built == 0 and there.outcome == here.outcome, there.outcome
        np.testing.assert_allclose(there.plan.trajectory.box_pose,
                                   here.plan.trajectory.box_pose, atol=1e-6)
        # a request the worker cannot read is refused with a one-line error; it goes on
        with pytest.raises(SolveError, match='re-plan worker'):
            worker.solve(None)
        assert worker.solve(request).outcome == here.outcome
    finally:
        worker.close()
    assert not worker.is_alive()
    event = tracker.finish_replan(there)
    assert event.replan == here.outcome and tracker.reference is there.plan.trajectory


def pushed_outside(reference, cycles, gap=0.004):
    """Measurements of ``cycles`` cycles of the contact: the reference's box, its pusher
    ``gap`` m farther out of face 2 (-x): a pusher pushing a face outside the model's."""
    return [(reference.box_pose[k].copy(), reference.pusher_xy[k] - np.array([gap, 0.0]))
            for k in range(4, 4 + cycles)]


@pytest.mark.parametrize('learn', [True, False])
def test_no_face_is_learned_while_a_stalls_replan_is_tracked_through(scenario, reference,
                                                                     learn):
    # decision 0040: the loop tracking the reference during a stall's re-plan (events not
    # acted on) learns no face offset, which the re-plan's plan would not know of
    tracker = PushTracker(scenario, mpc_settings=MpcSettings(intervals=8))
    tracker.start(reference)
    events = []
    for i, (box, pusher) in enumerate(pushed_outside(reference, 4)):
        cycle = tracker.cycle(0.2 * i, box, pusher, replan=False, defer_replan=True,
                              learn_faces=learn)
        events += [cycle.event.kind] if cycle.event is not None else []
    if learn:
        assert events == ['face_outside'], events
        assert tracker.face_offsets[2] == pytest.approx(0.0049, abs=0.001)
    else:
        assert events == [] and not np.any(tracker.face_offsets)
