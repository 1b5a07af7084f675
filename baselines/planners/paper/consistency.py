"""Section 3.3, eq. (12): the consistency cost, distance and heading difference to the route (reading 7 of
the package docstring)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.planners.paper._checks import _candidates, _lambdas, _route
from baselines.planners.paper._geometry import _BLOCK_PAIRS, _nearest_segment, _seg_terms
from uav_threat_env.geometry import segment_sq_dist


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
    l1, l2 = _lambdas(lambda1, lambda2)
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
    dist = np.sqrt(segment_sq_dist(flat[:, 0], flat[:, 1], aj[:, 0], aj[:, 1], ej[:, 0], ej[:, 1],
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
