"""Optional observation features beside the nearest-K vector: a ray-cast range scan and each visible
threat's closest approach.

Both are functions of what ``PlannerView`` holds (UAV pose and speed, the known obstacles, the visible
threats' states), so the env (``EnvConfig.lidar_rays``, ``observe_threat_approach``) and a policy that
flies a model on an env built without them (``baselines.agents.sb3_policy``) compute the same numbers from the
same arrays.

The scan is an exact ray-circle intersection in numpy, vectorised over rays × circles, rather than
pymunk's ``Space.segment_query_first``: one numpy pass serves every ray, while pymunk needs one query per
ray and a space holding the threats at their current positions (the env's space moves them by its own
integration, not by the observed states).
"""

from __future__ import annotations

import math

import numpy as np

#: Per visible threat (nearest first, as in the threat rows): time to closest approach / horizon, distance
#: between boundaries at closest approach / the observation's range (``EnvConfig.observation_scale``).
APPROACH_FEATURES = ("tcpa", "dcpa")
#: Time to closest approach that saturates its slot (s).
APPROACH_HORIZON = 10.0


def ray_directions(n_rays: int, half_angle: float = math.pi) -> np.ndarray:
    """(n, 2) unit vectors in the body frame. All around (``half_angle`` π): ray 0 straight ahead,
    counter-clockwise at 2π/n steps. A field of view (``half_angle`` < π, ``EnvConfig.lidar_fov``): evenly from
    -half_angle (right) to +half_angle (left), one ray straight ahead when n is 1."""
    if half_angle >= math.pi:
        angles = 2.0 * math.pi * np.arange(n_rays) / n_rays
    else:
        angles = np.linspace(-half_angle, half_angle, n_rays) if n_rays > 1 else np.zeros(n_rays)
    return np.column_stack([np.cos(angles), np.sin(angles)])


def ray_ranges(position, heading: float, circles: np.ndarray, world_size: float, uav_radius: float,
               max_range: float, directions: np.ndarray) -> np.ndarray:
    """(n,) free distance (m, in [0, max_range]) the UAV's centre can travel along each ray before its
    boundary touches a circle of ``circles`` (K, 3: x, y, radius) or the map edge; 0 when already
    touching."""
    c, s = math.cos(heading), math.sin(heading)
    world = directions @ np.array(((c, s), (-s, c)))  # body → world frame
    px, py = float(position[0]), float(position[1])
    best = np.full(len(world), float(max_range))
    if len(circles):
        offset = circles[:, :2] - (px, py)  # (K, 2)
        reach = circles[:, 2] + uav_radius
        along = world @ offset.T  # (n, K): projection of each centre on each ray
        inside = (offset * offset).sum(axis=1) - reach * reach  # < 0: overlapping already
        disc = along * along - inside
        hit = (disc >= 0.0) & (along > 0.0)
        t = np.where(hit, along - np.sqrt(np.where(hit, disc, 0.0)), np.inf)
        t = np.where(inside <= 0.0, 0.0, t)
        np.minimum(best, t.min(axis=1), out=best)
    # map edge: the centre stays uav_radius inside [0, world_size]; |.| and fmin absorb ±0 and 0/0 components
    toward = np.where(world > 0.0, world_size - uav_radius, uav_radius) - (px, py)
    with np.errstate(divide="ignore", invalid="ignore"):
        np.fmin(best, np.fmin.reduce(np.abs(toward / world), axis=1), out=best)
    return best


def threat_approach(position, heading: float, speed: float, threats: np.ndarray, uav_radius: float,
                    count: int, horizon: float, scale: float) -> np.ndarray:
    """(count, 2) ``APPROACH_FEATURES`` of the ``count`` nearest threats of ``threats`` (T, 5: x, y, vx, vy,
    r) by clearance, assuming both keep their velocities: time to closest approach (s, >= 0) / ``horizon``
    and clearance then (m) / ``scale``, clipped to [-1, 1]; all-zero rows when absent."""
    out = np.zeros((count, 2))
    if not len(threats):
        return out
    own = np.array((speed * math.cos(heading), speed * math.sin(heading)))
    offset = threats[:, :2] - np.asarray(position, dtype=float)
    reach = threats[:, 4] + uav_radius
    clearance = np.hypot(offset[:, 0], offset[:, 1]) - reach
    order = clearance.argsort(kind="stable")[:count]
    relative = threats[order, 2:4] - own
    offset = offset[order]
    closing = (relative * relative).sum(axis=1)
    tcpa = np.where(closing > 1e-12, -(offset * relative).sum(axis=1) / np.where(closing > 1e-12, closing, 1.0),
                    0.0)
    tcpa = np.maximum(tcpa, 0.0)
    at = offset + relative * tcpa[:, None]
    out[: len(order), 0] = np.minimum(tcpa / horizon, 1.0)
    out[: len(order), 1] = np.clip((np.hypot(at[:, 0], at[:, 1]) - reach[order]) / scale, -1.0, 1.0)
    return out


def feature_size(lidar_rays: int, approach_threats: int) -> int:
    """Length of ``features`` for ``lidar_rays`` rays and ``approach_threats`` approach rows."""
    return lidar_rays + len(APPROACH_FEATURES) * approach_threats


def features(position, heading: float, speed: float, obstacles: np.ndarray, threats: np.ndarray, *,
             lidar_rays: int, approach_threats: int, world_size: float, uav_radius: float, scale: float,
             horizon: float, directions: np.ndarray | None = None) -> np.ndarray:
    """The extra observation slots, float64: ``lidar_rays`` ranges reaching ``scale`` and divided by it (m; the
    env passes ``EnvConfig.observation_scale``) to known obstacles (K, 3), visible threats (T, 5: x, y, vx, vy,
    r) and the map edge, then ``approach_threats`` rows of ``threat_approach`` (clearances / ``scale``).
    ``directions`` caches ``ray_directions(lidar_rays)``. Which threats are visible is the caller's (the
    sensor's range and field of view), not ``scale``'s."""
    parts = []
    if lidar_rays:
        directions = ray_directions(lidar_rays) if directions is None else directions
        circles = np.vstack([np.asarray(obstacles)[:, :3].reshape(-1, 3),
                             np.asarray(threats)[:, [0, 1, 4]].reshape(-1, 3)])
        parts.append(ray_ranges(position, heading, circles, world_size, uav_radius, scale, directions) / scale)
    if approach_threats:
        parts.append(threat_approach(position, heading, speed, np.asarray(threats).reshape(-1, 5), uav_radius,
                                     approach_threats, horizon, scale).ravel())
    return np.concatenate(parts) if parts else np.empty(0)
