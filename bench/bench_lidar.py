"""A 32-ray range scan: ``uav_threat_env.lidar.ray_ranges`` (numpy, rays × circles at once) against pymunk 7's
``Space.segment_query_first`` (one query per ray), on the same 13 inflated circles; checks they agree, then
prints each one's median time and the ratio (repeats in the same run).

    python bench/bench_lidar.py [--repeat N]
"""

import argparse
import statistics
import timeit

import numpy as np
import pymunk

from uav_threat_env import lidar

RAYS, RANGE, UAV_RADIUS = 32, 40.0, 0.5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timed batches of 200 scans (median reported, >= 1)")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat must be >= 1, got {args.repeat}")
    rng = np.random.default_rng(0)
    circles = np.column_stack([rng.uniform(0, 100, 13), rng.uniform(0, 100, 13), rng.uniform(2, 7, 13)])
    space = pymunk.Space()
    for x, y, r in circles:
        space.add(pymunk.Circle(space.static_body, r + UAV_RADIUS, (x, y)))
    directions = lidar.ray_directions(RAYS)
    origin = (50.0, 50.0)

    def with_pymunk():
        hits = [space.segment_query_first(origin, (origin[0] + RANGE * dx, origin[1] + RANGE * dy), 0.0,
                                          pymunk.ShapeFilter()) for dx, dy in directions]
        return np.array([RANGE * q.alpha if q else RANGE for q in hits])

    def with_numpy():  # map edges far away: circles only, as in the pymunk space
        return lidar.ray_ranges(origin, 0.0, circles, 1e9, UAV_RADIUS, RANGE, directions)

    if not np.allclose(with_pymunk(), with_numpy(), atol=1e-6):
        raise SystemExit("the two scans disagree")
    times = {f.__name__: statistics.median(t / 200 for t in timeit.repeat(f, number=200, repeat=args.repeat))
             for f in (with_pymunk, with_numpy)}
    for name, t in times.items():
        print(f"{name}: {t * 1e6:.1f} us per {RAYS}-ray scan")
    print(f"pymunk / numpy: {times['with_pymunk'] / times['with_numpy']:.1f}x")


if __name__ == "__main__":
    main()
