"""``sa-plan`` for task 'navigation': ``plan(document, options) -> dict`` (DESIGN.md 4)."""

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.problems.navigation.planner import NavigationPlanner
from shared_autonomy_planner.problems.navigation.scenario import load_nav_scenario
from shared_autonomy_planner.problems.navigation.settings import NavigationSettings, paper_settings
from shared_autonomy_planner.problems.navigation.worlds import rrt_star_path


def plan_to_dict(scenario, plan) -> dict:
    """The JSON object of one navigation plan: the documented keys and task extras."""
    stats = plan.stats
    return {
        'task': 'navigation',
        'condition': plan.condition,
        'solver': stats.solver,
        'success': plan.success,
        'solver_status': stats.status,
        'iterations': stats.iterations,
        'solve_time_s': stats.solve_time_s,
        'cost': stats.cost,
        'dt': plan.dt,
        'states': plan.states.tolist(),
        'controls': plan.controls.tolist(),
        'failure_reason': plan.failure_reason,
        'converged': stats.converged,
        'effort': plan.effort,
        'knots': scenario.knots,
        'obstacles': scenario.obstacle_count,
        'obstacles_in_nlp': plan.obstacles_in_nlp,
        'corridor_refined': plan.corridor_refined,
        'retried_cold': plan.retried_cold,
        'heuristic_states': None if plan.heuristic is None else plan.heuristic.states.tolist(),
        'check': plan.check.to_dict(),
    }


def plan(document, options) -> dict:
    """Solve the navigation scenario ``document`` as ``options`` (cli.plan.PlanOptions) say."""
    if options.session is not None:
        raise InputError('--session is for pushing; navigation reads operator.waypoints')
    if options.solver not in (None, 'ipopt', 'fatrop'):
        raise InputError(f'navigation solves with ipopt or fatrop, not {options.solver}')
    scenario = load_nav_scenario(document)
    config = paper_settings() if options.paper_settings else NavigationSettings()
    result = NavigationPlanner(config).plan(scenario, options.condition, options.solver)
    if options.plot is not None:
        from shared_autonomy_planner.plots.nav import plot_plan
        rrt_path = rrt_star_path(scenario, config.world, seed=0)
        plot_plan(scenario, result, rrt_path, options.plot)
    return plan_to_dict(scenario, result)
