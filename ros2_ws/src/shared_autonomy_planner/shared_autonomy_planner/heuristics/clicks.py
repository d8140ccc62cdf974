"""Heuristic model H for clicks: the polyline start, waypoints, goal resampled by arc length.

The clicks need not be feasible (they may lie inside obstacles); H only maps them into the
decision-variable space: ``x_H`` at the knots and ``u_H`` its finite differences over dt.
"""

from dataclasses import dataclass

import numpy as np

from shared_autonomy_planner.errors import InputError


@dataclass(frozen=True)
class ClickHeuristic:
    """x_H, u_H of a navigation problem."""

    states: np.ndarray     # (K, 2) m, x_H at the knots
    controls: np.ndarray   # (K-1, 2) m/s, u_H = (x_H[k+1] - x_H[k]) / dt


def resample_polyline(points, knots) -> np.ndarray:
    """``knots`` points equally spaced by arc length along the polyline ``points`` (P, 2)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
        raise InputError(f'polyline: expected at least two points (P, 2), got {points.shape}')
    if knots < 2:
        raise InputError(f'polyline: need at least 2 knots, got {knots}')
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(lengths)])
    if arc[-1] == 0.0:
        return np.repeat(points[:1], knots, axis=0)
    targets = np.linspace(0.0, arc[-1], knots)
    return np.column_stack([np.interp(targets, arc, points[:, 0]),
                            np.interp(targets, arc, points[:, 1])])


def heuristic_from_clicks(start, waypoints, goal, knots, dt) -> 'ClickHeuristic':
    """``ClickHeuristic`` of the polyline start -> waypoints (W, 2) -> goal."""
    if dt <= 0:
        raise InputError(f'clicks heuristic: dt must be positive, got {dt}')
    waypoints = np.zeros((0, 2)) if waypoints is None else np.asarray(waypoints, dtype=float)
    polyline = np.vstack([np.asarray(start, float)[None], waypoints.reshape(-1, 2),
                          np.asarray(goal, float)[None]])
    states = resample_polyline(polyline, knots)
    return ClickHeuristic(states=states, controls=np.diff(states, axis=0) / dt)
