"""Tests of uav_threat_env.route: grid, A* against scipy's Dijkstra, shortcut, smoothing, Route geometry."""

import dataclasses
import heapq
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from uav_threat_env import route as route_module
from uav_threat_env.route import (
    Route,
    _round_corners,
    _row_norms,
    astar,
    occupancy_grid,
    octile_distance,
    plan_route,
    shortcut,
)

WORLD = 100.0  # m
RESOLUTION = 2.0  # m
CLEARANCE = 1.5  # m
TOL = 1e-9  # m


# ---------------------------------------------------------------- helpers built independently of the module


def grid_graph(blocked: np.ndarray) -> csr_matrix:
    """8-connected graph over free cells, node ix * ny + iy; diagonals between two blocked cells are cut."""
    nx, ny = blocked.shape
    rows, cols, weights = [], [], []
    for ix in range(nx):
        for iy in range(ny):
            if blocked[ix, iy]:
                continue
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    jx, jy = ix + dx, iy + dy
                    if (dx, dy) == (0, 0) or not (0 <= jx < nx and 0 <= jy < ny) or blocked[jx, jy]:
                        continue
                    if dx and dy and blocked[ix + dx, iy] and blocked[ix, iy + dy]:
                        continue
                    rows.append(ix * ny + iy)
                    cols.append(jx * ny + jy)
                    weights.append(math.sqrt(2.0) if dx and dy else 1.0)
    return csr_matrix((weights, (rows, cols)), shape=(nx * ny, nx * ny))


def random_grid(seed: int, n: int = 12, fraction: float = 0.15):
    """A grid with `fraction` of cells blocked and two distinct free cells."""
    rng = np.random.default_rng(seed)
    blocked = rng.random((n, n)) < fraction
    free = np.argwhere(~blocked)
    start, goal = free[rng.choice(len(free), 2, replace=False)]
    return blocked, tuple(int(v) for v in start), tuple(int(v) for v in goal)


def reference_astar(blocked: np.ndarray, start, goal):
    """A* as astar documents it, written plainly: F = G + H on (ix, iy) cells, H the octile distance, the
    heap ordered by (F, H, cell index ix * ny + iy), a closed set, a relaxation only when strictly cheaper,
    neighbours visited orthogonal (+x, -x, +y, -y) then diagonal (+x+y, +x-y, -x+y, -x-y)."""
    nx, ny = blocked.shape
    sqrt2 = math.sqrt(2.0)

    def h(cell):
        dx, dy = abs(cell[0] - goal[0]), abs(cell[1] - goal[1])
        return max(dx, dy) + (sqrt2 - 1.0) * min(dx, dy)

    def free(cell):
        return 0 <= cell[0] < nx and 0 <= cell[1] < ny and not blocked[cell]

    def key(cell):  # the padded grid's flat index orders cells as ix * ny + iy does
        return cell[0] * ny + cell[1]

    g, parent, closed = {start: 0.0}, {start: None}, set()
    heap = [(h(start), h(start), key(start), start)]
    moves = [((1, 0), 1.0), ((-1, 0), 1.0), ((0, 1), 1.0), ((0, -1), 1.0),
             ((1, 1), sqrt2), ((1, -1), sqrt2), ((-1, 1), sqrt2), ((-1, -1), sqrt2)]
    while heap:
        cell = heapq.heappop(heap)[3]
        if cell in closed:
            continue
        if cell == goal:
            path = []
            while cell is not None:
                path.append(cell)
                cell = parent[cell]
            return path[::-1], g[goal]
        closed.add(cell)
        for (dx, dy), cost in moves:
            nxt = (cell[0] + dx, cell[1] + dy)
            if not free(nxt) or nxt in closed:
                continue
            if dx and dy and not free((cell[0] + dx, cell[1])) and not free((cell[0], cell[1] + dy)):
                continue
            ng = g[cell] + cost
            if ng < g.get(nxt, math.inf):
                g[nxt], parent[nxt] = ng, cell
                heapq.heappush(heap, (ng + h(nxt), h(nxt), key(nxt), nxt))
    return None, math.inf


