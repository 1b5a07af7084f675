"""Polyline kernels shared by the cost modules: segments and the nearest segment (the point-to-segment distance
itself is ``uav_threat_env.geometry``'s, shared with the route)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from uav_threat_env.geometry import MIN_LEN2, clip01

_BLOCK_PAIRS = 8192
"""Sample-segment pairs per block in the route-distance search: temporaries of 64 KB stay in cache and
below glibc's mmap/trim thresholds (larger ones page-fault on every call, ~3x slower)."""

class _Segs(NamedTuple):
    """Segment geometry of candidate polylines ``(N, P, 2)``: starts ``a`` and steps ``e``, each ``(N, P-1)``."""

    ax: NDArray
    ay: NDArray
    ex: NDArray
    ey: NDArray


def _segs(pts: NDArray) -> _Segs:
    ax = pts[:, :-1, 0]
    ay = pts[:, :-1, 1]
    return _Segs(ax, ay, pts[:, 1:, 0] - ax, pts[:, 1:, 1] - ay)


def _linspace(stop: float, num: int) -> NDArray:
    """``np.linspace(0, stop, num)`` without its overhead; the last point is exactly ``stop``."""
    x = np.arange(num, dtype=float)
    x *= stop / (num - 1)
    x[-1] = stop
    return x


class _SegTerms(NamedTuple):
    """Per-segment terms of :func:`_nearest_segment` for segments ``a + t e``, ``t ∈ [0, 1]``."""

    inv: NDArray  # (S,) 1 / |e|^2 (0 for zero-length segments)
    e_inv_t: NDArray  # (2, S) (e / |e|^2)^T, contiguous
    m2a_t: NDArray  # (2, S) (-2 a)^T, contiguous
    ae_inv: NDArray  # (S,) a.e / |e|^2
    aa: NDArray  # (S,) |a|^2
    l2: NDArray  # (S,) |e|^2


def _seg_terms(a: NDArray, e: NDArray) -> _SegTerms:
    ax, ay, ex, ey = a[:, 0], a[:, 1], e[:, 0], e[:, 1]
    l2 = ex * ex + ey * ey
    inv = np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > MIN_LEN2)
    e_inv_t = np.empty((2, l2.size))
    np.multiply(ex, inv, out=e_inv_t[0])
    np.multiply(ey, inv, out=e_inv_t[1])
    m2a_t = np.empty((2, l2.size))
    np.multiply(ax, -2.0, out=m2a_t[0])
    np.multiply(ay, -2.0, out=m2a_t[1])
    return _SegTerms(inv, e_inv_t, m2a_t, (ax * ex + ay * ey) * inv, ax * ax + ay * ay, l2)


def _nearest_segment(p: NDArray, terms: _SegTerms) -> NDArray:
    """Index ``(Q,)`` of the segment nearest to each point ``p`` ``(Q, 2)``.

    Expanded so the pairwise dot products are matrix products: with ``t_u = (p - a).e / |e|^2`` and
    ``t = clip(t_u, 0, 1)``, ``|p - a - t e|^2 = |p|^2 - 2 p.a + |a|^2 + |e|^2 t (t - 2 t_u)``, and
    ``|p|^2``, constant per row, is left out. The expansion loses ~sqrt(eps) of absolute precision in
    the distance, so callers recompute the chosen segment's distance directly. Zero-length segments
    (``|e| = 0``) are points.
    """
    tu = p @ terms.e_inv_t
    tu -= terms.ae_inv
    t = clip01(tu)
    tu *= -2.0
    tu += t
    tu *= t
    tu *= terms.l2
    d2 = p @ terms.m2a_t
    d2 += terms.aa
    d2 += tu
    return d2.argmin(axis=1)
