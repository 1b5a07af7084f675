"""The global route: occupancy grid, A* (paper sec. 4.2), shortcutting, smoothing, and `Route`.

This module owns everything between the known circular obstacles of a map and the smooth reference path the
UAV follows: `occupancy_grid` rasterises the obstacles, `astar` finds the optimal 8-connected cell path,
`shortcut` removes redundant vertices by line of sight, and `plan_route` smooths, verifies and resamples the
result into a `Route` (arc length, tangents, headings, curvature, projection of a point onto the route).

World frame: x right, y up, metres; the map is the square [0, world_size]^2. Obstacles are an (K, 3) float
array of circles (x, y, r) in metres. Grid cells are indexed [ix, iy] with centres
((ix + 0.5) * resolution, (iy + 0.5) * resolution).
"""

from __future__ import annotations

import functools
import heapq
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import make_interp_spline

from uav_threat_env.geometry import inv_len2, segment_sq_dist

_SQRT2 = math.sqrt(2.0)
_TOL = 1e-9  # m, floating-point slack of the clearance and in-map checks
_DENSE_STEP = 0.05  # m of spline parameter between the samples used to integrate arc length
_ARC_STEP = 0.05  # rad, largest turn between consecutive vertices of a rounded corner
_DENSIFY = (2, 4, 8)  # spline fallbacks: each shortcut segment split into this many equal pieces
_ARC_FRACTIONS = (1.0, 0.25)  # arc fallbacks: tangent length as a fraction of half the shorter segment
_TINY = np.finfo(float).tiny
_FAR = (1.0 + 1e-9) ** 2  # squared-distance margin of _keeps_clearance, far above rounding (~1e-16)
_RASTER_CHUNK = 1 << 20  # cells tested at once by occupancy_grid (bounds its memory)


