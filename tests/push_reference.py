"""The frozen model behaviour of tests/data/push_reference.json (made by
scripts/freeze_push_reference.py): its boxes, its scenario and its stored plans."""

import json
from pathlib import Path

import numpy as np

from shared_autonomy_planner.problems.pushing.physics import PushParams
from shared_autonomy_planner.problems.pushing.scenario import load_push_scenario
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory

REFERENCE = json.loads((Path(__file__).parent / 'data' / 'push_reference.json').read_text())
BOXES = [PushParams(half_size=tuple(box['half_size']), limit_radius=box['limit_radius'],
                    mu_p=box['mu_p'], pusher_radius=box['pusher_radius'])
         for box in REFERENCE['boxes']]


def reference_scenario():
    """The scenario the reference's plans were made and checked in."""
    return load_push_scenario(Path(__file__).parents[1] / REFERENCE['scenario'])


def frozen_plan(case, scenario):
    """The ``PushTrajectory`` of a stored ``check_plan`` case (the check reads no modes:
    sticking stands for every contact)."""
    arrays = case['plan']
    face = np.array(arrays['face'])
    return PushTrajectory.from_intervals(
        times=np.linspace(0.0, scenario.horizon.duration, len(face) + 1),
        pusher_xy=arrays['pusher_xy'], box_pose=arrays['box_pose'],
        pusher_velocity=arrays['pusher_velocity'], face=face,
        mode=np.where(face == NO_FACE, ContactMode.NONE, ContactMode.STICK),
        forces=arrays['forces'])
