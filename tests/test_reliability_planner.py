"""Issue 14 item 4: the planner's worker survives whatever a solve raises."""
# ruff: noqa: F811 - the fixtures of test_graph_planner, used by name

from test_graph_planner import PlannerHarness, session_demonstration  # noqa: F401


def test_an_infinite_description_timeout_waits_and_later_demonstrations_are_answered(
        ros_context, session_demonstration):
    harness = PlannerHarness(ros_context, robot_description_timeout_s=float('inf'))
    demonstration = session_demonstration.to_joint_trajectory()
    try:
        assert harness.connected()
        harness.publish_demonstration(demonstration, stamp_s=1.0)
        # The plan is out; the worker now waits for /robot_description without a limit.
        assert harness.spin_until(lambda: harness.plans)
        harness.spin_until(lambda: False, 1.0)
        assert harness.last_final_status() is None
        harness.publish_urdf()
        assert harness.spin_until(lambda: harness.last_final_status() is not None)
        assert harness.last_final_status()['stage'] == 'done', harness.last_final_status()
        harness.publish_demonstration(demonstration, stamp_s=2.0)
        assert harness.spin_until(lambda: len([v for v in harness.stages()
                                               if v['stage'] == 'done']) >= 2)
        assert harness.spin_until(lambda: len(harness.arm) >= 2)
    finally:
        harness.close()
