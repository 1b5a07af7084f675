"""The observation, slot by slot, against a reference written from the documented table
(``OBSERVATION_TABLE``) from public state only (the planner's view, the route, the appeared threats, the
config): a plain per-item loop that projects, senses and sorts on its own, no shared code with the env's
vectorised builder or its bookkeeping."""

import math

import gymnasium as gym
import numpy as np
import pytest

from uav_threat_env import ENV_ID


def _body(dx, dy, heading):
    """World offset -> body frame (x forward, y left)."""
    c, s = math.cos(heading), math.sin(heading)
    return c * dx + s * dy, -s * dx + c * dy


def _clip(values):
    return [min(max(v, -1.0), 1.0) for v in values]


def reference_observation(env) -> np.ndarray:
    """The observation of the documented table, from ``planner_view()``, the route, ``threat_states()`` and
    the config."""
    u = env.unwrapped
    cfg, view = u.config, u.planner_view()
    scale = cfg.sensor_range if cfg.observation_range is None else cfg.observation_range
    x, y = view.uav_position
    heading, speed = view.uav_heading, view.uav_speed
    route = np.asarray(view.route)
    # the UAV's projection on the route polyline (nearest point, full search): segment, arc length, side
    best = (math.inf, 0, 0.0, 0.0)
    for i in range(len(route) - 1):
        (ax, ay), (bx, by) = route[i], route[i + 1]
        dx, dy = bx - ax, by - ay
        t = min(max(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0), 1.0)
        best = min(best, (math.hypot(x - ax - t * dx, y - ay - t * dy), i, t, dx * (y - ay) - dy * (x - ax)))
    distance, i, t, side = best
    s = u.world.route.s  # arc length of the route's samples
    arc = s[i] + t * (s[i + 1] - s[i])
    cross_track = distance if side >= 0 else -distance  # left of the route is positive
    error = heading - u.world.route.headings[i]  # the route's own tangent at that sample
    gx, gy = view.goal[0] - x, view.goal[1] - y
    goal_distance = math.hypot(gx, gy)
    obs = [speed / cfg.max_speed, math.sin(error), math.cos(error), cross_track / scale,
           arc / u.world.route.length, *_body(gx / goal_distance, gy / goal_distance, heading),
           goal_distance / (cfg.world_size * math.sqrt(2.0))]
    spacing = math.dist(route[0], route[1])
    stride = max(1, round(cfg.route_lookahead_spacing / spacing))
    for k in range(1, cfg.route_lookahead_points + 1):
        px, py = route[min(i + k * stride, len(route) - 1)]
        obs += _clip(v / scale for v in _body(px - x, py - y, heading))
    rows = []
    for ox, oy, r in view.obstacles:
        clearance = math.hypot(ox - x, oy - y) - r - cfg.uav_radius
        bx, by = _body(ox - x, oy - y, heading)
        rows.append((clearance, _clip([bx / scale, by / scale, clearance / scale, r / scale]) + [1.0]))
    rows = [row for _, row in sorted(rows)[: cfg.observed_obstacles]]
    obs += [v for row in rows for v in row] + [0.0] * 5 * (cfg.observed_obstacles - len(rows))
    velocity_scale = (cfg.max_speed + cfg.dynamic_speed_range[1] if cfg.observation_speed_range is None
                      else cfg.observation_speed_range)
    ux, uy = speed * math.cos(heading), speed * math.sin(heading)
    rows = []
    for threat_id, (tx, ty, vx, vy, r) in enumerate(u.threat_states()):  # every appeared threat, in order
        if math.hypot(tx - x, ty - y) - r > cfg.sensor_range:
            continue  # visible: its boundary within sensor range
        clearance = math.hypot(tx - x, ty - y) - r - cfg.uav_radius
        bx, by = _body(tx - x, ty - y, heading)
        bvx, bvy = _body(vx - ux, vy - uy, heading)
        dynamic = float(u.schedule.dynamic[threat_id])
        rows.append((clearance, _clip([bx / scale, by / scale, bvx / velocity_scale, bvy / velocity_scale,
                                       clearance / scale, r / scale]) + [dynamic, 1.0]))
    rows = [row for _, row in sorted(rows)[: cfg.observed_threats]]
    obs += [v for row in rows for v in row] + [0.0] * 8 * (cfg.observed_threats - len(rows))
    return np.clip(obs, -1.0, 1.0)  # the whole vector saturates


@pytest.mark.parametrize("overrides", [
    {},
    {"num_static_threats": 2, "num_dynamic_threats": 3, "observed_threats": 2, "dynamic_mode": "mixed"},
    {"num_obstacles": 2, "observed_obstacles": 5, "route_lookahead_points": 2, "trigger_mode": "time"},
    {"num_static_threats": 2, "num_dynamic_threats": 2, "sensor_range": 30.0, "observation_range": 40.0,
     "dynamic_lead_range": (12.0, 16.5)},
    {"num_static_threats": 1, "num_dynamic_threats": 2, "observation_range": 15.0},
    {"num_static_threats": 1, "num_dynamic_threats": 2, "dynamic_speed_range": (12.0, 16.0),
     "dynamic_lead_range": (8.0, 13.0), "observation_speed_range": 18.0},
])
def test_observation_matches_the_documented_table(overrides):
    env = gym.make(ENV_ID, **overrides)
    rng = np.random.default_rng(7)
    checked = with_threats = 0
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for _ in range(400):
            np.testing.assert_allclose(obs, reference_observation(env), atol=2e-6, rtol=1e-5)
            checked += 1
            with_threats += env.unwrapped.planner_view().threat_ids.size > 0
            action = np.clip(rng.normal([0.0, 0.0], [0.3, 0.5]), -1, 1).astype(np.float32)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    assert with_threats >= 20 and checked >= 4 * 20  # the threat rows were exercised, not only empty ones


def test_build_takes_the_position_and_goal_as_arrays_or_tuples_alike():
    """The env passes a float64 array and a list; callers of the old signature pass a tuple and an array."""
    env = gym.make(ENV_ID, num_dynamic_threats=1).unwrapped
    env.reset(seed=4)
    for _ in range(30):
        env.step(np.array([0.2, -0.1]))
    sensed = env._sense()
    route, physics = env.world.route, env.physics
    rest = (physics.heading, physics.speed, float(route.headings[env._route_index]), env.cross_track,
            env.route_s / route.length)
    tail = (env._ahead[env._route_index], sensed, env._threat_velocity)
    builder = env._observations
    as_env = builder.build(np.array(physics.position), *rest, env.world.goal.tolist(), *tail)
    as_before = builder.build(tuple(physics.position), *rest, env.world.goal, *tail)
    assert as_env.tobytes() == as_before.tobytes() == env._observation(sensed).tobytes()
