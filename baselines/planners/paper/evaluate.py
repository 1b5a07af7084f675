"""One planning step: the cluster (eqs. (1)-(7)), its four costs (8)-(19), the total (20) and the choice."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.planners.paper._checks import _history, _point, _readonly, _route, _rows, _scalar, _vector
from baselines.planners.paper._geometry import _linspace, _segs
from baselines.planners.paper.cluster import (
    END_FACTOR,
    _cubic_eval,
    _curvature_sq,
    _rotate,
    cluster_frame,
    cubic_coefficients,
)
from baselines.planners.paper.consistency import _consistency
from baselines.planners.paper.dynamic import DynamicSafety, _dynamic_safety
from baselines.planners.paper.parameters import PAPER_PARAMETERS, V0, CostParameters
from baselines.planners.paper.safety import _collision_indicator, _predicted_collision, _static_safety, gaussian_kernel
from baselines.planners.paper.smoothness import _max_deflection, _smoothness
from baselines.planners.paper.total import _select, _total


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
    v0: float = V0,
    acceleration_history: ArrayLike | None = None,
    map_size: float | None = None,
    params: CostParameters = PAPER_PARAMETERS,
) -> ClusterEvaluation:
    """One planning step of the paper: the cluster (eqs. (1)-(7)), the four costs (8)-(19), (20), select.

    ``start`` O and ``threat_center`` (the sudden threat the cluster surrounds), ``omegas`` metres (see
    :func:`paper_omegas`), ``route`` ``(M, 2)``, ``obstacles`` ``(K, 3)``, ``threats`` ``(T, 5)`` (all
    visible threats, the surrounded one included). ``uav_heading`` (radians; default the centre line)
    only breaks the near-edge tie of :func:`swept_near_edges`; ``v0`` is the UAV's speed (m/s) of eq. (13).
    ``acceleration_history`` ``(H, N)``: raw accelerations of the previous planning steps of this cluster
    (``result.dynamic.acceleration``), oldest first. ``map_size`` (our extension; None, the paper: no
    edge): side of the square map [0, map_size]^2 (m); a candidate that comes closer than ``uav_radius``
    to its edge collides (R = 1). Every constant comes from ``params`` (:class:`CostParameters`).
    """
    o = _point(start, "start")
    alpha, dx = cluster_frame(o, threat_center)
    w = _vector(omegas, "omegas").copy()
    n = w.size
    route_arr = _route(route)
    obs = _rows(obstacles, "obstacles", 3, 2)
    thr = _rows(threats, "threats", 5, 4)
    pad = _scalar(uav_radius, "uav_radius", low=0.0)
    heading = alpha if uav_heading is None else _scalar(uav_heading, "uav_heading")
    speed = _scalar(v0, "v0", low=0.0)
    hist = _history(acceleration_history, n)
    side = None if map_size is None else _scalar(map_size, "map_size", low=0.0, strict=True)

    # cluster, eqs. (1), (2), (7)
    a, b = cubic_coefficients(w, dx)
    x = _linspace(END_FACTOR * dx, params.num_points)
    y, dy, d2y = _cubic_eval(a, b, x)
    pts = _rotate(o, alpha, x[None, :], y)
    max_curv = np.sqrt(_curvature_sq(dy, d2y).max(axis=1))

    # static safety, eqs. (8)-(9)
    predicted = params.moving_threats == "predicted"
    in_place = thr[np.hypot(thr[:, 2], thr[:, 3]) == 0.0] if predicted else thr
    circles = np.concatenate([in_place[:, [0, 1, 4]], obs], axis=0)
    segs = _segs(pts)
    r_ind = _collision_indicator(pts, circles, pad, segs)
    if predicted:
        r_ind = r_ind | _predicted_collision(pts, thr, pad, speed)
    if side is not None:
        r_ind = r_ind | ((pts < pad) | (pts > side - pad)).any(axis=(1, 2))
    kernel = gaussian_kernel(params.sigma, n // 2, params.normalisation)
    f_safe = _static_safety(r_ind.astype(float), kernel, 1.0)

    # smoothness and deflection, eqs. (10)-(11)
    f_smooth = _smoothness(a, b, dx)
    max_defl = _max_deflection(pts, segs)
    feasible = np.ones(n, dtype=bool) if params.theta_max is None else max_defl <= params.theta_max

    # consistency, eq. (12), on its own samples of the span
    xc = _linspace((1.0 if params.coherence_span == "start_to_mid" else END_FACTOR) * dx, params.coherence_points)
    yc, dyc, _ = _cubic_eval(a, b, xc)
    f_coh = _consistency(_rotate(o, alpha, xc[None, :], yc), alpha + np.arctan(dyc), route_arr, params.lambda1,
                         params.lambda2)

    # dynamic safety, eqs. (13)-(19)
    dyn = _dynamic_safety(pts, thr, f_safe, max_curv, hist, pad, heading, speed, params, segs)

    # total and selection, eq. (20)
    total = _total([f_safe, f_smooth, f_coh, dyn.f_dynamic], params.weights, params.total_sum == "normalised")
    sel = _select(total, feasible)
    _readonly(pts, w, r_ind, f_safe, f_smooth, f_coh, total, feasible, max_curv, max_defl,
              dyn.f_dynamic, dyn.acceleration, dyn.acceleration_filtered, dyn.delta_s, dyn.s_g, dyn.v_lim,
              dyn.threat_index)
    return ClusterEvaluation(pts, w, alpha, dx, r_ind, f_safe, f_smooth, f_coh, dyn.f_dynamic, total, feasible,
                             sel.index, sel.fallback, max_curv, max_defl, dyn)
