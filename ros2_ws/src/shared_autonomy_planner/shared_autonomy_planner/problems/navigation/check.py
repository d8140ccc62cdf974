"""Independent check of a navigation plan against every constraint of the scenario.

Written in NumPy from the scenario alone (not from the NLP): dynamics, start, goal,
bounds, clearance of every obstacle at every knot and along every segment between knots,
and finite numbers throughout. A plan that cuts a corner between knots fails.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NavCheck:
    """What the verifier found; ``passed`` is every field within its tolerance."""

    passed: bool
    reason: str | None                 # first violated constraint, in words, or None
    finite: bool
    max_dynamics_error: float          # m
    start_error: float                 # m
    goal_error: float                  # m
    max_bounds_violation: float        # m (0 when inside)
    min_knot_clearance: float          # m, signed distance to the nearest circle (inf: none)
    min_segment_clearance: float       # m, the same along the segments between knots
    worst_obstacle: int | None         # index of the obstacle with the least clearance

    def to_dict(self) -> dict:
        """The report as a JSON-ready mapping (non-finite numbers as None)."""
        return {key: (value if not isinstance(value, float) or np.isfinite(value) else None)
                for key, value in vars(self).items()}


def segment_clearance(points, centers, radii) -> np.ndarray:
    """(K-1, M) signed distance from each segment p_k p_{k+1} to each circle."""
    starts, ends = points[:-1, None, :], points[1:, None, :]
    direction = ends - starts
    length_sq = np.sum(direction ** 2, axis=2)
    along = np.sum((centers[None] - starts) * direction, axis=2)
    fraction = np.clip(np.divide(along, length_sq, out=np.zeros_like(along),
                                 where=length_sq > 0), 0.0, 1.0)
    closest = starts + fraction[..., None] * direction
    return np.linalg.norm(closest - centers[None], axis=2) - radii[None]


def check_plan(scenario, states, controls, dt, settings) -> 'NavCheck':
    """``NavCheck`` of states (K, 2) and controls (K-1, 2) against ``scenario``."""
    states = np.asarray(states, dtype=float)
    controls = np.asarray(controls, dtype=float)
    knots = scenario.knots
    if states.shape != (knots, 2) or controls.shape != (knots - 1, 2):
        return _failed(f'shape: states {states.shape}, controls {controls.shape}, '
                       f'expected ({knots}, 2) and ({knots - 1}, 2)')
    finite = bool(np.all(np.isfinite(states)) and np.all(np.isfinite(controls)))
    if not finite:
        return _failed('non-finite values in the plan')
    dynamics = np.linalg.norm(states[1:] - states[:-1] - dt * controls, axis=1)
    start_error = float(np.linalg.norm(states[0] - scenario.start))
    goal_error = float(np.linalg.norm(states[-1] - scenario.goal))
    bounds = float(max(np.max(scenario.lower - states, initial=0.0),
                       np.max(states - scenario.upper, initial=0.0)))
    if scenario.obstacle_count:
        knot_clear = (np.linalg.norm(states[:, None, :] - scenario.centers[None], axis=2)
                      - scenario.radii[None])
        segment_clear = segment_clearance(states, scenario.centers, scenario.radii)
        min_knot = float(knot_clear.min())
        min_segment = float(segment_clear.min())
        worst = int(np.argmin(segment_clear.min(axis=0)))
    else:
        min_knot = min_segment = float('inf')
        worst = None
    checks = [
        (float(dynamics.max(initial=0.0)) <= settings.dynamics_tol,
         f'dynamics violated by {dynamics.max(initial=0.0):.3g} m'),
        (start_error <= settings.endpoint_tol, f'start missed by {start_error:.3g} m'),
        (goal_error <= settings.endpoint_tol, f'goal missed by {goal_error:.3g} m'),
        (bounds <= settings.bounds_tol, f'bounds violated by {bounds:.3g} m'),
        (min_knot >= -settings.clearance_tol,
         f'a knot is {-min_knot:.3g} m inside obstacles[{worst}]'),
        (min_segment >= -settings.clearance_tol,
         f'a segment cuts {-min_segment:.3g} m into obstacles[{worst}]'),
    ]
    reason = next((message for ok, message in checks if not ok), None)
    return NavCheck(
        passed=reason is None, reason=reason, finite=finite,
        max_dynamics_error=float(dynamics.max(initial=0.0)), start_error=start_error,
        goal_error=goal_error, max_bounds_violation=bounds, min_knot_clearance=min_knot,
        min_segment_clearance=min_segment, worst_obstacle=worst)


def _failed(reason):
    nan = float('nan')
    return NavCheck(passed=False, reason=reason, finite=False, max_dynamics_error=nan,
                    start_error=nan, goal_error=nan, max_bounds_violation=nan,
                    min_knot_clearance=nan, min_segment_clearance=nan, worst_obstacle=None)
