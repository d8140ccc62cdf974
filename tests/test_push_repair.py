"""The C4 repair ladder (problems/pushing/repair.py): its changes to z_H, what it says
about bad demonstrations, and real solves on shipped imperfect sessions."""

from dataclasses import replace
import json

import numpy as np
import pytest
from ros_helpers import REPO_ROOT

from shared_autonomy_planner.cli.plan import main as sa_plan
from shared_autonomy_planner.problems.pushing.cli import load_operator_demonstration
from shared_autonomy_planner.problems.pushing.repair import (
    _cleaned,
    _free_moves,
    contacts_of,
    demonstration_problems,
    pattern_of,
    plan_with_repair,
    RepairSettings,
)
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.trajectories import ContactMode

SCENES = REPO_ROOT / 'config' / 'scenarios'
SESSIONS = REPO_ROOT / 'data' / 'sessions'


def fig4():
    return load_push_scenario(SCENES / 'fig4_channel.yaml')


def test_patterns_and_contacts_convert_both_ways():
    free, stick = (-1, ContactMode.NONE), (1, ContactMode.STICK)
    slide = (2, ContactMode.SLIDE_POS)
    pattern = (free, stick, stick, free, slide, slide, free)
    assert contacts_of(pattern) == [(1, 3, 1), (4, 6, 2)]
    # The ladder plans with free_slip: the faces are kept, every contact labelled stick.
    rebuilt = pattern_of(contacts_of(pattern), len(pattern))
    assert rebuilt == (free, stick, stick, free, (2, ContactMode.STICK),
                       (2, ContactMode.STICK), free)
    assert pattern_of(contacts_of(pattern), len(pattern), modes=pattern) == pattern
    # Contacts on two faces that touch get a free interval between them.
    assert pattern_of([(0, 3, 1), (3, 5, 2)], 6)[3] == free


def test_cleaning_closes_slips_and_drops_brushes():
    runs = [(2, 4, 1), (5, 20, 1), (22, 30, 1), (35, 37, 3), (40, 55, 2)]
    cleaned, notes = _cleaned(runs, short=3)
    assert cleaned == [(2, 30, 1), (40, 55, 2)]
    assert any('gap of 1 knots' in note for note in notes)
    assert any('contact of 2 knots on face -y at knot 35 dropped' in note for note in notes)


def test_free_moves_between_faces_get_the_knots_to_go_round_the_box():
    scenario = fig4()
    widened, notes = _free_moves([(3, 30, 1), (31, 58, 2)], scenario, RepairSettings())
    (_, end, _), (start, _, _) = widened
    dt = scenario.horizon.duration / scenario.horizon.intervals
    distance = (start - end) * dt * scenario.pusher.max_speed
    assert distance >= sum(scenario.box.half_size) + scenario.pusher.radius
    assert notes and 'widened from 1' in notes[0]


def test_bad_demonstrations_are_named():
    scenario = fig4()
    demonstration = load_operator_demonstration(scenario, SESSIONS / 'fig4_a')
    intervals = scenario.horizon.intervals
    untouched = replace(demonstration, face=-np.ones_like(demonstration.face),
                        mode=np.zeros_like(demonstration.mode))
    free = (-1, ContactMode.NONE)
    assert 'never touches the box' in demonstration_problems(
        scenario, untouched, (free,) * intervals)[0]
    all_contact = ((1, ContactMode.STICK),) * intervals
    assert 'in contact all the time' in demonstration_problems(
        scenario, demonstration, all_contact)[0]
    in_wall = demonstration.box_pose.copy()
    in_wall[-1] = (0.48, 0.05, 0.0)   # on the wall of the upper L
    problems = demonstration_problems(scenario, replace(demonstration, box_pose=in_wall),
                                      (free,) * 3 + ((1, ContactMode.STICK),) * (intervals - 3))
    assert any('inside a wall' in problem for problem in problems)
    assert any('from the goal' in problem for problem in problems)


