"""Latency of one full re-planning of the paper's planner: baselines.planners.paper.evaluate_cluster.

Scene (seeded): a smooth 400-point route over 100 m, 20 known obstacles (radius 0.5-2 m) around it,
the UAV on the route, a static sudden threat of radius 1.5 m on the route 9 m ahead, the 17-candidate
cluster (omega in [-4, 4] x (threat radius + UAV radius 0.5 m)), and a moving threat coming down the
route at 6 m/s, 3.5 m to its left, so that all four costs are non-zero. Each call builds the cluster and
evaluates R, eqs. (8)-(20) and the selector. Prints the median (and 10th/90th percentiles) over the
timed repeats after a warm-up, and the paper's MATLAB figure for context.
Run: .venv/bin/python bench/bench_replan.py [--repeats N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from baselines.planners.paper import evaluate_cluster, paper_omegas

UAV_RADIUS = 0.5  # m
THREAT_RADIUS = 1.5  # m
N_OBSTACLES = 20
ROUTE_POINTS = 400
TARGET_MS = 1.0
PAPER_SECONDS = 1.5  # section 5.2: ~0.47 s to generate the candidates + ~1 s to select (MATLAB 2013, i5-3470)


def scene(seed: int = 0):
    """(start, threat_center, omegas, route, obstacles, threats) of the benchmark."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(0.0, 100.0, ROUTE_POINTS)
    route = np.stack([xs, 6.0 * np.sin(xs / 16.0)], axis=1)
    start = route[120]
    threat_center = route[156]  # ~9 m ahead along the route
    heading = np.arctan2(*(route[121] - route[119])[::-1])
    left = np.array([-np.sin(heading), np.cos(heading)])
    fwd = np.array([np.cos(heading), np.sin(heading)])
    obstacles = []
    while len(obstacles) < N_OBSTACLES:
        i = rng.integers(0, ROUTE_POINTS)
        r = rng.uniform(0.5, 2.0)
        off = rng.choice([-1.0, 1.0]) * rng.uniform(r + 3.0, r + 12.0)
        normal = np.array([-np.cos(xs[i] / 16.0) * 6.0 / 16.0, 1.0])
        normal /= np.hypot(*normal)
        obstacles.append([*(route[i] + off * normal), r])
    mover = start + 30.0 * fwd + 3.5 * left
    threats = np.array([[*threat_center, 0.0, 0.0, THREAT_RADIUS], [*mover, *(-6.0 * fwd), 0.8]])
    omegas = paper_omegas(17, THREAT_RADIUS + UAV_RADIUS)
    return start, threat_center, omegas, route, np.array(obstacles), threats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1000, help="timed calls (>= 200)")
    parser.add_argument("--warmup", type=int, default=100)
    args = parser.parse_args()
    if args.repeats < 200:
        parser.error(f"--repeats must be >= 200, got {args.repeats}")

    start, tc, omegas, route, obstacles, threats = scene()
    res = evaluate_cluster(start, tc, omegas, route, obstacles, threats, uav_radius=UAV_RADIUS)
    terms = {"R": res.collision.sum(), "f_safe": res.f_safe.max(), "f_smooth": res.f_smooth.max(),
             "f_coherence": res.f_coherence.max(), "f_dynamic": res.f_dynamic.max()}
    assert all(v > 0 for v in terms.values()), f"the scene must exercise every cost: {terms}"

    for _ in range(args.warmup):
        evaluate_cluster(start, tc, omegas, route, obstacles, threats, uav_radius=UAV_RADIUS)
    times = np.empty(args.repeats)
    for k in range(args.repeats):
        t0 = time.perf_counter()
        evaluate_cluster(start, tc, omegas, route, obstacles, threats, uav_radius=UAV_RADIUS)
        times[k] = time.perf_counter() - t0
    ms = times * 1e3
    p10, med, p90 = np.percentile(ms, [10, 50, 90])

    print(f"scene: {omegas.size} candidates x {res.candidates.shape[1]} samples, {len(obstacles)} obstacles, "
          f"route {len(route)} points, {len(threats)} threats (1 moving)")
    print(f"colliding candidates R=1: {int(res.collision.sum())}, feasible: {int(res.feasible.sum())}, "
          f"dynamic cost > 0: {int((res.f_dynamic > 0).sum())}, "
          f"chosen: {res.index} (omega {res.omegas[res.index]:+.2f} m)")
    print(f"evaluate_cluster: median {med:.3f} ms (p10 {p10:.3f}, p90 {p90:.3f}) over {args.repeats} repeats; "
          f"target <= {TARGET_MS:.1f} ms: {'met' if med <= TARGET_MS else 'MISSED'}")
    print(f"paper (section 5.2, MATLAB 2013 on an i5-3470): ~{PAPER_SECONDS:.1f} s for the same step")


if __name__ == "__main__":
    main()
