"""The closed loop's rates in the planner's status (decision 0049): ``loop_rate_hz``
counts every period the loop ran, a re-plan's holds included, over the push's time;
``tracking_rate_hz`` counts the periods that tracked over the time the arm did not hold,
so a long re-plan does not hide what the loop ran at when it ran."""

import pytest

from shared_autonomy_planner.nodes.planner_node import _LoopFigures


def test_a_hold_counts_in_the_loop_rate_and_is_left_out_of_the_tracking_rate():
    figures = _LoopFigures(100.0)
    # 4 s of tracking at 20 Hz, then a 2 s hold in which only 10 periods ran (the
    # re-plan's solve took the machine), then 4 s more of tracking at 20 Hz
    figures.cycles, figures.horizons = 80, 80
    figures.hold(104.0)
    figures.cycles += 10
    figures.hold_cycles += 10
    during = figures.rates(105.0)   # the hold under way counts as held
    assert during['tracking_rate_hz'] == pytest.approx(80 / 4.0)
    figures.release(106.0)
    figures.cycles += 80
    figures.horizons += 80
    rates = figures.rates(110.0)
    assert rates['loop_rate_hz'] == pytest.approx(170 / 10.0)
    assert rates['horizon_rate_hz'] == pytest.approx(160 / 10.0)
    assert rates['tracking_rate_hz'] == pytest.approx(160 / 8.0)
    # releasing without a hold under way changes nothing
    figures.release(110.0)
    assert figures.rates(110.0) == rates


def test_without_holds_the_tracking_rate_is_the_loop_rate():
    figures = _LoopFigures(0.0)
    figures.cycles = 57
    rates = figures.rates(3.0)
    assert rates['tracking_rate_hz'] == pytest.approx(rates['loop_rate_hz']) == 19.0
