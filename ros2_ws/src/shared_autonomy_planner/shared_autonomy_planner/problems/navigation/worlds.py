"""Random worlds like the paper's Fig. 2a, kept only when OMPL's RRT* finds a path.

World ``i`` of a study with seed ``s`` is drawn from ``numpy.random.default_rng([s, i,
attempt])`` and RRT* runs with OMPL's seed set from the same numbers and stops after a
fixed number of iterations, so the same seed gives the same worlds in any process and
with any number of jobs (the wall-clock budget is only a safety stop).
"""

from dataclasses import dataclass

import numpy as np
from ompl import base as ompl_base
from ompl import geometric as ompl_geometric
from ompl import util as ompl_util

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.navigation.scenario import load_nav_scenario

START = (0.05, 0.05)   # m, the paper's start
GOAL = (0.95, 0.95)    # m, the paper's goal
LOWER = (0.0, 0.0)     # m, the unit square
UPPER = (1.0, 1.0)
MAX_ATTEMPTS = 100     # worlds drawn for one trial before giving up

ompl_util.setLogLevel(ompl_util.LogLevel.LOG_NONE)


@dataclass(frozen=True)
class World:
    """One trial's world: the scenario (no operator yet) and the RRT* path that proves it."""

    trial: int
    attempt: int             # worlds drawn before this one was kept (RRT* found none)
    scenario: object         # NavScenario
    rrt_path: np.ndarray     # (P, 2) m, start to goal, collision-free


def _obstacle(rng, settings):
    """One circle that keeps ``free_radius`` around start and goal."""
    while True:
        center = rng.uniform(LOWER, UPPER)
        radius = rng.uniform(settings.min_radius, settings.max_radius)
        gap = min(np.linalg.norm(center - START), np.linalg.norm(center - GOAL)) - radius
        if gap > settings.free_radius:
            return center, radius


def draw_world(rng, settings) -> dict:
    """A scenario mapping: obstacle count uniform in [min, max], centres uniform, radii
    uniform in [min_radius, max_radius] (documented in the README)."""
    count = int(rng.integers(settings.min_obstacles, settings.max_obstacles + 1))
    obstacles = [_obstacle(rng, settings) for _ in range(count)]
    return {
        'task': 'navigation', 'start': list(START), 'goal': list(GOAL),
        'bounds': {'lower': list(LOWER), 'upper': list(UPPER)},
        'obstacles': [{'center': center.tolist(), 'radius': float(radius)}
                      for center, radius in obstacles],
        'horizon': {'knots': settings.knots, 'duration': settings.duration},
    }


def rrt_star_path(scenario, settings, seed) -> np.ndarray | None:
    """RRT* path (P, 2) from start to goal clear of every circle, or None if none found."""
    ompl_util.RNG.setSeed(int(seed) % (2 ** 31 - 1) + 1)
    space = ompl_base.RealVectorStateSpace(2)
    bounds = ompl_base.RealVectorBounds(2)
    for axis in range(2):
        bounds.setLow(axis, float(scenario.lower[axis]))
        bounds.setHigh(axis, float(scenario.upper[axis]))
    space.setBounds(bounds)
    information = ompl_base.SpaceInformation(space)
    circles = [(float(c[0]), float(c[1]), float(r) ** 2)
               for c, r in zip(scenario.centers, scenario.radii, strict=True)]

    def is_free(state):
        x, y = state[0], state[1]
        return all((x - cx) ** 2 + (y - cy) ** 2 > r2 for cx, cy, r2 in circles)

    information.setStateValidityChecker(is_free)
    extent = float(np.max(scenario.upper - scenario.lower))
    information.setStateValidityCheckingResolution(settings.rrt_collision_resolution / extent)
    information.setup()
    start, goal = space.allocState(), space.allocState()
    for axis in range(2):
        start[axis] = float(scenario.start[axis])
        goal[axis] = float(scenario.goal[axis])
    problem = ompl_base.ProblemDefinition(information)
    problem.setStartAndGoalStates(start, goal, 1e-3)
    problem.setOptimizationObjective(ompl_base.PathLengthOptimizationObjective(information))
    planner = ompl_geometric.RRTstar(information)
    planner.setProblemDefinition(problem)
    planner.setup()
    iterations = settings.rrt_iterations
    done = ompl_base.PlannerTerminationCondition(lambda: planner.numIterations() >= iterations)
    timed = ompl_base.timedPlannerTerminationCondition(settings.rrt_time_budget_s)
    planner.solve(ompl_base.plannerOrTerminationCondition(done, timed))
    if not problem.hasExactSolution():
        return None
    path = problem.getSolutionPath()
    return np.array([[path.getState(i)[0], path.getState(i)[1]]
                     for i in range(path.getStateCount())])


def make_world(seed, trial, settings) -> World:
    """World ``trial`` of the study with ``seed``: the first draw RRT* can solve."""
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([seed, trial, attempt])
        scenario = load_nav_scenario(draw_world(rng, settings))
        path = rrt_star_path(scenario, settings, seed=(seed * 1_000_003 + trial) * 101 + attempt)
        if path is not None:
            return World(trial=trial, attempt=attempt, scenario=scenario, rrt_path=path)
    raise InputError(f'world settings: no world RRT* could solve in {MAX_ATTEMPTS} draws '
                     f'(trial {trial}); use fewer or smaller obstacles')
