"""Synthetic operator: stands in for the person who clicks waypoints in batch studies.

A person clicking a path through clutter puts a few points roughly along a route they can
see; here the route is the RRT* path, the clicks are taken at equal arc-length fractions
along it and moved by Gaussian noise of a mouse user's size, then kept inside the bounds.
Clicks may land inside obstacles, as a person's do.
"""

import numpy as np

from shared_autonomy_planner.heuristics.clicks import resample_polyline


def synthetic_clicks(path, lower, upper, settings, rng) -> np.ndarray:
    """``settings.waypoints`` noisy clicks (W, 2) along ``path`` (P, 2), start and goal out."""
    count = settings.waypoints
    if count == 0:
        return np.zeros((0, 2))
    along = resample_polyline(path, count + 2)[1:-1]
    noisy = along + rng.normal(0.0, settings.noise_std, size=along.shape)
    return np.clip(noisy, lower, upper)
