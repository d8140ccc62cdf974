"""Plan one navigation scenario under a condition: seed, corridor, solve, verify."""

from dataclasses import dataclass, replace
import math

import numpy as np

from shared_autonomy_planner.conditions import Modes, Seed
from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.heuristics.clicks import heuristic_from_clicks
from shared_autonomy_planner.problems.navigation.check import check_plan, segment_clearance
from shared_autonomy_planner.problems.navigation.nlp import NlpCache, NlpShape
from shared_autonomy_planner.problems.navigation.seed import cleared_seed
from shared_autonomy_planner.problems.navigation.settings import NavigationSettings, SOLVERS


@dataclass(frozen=True)
class NavPlan:
    """The outcome of one solve; ``success`` is converged AND verified (see config)."""

    success: bool
    failure_reason: str | None
    condition: str
    stats: object                  # solvers.stats.SolverStats (both solves summed if refined)
    dt: float                      # s
    states: np.ndarray             # (K, 2) m
    controls: np.ndarray           # (K-1, 2) m/s
    effort: float                  # sum ||u_k||^2 dt, m^2/s, without the regulariser
    check: object                  # verify.NavCheck against every obstacle
    seed_states: np.ndarray        # (K, 2) the solver's initial guess
    heuristic: object              # heuristics.clicks.ClickHeuristic or None
    obstacles_in_nlp: int          # obstacles the (final) NLP held
    corridor_refined: bool         # the corridor left out an obstacle that mattered
    retried_cold: bool             # a stalled warm solve was run again with the cold barrier


def straight_line(start, goal, knots, dt) -> tuple[np.ndarray, np.ndarray]:
    """States and controls of the constant-velocity line from start to goal."""
    states = np.linspace(np.asarray(start, float), np.asarray(goal, float), knots)
    return states, np.diff(states, axis=0) / dt


def corridor_obstacles(scenario, path, width) -> np.ndarray:
    """Indices of the obstacles within ``width`` of the polyline ``path`` (K, 2)."""
    if scenario.obstacle_count == 0:
        return np.zeros(0, dtype=int)
    clearance = segment_clearance(path, scenario.centers, scenario.radii).min(axis=0)
    return np.flatnonzero(clearance < width)


def _checked_condition(condition, scenario):
    if condition.modes != Modes.FREE:
        raise InputError(f'navigation has no contact modes: condition {condition.name} asks '
                         f'for modes={condition.modes.value}; use C1, C2 or C3')
    needs_human = condition.seed == Seed.HUMAN or condition.regularise
    if needs_human and scenario.waypoints is None:
        raise InputError(f'condition {condition.name} needs the operator input: add '
                         f'operator.waypoints to the scenario')
    return needs_human


def _summed(first, second):
    return replace(second, iterations=first.iterations + second.iterations,
                   solve_time_s=first.solve_time_s + second.solve_time_s)