def test_a_demonstration_that_never_touches_the_box_goes_to_c2_and_says_so():
    scenario = fig4()
    demonstration = load_operator_demonstration(scenario, SESSIONS / 'fig4_a')
    untouched = replace(demonstration, face=-np.ones_like(demonstration.face),
                        mode=np.zeros_like(demonstration.mode))
    result = plan_with_repair(scenario, untouched)
    assert [attempt.step for attempt in result.attempts] == ['C2 from the demonstration']
    assert 'never touches the box' in result.summary()
    assert result.to_dict()['problems'][0] == 'the demonstration never touches the box'


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_the_ladder_repairs_a_keyboard_session_that_pure_c4_cannot_plan(capsys):
    """human_fig4_a (a brush, early contacts, a slip; recorded through key_joy): with its
    samples time-scaled by one factor (``seed_speed_retime`` false, the seed before the
    speed retime) the paper's C4 is infeasible on it and the ladder gives a checked plan
    and says how; with the default retimed seed sa-plan's C4 plans it as demonstrated."""
    from shared_autonomy_planner.problems.pushing.planner import PushPlanner
    from shared_autonomy_planner.problems.pushing.settings import PushSettings

    scenario = fig4()
    demonstration = load_operator_demonstration(scenario, SESSIONS / 'human_fig4_a')
    settings = PushSettings()
    uniform = replace(settings, problem=replace(settings.problem, seed_speed_retime=False))
    result = plan_with_repair(scenario, demonstration, planner=PushPlanner(uniform))
    first, last = result.attempts[0], result.attempts[-1]
    assert first.step == 'as demonstrated' and not first.success
    assert last.success and result.plan.success and result.plan.check.passed
    assert result.repaired_by not in (None, 'as demonstrated')
    assert result.total_iterations >= result.plan.stats.iterations
    assert result.repaired_by in result.summary()
    code = sa_plan([str(SCENES / 'fig4_channel.yaml'), '--condition', 'C4', '--session',
                    str(SESSIONS / 'human_fig4_a'), '--json'])
    retimed = json.loads(capsys.readouterr().out)
    assert code == 0 and retimed['success'] and retimed['check']['passed']
    assert retimed['repair'] is None


@pytest.mark.parametrize('name', ['human_fig4_b', 'human_reorient_a', 'human_wall_a',
                                  'human_longbox_b'])
def test_shipped_keyboard_sessions_replay_to_what_their_notes_say(name):
    import yaml

    note = yaml.safe_load((SESSIONS / name / 'session.yaml').read_text())
    scenario = load_push_scenario(REPO_ROOT / note['scenario'])
    demonstration = load_operator_demonstration(scenario, SESSIONS / name)
    recorded = note['recorded']
    assert demonstration.duration == pytest.approx(recorded['duration_s'], abs=0.011)
    phases = demonstration.contact_phases()
    assert [int(face) for _, _, face in phases] == [
        phase['face'] for phase in recorded['contact_phases']]
    assert note['mistakes'], 'an imperfect session names its mistakes'


def test_the_ladder_tries_shrunk_contacts_before_stick_slide_free():
    from shared_autonomy_planner.problems.pushing.repair import _ladder
    from shared_autonomy_planner.problems.pushing.settings import PushSettings

    scenario = fig4()
    demonstration = load_operator_demonstration(scenario, SESSIONS / 'human_fig4_a')
    free, stick = (-1, ContactMode.NONE), (1, ContactMode.STICK)
    base = (free,) * 5 + (stick,) * 20 + (free,) * 35
    runs = contacts_of(base)

    def steps(repair):
        return [(step, changed.split(':')[0]) for step, changed, _ in _ladder(
            scenario, demonstration, base, runs, 60, repair, PushSettings())]

    shrunk = ('contacts shifted', 'contacts 2 knots shorter at each end')
    assert steps(RepairSettings())[:2] == [shrunk, ('stick/slide free',
                                                    'stick/slide left free in face +y knots 5-25')]
    assert steps(RepairSettings(shrink_first=False))[:2] == [
        ('stick/slide free', 'stick/slide left free in face +y knots 5-25'), shrunk]
    assert sorted(steps(RepairSettings())) == sorted(steps(RepairSettings(shrink_first=False)))
