"""The paper's candidate cluster and four-term cost selector (sections 2 and 3) as pure numpy.

This module owns eqs. (1)-(21) of "Dynamic Path Planning of the UAV Avoiding Static and Moving
Obstacles" (``paper.md``): the cubic-spline candidate cluster around a sudden threat, its rotation
onto the threat's centre line, the static-safety, smoothness, consistency and dynamic-safety costs,
the weighted total and the selector. It has no environment dependency; a policy calls
:func:`evaluate_cluster` once per planning step. Every equation lives in one function whose
docstring cites it; everything is vectorised over candidates and points.

Conventions
-----------
Metres, seconds, radians; world frame x right, y up. Known obstacles ``(K, 3)``, rows ``(x, y, r)``.
Threats ``(T, 5)``, rows ``(x, y, vx, vy, r)``; ``vx = vy = 0`` is a static threat. Route ``(M, 2)``,
a polyline in flight order. Candidates ``(N, P, 2)`` world points, in the order of ``omegas``.
Every collision test pads radii by the UAV radius. Empty obstacle/threat arrays are allowed.

Cluster frame and sampling
--------------------------
The local frame has its origin at O = ``start`` and its x-axis from O to the threat centre, so the
threat sits at local ``(Δx, 0)`` (``Δx = x_mid - x_start``, eq. (1)). Candidate ``ω`` is the cubic
``y = a x^3 + b x^2`` of eq. (1) with ``c = 0`` and ``y_mid = ω`` (eq. (2); ``y_start = 0`` locally),
over ``x ∈ [0, 1.5 Δx]`` (O to the common end point A), rotated back to the world by
``α = atan2(threat - O)`` (eq. (7)). Samples are **uniform in local x** (the paper's integrals are
``dx`` integrals), not in arc length; ``y'``, ``y''`` and the curvature are analytic (:func:`cubic_local`).

Where we read the paper
-----------------------
The printed equations are ambiguous or inconsistent in places. Our readings, each repeated in the
docstring of the function that implements it:

1. Eqs. (1)-(2), (5)-(6): ``a = -2ω/Δx^3``, ``b = 3ω/Δx^2``; then ``y(Δx) = ω`` with ``y'(Δx) = 0``
   (the purple extreme points of Fig. 1) and ``y(1.5Δx) = 0`` (point A), as the paper derives.
2. "As long as ``|ω| ≥ r`` the candidate path must surround the sudden threat" holds exactly only when
   ``Δx ≥ κ|ω|`` with ``κ = SURROUND_RATIO ≈ 2.5215``: then the candidate's closest approach to the
   threat centre is ``|ω|`` (at ``x_mid``). For ``Δx < κ|ω|`` the curve passes closer than ``|ω|``
   just beyond ``x_mid``. Conversely ``|ω| < r + uav_radius`` always collides (at ``x_mid``).
3. R (section 3.1) uses the distance from each circle centre to the candidate *polyline* (segments,
   not just samples), radii padded by the UAV radius, strict ``<``; threats at their current position
   (their motion is the dynamic cost's job).
4. Eqs. (8)-(9): the kernel is indexed by the offset k, ``g[k] ∝ exp(-k^2 / 2σ^2)`` (the printed
   ``(k - i)`` in (9), combined with ``R[k + i]`` in (8), would shift twice); half-width ``N = n // 2``
   (the paper's ``2N + 1`` candidates); R is padded with **1 outside the cluster** ("outside is
   unsafe") - the only common edge rule that reproduces Fig. 10a (argmin at the second candidate for
   ``R = [0,0,0,1,1,1,1,1,1]``; zero or edge padding put it at the first). Normalisation
   ``1/(sqrt(2π) σ)`` (the printed ``1/sqrt(2πσ)`` is available); it only matters in eq. (17).
5. Eq. (10) integrates ``K^2`` over local x (not arc length) from O to A, ``K = y''/(1+y'^2)^{3/2}``
   analytic, by Gauss-Legendre on panels graded to each candidate's curvature peaks.
6. Eq. (11): ``θ_i`` is the angle between the step ``p_{i-1} -> p_i`` and the direction ``p_i -> p_{N_h}``
   to the candidate's last point A, for ``i = 1 .. N_h - 1``; a candidate is feasible when
   ``max_i θ_i ≤ θ_max``. The paper gives no ``θ_max``; :func:`evaluate_cluster` defaults to π/2.
7. Eq. (12): ``λ1/(x_start - x_mid) ∫_{x_mid}^{x_start}`` is a mean over the printed span
   ``[x_start, x_mid]`` (O to the extreme point) - kept as the default, the whole candidate is an
   option. The distance is to the nearest point of the route polyline (``y_plan(x)`` presumes a route
   that is a function of x). ``Δθ`` divides a sum over 0.05 m samples by their count: the mean over the
   span of ``|θ_route - θ_candidate|`` (wrapped to [0, π]), the route heading being that of its
   nearest segment. Metres and radians are mixed, as in the paper; it gives no λ, we default 0.5/0.5.
8. Collision points (section 3.4, Figs. 16-17): the threat moves at constant velocity; its swept band
   for the UAV centre has half-width ``S_c`` (threat + UAV radius); the collision point is the first
   intersection of the candidate with the band's near edge, a ray from the threat's current position
   forward. "Near" is the edge on the UAV's side of the threat's line of motion - the paper's "bottom
   when the threat is on the UAV's left, top when on its right" (:func:`threat_side`) in its Fig. 17
   situation, a threat moving along the route. Only approaching threats (``v·(O - P0) > 0``) count;
   a static, receding or non-intersecting threat costs 0. ``Δs`` is arc length along the polyline.
   The model degenerates, as in the paper, when O is already inside the band (a threat coming
   straight at the UAV): only candidates that leave it across the near edge are costed.
9. Eq. (14) as printed is ``S_g = max(S0, Δs)``; then (19), ``|a|Δs - S_g|a| = -|a| max(0, S0 - Δs)``,
   is never positive. We keep its zero set (no cost when the collision point is at least as far along
   the candidate as the threat is from the UAV) and its magnitude, and flip the sign:
   ``f = |a| |Δs - S_g|``, which is largest for candidates that meet the threat early (Fig. 19a). The
   same signed distance ``Δs - S_g`` in the denominator of (18) is read as ``|Δs - S_g|``.
10. Eq. (13) is the constant deceleration ``2(S_c - S_g) v0^2 / (Δs - S_c)^2``; its denominator
    vanishes at ``Δs = S_c``. ``|a|`` saturates at ``a_max`` (default the paper's 5000) as
    ``Δs - S_c`` shrinks to 0 and below, so it stays finite and, for fixed ``S_g``, monotone in Δs.
11. Eq. (16) with zero curvature gives ``v_sm = inf`` (no curvature limit). Eq. (17) is floored at 0
    (a speed limit cannot be negative; reached only if ``f_safe^2 > 1/k_safe``).
12. Eq. (18) bounds ``a`` from above: ``a <- min(a, bound)``; it binds only when ``v_lim < v0`` (the
    UAV must brake to ``v_lim`` before the collision point). ``|a| ≤ a_max`` afterwards as well.
13. "Gaussian filtering ... of the acceleration": a causal Gaussian average, per candidate index, of
    the accelerations of the last H planning steps (σ in steps), applied before (19).
14. Several moving threats: per candidate, the threat with the largest (19) value is kept.
15. Eq. (20): each sub-cost is divided by its maximum over the candidates (all-zero stays zero), so
    each lies in [0, 1] before weighting. With ``σ = 0.5`` and the paper's weights a collision-free
    candidate always beats a colliding one: ``0.65 * (1 - 2Σ_{k≥1} e^{-2k^2}) / (1 + 2Σ_{k≥1}
    e^{-2k^2}) = 0.3725 > 0.15 + 0.10 + 0.10``.
16. Ties in the selector go to the lowest index.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "A_LAT_MAX",
    "END_FACTOR",
    "K_SAFE",
    "MIN_DX",
    "PAPER_WEIGHTS",
    "SIGMA",
    "SURROUND_RATIO",
    "V0",
    "V_K",
    "ClusterEvaluation",
    "CollisionPoints",
    "DynamicSafety",
    "GaussianAccelerationFilter",
    "NearEdges",
    "Selection",
    "bound_acceleration",
    "candidate_paths",
    "cluster_frame",
    "collision_indicator",
    "collision_points",
    "consistency_cost",
    "cubic_coefficients",
    "cubic_local",
    "curvature",
    "curvature_speed",
    "deflection_angles",
    "deflection_feasible",
    "dynamic_safety",
    "dynamic_safety_cost",
    "evaluate_cluster",
    "gap_distance",
    "gaussian_filter_accelerations",
    "gaussian_kernel",
    "is_safety_focused",
    "normalise_cost",
    "paper_omegas",
    "predicted_collision_indicator",
    "required_acceleration",
    "rotate_to_world",
    "safety_speed",
    "select_candidate",
    "smoothness_cost",
    "speed_limit",
    "static_safety_cost",
    "swept_near_edges",
    "threat_side",
    "total_cost",
]

# ----------------------------------------------------------------------------------------- constants
V0 = 8.0
"""UAV speed of the paper, m/s (eq. (13))."""
A_LAT_MAX = 5000.0
"""Maximum lateral acceleration ``|a_l|max`` of eq. (16), as printed (m/s^2)."""
K_SAFE = 0.9
"""Safety gain of eq. (17)."""
V_K = 50.0
"""Reference speed of eq. (17), m/s."""
SIGMA = 0.5
"""Standard deviation of eq. (9), in candidate indices (Fig. 10)."""
PAPER_WEIGHTS = (0.65, 0.15, 0.10, 0.10)
"""β1..β4 of eq. (20) used in section 5.1."""
END_FACTOR = 1.5
"""The common end point A is at local x = 1.5 Δx (section 2)."""
MIN_DX = 1e-6
"""Smallest start-to-threat distance, metres, below which the cluster frame is undefined."""
SURROUND_RATIO = 2.5215297824912972
"""κ = sqrt(max_{u∈[0,1.5]} (1+2u)(1+3u²-2u³)) (max at u ≈ 1.16430): for Δx ≥ κ|ω| the candidate's
closest approach to the threat centre is exactly |ω|; for Δx < κ|ω| it is smaller."""

_BLOCK_PAIRS = 8192
"""Sample-segment pairs per block in the route-distance search: temporaries of 64 KB stay in cache and
below glibc's mmap/trim thresholds (larger ones page-fault on every call, ~3x slower)."""