def occupancy_grid(obstacles, world_size: float, resolution: float, inflation: float) -> np.ndarray:
    """Boolean grid (n, n), n = ceil(world_size / resolution), indexed [ix, iy]; True = blocked.

    A cell is blocked when its centre lies within r + inflation (m) of a circle's centre, or closer than
    `inflation` (m) to the map edge (centres outside the map are therefore blocked too).
    """
    obstacles = _as_obstacles(obstacles)
    _require_positive(world_size=world_size, resolution=resolution)
    if not inflation >= 0.0:
        raise ValueError(f"inflation must be >= 0 m, got {inflation!r}")
    n = math.ceil(world_size / resolution - _TOL)
    centres = (np.arange(n) + 0.5) * resolution
    near_edge = np.minimum(centres, world_size - centres) < inflation
    blocked = near_edge[:, None] | near_edge[None, :]
    if not len(obstacles):
        return blocked
    # Each circle over a window of cells around it holding every cell within reach, all circles of a chunk
    # at once (work and memory ~ the circles, not K n^2); cells outside a window fail the test anyway.
    reach = obstacles[:, 2] + inflation
    reach2 = reach * reach
    span = min(math.ceil(2.0 * float(reach.max()) / resolution) + 3, n)
    first = np.floor((obstacles[:, :2] - reach[:, None]) / resolution - 0.5).astype(np.int64) - 1
    first = np.zeros_like(first) if span == n else first
    window = np.arange(span)
    chunk = max(1, _RASTER_CHUNK // (span * span))
    for k0 in range(0, len(obstacles), chunk):
        cells = np.clip(first[k0 : k0 + chunk, :, None] + window, 0, n - 1)  # (k, 2, span) cell indices
        dx = centres[cells[:, 0]] - obstacles[k0 : k0 + chunk, 0, None]
        dy = centres[cells[:, 1]] - obstacles[k0 : k0 + chunk, 1, None]
        k, i, j = np.nonzero((dx * dx)[:, :, None] + (dy * dy)[:, None, :] <= reach2[k0 : k0 + chunk, None, None])
        blocked[cells[k, 0, i], cells[k, 1, j]] = True
    return blocked


def astar(occupancy, start_cell, goal_cell) -> tuple[list[tuple[int, int]] | None, float]:
    """A* (F = G + H) on an 8-connected grid; returns (cells start..goal, cost in cells) or (None, inf).

    Step costs are 1 (orthogonal) and sqrt(2) (diagonal); H is `octile_distance`, which is admissible and
    consistent for these costs, so every cell is expanded at most once (closed set, lazy deletion of stale
    heap entries). Corner rule: a diagonal step is forbidden when both orthogonal cells it passes between
    are blocked (it would cross a diagonal wall); it is allowed past a single blocked corner. Ties in F are
    broken toward smaller H (larger G). Returns (None, inf) when start or goal is blocked or unreachable.
    """
    occupancy = np.asarray(occupancy, dtype=bool)
    if occupancy.ndim != 2:
        raise ValueError(f"occupancy must be a 2-D grid, got shape {occupancy.shape}")
    nx, ny = occupancy.shape
    for name, cell in (("start_cell", start_cell), ("goal_cell", goal_cell)):
        if len(cell) != 2 or not (0 <= cell[0] < nx and 0 <= cell[1] < ny):
            raise ValueError(f"{name} must be (ix, iy) with 0 <= ix < {nx}, 0 <= iy < {ny}, got {cell!r}")
    # Flat indices into the grid padded by one blocked cell on each side: no bounds checks in the loop.
    w = ny + 2
    padded = np.ones((nx + 2, w), dtype=bool)
    padded[1:-1, 1:-1] = occupancy
    blocked = padded.tobytes()  # 1 = blocked; bytes index faster than a list and cost nothing to make
    start = (int(start_cell[0]) + 1) * w + int(start_cell[1]) + 1
    goal = (int(goal_cell[0]) + 1) * w + int(goal_cell[1]) + 1
    if blocked[start] or blocked[goal]:
        return None, math.inf
    x0, y0 = nx - 1 - int(goal_cell[0]), ny - 1 - int(goal_cell[1])  # the goal's window of the H table
    h = []
    for row in _octile_rows(nx, ny)[x0 : x0 + nx + 2]:
        h += row[y0 : y0 + w]
    # g is -inf for closed and blocked cells, so one comparison `ng < g[j]` both skips them and relaxes.
    closed = -math.inf
    g = [math.inf] * len(blocked)
    for j in np.flatnonzero(padded).tolist():
        g[j] = closed
    orthogonal = (w, -w, 1, -1)
    diagonal = ((w + 1, w, 1), (w - 1, w, -1), (-w + 1, -w, 1), (-w - 1, -w, -1))  # (step, orth a, orth b)
    g[start] = 0.0
    parent = [-1] * len(blocked)
    heap = [(h[start], h[start], start)]
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        i = pop(heap)[2]
        gi = g[i]
        if gi == closed:
            continue
        if i == goal:
            break
        g[i] = closed
        ng = gi + 1.0
        for d in orthogonal:
            j = i + d
            if ng < g[j]:
                g[j] = ng
                parent[j] = i
                hj = h[j]
                push(heap, (ng + hj, hj, j))
        ng = gi + _SQRT2
        for d, a, b in diagonal:
            j = i + d
            if ng < g[j] and not (blocked[i + a] and blocked[i + b]):
                g[j] = ng
                parent[j] = i
                hj = h[j]
                push(heap, (ng + hj, hj, j))
    else:
        return None, math.inf

    path = []
    i = goal
    while i != -1:
        ix, iy = divmod(i, w)
        path.append((ix - 1, iy - 1))
        i = parent[i]
    path.reverse()
    return path, g[goal]


@functools.lru_cache(maxsize=8)
def _octile_rows(nx: int, ny: int) -> tuple[list[float], ...]:
    """`octile_distance` of every cell offset (dx, dy), |dx| <= nx, |dy| <= ny, as rows of Python floats at
    [nx + dx][ny + dy]: A*'s H over the padded grid for a goal cell (gx, gy) is the window starting at
    [nx - 1 - gx][ny - 1 - gy], made once per grid size; a window of list rows is copied without
    converting a float (an array's ``tolist`` converts every one, each search)."""
    table = octile_distance(np.arange(-nx, nx + 1)[:, None], np.arange(-ny, ny + 1)[None, :])
    return tuple(table.tolist())


def octile_distance(dx, dy) -> np.ndarray:
    """A*'s heuristic H: octile distance in cells for cell offsets dx, dy (arrays, broadcast together).

    The cost of the cheapest 8-connected move sequence on an empty grid: max + (sqrt(2) - 1) * min of |dx|, |dy|.
    """
    dx, dy = np.abs(dx), np.abs(dy)
    return np.maximum(dx, dy) + (_SQRT2 - 1.0) * np.minimum(dx, dy)


def shortcut(points, obstacles, clearance: float) -> np.ndarray:
    """Greedy line-of-sight shortcut of a polyline (P, 2) m; returns the kept vertices (Q, 2), Q <= P.

    From each kept vertex, jump to the farthest later vertex whose straight segment keeps `clearance` (m)
    from every circle boundary (tested for all candidate segments and circles at once). The segment to the
    next vertex is always accepted: the input polyline is taken as clear (A* polylines of `plan_route` are,
    by the choice of inflation). First and last vertices are kept.
    """
    points = np.asarray(points, dtype=float)
    obstacles = _as_obstacles(obstacles)
    keep = [0]
    last = len(points) - 1
    while keep[-1] < last:
        i = keep[-1]
        ends = points[i + 1 :]
        clear = _segment_clearance(np.broadcast_to(points[i], ends.shape), ends, obstacles) >= clearance
        reachable = np.flatnonzero(clear)
        keep.append(i + 1 + int(reachable[-1]) if reachable.size else i + 1)
    return points[keep]


@dataclass(frozen=True, eq=False)
class Route:
    """A route resampled uniformly by arc length; all arrays are read-only.

    points (M, 2) m, M >= 2; s (M,) arc length in m from 0 to `length`; tangents (M, 2) unit vectors;
    headings (M,) rad, atan2 of the tangent; curvature (M,) signed 1/m, positive turning left (CCW);
    raw (R, 2) the A* polyline in m (for rendering); smoothing names how the route was smoothed (see
    `plan_route`); length in m.
    """

    points: np.ndarray
    s: np.ndarray
    tangents: np.ndarray
    headings: np.ndarray
    curvature: np.ndarray
    raw: np.ndarray
    smoothing: str
    length: float = field(init=False)
    # Per segment [x0, y0, dx, dy, 1/length^2, s0, ds] as Python floats, for the windowed `project`.
    _segments: list = field(init=False, repr=False)

    def __post_init__(self):
        for name in ("points", "s", "tangents", "headings", "curvature", "raw"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        m = len(self.s)
        if m < 2 or self.points.shape != (m, 2) or self.tangents.shape != (m, 2):
            raise ValueError(f"points and tangents must be (M, 2) and s (M,) with M >= 2, got "
                             f"{self.points.shape}, {self.tangents.shape}, {self.s.shape}")
        if self.headings.shape != (m,) or self.curvature.shape != (m,):
            raise ValueError(f"headings and curvature must be ({m},), got "
                             f"{self.headings.shape}, {self.curvature.shape}")
        object.__setattr__(self, "length", float(self.s[-1]))
        d = np.diff(self.points, axis=0)
        inv_len2 = 1.0 / np.maximum(np.einsum("ij,ij->i", d, d), _TINY)
        seg = np.column_stack([self.points[:-1], d, inv_len2, self.s[:-1], np.diff(self.s)])
        object.__setattr__(self, "_segments", seg.tolist())

    @classmethod
    def from_spline(cls, waypoints, spacing: float = 0.5, *, raw=None, smoothing: str = "spline") -> Route:
        """Natural cubic spline through waypoints (W, 2) m on the chord-length parameter, resampled by arc length.

        `make_interp_spline(k=3, bc_type="natural")`: it passes exactly through every waypoint (start and goal
        included), is C2, is the interpolant of least bending energy for its parameter (the paper's smoothness
        cost, eq. (10), integrates curvature squared), and gives analytic derivatives, from which tangents and
        curvature come. Arc length is the integral of the speed |dr/du| (trapezoid, every 0.05 m of u).
        `raw` defaults to the waypoints. Raises ValueError if the spline has a cusp (speed < 1e-6).
        """
        waypoints = _as_polyline("waypoints", waypoints)
        _require_positive(spacing=spacing)
        return cls._from_spline(waypoints, spacing, waypoints if raw is None else raw, smoothing)

    @classmethod
    def _from_spline(cls, waypoints: np.ndarray, spacing: float, raw: np.ndarray, smoothing: str) -> Route:
        """`from_spline` for checked arguments (the candidates of `plan_route`)."""
        u = _cumulative(_row_norms(np.diff(waypoints, axis=0)))
        spline = make_interp_spline(u, waypoints, k=3, bc_type="natural", axis=0, check_finite=False)
        u_dense = np.linspace(0.0, u[-1], math.ceil(u[-1] / _DENSE_STEP) + 1)
        speed = _row_norms(spline(u_dense, 1))
        if speed.min() < 1e-6:
            raise ValueError(f"the spline has a cusp at u = {u_dense[np.argmin(speed)]:.3f} m")
        s_dense = _cumulative(0.5 * (speed[1:] + speed[:-1]) * np.diff(u_dense))
        s = np.linspace(0.0, s_dense[-1], math.ceil(s_dense[-1] / spacing) + 1)
        us = np.interp(s, s_dense, u_dense)
        points, d1, d2 = spline(us), spline(us, 1), spline(us, 2)
        points[0], points[-1] = waypoints[0], waypoints[-1]
        norm = _row_norms(d1)
        tangents = d1 / norm[:, None]
        curvature = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / norm**3
        return cls(points, s, tangents, np.arctan2(tangents[:, 1], tangents[:, 0]), curvature, raw, smoothing)

    @classmethod
    def from_polyline(cls, vertices, spacing: float = 0.5, *, raw=None, smoothing: str = "polyline") -> Route:
        """A polyline (V, 2) m resampled by arc length; tangents are the directions of the segments holding
        the samples.

        Curvature is the finite difference d(heading)/ds of the unwrapped sample headings (np.gradient): ~1/R
        on a finely discretised arc of radius R; a corner of turn theta shows as about theta / (2 * spacing)
        at the two samples around it. `raw` defaults to the vertices.
        """
        vertices = _as_polyline("vertices", vertices)
        _require_positive(spacing=spacing)
        seg = np.diff(vertices, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        cum = _cumulative(seg_len)
        s = np.linspace(0.0, cum[-1], math.ceil(cum[-1] / spacing) + 1)
        points = np.stack([np.interp(s, cum, vertices[:, 0]), np.interp(s, cum, vertices[:, 1])], -1)
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        tangents = seg[k] / seg_len[k, None]
        headings = np.arctan2(tangents[:, 1], tangents[:, 0])
        return cls(points, s, tangents, headings, np.gradient(np.unwrap(headings), s),
                   vertices if raw is None else raw, smoothing)

    def point_at(self, s) -> np.ndarray:
        """Point(s) (..., 2) m at arc length s m, linear between samples; s is clipped to [0, length]."""
        s = self._clip(s)
        return _pair(np.interp(s, self.s, self.points[:, 0]), np.interp(s, self.s, self.points[:, 1]))

    def tangent_at(self, s) -> np.ndarray:
        """Unit tangent(s) (..., 2) at arc length s m, normalised linear blend of the sample tangents;
        s is clipped to [0, length]."""
        s = self._clip(s)
        t = _pair(np.interp(s, self.s, self.tangents[:, 0]), np.interp(s, self.s, self.tangents[:, 1]))
        return t / np.sqrt(np.add.reduce(t * t, axis=-1, keepdims=True))  # np.linalg.norm's sum, undispatched

    def _clip(self, s) -> np.ndarray:
        """s clipped to [0, length], as float64 (two ufuncs: `np.clip`'s wrapper costs more than the work)."""
        return np.minimum(np.maximum(np.asarray(s, dtype=float), 0.0), self.length)

    def project(self, p, hint: int | None = None, window: int = 8) -> tuple[float, float, int]:
        """Nearest point on the route polyline to p (x, y) m: returns (s m, lateral m, segment index i).

        lateral is the signed distance, positive left of the route's direction; i is the segment
        points[i] -> points[i + 1] holding the nearest point (pass it back as `hint` next step). With a hint,
        only segments hint - window .. hint + window are searched (the nearest point within that window);
        without, all segments.
        """
        x, y = float(p[0]), float(p[1])
        if hint is None:
            return self._project_all(x, y)
        last = len(self.s) - 2
        if not 0 <= hint <= last:
            raise ValueError(f"hint must be a segment index in [0, {last}], got {hint!r}")
        if window < 0:
            raise ValueError(f"window must be >= 0 segments, got {window!r}")
        lo = max(int(hint) - window, 0)
        best = math.inf
        for i, (ax, ay, dx, dy, inv_l2, s0, ds) in enumerate(self._segments[lo : hint + window + 1], lo):
            rx, ry = x - ax, y - ay
            t = (rx * dx + ry * dy) * inv_l2
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            ex, ey = rx - t * dx, ry - t * dy
            d2 = ex * ex + ey * ey
            if d2 < best:
                best, bi, bs, cross = d2, i, s0 + t * ds, dx * ry - dy * rx
        lateral = math.sqrt(best)
        return bs, lateral if cross >= 0.0 else -lateral, bi

    def _project_all(self, x: float, y: float) -> tuple[float, float, int]:
        a = self.points[:-1]
        d = np.diff(self.points, axis=0)
        r = np.array([x, y]) - a
        t = np.clip(np.einsum("ij,ij->i", r, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        e = r - t[:, None] * d
        i = int(np.argmin(np.einsum("ij,ij->i", e, e)))
        lateral = math.hypot(e[i, 0], e[i, 1])
        cross = d[i, 0] * r[i, 1] - d[i, 1] * r[i, 0]
        s = self.s[i] + t[i] * (self.s[i + 1] - self.s[i])
        return float(s), lateral if cross >= 0.0 else -lateral, i


def plan_route(obstacles, start, goal, world_size: float, *, clearance: float, resolution: float,
               spacing: float = 0.5) -> Route | None:
    """Plan a smooth route from start to goal (x, y) m keeping `clearance` m from every obstacle boundary.

    The grid is inflated by clearance + resolution * sqrt(2) / 2: every point of a segment between two
    adjacent free cell centres, and of the segment from start (goal) to its own cell centre, is within
    resolution * sqrt(2) / 2 of a free centre, so the A* polyline keeps `clearance` and stays in the map.
    A* runs between the cells holding start and goal; the polyline start, cell centres..., goal (see
    `_attach_endpoints`) is shortcut, then smoothed by the first of these that keeps `clearance` at every
    sample and stays in the map (named in `Route.smoothing`):
      "spline"     natural cubic spline through the shortcut vertices (`Route.from_spline`);
      "spline/k"   the same through the shortcut polyline with each segment split into k (k = 2, 4, 8);
      "arcs/f"     corners rounded by circular arcs of tangent length f * half the shorter segment (f = 1, 0.25);
      "polyline"   the shortcut polyline itself, clear by construction of `shortcut`.
    A spline with a cusp counts as failed. Samples are spaced length / (M - 1) <= `spacing` m apart. Any
    Route returned has every sample inside the map and >= clearance from every circle boundary (to 1e-9 m).
    Returns None when start or goal lies in a blocked cell or no path exists.
    """
    obstacles = _as_obstacles(obstacles)
    _require_positive(world_size=world_size, resolution=resolution, spacing=spacing)
    if not clearance >= 0.0:
        raise ValueError(f"clearance must be >= 0 m, got {clearance!r}")
    start, goal = _as_point("start", start, world_size), _as_point("goal", goal, world_size)
    if (start == goal).all():
        raise ValueError(f"start and goal must differ, both are {start.tolist()}")

    occupancy = occupancy_grid(obstacles, world_size, resolution, clearance + resolution * _SQRT2 / 2)
    n = occupancy.shape[0]
    cells, _ = astar(occupancy, _cell_of(start, resolution, n), _cell_of(goal, resolution, n))
    if cells is None:
        return None
    raw = _attach_endpoints((np.array(cells, dtype=float) + 0.5) * resolution, start, goal, obstacles, clearance)

    waypoints = shortcut(raw, obstacles, clearance)
    for route in _smoothing_candidates(waypoints, raw, spacing):
        if _keeps_clearance(route.points, obstacles, clearance, world_size):
            return route
    raise RuntimeError("the shortcut polyline failed its own clearance check")  # unreachable by construction


def _attach_endpoints(centres: np.ndarray, start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray,
                      clearance: float) -> np.ndarray:
    """The A* polyline in m: start replaces the first cell centre when its segment to the second keeps
    `clearance`, else it is joined to its own cell centre (clear by the inflation); likewise for goal."""
    n = len(centres)
    if n > 2:  # the two tests do not depend on each other: one call
        clear = _segment_clearance(np.array((start, centres[-2])), np.array((centres[1], goal)), obstacles)
        centres = centres[int(clear[0] >= clearance) : n - int(clear[1] >= clearance)]
    else:
        if n > 1 and _segment_clearance(start[None], centres[1:2], obstacles)[0] >= clearance:
            centres = centres[1:]
        if len(centres) > 1 and _segment_clearance(centres[-2:-1], goal[None], obstacles)[0] >= clearance:
            centres = centres[:-1]
    return _drop_repeats(np.vstack([start, centres, goal]))


def _smoothing_candidates(waypoints: np.ndarray, raw: np.ndarray, spacing: float):
    """Routes from the smoothest to the guaranteed one, in the order documented in `plan_route`."""
    for k in (1, *_DENSIFY):
        try:
            yield Route._from_spline(_densify(waypoints, k), spacing, raw, "spline" if k == 1 else f"spline/{k}")
        except ValueError:  # the spline has a cusp: a corner, not a smooth candidate
            continue
    for f in _ARC_FRACTIONS:
        yield Route.from_polyline(_round_corners(waypoints, f), spacing, raw=raw, smoothing=f"arcs/{f:g}")
    yield Route.from_polyline(waypoints, spacing, raw=raw, smoothing="polyline")


def _densify(vertices: np.ndarray, k: int) -> np.ndarray:
    """The polyline with each segment split into k equal pieces (k = 1: unchanged)."""
    f = np.arange(k)[None, :, None] / k
    inner = vertices[:-1, None, :] + f * np.diff(vertices, axis=0)[:, None, :]
    return np.vstack([inner.reshape(-1, 2), vertices[-1:]])


def _round_corners(vertices: np.ndarray, fraction: float) -> np.ndarray:
    """The polyline with each corner replaced by a tangent circular arc, discretised every <= _ARC_STEP rad.

    The arc touches both segments at `fraction` of half the shorter adjacent segment from the corner.
    """
    seg = np.diff(vertices, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    unit = seg / seg_len[:, None]
    out = [vertices[:1]]
    for i in range(1, len(vertices) - 1):
        a, b = unit[i - 1], unit[i]
        cross, dot = a[0] * b[1] - a[1] * b[0], float(a @ b)
        turn = math.atan2(abs(cross), dot)  # rad, in [0, pi]
        if turn < 1e-9:
            continue
        t = fraction * 0.5 * min(seg_len[i - 1], seg_len[i])  # m, corner to tangent point
        radius = t / math.tan(turn / 2)
        side = 1.0 if cross > 0 else -1.0  # centre left (CCW turn) or right of a
        p0 = vertices[i] - t * a
        centre = p0 + side * radius * np.array([-a[1], a[0]])
        phi = side * np.linspace(0.0, turn, math.ceil(turn / _ARC_STEP) + 1)
        r0 = p0 - centre
        c, s = np.cos(phi), np.sin(phi)
        out.append(centre + np.stack([c * r0[0] - s * r0[1], s * r0[0] + c * r0[1]], -1))
    out.append(vertices[-1:])
    return _drop_repeats(np.vstack(out))


def _drop_repeats(vertices: np.ndarray) -> np.ndarray:
    """The polyline without consecutive repeated vertices."""
    return vertices[np.concatenate(([True], np.any(np.diff(vertices, axis=0) != 0.0, axis=1)))]


def arc_lengths(points) -> np.ndarray:
    """(M,) distance along a (M, 2) polyline from its first point to each point (m)."""
    return _cumulative(np.linalg.norm(np.diff(points, axis=0), axis=1))


def _row_norms(v: np.ndarray) -> np.ndarray:
    """(N,) Euclidean norms of the rows of (N, 2) v: ``np.linalg.norm(v, axis=1)``'s own computation
    (sqrt of the summed squares), without its per-call dispatch, since the spline calls it on every candidate."""
    return np.sqrt(np.add.reduce(v * v, axis=1))


def _pair(x, y) -> np.ndarray:
    """(..., 2) array of x and y ((...) each): ``np.stack([x, y], -1)`` without its per-call checks."""
    x = np.asarray(x)
    out = np.empty(x.shape + (2,))
    out[..., 0] = x
    out[..., 1] = y
    return out


def _cumulative(lengths: np.ndarray) -> np.ndarray:
    """Running sum starting at 0: (N,) lengths -> (N + 1,)."""
    return np.concatenate(([0.0], np.cumsum(lengths)))


def segment_distances(a: np.ndarray, b: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(S, K) distance (m) from each segment a[i] -> b[i] ((S, 2) each) to each of (K, 2) points."""
    ex = (b[:, 0] - a[:, 0])[:, None]
    ey = (b[:, 1] - a[:, 1])[:, None]
    return np.sqrt(segment_sq_dist(points[None, :, 0], points[None, :, 1], a[:, 0, None], a[:, 1, None], ex, ey,
                                   inv_len2(ex, ey)))


def nearest_vertex(polyline, point) -> int:
    """Index of the vertex of the (M, 2) polyline nearest to ``point`` (the first on a tie)."""
    d = np.asarray(polyline) - point
    return int(np.argmin(np.einsum("ij,ij->i", d, d)))


def distance_to_polyline(points, polyline) -> np.ndarray:
    """(N,) distance (m) from each of (N, 2) points to the nearest point of the (M >= 2, 2) polyline."""
    polyline = np.asarray(polyline, dtype=np.float64)
    return segment_distances(polyline[:-1], polyline[1:], np.asarray(points, dtype=np.float64)).min(axis=0)


def _segment_clearance(a: np.ndarray, b: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Smallest distance (S,) m from each segment a[i] -> b[i] to any circle boundary (inf with no circles)."""
    if not len(obstacles):
        return np.full(len(a), math.inf)
    return (segment_distances(a, b, obstacles[:, :2]) - obstacles[None, :, 2]).min(axis=1)


def _keeps_clearance(points: np.ndarray, obstacles: np.ndarray, clearance: float, world_size: float) -> bool:
    """True when every point (M, 2) m is inside the map and >= clearance m from every circle boundary."""
    if points.min() < -_TOL or points.max() > world_size + _TOL:
        return False
    if not len(obstacles):
        return True
    dx = points[:, None, 0] - obstacles[None, :, 0]
    dy = points[:, None, 1] - obstacles[None, :, 1]
    # np.hypot costs ~4x the squares: a pair whose squared distance exceeds (r + clearance)^2 by the factor
    # _FAR passes whatever the rounding, so only the other pairs are measured, as all of them were before.
    i, k = np.nonzero(dx * dx + dy * dy < _FAR * (obstacles[:, 2] + clearance) ** 2)
    return not len(i) or bool((np.hypot(dx[i, k], dy[i, k]) - obstacles[k, 2]).min() >= clearance - _TOL)


def _cell_of(point: np.ndarray, resolution: float, n: int) -> tuple[int, int]:
    """Grid cell (ix, iy) holding a point in the map; the far map edge belongs to the last cell."""
    ix, iy = np.minimum((point // resolution).astype(int), n - 1)
    return int(ix), int(iy)


def _as_obstacles(obstacles) -> np.ndarray:
    obstacles = np.asarray(obstacles, dtype=float)
    if obstacles.size == 0:
        obstacles = obstacles.reshape(0, 3)
    if obstacles.ndim != 2 or obstacles.shape[1] != 3:
        raise ValueError(f"obstacles must be an (K, 3) array of circles (x, y, r) m, got shape {obstacles.shape}")
    if not np.isfinite(obstacles).all() or (obstacles[:, 2] < 0.0).any():
        raise ValueError(f"obstacles must be finite with radius r >= 0 m, got {obstacles.tolist()}")
    return obstacles


def _as_polyline(name: str, vertices) -> np.ndarray:
    vertices = np.asarray(vertices, dtype=float)
    if vertices.ndim != 2 or vertices.shape[1] != 2 or len(vertices) < 2:
        raise ValueError(f"{name} must be an (N, 2) array with N >= 2, got shape {vertices.shape}")
    if not np.isfinite(vertices).all() or (np.diff(vertices, axis=0) == 0.0).all(axis=1).any():
        raise ValueError(f"{name} must be finite without consecutive repeats, got {vertices.tolist()}")
    return vertices


def _as_point(name: str, point, world_size: float) -> np.ndarray:
    point = np.asarray(point, dtype=float)
    if point.shape != (2,) or not ((point >= 0.0) & (point <= world_size)).all():
        raise ValueError(f"{name} must be (x, y) m in [0, {world_size}]^2, got {point.tolist()}")
    return point


def _require_positive(**values: float) -> None:
    for name, value in values.items():
        if not value > 0.0:
            raise ValueError(f"{name} must be > 0, got {value!r}")
