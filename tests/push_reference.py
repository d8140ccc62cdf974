"""The frozen model behaviour of tests/data/push_reference.json (made by
scripts/freeze_push_reference.py): its boxes, its scenario and its stored plans."""

import json
from pathlib import Path

from stored_plan import stored_plan

from shared_autonomy_planner.problems.pushing.physics import PushParams
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario

REFERENCE = json.loads((Path(__file__).parent / 'data' / 'push_reference.json').read_text())
BOXES = [PushParams(half_size=tuple(box['half_size']), limit_radius=box['limit_radius'],
                    mu_p=box['mu_p'], pusher_radius=box['pusher_radius'])
         for box in REFERENCE['boxes']]


def reference_scenario():
    """The scenario the reference's plans were made and checked in."""
    return load_push_scenario(Path(__file__).parents[1] / REFERENCE['scenario'])


def frozen_plan(case, scenario):
    """The ``PushTrajectory`` of a stored ``check_plan`` case (stored_plan.py: the check
    reads no modes, sticking stands for every contact)."""
    return stored_plan(case['plan'], scenario.horizon.duration)
