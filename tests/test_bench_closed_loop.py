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


def test_the_replan_figures_leave_face_shifts_out_and_name_the_longest(bench):
    # decision 0049: the re-plans' spread and the longest, with each condition tried
    def attempt(condition, iterations, wall, outcome='ok'):
        return {'condition': condition, 'outcome': outcome, 'iterations': iterations,
                'solve_s': 0.9 * wall, 'wall_s': wall, 'built': 0}

    rows = [{'session': 'fig4_a', 'condition': 'C4', 'physics': 'model', 'world': 'kicks',
             'events': ['tracking_error@5.3s:C2', 'face_outside@6.0s:face_shift',
                        'stalled@9.0s:C4'],
             'replan_time_s': [12.0, 0.0, 1.0], 'replan_cpu_s': [6.0, 0.0, 0.5],
             'replan_built': [2, 0, 0],
             'replan_attempts': [[attempt('C4', 1000, 10.0, 'Maximum_Iterations_Exceeded'),
                                  attempt('C2', 44, 2.0)], [], [attempt('C4', 20, 1.0)]]}]
    figures = bench.replan_figures(rows, longest=1)
    assert figures['replans'] == 2 and figures['with_builds'] == 1
    assert figures['solved_by'] == {'C2': 1, 'C4': 1}
    assert figures['wall_s']['max'] == 12.0 and figures['cpu_s']['p50'] == 3.25
    assert figures['iterations']['max'] == 1044
    (longest,) = figures['longest']
    assert longest['event'] == 'tracking_error@5.3s:C2' and longest['run'] == \
        'fig4_a C4 model kicks'
    assert [a['condition'] for a in longest['attempts']] == ['C4', 'C2']
