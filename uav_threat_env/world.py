"""The map: known circular obstacles, start and goal, and the global route through them; seeded draws, or a
preset scenario's fixed map (checked against the config when the env is made)."""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields

import numpy as np

from uav_threat_env.arrays import readonly
from uav_threat_env.config import ENDPOINT_EDGE_MARGIN, EnvConfig, check_field
from uav_threat_env.route import Route, plan_route
from uav_threat_env.scenarios import FIXED_FIELDS, SCENARIOS, Scenario

#: Distance kept free of obstacles around the start and the goal, beyond the route clearance (m).
ENDPOINT_FREE_RADIUS = 4.0
#: Batches of random circles drawn before giving up on placing the obstacles.
OBSTACLE_BATCHES = 64


class ScenarioError(RuntimeError):
    """A valid config for which reset cannot draw a map: no route, or no room for the obstacles or threats,
    in ``max_map_attempts`` draws. The message names the fields to change."""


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


def draw_endpoints(cfg: EnvConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Start and goal inside the map, at least ``start_goal_min_distance`` apart, or None when 64 batches of
    pairs hold none that far apart."""
    low, high = ENDPOINT_EDGE_MARGIN, cfg.world_size - ENDPOINT_EDGE_MARGIN
    for _ in range(64):
        pairs = rng.uniform(low, high, size=(256, 2, 2))
        far = np.linalg.norm(pairs[:, 0] - pairs[:, 1], axis=1) >= cfg.start_goal_min_distance
        if far.any():
            start, goal = pairs[np.argmax(far)]
            return start, goal
    return None


def draw_obstacles(cfg: EnvConfig, rng: np.random.Generator, start: np.ndarray,
                   goal: np.ndarray) -> np.ndarray | None:
    """``num_obstacles`` circles uniform in the map, none within reach of start or goal, or None when
    ``OBSTACLE_BATCHES`` batches hold too few such circles."""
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
            return None
    return chosen[: cfg.num_obstacles]


def draw_world(cfg: EnvConfig, rng: np.random.Generator) -> World | str:
    """One map draw with its route, or what failed (the caller redraws): "endpoints" (no start and goal
    ``start_goal_min_distance`` apart), "obstacles" (too few circles clear of them) or "route" (A* found none)."""
    endpoints = draw_endpoints(cfg, rng)
    if endpoints is None:
        return "endpoints"
    start, goal = endpoints
    obstacles = draw_obstacles(cfg, rng, start, goal)
    if obstacles is None:
        return "obstacles"
    world = _world(cfg, obstacles, start, goal)
    return "route" if world is None else world


def _world(cfg: EnvConfig, obstacles: np.ndarray, start: np.ndarray, goal: np.ndarray) -> World | None:
    """The world of a map with its planned route, or None when there is no route."""
    route = plan_route(obstacles, start, goal, cfg.world_size, clearance=cfg.route_clearance,
                       resolution=cfg.grid_resolution, spacing=cfg.route_spacing)
    if route is None:
        return None
    return World(obstacles=readonly(obstacles), start=readonly(start), goal=readonly(goal), route=route)


def scenario_for(cfg: EnvConfig) -> Scenario | None:
    """The preset ``cfg.scenario`` names (None without one), checked against the config: ValueError naming
    the field for an unknown name, a map field the scenario fixes, or a config for which its map has no
    route."""
    if cfg.scenario is None:
        return None
    check_field(cfg.scenario in SCENARIOS, "scenario", cfg.scenario, f"None or one of {sorted(SCENARIOS)}")
    changed = [f.name for f in fields(cfg) if f.name in FIXED_FIELDS and getattr(cfg, f.name) != f.default]
    check_field(not changed, "scenario", cfg.scenario,
                f"a scenario fixes {', '.join(FIXED_FIELDS)}; do not also set {', '.join(changed)}")
    check_field(_scenario_has_route(cfg), "route_margin", cfg.route_margin,
                f"a value for which scenario {cfg.scenario!r} has a route: its fixed map has none keeping "
                f"uav_radius + route_margin = {cfg.route_clearance:g} m from the obstacles on a "
                f"grid_resolution={cfg.grid_resolution:g} m grid (lower route_margin or uav_radius, or refine "
                "grid_resolution)")
    return SCENARIOS[cfg.scenario]


@functools.lru_cache(maxsize=64)
def _scenario_has_route(cfg: EnvConfig) -> bool:
    """True when the preset's fixed map has a route for this config (planned once per config: it is
    deterministic)."""
    try:
        scenario_world(cfg, SCENARIOS[cfg.scenario])
    except ScenarioError:
        return False
    return True


def scenario_world(cfg: EnvConfig, scenario: Scenario) -> World:
    """The fixed map of a preset scenario with its route; ``ScenarioError`` when it has none."""
    paper_map = scenario.paper_map
    world = _world(cfg, scenario.obstacles(), np.array(paper_map.start), np.array(paper_map.goal))
    if world is None:
        raise ScenarioError(f"scenario {cfg.scenario!r} has no route with route_margin={cfg.route_margin} m, "
                            f"uav_radius={cfg.uav_radius} m, grid_resolution={cfg.grid_resolution} m: lower "
                            "route_margin or uav_radius, or refine grid_resolution")
    return world
