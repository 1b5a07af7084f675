"""Latency of the global route: occupancy_grid, astar, plan_route and Route.project on default-like maps.

Maps: world 100 m, resolution 2 m (a 50 x 50 grid), 12 circles of radius 3-8 m kept off the start and goal,
clearance 1.5 m, start near (5, 5) m and goal near (95, 95) m. Each figure is the median (and 90th
percentile) over N_MAPS seeded maps, one timed call per map; `project` is timed as a UAV 1 m left of the
route moving 0.1 m per call, the hint being the index returned by the previous call.
Run: .venv/bin/python bench/bench_route.py [--maps N]
"""

import argparse
import collections
import math
import time

import numpy as np

from uav_threat_env.route import astar, occupancy_grid, plan_route

WORLD = 100.0  # m
RESOLUTION = 2.0  # m
CLEARANCE = 1.5  # m
N_OBSTACLES = 12
N_MAPS = 200
PROJECT_STEP = 0.1  # m of arc length between consecutive project calls


def default_map(rng: np.random.Generator):
    """12 circles (x, y, r) m at least 4 m from start and goal, and the start and goal (x, y) m."""
    start, goal = rng.uniform(3.0, 8.0, 2), WORLD - rng.uniform(3.0, 8.0, 2)
    circles = []
    while len(circles) < N_OBSTACLES:
        x, y, r = rng.uniform(0.0, WORLD), rng.uniform(0.0, WORLD), rng.uniform(3.0, 8.0)
        if min(math.dist((x, y), start), math.dist((x, y), goal)) > r + CLEARANCE + 4.0:
            circles.append((x, y, r))
    return np.array(circles), start, goal


def per_call(fn, args_list) -> float:
    """Mean seconds per call of fn over args_list."""
    t0 = time.perf_counter()
    for args in args_list:
        fn(*args)
    return (time.perf_counter() - t0) / len(args_list)


def report(name: str, seconds: list[float]) -> None:
    us = np.array(seconds) * 1e6
    print(f"{name:<38} median {np.median(us):8.1f} us   p90 {np.percentile(us, 90):8.1f} us   n={len(us)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=int, default=N_MAPS, help=f"seeded maps timed (>= 1, default {N_MAPS})")
    args = parser.parse_args()
    if args.maps < 1:
        parser.error(f"--maps must be >= 1, got {args.maps}")
    inflation = CLEARANCE + RESOLUTION * math.sqrt(2.0) / 2
    times = collections.defaultdict(list)
    smoothing = collections.Counter()
    for seed in range(args.maps):
        obstacles, start, goal = default_map(np.random.default_rng(seed))
        times["occupancy_grid"].append(per_call(occupancy_grid, [(obstacles, WORLD, RESOLUTION, inflation)]))
        grid = occupancy_grid(obstacles, WORLD, RESOLUTION, inflation)
        cells = [tuple(int(v) for v in np.minimum(p // RESOLUTION, grid.shape[0] - 1)) for p in (start, goal)]
        times["astar"].append(per_call(astar, [(grid, *cells)]))
        t0 = time.perf_counter()
        route = plan_route(obstacles, start, goal, WORLD, clearance=CLEARANCE, resolution=RESOLUTION)
        times["plan_route"].append(time.perf_counter() - t0)
        smoothing[None if route is None else route.smoothing] += 1
        if route is None:
            continue
        s = np.arange(0.0, route.length, PROJECT_STEP)
        t = route.tangent_at(s)
        queries = [tuple(q) for q in (route.point_at(s) + np.c_[-t[:, 1], t[:, 0]]).tolist()]
        hint = 0
        t0 = time.perf_counter()
        for q in queries:
            hint = route.project(q, hint)[2]
        times["Route.project with hint (window 8)"].append((time.perf_counter() - t0) / len(queries))
        times["Route.project without hint"].append(per_call(route.project, [(q,) for q in queries[::10]]))
    print(f"{args.maps} maps; smoothing used: {dict(smoothing)}")
    for name, seconds in times.items():
        report(name, seconds)


if __name__ == "__main__":
    main()
