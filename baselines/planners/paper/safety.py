"""Section 3.1, eqs. (8)-(9): the collision indicator R (and our predicted R for moving threats), the
Gaussian kernel and the static-safety cost (readings 3-4 of the package docstring)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.planners.paper._checks import _candidates, _rows, _scalar, _vector
from baselines.planners.paper._geometry import _Segs, _segs
from baselines.planners.paper.parameters import SIGMA, Normalisation
from uav_threat_env.geometry import inv_len2, segment_sq_dist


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
    d2 = segment_sq_dist(c[:, 0, None, None], c[:, 1, None, None], sg.ax, sg.ay, sg.ex, sg.ey,
                          inv_len2(sg.ex, sg.ey))  # (C, N, S)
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
