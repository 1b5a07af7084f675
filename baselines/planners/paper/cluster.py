"""Section 2, eqs. (1)-(7): the candidate cluster - its local frame, the cubics and their rotation to the world.

Candidate ``ω`` is ``y = a x^3 + b x^2`` in the frame with origin O = ``start`` and x-axis towards the threat
centre, sampled uniformly in local x over ``[0, 1.5 Δx]`` (readings 1-2 of the package docstring).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.planners.paper._checks import _num_points, _point, _scalar, _vector
from baselines.planners.paper._geometry import _linspace
from baselines.planners.paper.parameters import DEFAULT_NUM_POINTS

END_FACTOR = 1.5
"""The common end point A is at local x = 1.5 Δx (section 2)."""
MIN_DX = 1e-6
"""Smallest start-to-threat distance, metres, below which the cluster frame is undefined."""
SURROUND_RATIO = 2.5215297824912972
"""κ = sqrt(max_{u∈[0,1.5]} (1+2u)(1+3u²-2u³)) (max at u ≈ 1.16430): for Δx ≥ κ|ω| the candidate's
closest approach to the threat centre is exactly |ω|; for Δx < κ|ω| it is smaller."""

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
