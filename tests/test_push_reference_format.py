"""The stored plans of tests/data/push_reference.json round-trip: read into
``PushTrajectory`` and written back with stored_plan.py (the format's one copy, which
scripts/freeze_push_reference.py writes with), the file comes out unchanged."""

import json
from pathlib import Path

import numpy as np
from push_reference import frozen_plan, reference_scenario
from stored_plan import plan_arrays

from shared_autonomy_planner.trajectories import ContactMode, NO_FACE

FILE = Path(__file__).parent / 'data' / 'push_reference.json'


def test_the_stored_plans_write_back_to_the_same_file():
    scenario = reference_scenario()
    text = FILE.read_text()
    document = json.loads(text)
    cases = document['check_plan']
    assert [case['name'] for case in cases] == ['c4', 'box_jumps', 'pusher_in_wall',
                                                'pusher_resting']
    for case in cases:
        case['plan'] = plan_arrays(frozen_plan(case, scenario))
    # the writer's serialisation (freeze_push_reference.main)
    assert json.dumps(document, separators=(',', ':')) + '\n' == text


def test_a_stored_plan_is_read_on_the_horizon_with_sticking_contacts():
    scenario = reference_scenario()
    case = json.loads(FILE.read_text())['check_plan'][0]
    plan = frozen_plan(case, scenario)
    intervals = len(case['plan']['face'])
    assert intervals == scenario.horizon.intervals
    assert np.array_equal(plan.times, np.linspace(0.0, scenario.horizon.duration,
                                                  intervals + 1))
    faces = np.array(case['plan']['face'])
    assert np.any(faces != NO_FACE) and np.any(faces == NO_FACE)
    assert np.array_equal(plan.mode[:-1] == ContactMode.STICK, faces != NO_FACE)
    assert plan.face[-1] == NO_FACE and plan.mode[-1] == ContactMode.NONE
    assert np.array_equal(plan.forces[-1], [0.0, 0.0])
