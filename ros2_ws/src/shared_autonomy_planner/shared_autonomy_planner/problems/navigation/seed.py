"""The human seed moved out of the obstacles it crosses, before the solver starts from it.

The clicks heuristic x_H often runs through circles (the straight lines between clicks cut
corners the operator went around). From such a seed an interior-point solver with a small
barrier must first find out on which side of each circle to go; where x_H passes close to
a centre, or through two overlapping circles, that choice is ill-posed and the solver can
stall or end locally infeasible (a seed inside two overlapping circles is pushed out of
each into the other). This module makes the choice geometrically, once, before the solve:
overlapping circles are one obstacle (no path passes between them), and every knot inside
a circle is moved onto the edge of its circle, in the direction from the centre of the
circle's cluster to the point of x_H nearest to it, so the seed passes each cluster on the
side x_H already leans to. Start and goal stay where they are. The regulariser of C3 still
pulls towards x_H itself, and the plan is verified as before.
"""

import numpy as np

_SIDE_TOLERANCE = 1e-12   # m: below this the nearest point is the centre itself


def _nearest_point(path, center):
    """Point of the polyline ``path`` (K, 2) nearest to ``center`` (2,)."""
    starts, ends = path[:-1], path[1:]
    direction = ends - starts
    length_sq = np.sum(direction ** 2, axis=1)
    along = np.sum((center - starts) * direction, axis=1)
    fraction = np.clip(np.divide(along, length_sq, out=np.zeros_like(along),
                                 where=length_sq > 0), 0.0, 1.0)
    closest = starts + fraction[:, None] * direction
    return closest[np.argmin(np.linalg.norm(closest - center, axis=1))]


def _push_direction(path, center):
    """Unit vector from ``center`` to the side of the circle ``path`` passes on."""
    offset = _nearest_point(path, center) - center
    norm = np.linalg.norm(offset)
    if norm > _SIDE_TOLERANCE:
        return offset / norm
    tangent = path[-1] - path[0]   # through the centre: the left of the start-goal line
    normal = np.array([-tangent[1], tangent[0]])
    return normal / max(np.linalg.norm(normal), _SIDE_TOLERANCE)


def overlap_clusters(centers, radii) -> np.ndarray:
    """Label per circle; circles that overlap, directly or through others, share one."""
    count = len(radii)
    labels = np.arange(count)
    for i in range(count):
        for j in range(i + 1, count):
            if np.linalg.norm(centers[i] - centers[j]) < radii[i] + radii[j]:
                labels[labels == labels[j]] = labels[i]
    return labels


def cleared_seed(states, centers, radii, margin, passes) -> np.ndarray:
    """``states`` (K, 2) with the interior knots moved out of the circles.

    Circles that overlap form one cluster: the seed cannot pass between them, so all of a
    cluster's circles push in one direction, from the cluster's centre (mean of its
    centres weighted by area) to the point of ``states`` nearest to it. One pass moves,
    for each circle in turn, the knots inside it to ``margin`` (m) beyond its edge; passes
    repeat while a knot was moved, at most ``passes`` times (moving out of one circle can
    enter another).
    """
    seed = np.array(states, dtype=float)
    centers = np.asarray(centers, float).reshape(-1, 2)
    radii = np.asarray(radii, float).reshape(-1)
    labels = overlap_clusters(centers, radii)
    weights = radii ** 2
    directions = {}
    for label in np.unique(labels):
        members = labels == label
        middle = weights[members] @ centers[members] / weights[members].sum()
        directions[label] = _push_direction(seed, middle)
    for _ in range(passes):
        moved = False
        for center, radius, label in zip(centers, radii, labels, strict=True):
            reach = radius + margin
            offsets = seed[1:-1] - center
            inside = np.flatnonzero(np.sum(offsets ** 2, axis=1) < reach ** 2) + 1
            if inside.size == 0:
                continue
            direction = directions[label]
            offsets = seed[inside] - center
            along = offsets @ direction
            # x + t d on the circle of radius reach: t = -b + sqrt(b^2 - (|x - c|^2 - R^2)).
            step = -along + np.sqrt(along ** 2 - np.sum(offsets ** 2, axis=1) + reach ** 2)
            seed[inside] += step[:, None] * direction
            moved = True
        if not moved:
            break
    return seed
