"""Rotation conversions in plain NumPy.

``pin.Quaternion(matrix)`` keeps about 80 bytes per call that are never freed (pin 4.1),
which a node calling it at its publishing rate turns into a steady memory leak; this
module computes the same quaternion with no allocation that outlives the call.
"""

import math

import numpy as np


def quaternion_from_matrix(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) unit quaternion, w >= 0, of a 3x3 rotation matrix (Shepperd's method).

    The largest of the four squared components is taken from the diagonal first, so the
    division below never divides by a small number; the result is normalised.
    """
    r = np.asarray(rotation, dtype=float)
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise ValueError(f'a rotation must be a finite 3x3 matrix, got shape {r.shape}')
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    candidates = (trace, r[0, 0], r[1, 1], r[2, 2])
    largest = max(range(4), key=candidates.__getitem__)
    if largest == 0:
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        w, x = 0.25 * s, (r[2, 1] - r[1, 2]) / s
        y, z = (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif largest == 1:
        s = 2.0 * math.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], 0.0))
        w, x = (r[2, 1] - r[1, 2]) / s, 0.25 * s
        y, z = (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif largest == 2:
        s = 2.0 * math.sqrt(max(1.0 - r[0, 0] + r[1, 1] - r[2, 2], 0.0))
        w, x = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s
        y, z = 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 - r[0, 0] - r[1, 1] + r[2, 2], 0.0))
        w, x = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s
        y, z = (r[1, 2] + r[2, 1]) / s, 0.25 * s
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    sign = -1.0 if w < 0.0 else 1.0
    return (float(sign * x / norm), float(sign * y / norm), float(sign * z / norm),
            float(sign * w / norm))
