"""The planner node's start-up warm-up plan (decision 0041), through real DDS.

After the start-up build the planner plans the scenario's operator demonstration once,
unpublished, and says 'ready' again with ``warm`` true; the first demonstration then
finds its problem built and its solvers called before (``first_solves_for_plan`` 0).
Without the warm-up the same first demonstration is the solvers' first call.
"""

from test_graph_planner import PlannerHarness, session_demonstration  # noqa: F401


def _plan_first_demonstration(harness, demonstration, warm_up):
    """Wait for the last 'ready' (the warm one with ``warm_up``), then plan
    ``demonstration``; the 'ready' statuses and the plan's final status."""
    assert harness.connected()
    harness.publish_urdf()
    assert harness.spin_until(lambda: any(v['stage'] == 'ready' and (v['warm_up'] or not warm_up)
                                          for v in harness.stages()), timeout_s=600.0)
    ready = [v for v in harness.stages() if v['stage'] == 'ready']
    harness.publish_demonstration(demonstration.to_joint_trajectory(), stamp_s=77.0)
    assert harness.spin_until(
        lambda: (harness.last_final_status() or {}).get('demonstration_stamp')
        == '77.000000000', timeout_s=600.0)
    assert harness.spin_until(lambda: harness.arm)
    return ready, harness.last_final_status()


def test_the_warm_up_plan_leaves_the_first_demonstration_no_first_solver_call(
        ros_context, session_demonstration):  # noqa: F811
    harness = PlannerHarness(ros_context)
    try:
        ready, status = _plan_first_demonstration(harness, session_demonstration, True)
    finally:
        harness.close()
    # 'ready' once built (not yet warm), then again once the warm-up plan has solved
    assert ready[0]['warm'] == 'false', ready[0]
    warm = next(v for v in ready if v['warm_up'])
    assert warm['warm'] == 'true', warm
    assert 'plan solved' in warm['warm_up'] and 'arm motion' in warm['warm_up'], warm
    assert status['stage'] == 'done' and status['success'] == 'true', status
    assert status['built_for_plan'] == '0', status
    assert status['first_solves_for_plan'] == '0', status
    # nothing of the warm-up reached the topics: one plan, one arm trajectory
    assert len(harness.plans) == 1 and len(harness.arm) == 1
    assert float(status['plan_cpu_s']) > 0.0 and float(status['arm_cpu_s']) > 0.0


def test_without_the_warm_up_the_first_demonstration_is_the_first_solver_call(
        ros_context, session_demonstration):  # noqa: F811
    harness = PlannerHarness(ros_context, warm_up=False)
    try:
        ready, status = _plan_first_demonstration(harness, session_demonstration, False)
    finally:
        harness.close()
    assert all(v['warm'] == 'false' and v['warm_up'] == '' for v in ready), ready
    assert status['stage'] == 'done', status
    assert status['built_for_plan'] == '0', status
    assert int(status['first_solves_for_plan']) >= 1, status