def random_map(seed: int, n_circles: int = 12, radii: tuple[float, float] = (3.0, 8.0)):
    """Circles (x, y, r) m with r in `radii` kept off a start near (0, 0) and a goal near (WORLD, WORLD)."""
    rng = np.random.default_rng(seed)
    start, goal = rng.uniform(3.0, 8.0, 2), WORLD - rng.uniform(3.0, 8.0, 2)
    circles = []
    while len(circles) < n_circles:
        x, y, r = *rng.uniform(0.0, WORLD, 2), rng.uniform(*radii)
        if min(math.dist((x, y), start), math.dist((x, y), goal)) > r + CLEARANCE + 3.0:
            circles.append((x, y, r))
    return np.array(circles), start, goal


def boundary_distance(points: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Distance (M,) m of each point to the nearest circle boundary."""
    centres = obstacles[None, :, :2]
    return (np.linalg.norm(points[:, None, :] - centres, axis=-1) - obstacles[None, :, 2]).min(axis=1)


def assert_route_safe(route: Route, obstacles: np.ndarray, clearance: float) -> None:
    assert np.all(route.points >= -TOL) and np.all(route.points <= WORLD + TOL)
    if len(obstacles):
        assert boundary_distance(route.points, obstacles).min() >= clearance - TOL


def plan(obstacles, start, goal, **kwargs):
    return plan_route(obstacles, start, goal, WORLD, clearance=CLEARANCE, resolution=RESOLUTION, **kwargs)


# ---------------------------------------------------------------- occupancy grid


def test_occupancy_grid_matches_cell_by_cell_definition():
    obstacles = np.array([[20.0, 30.0, 5.0], [70.0, 64.0, 8.0], [99.0, 1.0, 3.0]])
    inflation = 2.5
    grid = occupancy_grid(obstacles, WORLD, RESOLUTION, inflation)
    assert grid.shape == (50, 50) and grid.dtype == bool
    for ix in range(50):
        for iy in range(50):
            cx, cy = (ix + 0.5) * RESOLUTION, (iy + 0.5) * RESOLUTION
            near_circle = any(math.hypot(cx - x, cy - y) <= r + inflation for x, y, r in obstacles)
            near_edge = min(cx, cy, WORLD - cx, WORLD - cy) < inflation
            assert grid[ix, iy] == (near_circle or near_edge)


def test_occupancy_grid_without_obstacles_blocks_only_the_edge_band():
    grid = occupancy_grid(np.empty((0, 3)), 10.0, 1.0, 1.0)
    assert grid[0].all() and grid[-1].all() and grid[:, 0].all() and grid[:, -1].all()
    assert not grid[1:-1, 1:-1].any()


# ---------------------------------------------------------------- A*


@pytest.mark.parametrize("seed", range(150))
def test_astar_is_optimal_against_dijkstra(seed):
    blocked, start, goal = random_grid(seed)
    ny = blocked.shape[1]
    expected = dijkstra(grid_graph(blocked), indices=start[0] * ny + start[1])[goal[0] * ny + goal[1]]
    path, cost = astar(blocked, start, goal)
    if math.isinf(expected):
        assert path is None and math.isinf(cost)
        return
    assert cost == pytest.approx(expected, abs=1e-9)
    assert path[0] == start and path[-1] == goal
    steps = np.diff(np.array(path), axis=0)
    assert np.all(np.abs(steps).max(axis=1) == 1)  # adjacent, no repeats
    assert not any(blocked[c] for c in path)
    for (ix, iy), (dx, dy) in zip(path, steps.tolist()):
        assert not (dx and dy and blocked[ix + dx, iy] and blocked[ix, iy + dy])
    assert np.sum(np.where(np.abs(steps).sum(axis=1) == 2, math.sqrt(2.0), 1.0)) == pytest.approx(cost)


@pytest.mark.parametrize("seed", range(60))
def test_astar_takes_the_reference_search_path_cell_for_cell(seed):
    """Not just an optimal path: the same one, tie-breaks included, and the same float cost (the route, and
    so every episode, is built from it)."""
    blocked, start, goal = random_grid(seed, n=10 + seed % 23, fraction=0.1 + 0.25 * (seed % 3) / 2)
    blocked[start] = blocked[goal] = seed % 7 == 0  # blocked endpoints too, now and then
    assert astar(blocked, start, goal) == reference_astar(blocked, start, goal)


def test_astar_follows_the_reference_on_default_maps():
    inflation = CLEARANCE + RESOLUTION * math.sqrt(2.0) / 2
    for seed in range(15):
        obstacles, start, goal = random_map(seed)
        grid = occupancy_grid(obstacles, WORLD, RESOLUTION, inflation)
        cells = [tuple(int(v) for v in p // RESOLUTION) for p in (start, goal)]
        assert astar(grid, *cells) == reference_astar(grid, *cells)


@pytest.mark.parametrize("seed", range(40))
def test_octile_heuristic_is_admissible_and_consistent(seed):
    blocked, _, goal = random_grid(seed)
    graph = grid_graph(blocked)
    nx, ny = blocked.shape
    true_cost = dijkstra(graph, indices=goal[0] * ny + goal[1])  # the graph is symmetric
    ix, iy = np.divmod(np.arange(nx * ny), ny)
    h = octile_distance(ix - goal[0], iy - goal[1])
    reachable = np.isfinite(true_cost)
    assert np.all(h[reachable] <= true_cost[reachable] + 1e-9)
    rows, cols = graph.nonzero()
    assert np.all(h[rows] <= np.asarray(graph[rows, cols]).ravel() + h[cols] + 1e-9)


def test_astar_diagonal_wall_is_not_crossed():
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[[0, 1, 2, 3], [3, 2, 1, 0]] = True  # anti-diagonal wall
    assert astar(blocked, (0, 0), (3, 3)) == (None, math.inf)


def test_astar_blocked_endpoint_and_trivial_path():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[2, 2] = True
    assert astar(blocked, (2, 2), (0, 0)) == (None, math.inf)
    assert astar(blocked, (1, 1), (1, 1)) == ([(1, 1)], 0.0)


def test_astar_rejects_cells_outside_the_grid():
    with pytest.raises(ValueError, match="start_cell"):
        astar(np.zeros((5, 5), dtype=bool), (5, 0), (0, 0))


# ---------------------------------------------------------------- shortcut


def test_shortcut_keeps_endpoints_and_clearance():
    obstacles = np.array([[50.0, 50.0, 10.0]])
    line = np.linspace([10.0, 10.0], [90.0, 90.0], 41)
    detour = np.vstack([line[:20], [[40.0, 70.0], [60.0, 75.0]], line[22:]])
    out = shortcut(detour, obstacles, CLEARANCE)
    assert np.array_equal(out[0], detour[0]) and np.array_equal(out[-1], detour[-1])
    assert len(out) < len(detour)
    assert all(any(np.array_equal(p, q) for q in detour) for p in out)  # a subset of the input vertices
    t = np.linspace(0.0, 1.0, 200)[None, :, None]
    dense = (out[:-1, None] + t * np.diff(out, axis=0)[:, None]).reshape(-1, 2)
    assert boundary_distance(dense, obstacles).min() >= CLEARANCE - TOL
    assert len(shortcut(line, np.empty((0, 3)), CLEARANCE)) == 2


# ---------------------------------------------------------------- plan_route on random maps


@pytest.fixture(scope="module")
def planned():
    """(obstacles, start, goal, route) over 150 seeded random maps."""
    return [(*m, plan(*m)) for m in (random_map(seed) for seed in range(150))]


def test_routes_exist_on_most_maps(planned):
    assert sum(route is not None for *_, route in planned) >= 0.9 * len(planned)


def test_routes_keep_clearance_and_stay_in_map(planned):
    for obstacles, _, _, route in planned:
        if route is not None:
            assert_route_safe(route, obstacles, CLEARANCE)


def test_spline_routes_have_no_corner(planned):
    """Spline routes turn smoothly: the largest heading change between samples shrinks with the spacing
    (a corner's would not) and stays small."""
    turns = {}
    for obstacles, start, goal, route in planned:
        if route is None or not route.smoothing.startswith("spline"):
            continue
        turn = np.abs(np.diff(np.unwrap(route.headings))).max()
        turns.setdefault(route.smoothing, []).append(turn)
        fine = plan(obstacles, start, goal, spacing=0.125)
        if fine.smoothing == route.smoothing:
            assert np.abs(np.diff(np.unwrap(fine.headings))).max() < 0.5 * turn + 1e-3
    everything = np.concatenate(list(turns.values()))
    assert np.median(everything) < 0.1 and max(turns["spline"]) < 0.2 and everything.max() < 0.5


def test_routes_prefer_the_plain_spline(planned):
    smoothing = [route.smoothing for *_, route in planned if route is not None]
    assert smoothing.count("spline") >= 0.4 * len(smoothing)
    assert all(s.startswith(("spline", "arcs")) for s in smoothing)  # no corner on these maps


def test_dense_maps_exercise_the_fallbacks_and_stay_safe():
    smoothing = set()
    for seed in range(120):
        obstacles, start, goal = random_map(seed, n_circles=80, radii=(1.0, 3.0))
        route = plan_route(obstacles, start, goal, WORLD, clearance=CLEARANCE, resolution=1.0)
        if route is not None:
            assert_route_safe(route, obstacles, CLEARANCE)
            smoothing.add(route.smoothing)
    assert {"spline", "spline/2", "spline/4"} <= smoothing
    assert any(s.startswith("arcs") for s in smoothing)


def test_round_corners_is_a_tangent_arc():
    l_shape = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    rounded = _round_corners(l_shape, 1.0)  # tangent points at (5, 0) and (10, 5): radius 5 m about (5, 5)
    assert np.array_equal(rounded[[0, -1]], l_shape[[0, -1]])
    arc = rounded[1:-1]
    assert np.allclose(arc[[0, -1]], [[5.0, 0.0], [10.0, 5.0]])
    assert np.allclose(np.linalg.norm(arc - [5.0, 5.0], axis=1), 5.0)
    headings = np.unwrap(np.arctan2(*np.diff(rounded, axis=0).T[::-1]))
    assert np.all(np.diff(headings) > 0) and np.abs(np.diff(headings)).max() <= 0.05 + 1e-12
    assert headings[-1] - headings[0] == pytest.approx(math.pi / 2)


def test_route_invariants(planned):
    for _, start, goal, route in planned:
        if route is None:
            continue
        ds = np.diff(route.s)
        assert route.s[0] == 0.0 and route.s[-1] == pytest.approx(route.length)
        assert np.all(ds > 0) and np.allclose(ds, ds[0]) and ds[0] <= 0.5 + TOL
        chords = np.linalg.norm(np.diff(route.points, axis=0), axis=1)
        assert np.allclose(chords, ds, rtol=0.02)  # uniform spacing in space too
        assert np.allclose(np.linalg.norm(route.tangents, axis=1), 1.0)
        assert np.allclose(route.headings, np.arctan2(route.tangents[:, 1], route.tangents[:, 0]))
        assert np.allclose(route.points[0], start, atol=1e-9) and np.allclose(route.points[-1], goal, atol=1e-9)
        assert np.allclose(route.raw[0], start) and np.allclose(route.raw[-1], goal)
        assert route.length >= math.dist(start, goal) - TOL


def test_project_returns_own_arc_length_and_agrees_with_windowed_search(planned):
    rng = np.random.default_rng(0)
    for *_, route in planned[:30]:
        if route is None:
            continue
        for i in range(1, len(route.s) - 1, 7):
            s, lateral, _ = route.project(route.points[i])
            assert s == pytest.approx(route.s[i], abs=1e-9) and abs(lateral) < 1e-9
        for i in rng.integers(0, len(route.s) - 1, 20):
            p = route.points[i] + rng.uniform(-1.0, 1.0, 2)
            full = route.project(p)
            hint = int(np.clip(i + rng.integers(-3, 4), 0, len(route.s) - 2))
            windowed = route.project(p, hint=hint)
            assert windowed[0] == pytest.approx(full[0], abs=1e-9)
            assert windowed[1] == pytest.approx(full[1], abs=1e-9)


# ---------------------------------------------------------------- Route geometry on constructed routes


def test_straight_route_has_zero_curvature_and_left_positive_lateral():
    route = plan(np.empty((0, 3)), (10.0, 10.0), (90.0, 50.0))
    assert route.smoothing == "spline"
    assert route.length == pytest.approx(math.dist((10.0, 10.0), (90.0, 50.0)))
    assert np.abs(route.curvature).max() < 1e-9
    left = np.array([-route.tangents[0, 1], route.tangents[0, 0]])
    for offset in (0.7, -0.7):
        s, lateral, _ = route.project(route.point_at(30.0) + offset * left)
        assert s == pytest.approx(30.0) and lateral == pytest.approx(offset)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_route_around_a_circle_has_curvature_one_over_radius(direction):
    radius = 12.0  # m
    phi = direction * np.linspace(0.0, 1.5 * math.pi, 60)
    circle = np.c_[50.0 + radius * np.cos(phi), 50.0 + radius * np.sin(phi)]
    spline = Route.from_spline(circle)
    assert np.allclose(spline.curvature[10:-10], direction / radius, rtol=0.01)
    # A polyline turns at its vertices only: its finite-difference curvature is right on average.
    polyline = Route.from_polyline(circle)
    assert np.mean(polyline.curvature[10:-10]) == pytest.approx(direction / radius, rel=0.05)
    assert spline.length == pytest.approx(1.5 * math.pi * radius, rel=1e-3)
    _, lateral, _ = spline.project((50.0, 50.0), hint=len(spline.s) // 2)  # the centre is on the inner side
    assert np.sign(lateral) == direction and abs(lateral) == pytest.approx(radius, rel=1e-3)


def test_point_and_tangent_at_are_vectorised_and_clipped():
    route = plan(np.array([[50.0, 50.0, 10.0]]), (5.0, 5.0), (95.0, 95.0))
    s = np.array([[-3.0, 0.0], [route.length / 2, route.length + 5.0]])
    points, tangents = route.point_at(s), route.tangent_at(s)
    assert points.shape == tangents.shape == (2, 2, 2)
    assert np.allclose(points[0, 0], route.points[0]) and np.allclose(points[1, 1], route.points[-1])
    assert np.allclose(np.linalg.norm(tangents, axis=-1), 1.0)
    assert np.allclose(route.point_at(route.s), route.points)
    assert route.point_at(1.0).shape == (2,)


def test_route_is_read_only():
    route = plan(np.empty((0, 3)), (10.0, 10.0), (90.0, 50.0))
    for name in ("points", "s", "tangents", "headings", "curvature", "raw"):
        with pytest.raises(ValueError):
            getattr(route, name)[0] = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        route.length = 1.0


def test_project_rejects_a_hint_outside_the_segments():
    route = plan(np.empty((0, 3)), (10.0, 10.0), (90.0, 50.0))
    with pytest.raises(ValueError, match="hint"):
        route.project((20.0, 20.0), hint=len(route.s) - 1)


# ---------------------------------------------------------------- no route, bad input


def test_enclosed_goal_has_no_route():
    angles = np.linspace(0.0, 2 * math.pi, 12, endpoint=False)
    ring = np.c_[70.0 + 15.0 * np.cos(angles), 70.0 + 15.0 * np.sin(angles), np.full(12, 5.0)]
    assert plan(ring, (10.0, 10.0), (70.0, 70.0)) is None


def test_blocked_start_has_no_route():
    assert plan(np.array([[10.0, 10.0, 4.0]]), (10.0, 10.0), (90.0, 90.0)) is None


@pytest.mark.parametrize(
    ("start", "goal", "match"),
    [((-1.0, 5.0), (90.0, 90.0), "start"), ((5.0, 5.0), (90.0, 101.0), "goal"), ((5.0, 5.0), (5.0, 5.0), "differ")],
)
def test_plan_route_rejects_bad_endpoints(start, goal, match):
    with pytest.raises(ValueError, match=match):
        plan(np.empty((0, 3)), start, goal)


# ---------------------------------------------------------------- property: never raises, always safe

circle = st.tuples(st.floats(-10.0, 110.0), st.floats(-10.0, 110.0), st.floats(0.0, 20.0))
point = st.tuples(st.floats(0.0, WORLD), st.floats(0.0, WORLD))


@settings(max_examples=150, deadline=None)
@given(st.lists(circle, max_size=20), point, point, st.sampled_from([0.5, 1.0, 2.0, 3.0]))
def test_plan_route_never_raises_and_any_route_is_safe(circles, start, goal, resolution):
    assume(start != goal)
    obstacles = np.array(circles, dtype=float).reshape(-1, 3)
    route = plan_route(obstacles, start, goal, WORLD, clearance=CLEARANCE, resolution=resolution)
    if route is not None:
        assert_route_safe(route, obstacles, CLEARANCE)


def test_occupancy_grid_per_obstacle_windows_match_the_full_broadcast():
    """Each circle is rasterised over the cells within its reach only: the same cells as testing every cell
    of every circle, for circles inside, across and outside the map edge and centred on cell boundaries."""
    rng = np.random.default_rng(5)
    obstacles = np.column_stack([rng.uniform(-15.0, WORLD + 15.0, (60, 2)), rng.uniform(0.0, 12.0, 60)])
    obstacles[:20, :2] = np.round(obstacles[:20, :2] / RESOLUTION) * RESOLUTION
    inflation = 1.7
    centres = (np.arange(50) + 0.5) * RESOLUTION
    dx = centres[None, :, None] - obstacles[:, 0, None, None]
    dy = centres[None, None, :] - obstacles[:, 1, None, None]
    reach = obstacles[:, 2, None, None] + inflation
    near_edge = np.minimum(centres, WORLD - centres) < inflation
    expected = np.any(dx * dx + dy * dy <= reach * reach, axis=0) | near_edge[:, None] | near_edge[None, :]
    assert np.array_equal(occupancy_grid(obstacles, WORLD, RESOLUTION, inflation), expected)


@pytest.mark.parametrize("chunk", [1, 97, 1 << 20])
def test_occupancy_grid_is_the_same_whatever_the_chunk_of_circles_rasterised_at_once(chunk, monkeypatch):
    """Chunks of one circle, of a few windows, and all at once; with a circle wider than the map, whose
    window is the whole grid."""
    rng = np.random.default_rng(9)
    obstacles = np.column_stack([rng.uniform(0.0, WORLD, (30, 2)), rng.uniform(0.5, 9.0, 30)])
    expected = occupancy_grid(obstacles, WORLD, RESOLUTION, 2.9)
    monkeypatch.setattr(route_module, "_RASTER_CHUNK", chunk)
    assert np.array_equal(occupancy_grid(obstacles, WORLD, RESOLUTION, 2.9), expected)
    assert occupancy_grid(np.vstack([obstacles, [[50.0, 50.0, 80.0]]]), WORLD, RESOLUTION, 0.0).all()
    huge = occupancy_grid(np.array([[50.0, 50.0, 30.0]]), WORLD, RESOLUTION, 0.0)
    centres = (np.arange(50) + 0.5) * RESOLUTION
    assert np.array_equal(huge, (centres[:, None] - 50.0) ** 2 + (centres[None, :] - 50.0) ** 2 <= 900.0)


def test_keeps_clearance_decides_as_measuring_every_pair_does():
    """Points at clearance + r from a circle's centre give or take a few ulps and 1e-9 m (where the
    hypot-free shortcut must not decide), and far ones: the answer of measuring every pair with hypot."""
    from uav_threat_env.route import _TOL, _keeps_clearance

    rng = np.random.default_rng(4)
    obstacles = np.array([[40.0, 60.0, 5.0], [70.0, 20.0, 3.3]])
    angles = rng.uniform(0.0, 2 * math.pi, 400)
    outcomes = set()
    for clearance in (0.0, 1.5, 2.0 / 3.0):
        for nudge in (-2e-9, -1e-9, -1e-12, 0.0, 1e-12, 1e-9, 2e-9):
            distance = obstacles[0, 2] + clearance + nudge
            ring = obstacles[0, :2] + distance * np.column_stack([np.cos(angles), np.sin(angles)])
            for points in (ring, np.vstack([ring, [[90.0, 90.0]]]), ring[:1], np.array([[10.0, 90.0]])):
                d = np.hypot(points[:, None, 0] - obstacles[None, :, 0], points[:, None, 1] - obstacles[None, :, 1])
                expected = bool((d - obstacles[None, :, 2]).min() >= clearance - _TOL)
                assert _keeps_clearance(points, obstacles, clearance, WORLD) is expected
                outcomes.add(expected)
    assert outcomes == {True, False}


def test_row_norms_are_numpys_norms_bit_for_bit():
    v = np.random.default_rng(2).normal(scale=30.0, size=(5000, 2))
    assert np.array_equal(_row_norms(v), np.linalg.norm(v, axis=1))


def test_distance_to_polyline_is_exact_between_vertices():
    from uav_threat_env.route import distance_to_polyline

    polyline = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    points = np.array([[5.0, 3.0], [12.0, 5.0], [-3.0, -4.0], [5.0, 0.0], [13.0, 14.0]])
    assert np.allclose(distance_to_polyline(points, polyline), [3.0, 2.0, 5.0, 0.0, 5.0], atol=1e-12)


def test_nearest_vertex_is_the_first_closest_vertex():
    from uav_threat_env.route import nearest_vertex

    polyline = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 0.0]])
    assert nearest_vertex(polyline, (9.0, 1.0)) == 1
    assert nearest_vertex(polyline, (-1.0, -1.0)) == 0  # the first of the two equal vertices
