"""Where the heuristic model's virtual scene starts: the measured box, until the human starts.

After start-up and after each reset the virtual box follows every measured box pose (the
pusher placed at the scenario's start, moved out of the box when the box would overlap
it), so a reset of the model and a reset of the world may come in either order: the
virtual box ends where the real one was last measured. The first input that is not idle
starts the demonstration and freezes the start; measurements that come in while the
human demonstrates (the box pushed by the arm afterwards) no longer move it, until the
next reset.
"""

from dataclasses import replace
import math

import numpy as np

from shared_autonomy_planner.problems.pushing.physics import project_out_of_box, PushParams
from shared_autonomy_planner.problems.pushing.scenario import PushScenario


def scenario_with_box_at(scenario, box_pose) -> PushScenario:
    """The scenario with its box starting at ``box_pose`` (x, y, yaw; None: the scenario's
    own); a pusher start the moved box would overlap is moved out of the box."""
    if box_pose is None:
        return scenario
    params = PushParams.from_scenario(scenario)
    pusher = project_out_of_box(np.array(box_pose, dtype=float),
                                np.array(scenario.pusher.start, dtype=float), params)
    return replace(scenario, box=replace(scenario.box, start=tuple(map(float, box_pose))),
                   pusher=replace(scenario.pusher, start=tuple(map(float, pusher))))


class SceneStart:
    """The start of the virtual scene: follows the measured box while waiting for input.

    ``following`` is True after start-up and after :meth:`reset`, False from
    :meth:`freeze` (the demonstration started) to the next reset.
    """

    def __init__(self, scenario):
        self.scenario = scenario           # the scenario as loaded
        self.measured_box = None           # last measured box pose (x, y, yaw), or None
        self.following = True
        self.start_scenario = scenario     # the scenario the virtual scene starts from

    def measured(self, box_pose) -> bool:
        """Take a measured box pose (x, y, yaw); True when the start moved with it.

        Raises ValueError on a pose that is not three finite numbers.
        """
        pose = tuple(float(value) for value in box_pose)
        if len(pose) != 3 or not all(math.isfinite(value) for value in pose):
            raise ValueError(f'a box pose is three finite numbers, got {box_pose!r}')
        self.measured_box = pose
        if not self.following or self.start_scenario.box.start == pose:
            return False
        self.start_scenario = scenario_with_box_at(self.scenario, pose)
        return True

    def reset(self) -> None:
        """Start again from the last measured box (the scenario's start when none came);
        follow the measurements until the next :meth:`freeze`."""
        self.following = True
        self.start_scenario = scenario_with_box_at(self.scenario, self.measured_box)

    def freeze(self) -> None:
        """The demonstration started: the start stays where it is until the next reset."""
        self.following = False
