"""Settings of the navigation planner and of its study, as frozen dataclasses.

``config/navigation.yaml`` holds the defaults below (a test keeps the two equal) and
``config/navigation_paper.yaml`` the paper-like choices that ``--paper-settings`` selects.
"""

from dataclasses import dataclass, field, fields
from pathlib import Path

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.scenario_io import load_yaml_mapping
from shared_autonomy_planner.settings_io import one_of, settings_from_mapping

COST_FORMS = ('squared', 'norm')           # sum ||u||^2 dt, or the paper's sum ||u|| dt
OBSTACLE_FORMS = ('squared', 'distance')   # ||x-c||^2 >= r^2, or ||x-c|| >= r
SOLVERS = ('ipopt', 'fatrop')
SUCCESS_CRITERIA = ('verified', 'converged')   # converged AND verifier passed, or converged


@dataclass(frozen=True)
class ProblemSettings:
    """How the NLP is written."""

    cost_form: str = one_of('squared', COST_FORMS)
    obstacle_form: str = one_of('squared', OBSTACLE_FORMS)
    clearance_margin: float = 1e-4     # m added to every radius in the NLP (segments stay clear)
    state_weight: float = 100.0        # xi_x of the regulariser, 1/(m^2 s)
    control_weight: float = 0.01       # xi_u of the regulariser, s/m^2
    obstacle_slot_step: int = 4        # obstacle capacity of a built shape: multiples of this


@dataclass(frozen=True)
class SolverSettings:
    """Which solver and its options."""

    default_solver: str = one_of('fatrop', SOLVERS)
    ipopt_tol: float = 1e-8            # IPOPT's default
    ipopt_max_iter: int = 3000         # IPOPT's default
    ipopt_mu_strategy: str = one_of('monotone', ('monotone', 'adaptive'))
    fatrop_tol: float = 1e-6           # fatrop reports failure at an optimum with tighter ones
    fatrop_max_iter: int = 1000
    mu_init: float = 0.1               # initial barrier parameter from a straight-line seed
    bound_push: float = 0.01           # how far the seed is moved inside its bounds
    warm_mu_init: float = 1e-4         # the same from a human seed (near a solution)
    warm_bound_push: float = 1e-5
    retry_cold: bool = True            # a warm solve that does not converge is run again cold
    clear_seed: bool = True            # move the human seed's knots out of the circles first
    clear_seed_margin: float = 0.005   # m beyond a circle's edge a moved knot lands
    clear_seed_passes: int = 10        # at most this many sweeps over the circles
    success_criterion: str = one_of('verified', SUCCESS_CRITERIA)


@dataclass(frozen=True)
class CorridorSettings:
    """Obstacles far from the operator's path are left out of the NLP (human seeds only)."""

    enabled: bool = True
    width: float = 0.10                # m either side of the heuristic path x_H


@dataclass(frozen=True)
class CheckSettings:
    """Tolerances of the independent check."""

    dynamics_tol: float = 1e-6         # m, |x_{k+1} - x_k - dt u_k|
    endpoint_tol: float = 1e-6         # m, start and goal
    bounds_tol: float = 1e-6           # m
    clearance_tol: float = 1e-6        # m, knots and segments may touch a circle by this much


@dataclass(frozen=True)
class WorldSettings:
    """Random worlds like the paper's Fig. 2a."""

    min_obstacles: int = 0
    max_obstacles: int = 35
    min_radius: float = 0.02           # m, radii uniform in [min_radius, max_radius]
    max_radius: float = 0.07           # m
    free_radius: float = 0.05          # m of free space kept around start and goal
    knots: int = 50
    duration: float = 1.0              # s
    rrt_iterations: int = 1500         # RRT* iterations after which it stops (deterministic)
    rrt_time_budget_s: float = 30.0    # safety stop only: hitting it makes worlds depend on load
    rrt_collision_resolution: float = 0.002   # m between collision checks along a motion


@dataclass(frozen=True)
class OperatorSettings:
    """The synthetic operator: a few noisy clicks along an RRT* path."""

    waypoints: int = 3                 # clicks between start and goal
    noise_std: float = 0.02            # m, Gaussian noise on each click (a careful mouse user)


@dataclass(frozen=True)
class TimeLimitSettings:
    """Wall-clock limit of one solve per condition, s (0: none); a study stops a solve
    that overruns it (experiments.executors)."""

    c1: float = 60.0
    c2: float = 60.0
    c3: float = 60.0

    def for_condition(self, condition) -> float:
        """The limit of ``condition`` (conditions.Condition): C1's for a straight-line
        seed, C3's with the regulariser, C2's otherwise."""
        if condition.seed.value == 'straight':
            return self.c1
        return self.c3 if condition.regularise else self.c2


@dataclass(frozen=True)
class NavigationSettings:
    """Every setting of the navigation planner and its study, by section."""

    problem: ProblemSettings = field(default_factory=ProblemSettings)
    solver: SolverSettings = field(default_factory=SolverSettings)
    corridor: CorridorSettings = field(default_factory=CorridorSettings)
    check: CheckSettings = field(default_factory=CheckSettings)
    world: WorldSettings = field(default_factory=WorldSettings)
    operator: OperatorSettings = field(default_factory=OperatorSettings)
    time_limits: TimeLimitSettings = field(default_factory=TimeLimitSettings)



def navigation_settings_from_mapping(mapping, base=None,
                                     where='navigation settings') -> 'NavigationSettings':
    """``base`` (default ``NavigationSettings()``) with the sections of ``mapping`` applied."""
    config = settings_from_mapping(mapping, base or NavigationSettings(), where)
    world = config.world
    if world.min_radius > world.max_radius or world.min_obstacles > world.max_obstacles:
        raise InputError(f'{where}: world minimums must not exceed the maximums')
    if config.problem.obstacle_slot_step < 1:
        raise InputError(f'{where}: problem.obstacle_slot_step must be at least 1')
    return config


def load_navigation_settings(path, base=None) -> 'NavigationSettings':
    """A ``NavigationSettings`` from a YAML file of sections (problem, solver, ...)."""
    return navigation_settings_from_mapping(load_yaml_mapping(Path(path)), base, where=str(path))


def navigation_settings_to_mapping(config) -> dict:
    """The settings as a mapping of sections (the YAML form)."""
    return {f.name: dict(vars(getattr(config, f.name))) for f in fields(config)}


# The paper-like choices, also written as config/navigation_paper.yaml: the paper's solver
# (IPOPT) with none of our additions (no small barrier for human seeds, no corridor, no
# cold retry, the human seed as clicked), on worlds with larger circles. The sensitivity study in
# The README's navigation section shows the radii are what moves C1 into the paper's range while
# C2 and C3 stay near 98 %. The printed psi = ||u|| is not among them: IPOPT fails on it
# from either seed, which the paper's C2 and C3 rates rule out.
PAPER_OVERRIDES = {
    'solver': {'default_solver': 'ipopt', 'warm_mu_init': 0.1, 'warm_bound_push': 0.01,
               'ipopt_max_iter': 500, 'retry_cold': False, 'clear_seed': False},
    'corridor': {'enabled': False},
    'world': {'min_radius': 0.05, 'max_radius': 0.15},
}


def paper_settings() -> 'NavigationSettings':
    """The settings that reproduces the paper's choices as far as they are known."""
    return navigation_settings_from_mapping(PAPER_OVERRIDES)
