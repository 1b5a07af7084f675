"""Section 3.4, eqs. (13)-(19): collision points on the threats' swept bands, the required and bounded
accelerations, the speed limits, the acceleration filter and the dynamic-safety cost (readings 8-14 of the
package docstring)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.planners.paper._checks import _candidates, _history, _point, _rows, _scalar, _vector
from baselines.planners.paper._geometry import _Segs, _segs
from baselines.planners.paper.parameters import A_LAT_MAX, K_SAFE, PAPER_PARAMETERS, V0, V_K, CostParameters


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
    acceleration_history: ArrayLike | None = None,
    params: CostParameters = PAPER_PARAMETERS,
) -> DynamicSafety:
    """Eqs. (13)-(19) for every candidate: the dynamic security cost against the moving threats.

    Per threat: collision points and Δs (:func:`collision_points`), ``S_c = r + uav_radius``, ``S0`` =
    UAV-threat centre distance, ``S_g`` (14), ``a`` (13) at speed ``v0`` (m/s), ``v_lim`` (15) from ``v_sm``
    (16, with ``max_curvature`` ``(N,)`` 1/m) and ``v_sa`` (17, with ``f_safe`` ``(N,)``), the bound (18),
    the cost (19); the constants from ``params``. Per candidate the threat with the largest cost is kept;
    its acceleration is smoothed over the previous planning steps ``acceleration_history`` ``(H, N)``
    (oldest first, may be None) with :func:`gaussian_filter_accelerations`, and (19) is evaluated with the
    smoothed value. Static, receding and unreached threats contribute 0.
    """
    pts = _candidates(candidates)
    n = pts.shape[0]
    thr = _rows(threats, "threats", 5, 4)
    fs = _vector(f_safe, "f_safe")
    kc = _vector(max_curvature, "max_curvature")
    if fs.size != n or kc.size != n:
        raise ValueError(f"f_safe and max_curvature must have {n} entries, got {fs.size} and {kc.size}")
    hist = _history(acceleration_history, n)
    return _dynamic_safety(pts, thr, fs, kc, hist, _scalar(uav_radius, "uav_radius", low=0.0),
                           None if heading is None else _scalar(heading, "heading"),
                           _scalar(v0, "v0", low=0.0), params)


def _dynamic_safety(pts: NDArray, thr: NDArray, fs: NDArray, kc: NDArray, hist: NDArray | None, uav_radius: float,
                    heading: float | None, v0: float, params: CostParameters,
                    segs: _Segs | None = None) -> DynamicSafety:
    a_max, filter_sigma = params.a_max, params.filter_sigma
    n = pts.shape[0]
    v_lim = speed_limit(curvature_speed(kc, params.a_lat_max), safety_speed(fs, params.k_safe, params.v_k),
                        params.v_sign)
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