DEFAULT_NUM_POINTS = 61
"""Samples per candidate (uniform in local x; index 40 is x_mid)."""
DEFAULT_COHERENCE_POINTS = 11
"""Samples over the span of eq. (12) (every 0.1 Δx over [x_start, x_mid])."""

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(10)
_GL_NODES.flags.writeable = False
_GL_WEIGHTS.flags.writeable = False

Normalisation = Literal["standard", "printed", "unit_sum"]


# ---------------------------------------------------------------------------------------- validation
def _point(value: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _scalar(value: float, name: str, *, low: float | None = None, strict: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if low is not None and (x <= low if strict else x < low):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {low}, got {x}")
    return x


def _vector(value: ArrayLike, name: str, *, allow_empty: bool = False) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or (arr.size == 0 and not allow_empty):
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _rows(value: ArrayLike, name: str, ncols: int, radius_col: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.size == 0:
        return np.zeros((0, ncols))
    if arr.ndim != 2 or arr.shape[1] != ncols:
        raise ValueError(f"{name} must have shape (k, {ncols}), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if (arr[:, radius_col] < 0).any():
        raise ValueError(f"{name} radii must be >= 0, got {arr[:, radius_col].tolist()}")
    return arr


def _candidates(value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 3 or arr.shape[2] != 2 or arr.shape[0] < 1 or arr.shape[1] < 2:
        raise ValueError(f"candidates must have shape (N >= 1, P >= 2, 2), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("candidates must be finite")
    return arr


def _route(value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"route must have shape (M, 2), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("route must be finite")
    dup = (arr[1:, 0] == arr[:-1, 0]) & (arr[1:, 1] == arr[:-1, 1])
    if dup.any():  # consecutive duplicates carry no heading
        arr = arr[np.concatenate(([True], ~dup))]
    if arr.shape[0] < 2:
        raise ValueError(f"route must contain at least 2 distinct consecutive points, got {arr.shape[0]}")
    return arr


def _readonly(*arrays: NDArray) -> None:
    for a in arrays:
        a.flags.writeable = False


# ------------------------------------------------------------------------------ section 2: the cluster
def cluster_frame(start: ArrayLike, threat_center: ArrayLike) -> tuple[float, float]:
    """Angle α (radians) and Δx (metres) of the local frame: x-axis from O = ``start`` to the threat.

    ``Δx = x_mid - x_start`` of eq. (1) is the O-to-threat distance; α is the rotation of eq. (7),
    ``atan2`` of O -> threat. Raises ValueError if the two points are closer than ``MIN_DX``.
    """
    o = _point(start, "start")
    c = _point(threat_center, "threat_center")
    d = c - o
    dx = math.hypot(d[0], d[1])
    if not dx >= MIN_DX:
        raise ValueError(
            f"threat_center {c.tolist()} coincides with start {o.tolist()} "
            f"(distance {dx} m < MIN_DX = {MIN_DX} m); the cluster frame is undefined"
        )
    return math.atan2(d[1], d[0]), dx


def cubic_coefficients(omegas: ArrayLike, dx: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Coefficients ``(a, b)``, each ``(N,)``, of the candidate cubics, eqs. (1)-(2).

    Eq. (1) with ``c = 0`` in the local frame (``x_start = y_start = 0``) and eq. (2)
    ``y_mid = y_start + ω``: ``a = 2(y_start - y_mid)/Δx^3 = -2ω/Δx^3``, ``b = 3(y_mid - y_start)/Δx^2
    = 3ω/Δx^2``. ``omegas`` and ``dx`` in metres.
    """
    w = _vector(omegas, "omegas")
    d = _scalar(dx, "dx", low=0.0, strict=True)
    return -2.0 * w / d**3, 3.0 * w / d**2


def cubic_local(
    omegas: ArrayLike, dx: float, x: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Local-frame ``y, y', y''`` of every candidate at local abscissae ``x``, each ``(N, len(x))``.

    Eq. (1) (``y = a x^3 + b x^2``) and its analytic derivatives ``y' = 3a x^2 + 2b x``,
    ``y'' = 6a x + 2b``; ``x`` in metres from O along the centre line.
    """
    a, b = cubic_coefficients(omegas, dx)
    return _cubic_eval(a, b, _vector(x, "x"))


def _cubic_eval(a: NDArray, b: NDArray, x: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    a = a[:, None]
    b = b[:, None]
    x2 = x * x
    y = a * (x2 * x) + b * x2
    dy = 3.0 * a * x2 + 2.0 * b * x
    d2y = 6.0 * a * x + 2.0 * b
    return y, dy, d2y


def _curvature(dy: NDArray, d2y: NDArray) -> NDArray:
    return d2y / (1.0 + dy * dy) ** 1.5


def _curvature_sq(dy: NDArray, d2y: NDArray) -> NDArray:
    """``K^2 = y''^2 / (1 + y'^2)^3`` (no fractional power)."""
    den = dy * dy
    den += 1.0
    k2 = den * den
    k2 *= den
    np.divide(d2y * d2y, k2, out=k2)
    return k2


def curvature(omegas: ArrayLike, dx: float, x: ArrayLike) -> NDArray[np.float64]:
    """Signed curvature ``K = y''/(1 + y'^2)^{3/2}`` (1/m) of every candidate at local ``x``, ``(N, len(x))``.

    The ``K_i(x)`` of eq. (10), from the analytic derivatives of eq. (1) (no finite differences).
    Rotation (eq. (7)) does not change curvature.
    """
    _, dy, d2y = cubic_local(omegas, dx, x)
    return _curvature(dy, d2y)


def rotate_to_world(start: ArrayLike, alpha: float, x_local: ArrayLike, y_local: ArrayLike) -> NDArray[np.float64]:
    """Eq. (7): rotate local ``(x, y)`` by α (radians) about O = ``start``; returns ``(..., 2)`` world points.

    ``x0 = x cos α - y sin α + x_start``, ``y0 = x sin α + y cos α + y_start`` (local coordinates are
    offsets from O, so the paper's ``x - x_start`` is our ``x``).
    """
    o = _point(start, "start")
    return _rotate(o, _scalar(alpha, "alpha"), np.asarray(x_local, dtype=float), np.asarray(y_local, dtype=float))


def _rotate(o: NDArray, alpha: float, x: NDArray, y: NDArray) -> NDArray:
    c, s = math.cos(alpha), math.sin(alpha)
    out = np.empty(np.broadcast_shapes(x.shape, y.shape) + (2,))
    out[..., 0] = x * c - y * s + o[0]
    out[..., 1] = x * s + y * c + o[1]
    return out


def candidate_paths(
    start: ArrayLike, threat_center: ArrayLike, omegas: ArrayLike, num_points: int = DEFAULT_NUM_POINTS
) -> NDArray[np.float64]:
    """The candidate cluster, ``(N, num_points, 2)`` world points, candidates in the order of ``omegas``.

    Each candidate is the cubic of eqs. (1)-(2) (``ω`` metres) from O = ``start`` (local x = 0) to the
    common end point A (local x = 1.5 Δx, on the centre line), sampled **uniformly in local x**, and
    rotated onto the O -> threat centre line by eq. (7). ``num_points >= 2``.
    """
    n = _num_points(num_points)
    alpha, dx = cluster_frame(start, threat_center)
    w = _vector(omegas, "omegas")
    x = _linspace(END_FACTOR * dx, n)
    a, b = cubic_coefficients(w, dx)
    y, _, _ = _cubic_eval(a, b, x)
    return _rotate(np.asarray(start, dtype=float), alpha, x[None, :], y)


def _num_points(num_points: int) -> int:
    if isinstance(num_points, bool) or not isinstance(num_points, (int, np.integer)) or num_points < 2:
        raise ValueError(f"num_points must be an integer >= 2, got {num_points!r}")
    return int(num_points)


def paper_omegas(n_candidates: int, scale: float) -> NDArray[np.float64]:
    """The paper's two clusters (section 2) times ``scale`` metres, ascending as printed.

    ``n_candidates = 9``: ω ∈ [-2, 2] step 0.5; ``17``: ω ∈ [-4, 4] step 0.5. ``scale > 0`` (a policy
    passes threat radius + UAV radius, since |ω| ≥ r surrounds the threat - see ``SURROUND_RATIO``).
    """
    if isinstance(n_candidates, bool) or n_candidates not in (9, 17):
        raise ValueError(f"n_candidates must be 9 or 17 (the paper's two clusters), got {n_candidates!r}")
    s = _scalar(scale, "scale", low=0.0, strict=True)
    half = (int(n_candidates) - 1) // 2
    return np.arange(-half, half + 1, dtype=float) * 0.5 * s


# ------------------------------------------------------------------------------ section 3.1: safety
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


def _segment_sq_dist(px: NDArray, py: NDArray, ax: NDArray, ay: NDArray, ex: NDArray, ey: NDArray,
                     inv: NDArray) -> NDArray:
    """Squared distance from points ``p`` to segments ``a + t e`` (all broadcast); ``inv = 1/|e|^2`` or 0."""
    dx = px - ax
    dy = py - ay
    t = dx * ex
    t += dy * ey
    t *= inv
    _clip01(t, out=t)
    dx -= t * ex
    dy -= t * ey
    dx *= dx
    dy *= dy
    dx += dy
    return dx


def _clip01(x: NDArray, out: NDArray | None = None) -> NDArray:
    """``clip(x, 0, 1)`` with two ufuncs (``np.clip``'s Python wrapper costs more than the work here)."""
    r = np.maximum(x, 0.0, out=out)
    return np.minimum(r, 1.0, out=r)


def _linspace(stop: float, num: int) -> NDArray:
    """``np.linspace(0, stop, num)`` without its overhead; the last point is exactly ``stop``."""
    x = np.arange(num, dtype=float)
    x *= stop / (num - 1)
    x[-1] = stop
    return x


_MIN_LEN2 = 1e-200
"""Squared length (m^2) below which a segment is treated as a point (its 1/|e|^2 would overflow)."""


def _inv_len2(ex: NDArray, ey: NDArray) -> NDArray:
    l2 = ex * ex + ey * ey
    return np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > _MIN_LEN2)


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
    inv = np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > _MIN_LEN2)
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
    t = _clip01(tu)
    tu *= -2.0
    tu += t
    tu *= t
    tu *= terms.l2
    d2 = p @ terms.m2a_t
    d2 += terms.aa
    d2 += tu
    return d2.argmin(axis=1)


def collision_indicator(
    candidates: ArrayLike, threats: ArrayLike, obstacles: ArrayLike, uav_radius: float
) -> NDArray[np.int_]:
    """R of eq. (8) (section 3.1): ``(N,)`` ints, 1 if the candidate collides, else 0.

    Collides: the candidate polyline comes closer than ``r + uav_radius`` to a threat centre
    (``d(n) < r``) or closer than ``r0 + uav_radius`` to a known obstacle centre (``t(n) < r0``);
    distances to the segments, not just the samples. Moving threats are tested at their *current*
    position; their motion is the dynamic cost's job (:func:`dynamic_safety`).
    """
    pts = _candidates(candidates)
    thr = _rows(threats, "threats", 5, 4)
    obs = _rows(obstacles, "obstacles", 3, 2)
    pad = _scalar(uav_radius, "uav_radius", low=0.0)
    circles = np.concatenate([thr[:, [0, 1, 4]], obs], axis=0)
    return _collision_indicator(pts, circles, pad)


def _collision_indicator(pts: NDArray, circles: NDArray, pad: float, segs: _Segs | None = None) -> NDArray[np.int_]:
    n = pts.shape[0]
    if circles.shape[0] == 0:
        return np.zeros(n, dtype=np.int_)
    radii = circles[:, 2] + pad
    px = pts[..., 0]
    py = pts[..., 1]
    gx = np.maximum(np.maximum(px.min() - circles[:, 0], circles[:, 0] - px.max()), 0.0)
    gy = np.maximum(np.maximum(py.min() - circles[:, 1], circles[:, 1] - py.max()), 0.0)
    near = gx * gx + gy * gy < radii * radii  # circles that can touch the cluster's box
    if not near.any():
        return np.zeros(n, dtype=np.int_)
    c = circles[near]
    sg = _segs(pts) if segs is None else segs
    d2 = _segment_sq_dist(c[:, 0, None, None], c[:, 1, None, None], sg.ax, sg.ay, sg.ex, sg.ey,
                          _inv_len2(sg.ex, sg.ey))  # (C, N, S)
    return (d2.min(axis=2) < (radii[near] ** 2)[:, None]).any(axis=0).astype(np.int_)


def predicted_collision_indicator(candidates: ArrayLike, threats: ArrayLike, uav_radius: float,
                                  speed: float) -> NDArray[np.int_]:
    """Our extension beyond the paper: R for *moving* threats in space-time, ``(N,)`` ints.

    The UAV flies each candidate from O at ``speed`` (m/s), reaching sample k at ``t_k = s_k / speed``;
    a moving threat is at ``p + v t_k`` then. The candidate collides when some sample comes closer than
    ``r + uav_radius`` to the threat's position at that sample's time. Static threats (v = 0) are left to
    :func:`collision_indicator`. The paper tests moving threats only through eq. (19), whose swept-edge
    model has no collision point for a threat coming straight at the UAV (the UAV is inside the band).
    """
    pts = _candidates(candidates)
    thr = _rows(threats, "threats", 5, 4)
    pad = _scalar(uav_radius, "uav_radius", low=0.0)
    v = _scalar(speed, "speed", low=0.0, strict=True)
    return _predicted_collision(pts, thr, pad, v)


def _predicted_collision(pts: NDArray, thr: NDArray, pad: float, speed: float) -> NDArray[np.int_]:
    moving = thr[np.hypot(thr[:, 2], thr[:, 3]) > 0.0]
    if moving.shape[0] == 0:
        return np.zeros(pts.shape[0], dtype=np.int_)
    steps = np.hypot(*np.moveaxis(np.diff(pts, axis=1), -1, 0))  # (N, P-1)
    t = np.concatenate([np.zeros((pts.shape[0], 1)), np.cumsum(steps, axis=1)], axis=1) / speed  # (N, P)
    fx = moving[:, 0, None, None] + moving[:, 2, None, None] * t  # (M, N, P)
    fy = moving[:, 1, None, None] + moving[:, 3, None, None] * t
    d2 = (fx - pts[None, ..., 0]) ** 2 + (fy - pts[None, ..., 1]) ** 2
    reach = (moving[:, 4] + pad) ** 2
    return (d2.min(axis=2) < reach[:, None]).any(axis=0).astype(np.int_)


def gaussian_kernel(sigma: float, half_width: int, normalisation: Normalisation = "standard") -> NDArray[np.float64]:
    """Eq. (9): the discrete Gaussian ``g[k] = c exp(-k^2 / (2σ^2))`` for offsets ``k = -half_width..half_width``.

    ``σ`` (candidate indices, > 0) sets the reach of a collision along the cluster. The paper prints
    ``c = 1/sqrt(2πσ)`` (``normalisation="printed"``); we read it as the Gaussian density's
    ``1/(sqrt(2π) σ)`` (``"standard"``, the default); ``"unit_sum"`` makes the discrete kernel sum to 1.
    The constant scales f_safe and so does not change its argmin; it matters only in eq. (17).
    """
    s = _scalar(sigma, "sigma", low=0.0, strict=True)
    if isinstance(half_width, bool) or not isinstance(half_width, (int, np.integer)) or half_width < 0:
        raise ValueError(f"half_width must be an integer >= 0, got {half_width!r}")
    k = np.arange(-int(half_width), int(half_width) + 1, dtype=float)
    g = np.exp(-(k * k) / (2.0 * s * s))
    if normalisation == "standard":
        return g / (math.sqrt(2.0 * math.pi) * s)
    if normalisation == "printed":
        return g / math.sqrt(2.0 * math.pi * s)
    if normalisation == "unit_sum":
        return g / g.sum()
    raise ValueError(f"normalisation must be 'standard', 'printed' or 'unit_sum', got {normalisation!r}")


def static_safety_cost(
    R: ArrayLike,
    sigma: float = SIGMA,
    *,
    half_width: int | None = None,
    pad_value: float = 1.0,
    normalisation: Normalisation = "standard",
) -> NDArray[np.float64]:
    """Eq. (8): ``f_safe(i) = Σ_{k=-N}^{N} g[k] R[k + i]``, the discrete Gaussian convolution of R.

    ``R`` ``(n,)`` in [0, 1] (normally the 0/1 of :func:`collision_indicator`), ordered along the
    cluster. ``N = half_width``, default ``n // 2`` (the paper's ``2N + 1`` candidates). Indices outside
    the cluster read ``pad_value``, default 1: "outside the cluster is unsafe", the edge rule that makes
    Fig. 10a hold (R = [0,0,0,1,1,1,1,1,1], σ = 0.5 -> argmin at index 1; 0-padding gives index 0).
    ``g`` is eq. (9) with ``normalisation`` (see :func:`gaussian_kernel`).
    """
    r = _vector(R, "R")
    if ((r < 0.0) | (r > 1.0)).any():
        raise ValueError(f"R must lie in [0, 1], got {r.tolist()}")
    h = r.size // 2 if half_width is None else half_width
    g = gaussian_kernel(sigma, h, normalisation)
    pad = _scalar(pad_value, "pad_value")
    return _static_safety(r, g, pad)


def _static_safety(r: NDArray, g: NDArray, pad: float) -> NDArray:
    h = g.size // 2
    padded = np.concatenate([np.full(h, pad), r, np.full(h, pad)])
    return np.convolve(padded, g, mode="valid")  # g symmetric: convolution = correlation


# ------------------------------------------------------------------------------ section 3.2: smoothness
def smoothness_cost(omegas: ArrayLike, dx: float) -> NDArray[np.float64]:
    """Eq. (10): ``f_smooth(i) = ∫ K_i^2(x) dx`` over local x from O (0) to A (1.5 Δx), ``(N,)``, 1/m.

    ``K`` from the analytic derivatives of eq. (1) (:func:`curvature`). Quadrature: 10-point
    Gauss-Legendre on 9 panels per candidate, graded towards the curvature peaks at ``x = 0`` and
    ``x = Δx`` (width ~ ``Δx^2 / (6|ω|)``); relative error against adaptive quadrature < 1e-10 for
    ``|ω| ≤ Δx``, < 1e-7 for ``|ω| ≤ 3Δx``, < 1e-5 up to ``|ω| = 1000Δx``.
    """
    a, b = cubic_coefficients(omegas, dx)
    return _smoothness(a, b, float(dx))


def _smoothness(a: NDArray, b: NDArray, dx: float) -> NDArray:
    q = np.abs(b) * (dx / 3.0)  # |ω| / Δx
    d1 = np.minimum(0.05, 0.2 / (1.0 + q))
    d2 = np.minimum(0.25, 1.5 / (1.0 + q))
    one = np.ones_like(q)
    edges = np.stack([0.0 * one, d1, d2, 0.5 * one, 1.0 - d2, 1.0 - d1, one, 1.0 + d1, 1.0 + d2, 1.5 * one], axis=1)
    lo = edges[:, :-1, None]
    half = 0.5 * (edges[:, 1:, None] - lo)
    n = q.size
    u = (lo + half * (_GL_NODES + 1.0)).reshape(n, -1)
    w = (half * _GL_WEIGHTS).reshape(n, -1)
    _, dy, d2y = _cubic_eval(a, b, u * dx)
    k2 = _curvature_sq(dy, d2y)
    k2 *= w
    return k2.sum(axis=1) * dx


def deflection_angles(candidates: ArrayLike) -> NDArray[np.float64]:
    """Eq. (11): ``θ_i`` (radians) at samples ``i = 1 .. P-2`` of every candidate, ``(N, P-2)``.

    ``θ_i = arccos(û_i · v̂_i)`` with ``u_i = p_i - p_{i-1}`` (the step that arrives at sample i) and
    ``v_i = p_{N_h} - p_i`` (towards the candidate's last point ``N_h``, the end point A): how far the
    UAV's heading turns away from its local goal. Undefined at ``i = N_h`` (``v = 0``), so omitted;
    a zero-length step gives θ = 0.
    """
    return _deflection_angles(_candidates(candidates))


def _deflection_cos(pts: NDArray, segs: _Segs | None = None) -> NDArray:
    sg = _segs(pts) if segs is None else segs
    ux = sg.ex[:, :-1]
    uy = sg.ey[:, :-1]
    vx = pts[:, -1:, 0] - pts[:, 1:-1, 0]
    vy = pts[:, -1:, 1] - pts[:, 1:-1, 1]
    den = np.sqrt((ux * ux + uy * uy) * (vx * vx + vy * vy))
    dot = ux * vx
    dot += uy * vy  # (segs are shared: never write into ux, uy)
    return np.divide(dot, den, out=np.ones_like(den), where=den > 0.0)


def _deflection_angles(pts: NDArray) -> NDArray:
    return np.arccos(np.maximum(np.minimum(_deflection_cos(pts), 1.0), -1.0))


def _max_deflection(pts: NDArray, segs: _Segs | None = None) -> NDArray:
    """``max_i θ_i`` per candidate, ``(N,)``: arccos of the smallest cosine (0 when P < 3)."""
    c = _deflection_cos(pts, segs)
    return np.arccos(np.maximum(np.minimum(c.min(axis=1, initial=1.0), 1.0), -1.0))


def deflection_feasible(candidates: ArrayLike, theta_max: float) -> NDArray[np.bool_]:
    """The constraint under eq. (11): ``(N,)`` True where every ``θ_i ≤ θ_max`` (radians, in [0, π])."""
    t = _scalar(theta_max, "theta_max", low=0.0)
    if t > math.pi:
        raise ValueError(f"theta_max must be in [0, pi] radians, got {t}")
    th = deflection_angles(candidates)
    return (th <= t).all(axis=1)


# ------------------------------------------------------------------------------ section 3.3: consistency
def consistency_cost(
    candidates: ArrayLike,
    route: ArrayLike,
    lambda1: float = 0.5,
    lambda2: float = 0.5,
    *,
    candidate_headings: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Eq. (12): ``f_coherence = λ1 mean_x dist(candidate, route) + λ2 Δθ``, ``(N,)``, with ``λ1 + λ2 = 1``.

    ``candidates`` ``(N, P, 2)`` are the samples of the span to average over, uniform in local x
    (trapezoid weights): the printed ``λ1/(x_start - x_mid) ∫_{x_mid}^{x_start} ... dx`` is the mean over
    ``[x_start, x_mid]`` (:func:`evaluate_cluster` passes that span by default). ``dist`` is the distance
    from each sample to the nearest point of the ``route`` polyline ``(M, 2)``, metres. ``Δθ_i`` -
    printed ``|θ1 - θ2| / (|x_start - x_mid| / 0.05)``, a sum over 0.05 m samples divided by their
    count - is the mean of ``|θ_route - θ_candidate|`` wrapped to [0, π] (radians), with the route
    heading of the nearest route segment and the candidate heading ``candidate_headings`` ``(N, P)``
    (radians; default: from the samples by central differences). λ1, λ2 >= 0.
    """
    pts = _candidates(candidates)
    rt = _route(route)
    l1 = _scalar(lambda1, "lambda1", low=0.0)
    l2 = _scalar(lambda2, "lambda2", low=0.0)
    if abs(l1 + l2 - 1.0) > 1e-9:
        raise ValueError(f"lambda1 + lambda2 must equal 1 (eq. (12)), got {l1} + {l2} = {l1 + l2}")
    if candidate_headings is None:
        g = np.gradient(pts, axis=1)
        heads = np.arctan2(g[..., 1], g[..., 0])
    else:
        heads = np.asarray(candidate_headings, dtype=float)
        if heads.shape != pts.shape[:2]:
            raise ValueError(f"candidate_headings must have shape {pts.shape[:2]}, got {heads.shape}")
        if not np.isfinite(heads).all():
            raise ValueError("candidate_headings must be finite")
    return _consistency(pts, heads, rt, l1, l2)


def _consistency(pts: NDArray, heads: NDArray, route: NDArray, l1: float, l2: float) -> NDArray:
    n, p, _ = pts.shape
    o = pts[0, 0]
    flat = pts.reshape(-1, 2) - o  # centred at O for the expanded distance kernel
    rt = route - o
    # Exact window. Any route point's distance bounds the nearest-route distance from above, so through
    # a few anchor samples (distance to the nearest route vertex known) every sample's nearest-route
    # distance is at most U; a segment farther than U from the samples' bounding box is nearest to none.
    rows = np.unique(np.array([0, n // 2, n - 1]))
    anchors = pts[rows][:, [0, p // 2, p - 1]].reshape(-1, 2) - o
    gx = anchors[:, 0, None] - rt[:, 0]
    gy = anchors[:, 1, None] - rt[:, 1]
    gx *= gx
    gy *= gy
    gx += gy
    d_anchor = np.sqrt(gx.min(axis=1))
    to_anchor = np.hypot(flat[:, 0, None] - anchors[:, 0], flat[:, 1, None] - anchors[:, 1])
    to_anchor += d_anchor
    u = to_anchor.min(axis=1).max() * (1.0 + 1e-9) + 1e-9
    a = rt[:-1]
    b = rt[1:]
    keep = np.ones(a.shape[0], dtype=bool)
    for k in (0, 1):  # per coordinate: reductions over a length-2 axis are slow in numpy
        c = flat[:, k]
        keep &= (np.maximum(a[:, k], b[:, k]) >= c.min() - u) & (np.minimum(a[:, k], b[:, k]) <= c.max() + u)
    keep = np.flatnonzero(keep)
    if keep.size == 0:  # cannot happen (the anchors' nearest vertices are inside); stay exact if it does
        keep = np.arange(a.shape[0])
    a = a[keep]
    e = b[keep] - a
    terms = _seg_terms(a, e)
    q = flat.shape[0]
    j = np.empty(q, dtype=np.intp)
    step = max(1, _BLOCK_PAIRS // max(1, keep.size))
    for i in range(0, q, step):  # blocks of samples so that temporaries stay small (_BLOCK_PAIRS)
        j[i:i + step] = _nearest_segment(flat[i:i + step], terms)
    aj = a[j]
    ej = e[j]
    dist = np.sqrt(_segment_sq_dist(flat[:, 0], flat[:, 1], aj[:, 0], aj[:, 1], ej[:, 0], ej[:, 1],
                                    terms.inv[j])).reshape(n, p)  # direct formula: no cancellation
    dtheta = np.arctan2(ej[:, 1], ej[:, 0]).reshape(n, p)  # route heading of the nearest segment
    dtheta -= heads
    dtheta += np.pi
    dtheta %= 2.0 * np.pi
    dtheta -= np.pi
    np.abs(dtheta, out=dtheta)
    w = np.full(p, 1.0 / (p - 1))
    w[0] = w[-1] = 0.5 / (p - 1)
    return (l1 * dist + l2 * dtheta) @ w


# -------------------------------------------------------------------------- section 3.4: dynamic safety
def threat_side(origin: ArrayLike, heading: float, threats: ArrayLike) -> NDArray[np.int_]:
    """Side of each threat relative to the UAV (Fig. 17): ``(T,)`` +1 left, -1 right, 0 dead ahead/behind.

    The sign of the cross product ``heading × (threat - origin)``; ``heading`` in radians (world frame).
    """
    o = _point(origin, "origin")
    h = _scalar(heading, "heading")
    thr = _rows(threats, "threats", 5, 4)
    return _threat_side(o, h, thr)


def _threat_side(o: NDArray, h: float, thr: NDArray) -> NDArray[np.int_]:
    dx = thr[:, 0] - o[0]
    dy = thr[:, 1] - o[1]
    cross = math.cos(h) * dy - math.sin(h) * dx
    cross[np.abs(cross) <= 1e-12 * np.hypot(dx, dy)] = 0.0  # on the heading line, up to rounding
    return np.sign(cross).astype(np.int_)


class NearEdges(NamedTuple):
    """Near edges of the threats' swept bands: rays ``start + t direction``, ``t >= 0``."""

    start: NDArray[np.float64]  # (T, 2) world metres
    direction: NDArray[np.float64]  # (T, 2) unit vectors (zeros for static threats)
    active: NDArray[np.bool_]  # (T,) moving and approaching the UAV
    s_c: NDArray[np.float64]  # (T,) threat radius + UAV radius, metres


def swept_near_edges(
    origin: ArrayLike, threats: ArrayLike, uav_radius: float, heading: float | None = None
) -> NearEdges:
    """Near edge of each threat's swept band (section 3.4, Figs. 16-17).

    A threat at ``P0`` with constant velocity ``v`` sweeps a band of half-width ``S_c = r + uav_radius``
    (the UAV centres that touch it) along the ray ``P0 + v t``, ``t >= 0``. Its near edge is the edge on
    the UAV's side of that line: ``P0 + s S_c n̂ + t v̂`` with ``n̂`` the left normal of ``v̂`` and
    ``s = sign(n̂ · (O - P0))``. For a threat moving along the route (Fig. 17) this is the paper's
    "bottom edge when the threat is on the UAV's left, top edge when on its right"; that rule
    (:func:`threat_side` with ``heading``, default the O -> threat direction) decides only when O lies
    on the threat's line of motion. ``active``: moving and approaching, ``v · (O - P0) > 0``.
    """
    o = _point(origin, "origin")
    thr = _rows(threats, "threats", 5, 4)
    pad = _scalar(uav_radius, "uav_radius", low=0.0)
    h = None if heading is None else _scalar(heading, "heading")
    return _near_edges(o, thr, pad, h)


def _near_edges(o: NDArray, thr: NDArray, pad: float, heading: float | None) -> NearEdges:
    p0 = thr[:, :2]
    v = thr[:, 2:4]
    speed = np.hypot(v[:, 0], v[:, 1])
    moving = speed > 0.0
    vhat = np.divide(v, speed[:, None], out=np.zeros_like(v), where=moving[:, None])
    nhat = np.stack([-vhat[:, 1], vhat[:, 0]], axis=1)
    rel = o - p0
    s = np.sign(nhat[:, 0] * rel[:, 0] + nhat[:, 1] * rel[:, 1])
    if (s == 0).any():
        h = heading if heading is not None else np.arctan2(-rel[:, 1], -rel[:, 0])
        hx, hy = np.cos(h), np.sin(h)
        side = np.sign(hx * (-rel[:, 1]) - hy * (-rel[:, 0]))  # +1: threat on the UAV's left
        n_dot_left = nhat[:, 0] * (-hy) + nhat[:, 1] * hx
        fallback = -side * np.sign(n_dot_left)
        fallback = np.where(fallback == 0, 1.0, fallback)
        s = np.where(s == 0, fallback, s)
    s_c = thr[:, 4] + pad
    start = p0 + (s * s_c)[:, None] * nhat
    approaching = v[:, 0] * rel[:, 0] + v[:, 1] * rel[:, 1] > 0.0
    return NearEdges(start, vhat, moving & approaching, s_c)


class CollisionPoints(NamedTuple):
    """First intersection of each candidate with each threat's near edge."""

    point: NDArray[np.float64]  # (T, N, 2) world metres; the start point O where there is no hit
    arc_length: NDArray[np.float64]  # (T, N) Δs(r_i), metres along the candidate; inf where no hit
    hit: NDArray[np.bool_]  # (T, N)


def collision_points(
    candidates: ArrayLike, threats: ArrayLike, uav_radius: float, heading: float | None = None
) -> CollisionPoints:
    """Collision points and ``Δs(r_i)`` (the arc of eq. (13)) for every threat and candidate.

    The collision point is the first intersection, along the candidate polyline from O, with the
    threat's near edge (:func:`swept_near_edges`; O is the candidates' common first point). ``Δs`` is
    the polyline arc length from O to it. No hit (a static, receding or missing threat, or an edge the
    candidate never crosses): ``hit = False``, ``Δs = inf``.
    """
    pts = _candidates(candidates)
    thr = _rows(threats, "threats", 5, 4)
    pad = _scalar(uav_radius, "uav_radius", low=0.0)
    h = None if heading is None else _scalar(heading, "heading")
    edges = _near_edges(pts[0, 0], thr, pad, h)
    return _collision_points(pts, edges)


def _collision_points(pts: NDArray, edges: NearEdges, segs: _Segs | None = None) -> CollisionPoints:
    t_count, n = edges.start.shape[0], pts.shape[0]
    sg = _segs(pts) if segs is None else segs
    # solve a + s e = E + t d  (s in [0, 1], t >= 0) for every threat/candidate/segment: (T, N, S)
    dx = edges.direction[:, 0, None, None]
    dy = edges.direction[:, 1, None, None]
    wx = edges.start[:, 0, None, None] - sg.ax
    wy = edges.start[:, 1, None, None] - sg.ay
    den = sg.ex * dy - sg.ey * dx
    sgn = np.sign(den)  # compare s = ns / |den|, t = nt / |den| without dividing (no overflow)
    ns = (wx * dy - wy * dx) * sgn
    nt = (wx * sg.ey - wy * sg.ex) * sgn
    ad = np.abs(den)
    hits = (ad > 0.0) & (ns >= 0.0) & (ns <= ad) & (nt >= 0.0) & edges.active[:, None, None]
    hit = hits.any(axis=2)
    j = hits.argmax(axis=2)  # first hit segment (0 where none)
    ti = np.arange(t_count)[:, None]
    ni = np.arange(n)[None, :]
    adj = ad[ti, ni, j]
    sj = np.divide(ns[ti, ni, j], adj, out=np.zeros(hit.shape), where=hit)  # in [0, 1]
    seg_len = np.hypot(sg.ex, sg.ey)
    cum = np.cumsum(seg_len, axis=1)
    cum -= seg_len  # arc length to each segment's start
    arc = np.where(hit, cum[ni, j] + sj * seg_len[ni, j], np.inf)
    point = np.stack([sg.ax[ni, j] + sj * sg.ex[ni, j], sg.ay[ni, j] + sj * sg.ey[ni, j]], axis=-1)
    return CollisionPoints(point, arc, hit)


def gap_distance(s0: ArrayLike, delta_s: ArrayLike) -> NDArray[np.float64]:
    """Eq. (14) as printed: ``S_g = S0`` where ``S0 >= Δs``, else ``Δs`` (i.e. ``max(S0, Δs)``), metres.

    ``S0`` is the UAV-threat centre distance. Broadcasts; ``Δs = inf`` (no collision point) gives inf.
    """
    s0a = np.asarray(s0, dtype=float)
    ds = np.asarray(delta_s, dtype=float)
    return np.where(s0a >= ds, s0a, ds)


def required_acceleration(
    delta_s: ArrayLike, s_c: ArrayLike, s_g: ArrayLike, v0: float = V0, a_max: float = A_LAT_MAX
) -> NDArray[np.float64]:
    """Eq. (13): ``a(r_i) = 2 (S_c - S_g) v0^2 / (Δs - S_c)^2`` (m/s^2; negative = braking).

    The printed denominator vanishes at ``Δs = S_c`` and flips meaning below it (the collision point is
    already within contact distance of O). We saturate: ``|a| ≤ a_max`` (default the paper's 5000),
    reached smoothly as ``Δs - S_c`` shrinks, and kept for ``Δs ≤ S_c``; so ``|a|`` is finite and, for
    fixed ``S_g``, non-increasing in Δs. Non-finite ``Δs`` or ``S_g`` (no collision point) gives 0.
    """
    v = _scalar(v0, "v0", low=0.0)
    amax = _scalar(a_max, "a_max", low=0.0, strict=True)
    ds, sc, sg = np.broadcast_arrays(*(np.asarray(z, dtype=float) for z in (delta_s, s_c, s_g)))
    return _required_acceleration(ds, sc, sg, v, amax)


def _required_acceleration(ds: NDArray, sc: NDArray, sg: NDArray, v0: float, amax: float) -> NDArray:
    reach = np.isfinite(ds) & np.isfinite(sg)
    num = 2.0 * (sc - np.where(reach, sg, sc)) * v0 * v0  # 0 where there is no collision point
    d = np.where(reach, ds, sc + 1.0) - sc
    d_sat = np.sqrt(np.abs(num) / amax)  # braking distance at which |a| reaches a_max
    d_eff = np.maximum(d, d_sat)
    den = d_eff * d_eff
    a = np.divide(num, den, out=np.zeros_like(num), where=den > 0.0)
    return np.maximum(np.minimum(a, amax), -amax)


def curvature_speed(max_curvature: ArrayLike, a_lat_max: float = A_LAT_MAX) -> NDArray[np.float64]:
    """Eq. (16): ``v_sm = sqrt(|a_l|max / max k(r_i))`` (m/s) from each candidate's largest |curvature| (1/m).

    Zero curvature (a straight candidate) gives ``inf``: no curvature limit.
    """
    k = np.abs(np.asarray(max_curvature, dtype=float))
    al = _scalar(a_lat_max, "a_lat_max", low=0.0, strict=True)
    rk = np.sqrt(k)
    return np.divide(math.sqrt(al), rk, out=np.full(k.shape, np.inf), where=rk > 0.0)


def safety_speed(f_safe: ArrayLike, k_safe: float = K_SAFE, v_k: float = V_K) -> NDArray[np.float64]:
    """Eq. (17): ``v_sa = v_k - k_safe f_safe^2 v_k`` (m/s), floored at 0 (a speed limit is never negative)."""
    f = np.asarray(f_safe, dtype=float)
    ks = _scalar(k_safe, "k_safe", low=0.0)
    vk = _scalar(v_k, "v_k", low=0.0)
    return np.maximum(vk - ks * f * f * vk, 0.0)


def speed_limit(v_sm: ArrayLike, v_sa: ArrayLike, v_sign: float) -> NDArray[np.float64]:
    """Eq. (15): ``v_lim = min(v_sm, v_sa, v_sign)`` (m/s); ``v_sign`` is the UAV's maximum speed."""
    vs = _scalar(v_sign, "v_sign", low=0.0)
    return np.minimum(np.minimum(np.asarray(v_sm, dtype=float), np.asarray(v_sa, dtype=float)), vs)


def bound_acceleration(
    a: ArrayLike, v_lim: ArrayLike, v0: float, delta_s: ArrayLike, s_g: ArrayLike, a_max: float = A_LAT_MAX
) -> NDArray[np.float64]:
    """Eq. (18): ``a(r_i) ≤ 0.5 (v_lim^2 - v0^2) / (Δs - S_g)``, applied as ``a <- min(a, bound)`` (m/s^2).

    ``Δs - S_g`` is ``≤ 0`` by eq. (14); used as the distance left it is read ``|Δs - S_g|``. The bound
    binds only when ``v_lim < v0`` (the UAV must brake to ``v_lim``); it is skipped where that distance
    is 0 or undefined (no collision point). The result is clipped to ``|a| ≤ a_max``.
    """
    v = _scalar(v0, "v0", low=0.0)
    amax = _scalar(a_max, "a_max", low=0.0, strict=True)
    arr, vl, ds, sg = np.broadcast_arrays(*(np.asarray(z, dtype=float) for z in (a, v_lim, delta_s, s_g)))
    return _bound_acceleration(arr, vl, v, ds, sg, amax)


def _bound_acceleration(a: NDArray, vl: NDArray, v0: float, ds: NDArray, sg: NDArray, amax: float) -> NDArray:
    reach = np.isfinite(ds) & np.isfinite(sg)
    dist = np.abs(np.where(reach, ds, 0.0) - np.where(reach, sg, 0.0))
    dv2 = 0.5 * (vl * vl - v0 * v0)
    den = np.maximum(dist, np.abs(dv2) / amax)  # |bound| <= a_max: the clip below, without overflow
    bound = np.divide(dv2, den, out=np.full(dist.shape, np.inf), where=dist > 0.0)
    return np.maximum(np.minimum(np.minimum(a, bound), amax), -amax)


def gaussian_filter_accelerations(accelerations: ArrayLike, sigma_steps: float = 1.0) -> NDArray[np.float64]:
    """The paper's "Gaussian filtering ... to process the acceleration" across planning steps (section 3.4).

    ``accelerations`` ``(H + 1, N)``: rows are consecutive planning steps, the current one last. Returns
    ``(N,)``: the causal Gaussian average ``Σ_k w_k a_{t-k} / Σ_k w_k``, ``w_k = exp(-k^2/(2 σ^2))``,
    ``k`` steps back, ``σ = sigma_steps > 0``. One row returns it unchanged.
    """
    hist = np.asarray(accelerations, dtype=float)
    if hist.ndim != 2 or hist.shape[0] < 1:
        raise ValueError(f"accelerations must have shape (H + 1 >= 1, N), got shape {hist.shape}")
    if not np.isfinite(hist).all():
        raise ValueError("accelerations must be finite")
    s = _scalar(sigma_steps, "sigma_steps", low=0.0, strict=True)
    return _gaussian_filter(hist, s)


def _gaussian_filter(hist: NDArray, sigma: float) -> NDArray:
    k = np.arange(hist.shape[0] - 1, -1, -1, dtype=float)
    w = np.exp(-(k * k) / (2.0 * sigma * sigma))
    return (w @ hist) / w.sum()


class GaussianAccelerationFilter:
    """Smooths a cluster's accelerations ``(N,)`` over the current and the ``window - 1`` previous steps.

    Use: ``a_f = filt(a_raw)`` each planning step (pure :func:`gaussian_filter_accelerations` over the
    stored history plus ``a_raw``, which is then stored); or pass ``filt.history`` as
    ``acceleration_history`` to :func:`evaluate_cluster` and ``filt.push(result.dynamic.acceleration)``.
    ``reset()`` when a new cluster (new threat or size) begins; a size change raises ValueError.
    """

    def __init__(self, sigma_steps: float = 1.0, window: int = 5) -> None:
        self.sigma_steps = _scalar(sigma_steps, "sigma_steps", low=0.0, strict=True)
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
            raise ValueError(f"window must be an integer >= 1, got {window!r}")
        self.window = int(window)
        self._hist: deque[NDArray[np.float64]] = deque(maxlen=self.window - 1 if self.window > 1 else 0)
        self._n: int | None = None

    @property
    def history(self) -> NDArray[np.float64]:
        """Stored raw accelerations ``(H, N)``, oldest first (``(0, 0)`` when empty)."""
        if not self._hist:
            return np.zeros((0, self._n or 0))
        return np.stack(list(self._hist))

    def reset(self) -> None:
        self._hist.clear()
        self._n = None

    def push(self, a_raw: ArrayLike) -> None:
        a = _vector(a_raw, "a_raw")
        if self._n is not None and a.size != self._n:
            raise ValueError(f"a_raw has {a.size} candidates, the filter holds {self._n}; call reset()")
        self._n = a.size
        if self._hist.maxlen:
            self._hist.append(a.copy())

    def __call__(self, a_raw: ArrayLike) -> NDArray[np.float64]:
        a = _vector(a_raw, "a_raw")
        if self._n is not None and a.size != self._n:
            raise ValueError(f"a_raw has {a.size} candidates, the filter holds {self._n}; call reset()")
        out = _gaussian_filter(np.vstack([self.history.reshape(-1, a.size), a[None]]), self.sigma_steps)
        self.push(a)
        return out


def dynamic_safety_cost(a: ArrayLike, delta_s: ArrayLike, s_g: ArrayLike) -> NDArray[np.float64]:
    """Eq. (19), sign-corrected: ``f_dynamic = |a| |Δs - S_g|`` (m^2/s^2); 0 where Δs is not finite.

    As printed, ``|a|Δs - S_g|a| = |a|(Δs - S_g)`` with ``S_g = max(S0, Δs)`` (eq. (14)) is never
    positive: ``-|a| max(0, S0 - Δs)``. We keep its zero set and magnitude: the cost is ``|a|(S0 - Δs)``
    when the collision point is nearer along the candidate than the threat is to the UAV, else 0.
    With eq. (13) it decreases with Δs: candidates that meet the threat early cost most (Fig. 19a).
    """
    arr, ds, sg = np.broadcast_arrays(*(np.asarray(z, dtype=float) for z in (a, delta_s, s_g)))
    return _dynamic_cost(arr, ds, sg)


def _dynamic_cost(a: NDArray, ds: NDArray, sg: NDArray) -> NDArray:
    reach = np.isfinite(ds) & np.isfinite(sg) & np.isfinite(a)
    dist = np.abs(np.where(reach, ds, 0.0) - np.where(reach, sg, 0.0))
    return np.where(reach, np.abs(a) * dist, 0.0)


@dataclass(frozen=True)
class DynamicSafety:
    """Dynamic-safety terms per candidate (eqs. (13)-(19)), for the most demanding moving threat."""

    f_dynamic: NDArray[np.float64]  # (N,) eq. (19)
    acceleration: NDArray[np.float64]  # (N,) raw a(r_i) after eq. (18), before filtering, m/s^2
    acceleration_filtered: NDArray[np.float64]  # (N,) after the Gaussian filter, m/s^2
    delta_s: NDArray[np.float64]  # (N,) Δs(r_i), metres (inf: no collision point)
    s_g: NDArray[np.float64]  # (N,) eq. (14), metres (inf: no collision point)
    v_lim: NDArray[np.float64]  # (N,) eq. (15), m/s
    threat_index: NDArray[np.int_]  # (N,) row of `threats` used (-1: none)


def dynamic_safety(
    candidates: ArrayLike,
    threats: ArrayLike,
    f_safe: ArrayLike,
    max_curvature: ArrayLike,
    uav_radius: float,
    *,
    heading: float | None = None,
    v0: float = V0,
    v_sign: float = V_K,
    a_lat_max: float = A_LAT_MAX,
    k_safe: float = K_SAFE,
    v_k: float = V_K,
    a_max: float = A_LAT_MAX,
    acceleration_history: ArrayLike | None = None,
    filter_sigma: float = 1.0,
) -> DynamicSafety:
    """Eqs. (13)-(19) for every candidate: the dynamic security cost against the moving threats.

    Per threat: collision points and Δs (:func:`collision_points`), ``S_c = r + uav_radius``, ``S0`` =
    UAV-threat centre distance, ``S_g`` (14), ``a`` (13), ``v_lim`` (15) from ``v_sm`` (16, with
    ``max_curvature`` ``(N,)`` 1/m) and ``v_sa`` (17, with ``f_safe`` ``(N,)``), the bound (18), the
    cost (19). Per candidate the threat with the largest cost is kept; its acceleration is smoothed
    over the previous planning steps ``acceleration_history`` ``(H, N)`` (oldest first, may be None)
    with :func:`gaussian_filter_accelerations`, and (19) is evaluated with the smoothed value.
    Static, receding and unreached threats contribute 0.
    """
    pts = _candidates(candidates)
    n = pts.shape[0]
    thr = _rows(threats, "threats", 5, 4)
    fs = _vector(f_safe, "f_safe")
    kc = _vector(max_curvature, "max_curvature")
    if fs.size != n or kc.size != n:
        raise ValueError(f"f_safe and max_curvature must have {n} entries, got {fs.size} and {kc.size}")
    hist = _history(acceleration_history, n)
    pars = _dynamic_params(_scalar(uav_radius, "uav_radius", low=0.0),
                           None if heading is None else _scalar(heading, "heading"),
                           v0, v_sign, a_lat_max, k_safe, v_k, a_max, filter_sigma)
    return _dynamic_safety(pts, thr, fs, kc, hist, **pars)


def _dynamic_params(uav_radius: float, heading: float | None, v0: float, v_sign: float, a_lat_max: float,
                    k_safe: float, v_k: float, a_max: float, filter_sigma: float) -> dict:
    """Validated keyword arguments of :func:`_dynamic_safety`."""
    return {
        "uav_radius": uav_radius,
        "heading": heading,
        "v0": _scalar(v0, "v0", low=0.0),
        "v_sign": _scalar(v_sign, "v_sign", low=0.0),
        "a_lat_max": _scalar(a_lat_max, "a_lat_max", low=0.0, strict=True),
        "k_safe": _scalar(k_safe, "k_safe", low=0.0),
        "v_k": _scalar(v_k, "v_k", low=0.0),
        "a_max": _scalar(a_max, "a_max", low=0.0, strict=True),
        "filter_sigma": _scalar(filter_sigma, "filter_sigma", low=0.0, strict=True),
    }


def _history(value: ArrayLike | None, n: int) -> NDArray | None:
    if value is None:
        return None
    h = np.asarray(value, dtype=float)
    if h.size == 0:
        return None
    if h.ndim != 2 or h.shape[1] != n:
        raise ValueError(f"acceleration_history must have shape (H, {n}), got shape {h.shape}")
    if not np.isfinite(h).all():
        raise ValueError("acceleration_history must be finite")
    return h


def _dynamic_safety(pts, thr, fs, kc, hist, *, uav_radius, heading, v0, v_sign, a_lat_max, k_safe, v_k,
                    a_max, filter_sigma, segs=None) -> DynamicSafety:
    n = pts.shape[0]
    v_lim = speed_limit(curvature_speed(kc, a_lat_max), safety_speed(fs, k_safe, v_k), v_sign)
    o = pts[0, 0]
    moving = np.flatnonzero((thr[:, 2] != 0.0) | (thr[:, 3] != 0.0))
    cp = None
    if moving.size:
        edges = _near_edges(o, thr[moving], uav_radius, heading)
        active = np.flatnonzero(edges.active)
        if active.size:
            moving = moving[active]
            edges = NearEdges(*(f[active] for f in edges))
            cp = _collision_points(pts, edges, segs)
    if cp is None or not cp.hit.any():
        zeros = np.zeros(n)
        a_f = _gaussian_filter(np.vstack([hist, zeros[None]]), filter_sigma) if hist is not None else zeros
        return DynamicSafety(zeros, zeros, a_f, np.full(n, np.inf), np.full(n, np.inf), v_lim,
                             np.full(n, -1, dtype=np.int_))
    sub = thr[moving]
    s0 = np.hypot(sub[:, 0] - o[0], sub[:, 1] - o[1])[:, None]  # (T, 1)
    ds = cp.arc_length  # (T, N)
    sg = gap_distance(s0, ds)
    a13 = _required_acceleration(ds, edges.s_c[:, None], sg, v0, a_max)
    a18 = _bound_acceleration(a13, v_lim[None, :], v0, ds, sg, a_max)
    f_all = _dynamic_cost(a18, ds, sg)
    best = np.where(cp.hit, f_all, -1.0).argmax(axis=0)  # largest cost; a hit beats no hit
    cols = np.arange(n)
    hit = cp.hit[best, cols]
    a_raw = np.where(hit, a18[best, cols], 0.0)
    ds_b = ds[best, cols]
    sg_b = sg[best, cols]
    a_f = _gaussian_filter(np.vstack([hist, a_raw[None]]), filter_sigma) if hist is not None else a_raw
    f = _dynamic_cost(a_f, ds_b, sg_b)
    idx = np.where(hit, moving[best], -1).astype(np.int_)
    return DynamicSafety(f, a_raw, a_f, ds_b, sg_b, v_lim, idx)


# ------------------------------------------------------------------------------ section 3.5: total
def normalise_cost(f: ArrayLike) -> NDArray[np.float64]:
    """A sub-cost ``(N,) >= 0`` divided by its maximum over the candidates (all zeros stay zeros), in [0, 1]."""
    arr = _vector(f, "f")
    if (arr < 0).any():
        raise ValueError(f"a sub-cost must be >= 0, got {arr.tolist()}")
    return _normalise(arr)


def _normalise(arr: NDArray) -> NDArray:
    m = arr.max()
    return arr / m if m > 0.0 else np.zeros_like(arr)


def _weights(weights: ArrayLike) -> NDArray[np.float64]:
    w = np.asarray(weights, dtype=float)
    if w.shape != (4,):
        raise ValueError(f"weights must be 4 numbers (β1..β4 of eq. (20)), got shape {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError(f"weights must be finite and >= 0, got {w.tolist()}")
    if abs(w.sum() - 1.0) > 1e-9:
        raise ValueError(f"weights must sum to 1 (eq. (20)), got {w.tolist()} (sum {w.sum()})")
    return w


def is_safety_focused(weights: ArrayLike = PAPER_WEIGHTS) -> bool:
    """Eq. (21): the total cost focuses on safety when ``β1 > max(β2, β3, β4)`` (weights valid for (20))."""
    w = _weights(weights)
    return bool(w[0] > w[1:].max())


def total_cost(
    f_safe: ArrayLike,
    f_smooth: ArrayLike,
    f_coherence: ArrayLike,
    f_dynamic: ArrayLike,
    weights: ArrayLike = PAPER_WEIGHTS,
) -> NDArray[np.float64]:
    """Eq. (20): ``f_z = β1 f_safe + β2 f_smooth + β3 f_coherence + β4 f_dynamic``, ``(N,)`` in [0, 1].

    ``Σβ = 1``, ``β >= 0`` (ValueError otherwise). The sub-costs have different units, so each is first
    normalised across the candidates (:func:`normalise_cost`: divided by its max, all-zero stays 0).
    """
    w = _weights(weights)
    fs = [_vector(f, name) for f, name in zip((f_safe, f_smooth, f_coherence, f_dynamic),
                                              ("f_safe", "f_smooth", "f_coherence", "f_dynamic"))]
    if len({f.size for f in fs}) != 1:
        raise ValueError(f"sub-costs must have equal lengths, got {[f.size for f in fs]}")
    for f, name in zip(fs, ("f_safe", "f_smooth", "f_coherence", "f_dynamic")):
        if (f < 0).any():
            raise ValueError(f"{name} must be >= 0, got {f.tolist()}")
    return _total(fs, w)


def _total(fs: list[NDArray], w: NDArray) -> NDArray:
    return w[0] * _normalise(fs[0]) + w[1] * _normalise(fs[1]) + w[2] * _normalise(fs[2]) + w[3] * _normalise(fs[3])


class Selection(NamedTuple):
    """The chosen candidate: ``index``; ``fallback`` True when no candidate was feasible."""

    index: int
    fallback: bool


def select_candidate(total: ArrayLike, feasible: ArrayLike | None = None) -> Selection:
    """Least total cost (eq. (20)) among the feasible candidates; the least overall, flagged, if none is.

    Ties go to the lowest index. ``feasible`` ``(N,)`` bool, default all True.
    """
    t = _vector(total, "total")
    if feasible is None:
        return Selection(int(t.argmin()), False)
    f = np.asarray(feasible)
    if f.shape != t.shape or f.dtype != np.bool_:
        raise ValueError(f"feasible must be a bool array of shape {t.shape}, got {f.dtype} {f.shape}")
    return _select(t, f)


def _select(t: NDArray, f: NDArray) -> Selection:
    if f.any():
        return Selection(int(np.where(f, t, np.inf).argmin()), False)
    return Selection(int(t.argmin()), True)


# ------------------------------------------------------------------------------ one planning step
@dataclass(frozen=True)
class ClusterEvaluation:
    """Everything one planning step computed; arrays are read-only, candidates in the order of omegas."""

    candidates: NDArray[np.float64]  # (N, P, 2) world metres
    omegas: NDArray[np.float64]  # (N,) metres
    alpha: float  # radians, eq. (7)
    dx: float  # metres, eq. (1)
    collision: NDArray[np.int_]  # (N,) R of eq. (8)
    f_safe: NDArray[np.float64]  # (N,) eq. (8)
    f_smooth: NDArray[np.float64]  # (N,) eq. (10), 1/m
    f_coherence: NDArray[np.float64]  # (N,) eq. (12)
    f_dynamic: NDArray[np.float64]  # (N,) eq. (19)
    total: NDArray[np.float64]  # (N,) eq. (20)
    feasible: NDArray[np.bool_]  # (N,) eq. (11) constraint
    index: int  # chosen candidate
    fallback: bool  # True: no candidate was feasible, `index` is the least-cost one
    max_curvature: NDArray[np.float64]  # (N,) 1/m, analytic, at the samples
    max_deflection: NDArray[np.float64]  # (N,) radians, eq. (11)
    dynamic: DynamicSafety

    @property
    def chosen(self) -> NDArray[np.float64]:
        """The chosen candidate, ``(P, 2)`` world metres."""
        return self.candidates[self.index]


def evaluate_cluster(
    start: ArrayLike,
    threat_center: ArrayLike,
    omegas: ArrayLike,
    route: ArrayLike,
    obstacles: ArrayLike,
    threats: ArrayLike,
    *,
    uav_radius: float,
    uav_heading: float | None = None,
    num_points: int = DEFAULT_NUM_POINTS,
    sigma: float = SIGMA,
    normalisation: Normalisation = "standard",
    theta_max: float | None = math.pi / 2,
    lambda1: float = 0.5,
    lambda2: float = 0.5,
    coherence_span: Literal["start_to_mid", "start_to_end"] = "start_to_mid",
    coherence_points: int = DEFAULT_COHERENCE_POINTS,
    weights: ArrayLike = PAPER_WEIGHTS,
    v0: float = V0,
    v_sign: float = V_K,
    a_lat_max: float = A_LAT_MAX,
    k_safe: float = K_SAFE,
    v_k: float = V_K,
    a_max: float = A_LAT_MAX,
    acceleration_history: ArrayLike | None = None,
    filter_sigma: float = 1.0,
    moving_threats: Literal["current", "predicted"] = "current",
    map_size: float | None = None,
) -> ClusterEvaluation:
    """One planning step of the paper: the cluster (eqs. (1)-(7)), the four costs (8)-(19), (20), select.

    ``start`` O and ``threat_center`` (the sudden threat the cluster surrounds), ``omegas`` metres (see
    :func:`paper_omegas`), ``route`` ``(M, 2)``, ``obstacles`` ``(K, 3)``, ``threats`` ``(T, 5)`` (all
    visible threats, the surrounded one included). ``uav_heading`` (radians; default the centre line)
    only breaks the near-edge tie of :func:`swept_near_edges`. ``theta_max`` (radians, None: no
    deflection constraint) defines ``feasible``. ``coherence_span`` is the span of eq. (12),
    ``coherence_points`` its samples. ``acceleration_history`` ``(H, N)``: raw accelerations of the
    previous planning steps of this cluster (``result.dynamic.acceleration``), oldest first.
    ``moving_threats``: "current" (the paper) tests moving threats in R at their current position;
    "predicted" (our extension, :func:`predicted_collision_indicator`) tests them in space-time at ``v0``.
    ``map_size`` (our extension; None, the paper: no edge): side of the square map [0, map_size]^2 (m); a
    candidate that comes closer than ``uav_radius`` to its edge collides (R = 1).
    """
    o = _point(start, "start")
    alpha, dx = cluster_frame(o, threat_center)
    w = _vector(omegas, "omegas").copy()
    n = w.size
    p = _num_points(num_points)
    pc = _num_points(coherence_points)
    route_arr = _route(route)
    obs = _rows(obstacles, "obstacles", 3, 2)
    thr = _rows(threats, "threats", 5, 4)
    pad = _scalar(uav_radius, "uav_radius", low=0.0)
    heading = alpha if uav_heading is None else _scalar(uav_heading, "uav_heading")
    if normalisation not in ("standard", "printed", "unit_sum"):
        raise ValueError(f"normalisation must be 'standard', 'printed' or 'unit_sum', got {normalisation!r}")
    l1 = _scalar(lambda1, "lambda1", low=0.0)
    l2 = _scalar(lambda2, "lambda2", low=0.0)
    if abs(l1 + l2 - 1.0) > 1e-9:
        raise ValueError(f"lambda1 + lambda2 must equal 1 (eq. (12)), got {l1} + {l2} = {l1 + l2}")
    if coherence_span not in ("start_to_mid", "start_to_end"):
        raise ValueError(f"coherence_span must be 'start_to_mid' or 'start_to_end', got {coherence_span!r}")
    wts = _weights(weights)
    hist = _history(acceleration_history, n)
    if theta_max is not None:
        theta_max = _scalar(theta_max, "theta_max", low=0.0)
        if theta_max > math.pi:
            raise ValueError(f"theta_max must be in [0, pi] radians, got {theta_max}")
    dyn_pars = _dynamic_params(pad, heading, v0, v_sign, a_lat_max, k_safe, v_k, a_max, filter_sigma)
    side = None if map_size is None else _scalar(map_size, "map_size", low=0.0, strict=True)

    # cluster, eqs. (1), (2), (7)
    a, b = cubic_coefficients(w, dx)
    x = _linspace(END_FACTOR * dx, p)
    y, dy, d2y = _cubic_eval(a, b, x)
    pts = _rotate(o, alpha, x[None, :], y)
    max_curv = np.sqrt(_curvature_sq(dy, d2y).max(axis=1))

    # static safety, eqs. (8)-(9)
    if moving_threats not in ("current", "predicted"):
        raise ValueError(f"moving_threats must be 'current' or 'predicted', got {moving_threats!r}")
    in_place = thr if moving_threats == "current" else thr[np.hypot(thr[:, 2], thr[:, 3]) == 0.0]
    circles = np.concatenate([in_place[:, [0, 1, 4]], obs], axis=0)
    segs = _segs(pts)
    r_ind = _collision_indicator(pts, circles, pad, segs)
    if moving_threats == "predicted":
        r_ind = r_ind | _predicted_collision(pts, thr, pad, v0)
    if side is not None:
        r_ind = r_ind | ((pts < pad) | (pts > side - pad)).any(axis=(1, 2))
    kernel = gaussian_kernel(sigma, n // 2, normalisation)
    f_safe = _static_safety(r_ind.astype(float), kernel, 1.0)

    # smoothness and deflection, eqs. (10)-(11)
    f_smooth = _smoothness(a, b, dx)
    max_defl = _max_deflection(pts, segs)
    feasible = np.ones(n, dtype=bool) if theta_max is None else max_defl <= theta_max

    # consistency, eq. (12), on its own samples of the span
    xc = _linspace((1.0 if coherence_span == "start_to_mid" else END_FACTOR) * dx, pc)
    yc, dyc, _ = _cubic_eval(a, b, xc)
    f_coh = _consistency(_rotate(o, alpha, xc[None, :], yc), alpha + np.arctan(dyc), route_arr, l1, l2)

    # dynamic safety, eqs. (13)-(19)
    dyn = _dynamic_safety(pts, thr, f_safe, max_curv, hist, segs=segs, **dyn_pars)

    # total and selection, eq. (20)
    total = _total([f_safe, f_smooth, f_coh, dyn.f_dynamic], wts)
    sel = _select(total, feasible)
    _readonly(pts, w, r_ind, f_safe, f_smooth, f_coh, total, feasible, max_curv, max_defl,
              dyn.f_dynamic, dyn.acceleration, dyn.acceleration_filtered, dyn.delta_s, dyn.s_g, dyn.v_lim,
              dyn.threat_index)
    return ClusterEvaluation(pts, w, alpha, dx, r_ind, f_safe, f_smooth, f_coh, dyn.f_dynamic, total, feasible,
                             sel.index, sel.fallback, max_curv, max_defl, dyn)