class NavigationPlanner:
    """Plans scenarios with one configuration, keeping the built NLP shapes between calls."""

    def __init__(self, settings: NavigationSettings | None = None) -> None:
        self.settings = settings or NavigationSettings()
        self._cache = NlpCache(self.settings.solver)

    @property
    def shapes_built(self) -> int:
        """How many problem shapes this planner holds."""
        return len(self._cache)

    def _shape(self, scenario, count, regularise, solver):
        step = self.settings.problem.obstacle_slot_step
        return NlpShape(knots=scenario.knots, slots=int(math.ceil(count / step) * step),
                        regularise=regularise, cost_form=self.settings.problem.cost_form,
                        obstacle_form=self.settings.problem.obstacle_form, solver=solver)

    def _solve(self, scenario, indices, regularise, solver, seed, heuristic, warm):
        nlp = self._cache.get(self._shape(scenario, len(indices), regularise, solver))
        problem = self.settings.problem
        return nlp.solve(
            start=scenario.start, goal=scenario.goal, dt=scenario.dt,
            centers=scenario.centers[indices],
            radii=scenario.radii[indices] + problem.clearance_margin,
            lower=scenario.lower, upper=scenario.upper, seed_states=seed[0],
            seed_controls=seed[1], reference=heuristic,
            weights=(problem.state_weight, problem.control_weight), warm=warm)

    def _solve_retrying(self, scenario, indices, regularise, solver, seed, reference, warm):
        """Solution, summed stats and whether a stalled warm solve was run again cold."""
        solution = self._solve(scenario, indices, regularise, solver, seed, reference, warm)
        if not warm or solution.stats.converged or not self.settings.solver.retry_cold:
            return solution, solution.stats, False
        # The small barrier can stall in a narrow gap; the default one gets through.
        cold = self._solve(scenario, indices, regularise, solver, seed, reference, warm=False)
        return cold, _summed(solution.stats, cold.stats), True

    def plan(self, scenario, condition, solver: str | None = None) -> NavPlan:
        """``NavPlan`` of ``scenario`` under ``condition`` (C1..C3 or a free-mode mix)."""
        solver = solver or self.settings.solver.default_solver
        if solver not in SOLVERS:
            raise InputError(f'navigation solver must be one of {", ".join(SOLVERS)}, '
                             f'got {solver!r}')
        needs_human = _checked_condition(condition, scenario)
        heuristic = None
        if needs_human:
            heuristic = heuristic_from_clicks(scenario.start, scenario.waypoints, scenario.goal,
                                              scenario.knots, scenario.dt)
        if condition.seed == Seed.HUMAN:
            seed = (heuristic.states, heuristic.controls)
        else:
            seed = straight_line(scenario.start, scenario.goal, scenario.knots, scenario.dt)
        all_obstacles = np.arange(scenario.obstacle_count)
        indices = all_obstacles
        if needs_human and self.settings.corridor.enabled:
            indices = corridor_obstacles(scenario, heuristic.states, self.settings.corridor.width)
        reference = heuristic if condition.regularise else None
        settings = self.settings.solver
        if condition.seed == Seed.HUMAN and settings.clear_seed and len(indices):
            states = cleared_seed(seed[0], scenario.centers[indices],
                                  scenario.radii[indices] + self.settings.problem.clearance_margin,
                                  settings.clear_seed_margin, settings.clear_seed_passes)
            seed = (states, np.diff(states, axis=0) / scenario.dt)

        warm = condition.seed == Seed.HUMAN
        solution, stats, retried = self._solve_retrying(scenario, indices, condition.regularise,
                                                        solver, seed, reference, warm)
        check = check_plan(scenario, solution.states, solution.controls, scenario.dt,
                            self.settings.check)
        refined = False
        if not check.passed and len(indices) < scenario.obstacle_count \
                and check.worst_obstacle not in set(indices.tolist()):
            # The corridor left out an obstacle the plan now hits: solve again with all.
            solution, retry_stats, retried_again = self._solve_retrying(
                scenario, all_obstacles, condition.regularise, solver, seed, reference, warm)
            refined, indices = True, all_obstacles
            stats, retried = _summed(stats, retry_stats), retried or retried_again
            check = check_plan(scenario, solution.states, solution.controls, scenario.dt,
                                self.settings.check)
        return self._result(condition, solution, stats, check, scenario, seed, heuristic,
                            len(indices), refined, retried)

    def _result(self, condition, solution, stats, check, scenario, seed, heuristic,
                obstacles_in_nlp, refined, retried):
        if self.settings.solver.success_criterion == 'converged':
            success = stats.converged
        else:
            success = stats.converged and check.passed
        if not stats.converged:
            reason = f'solver did not converge: {stats.status}'
        elif not check.passed:
            reason = f'verifier: {check.reason}'
        else:
            reason = None
        effort = float(np.sum(solution.controls ** 2) * scenario.dt)
        return NavPlan(
            success=bool(success), failure_reason=reason, condition=condition.name,
            stats=stats, dt=scenario.dt, states=solution.states, controls=solution.controls,
            effort=effort, check=check, seed_states=seed[0], heuristic=heuristic,
            obstacles_in_nlp=int(obstacles_in_nlp), corridor_refined=refined,
            retried_cold=retried)
