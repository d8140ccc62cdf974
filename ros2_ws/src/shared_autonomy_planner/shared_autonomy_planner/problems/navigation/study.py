"""One trial of the navigation study, and the summary of many (the numbers of Fig. 3)."""

import numpy as np

from shared_autonomy_planner.conditions import condition_from_name
from shared_autonomy_planner.problems.navigation.scenario import scenario_to_mapping
from shared_autonomy_planner.problems.navigation.synthetic_operator import synthetic_clicks
from shared_autonomy_planner.problems.navigation.worlds import make_world

CONDITIONS = ('C1', 'C2', 'C3')


def operator_rng(seed, trial) -> np.random.Generator:
    """The synthetic operator's generator for one trial (independent of the world's)."""
    return np.random.default_rng([seed, trial, 7919])


def run_trial(planner, seed, trial, conditions, solver=None) -> tuple[list[dict], dict]:
    """Rows (one per condition) and the world record of trial ``trial`` of study ``seed``."""
    config = planner.settings
    world = make_world(seed, trial, config.world)
    clicks = synthetic_clicks(world.rrt_path, world.scenario.lower, world.scenario.upper,
                              config.operator, operator_rng(seed, trial))
    scenario = world.scenario.with_waypoints(clicks)
    rows = []
    for name in conditions:
        plan = planner.plan(scenario, condition_from_name(name), solver)
        rows.append({
            'trial': trial, 'seed': seed, 'condition': plan.condition,
            'solver': plan.stats.solver, 'obstacles': scenario.obstacle_count,
            'success': plan.success, 'converged': plan.stats.converged,
            'verified': plan.check.passed, 'failure_reason': plan.failure_reason,
            'solver_status': plan.stats.status, 'iterations': plan.stats.iterations,
            'solve_time_s': plan.stats.solve_time_s, 'cost': plan.stats.cost,
            'effort': plan.effort, 'obstacles_in_nlp': plan.obstacles_in_nlp,
            'corridor_refined': plan.corridor_refined, 'retried_cold': plan.retried_cold,
            'min_segment_clearance': _finite_or_none(plan.check.min_segment_clearance),
        })
    record = {'trial': trial, 'seed': seed, 'attempt': world.attempt,
              'scenario': scenario_to_mapping(scenario), 'rrt_path': world.rrt_path.tolist()}
    return rows, record


def _finite_or_none(value):
    return float(value) if value is not None and np.isfinite(value) else None


def fit_line(obstacles, iterations) -> dict[str, float]:
    """Least-squares line iterations = m * obstacles + c, and rho, the sum of squared
    residuals; NaNs when fewer than two distinct obstacle counts."""
    x = np.asarray(obstacles, float)
    y = np.asarray(iterations, float)
    if x.size < 2 or np.unique(x).size < 2:
        return {'m': float('nan'), 'c': float('nan'), 'rho': float('nan')}
    design = np.column_stack([x, np.ones_like(x)])
    (m, c), *_ = np.linalg.lstsq(design, y, rcond=None)
    residual = y - (m * x + c)
    return {'m': float(m), 'c': float(c), 'rho': float(residual @ residual)}


def summarise(rows) -> dict:
    """Per condition: success rate, medians, and the line fit over the successful trials."""
    summary = {}
    for name in dict.fromkeys(row['condition'] for row in rows):
        mine = [row for row in rows if row['condition'] == name]
        good = [row for row in mine if row['success']]
        times = [row['solve_time_s'] for row in mine]
        summary[name] = {
            'trials': len(mine),
            'successes': len(good),
            'success_rate': len(good) / len(mine),
            'converged_rate': sum(row['converged'] for row in mine) / len(mine),
            'median_iterations': float(np.median([row['iterations'] for row in mine])),
            'median_solve_time_s': float(np.median(times)),
            'fit': fit_line([row['obstacles'] for row in good],
                            [row['iterations'] for row in good]),
        }
    return summary

