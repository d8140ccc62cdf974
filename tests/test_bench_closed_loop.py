"""bench/closed_loop.py's session -> scenario lookup and the grid worlds it skips."""

from pathlib import Path

import pytest
from script_module import script_module

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def bench():
    """bench/closed_loop.py as a module (it imports bench/machine.py by its own path)."""
    return script_module('bench/closed_loop.py', 'closed_loop_bench')


def test_a_keyboard_session_resolves_to_its_own_scenario(bench):
    assert bench.scenario_of('human_wall_a') == REPO / 'config/scenarios/around_wall.yaml'
    assert bench.scenario_of('human_longbox_b') == \
        REPO / 'config/scenarios/long_box_slippery.yaml'
    assert bench.scenario_of('fig4_b') == REPO / 'config/scenarios/fig4_channel.yaml'


def test_an_unknown_session_is_a_one_line_error(bench, capsys):
    with pytest.raises(InputError, match="unknown session 'human_nope'"):
        bench.scenario_of('human_nope')
    assert bench.main(['--sessions', 'fig4_a', 'human_nope']) == 2
    error = capsys.readouterr().err
    assert error.startswith("closed_loop: unknown session 'human_nope'; known: fig4_a")
    assert error.count('\n') == 1


def test_the_grown_long_box_swallows_the_pusher_start_and_is_skipped(bench):
    longbox = bench.unfit_worlds(load_push_scenario(
        REPO / 'config/scenarios/long_box_slippery.yaml'))
    assert list(longbox) == ['size_x1.1']
    assert 'pusher start is 4.0 mm inside the box' in longbox['size_x1.1']
    for name in ('fig4_channel', 'around_wall', 'wide_channel'):
        assert bench.unfit_worlds(load_push_scenario(
            REPO / 'config/scenarios' / f'{name}.yaml')) == {}
