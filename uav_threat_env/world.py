"""The seeded map: known circular obstacles, start and goal, and the global route through them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uav_threat_env.arrays import readonly
from uav_threat_env.config import EnvConfig
from uav_threat_env.route import Route, plan_route

#: Distance kept free of obstacles around the start and the goal, beyond the route clearance (m).
ENDPOINT_FREE_RADIUS = 4.0
#: Distance of start and goal from the map edge (m).
ENDPOINT_EDGE_MARGIN = 5.0
#: Batches of random circles drawn before giving up on placing the obstacles.
OBSTACLE_BATCHES = 64


@dataclass(frozen=True)
class World:
    """A drawn map with its verified route. Arrays are read-only."""

    obstacles: np.ndarray
    """(K, 3) known circles x, y, r (m)."""
    start: np.ndarray
    """(2,) start position (m)."""
    goal: np.ndarray
    """(2,) goal position (m)."""
    route: Route
    """The smoothed A* route from start to goal."""


def draw_endpoints(cfg: EnvConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal inside the map, at least ``start_goal_min_distance`` apart."""
    low, high = ENDPOINT_EDGE_MARGIN, cfg.world_size - ENDPOINT_EDGE_MARGIN
    for _ in range(64):
        pairs = rng.uniform(low, high, size=(256, 2, 2))
        far = np.linalg.norm(pairs[:, 0] - pairs[:, 1], axis=1) >= cfg.start_goal_min_distance
        if far.any():
            start, goal = pairs[np.argmax(far)]
            return start, goal
    raise RuntimeError(f"could not place start and goal {cfg.start_goal_min_distance} m apart in a "
                       f"{cfg.world_size} m map")


def draw_obstacles(cfg: EnvConfig, rng: np.random.Generator, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """``num_obstacles`` circles uniform in the map, none within reach of start or goal."""
    lo, hi = cfg.obstacle_radius_range
    keep_free = cfg.route_clearance + ENDPOINT_FREE_RADIUS
    chosen = np.empty((0, 3))
    for _ in range(OBSTACLE_BATCHES):
        if len(chosen) >= cfg.num_obstacles:
            break
        batch = 4 * cfg.num_obstacles + 8
        circles = np.column_stack([rng.uniform(0.0, cfg.world_size, size=(batch, 2)),
                                   rng.uniform(lo, hi, size=batch)])
        gap_start = np.linalg.norm(circles[:, :2] - start, axis=1) - circles[:, 2]
        gap_goal = np.linalg.norm(circles[:, :2] - goal, axis=1) - circles[:, 2]
        ok = (gap_start >= keep_free) & (gap_goal >= keep_free)
        chosen = np.vstack([chosen, circles[ok]])
    else:
        if len(chosen) < cfg.num_obstacles:
            raise RuntimeError(f"could place only {len(chosen)} of num_obstacles={cfg.num_obstacles} obstacles "
                               f"{keep_free:.1f} m clear of start and goal in {OBSTACLE_BATCHES} batches; lower "
                               "num_obstacles, obstacle_radius_range or route_margin")
    return chosen[: cfg.num_obstacles]


def draw_world(cfg: EnvConfig, rng: np.random.Generator) -> World | None:
    """One map draw with its route, or None when A* finds no route (the caller redraws)."""
    start, goal = draw_endpoints(cfg, rng)
    return _world(cfg, draw_obstacles(cfg, rng, start, goal), start, goal)


def _world(cfg: EnvConfig, obstacles: np.ndarray, start: np.ndarray, goal: np.ndarray) -> World | None:
    """The world of a map with its planned route, or None when there is no route."""
    route = plan_route(obstacles, start, goal, cfg.world_size, clearance=cfg.route_clearance,
                       resolution=cfg.grid_resolution, spacing=cfg.route_spacing)
    if route is None:
        return None
    return World(obstacles=readonly(obstacles), start=readonly(start), goal=readonly(goal), route=route)


def scenario_world(cfg: EnvConfig, scenario) -> World:
    """The fixed map of a preset ``uav_threat_env.scenarios.Scenario`` with its route."""
    paper_map = scenario.paper_map
    world = _world(cfg, scenario.obstacles(), np.array(paper_map.start), np.array(paper_map.goal))
    if world is None:
        raise RuntimeError(f"scenario {cfg.scenario!r} has no route with route_margin={cfg.route_margin} m, "
                           f"uav_radius={cfg.uav_radius} m")
    return world
