"""Point-to-segment distance, the one kernel of the route's clearance checks and the planner's costs.

Written for numpy broadcasting over split coordinates, so callers pass any shapes (segments × points,
candidates × points × circles) without stacking, and with in-place ufuncs, since the planner calls it in its
hot path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

MIN_LEN2 = 1e-200
"""Squared length (m^2) below which a segment is treated as a point (its 1/|e|^2 would overflow)."""


def clip01(x: NDArray, out: NDArray | None = None) -> NDArray:
    """``clip(x, 0, 1)`` with two ufuncs (``np.clip``'s Python wrapper costs more than the work here)."""
    r = np.maximum(x, 0.0, out=out)
    return np.minimum(r, 1.0, out=r)


def inv_len2(ex: NDArray, ey: NDArray) -> NDArray:
    """``1 / |e|^2`` of segment steps ``e``, 0 for segments shorter than ``sqrt(MIN_LEN2)``."""
    l2 = ex * ex + ey * ey
    return np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > MIN_LEN2)


def segment_sq_dist(px: NDArray, py: NDArray, ax: NDArray, ay: NDArray, ex: NDArray, ey: NDArray,
                    inv: NDArray) -> NDArray:
    """Squared distance (m^2) from points ``p`` to segments ``a + t e``, ``t ∈ [0, 1]`` (all broadcast);
    ``inv`` is ``inv_len2(ex, ey)``."""
    dx = px - ax
    dy = py - ay
    t = dx * ex
    t += dy * ey
    t *= inv
    clip01(t, out=t)
    dx -= t * ex
    dy -= t * ey
    dx *= dx
    dy *= dy
    dx += dy
    return dx
