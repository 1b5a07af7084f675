"""Property tests: any valid config and any valid actions keep observations finite and inside the space."""

import math

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from uav_threat_env import ENV_ID, EnvConfig


@st.composite
def configs(draw):
    world = draw(st.floats(40.0, 150.0))
    sensor = draw(st.floats(30.0, 60.0))
    uav_r = draw(st.floats(0.2, 1.0))
    r_lo = draw(st.floats(1.0, 3.0))
    r_hi = draw(st.floats(r_lo, 4.0))
    cruise = draw(st.floats(4.0, 10.0))
    v_hi = draw(st.floats(1.0, 8.0))
    lead_hi = (sensor - uav_r) / (1.0 + v_hi / cruise)
    lead_lo = draw(st.floats(uav_r + r_hi, lead_hi))
    grid = draw(st.floats(1.0, 3.0))
    ahead_hi = draw(st.floats(ahead_lo := draw(st.floats(uav_r + r_hi, sensor * 0.8)), sensor))
    # leave room on the shortest possible route (start_goal_min_distance) for a threat and the goal area
    room = 0.6 * world - max(ahead_hi, lead_hi) - r_hi - uav_r - 10.0
    assume(room > 0.1 * 0.6 * world)
    trigger_hi = draw(st.floats(0.05, min(0.7, room / (0.6 * world))))
    trigger_lo = draw(st.floats(0.05, trigger_hi))
    return dict(
        world_size=world, start_goal_min_distance=0.6 * world, sensor_range=sensor, uav_radius=uav_r,
        num_obstacles=draw(st.integers(0, 14)), obstacle_radius_range=(2.0, draw(st.floats(2.0, 6.0))),
        num_static_threats=draw(st.integers(0, 2)), num_dynamic_threats=draw(st.integers(0, 2)),
        threat_radius_range=(r_lo, r_hi), cruise_speed=cruise, max_speed=cruise + draw(st.floats(0.0, 6.0)),
        max_acceleration=draw(st.floats(0.5, 10.0)), max_yaw_rate=draw(st.floats(0.2, 3.0)),
        dynamic_speed_range=(draw(st.floats(0.5, v_hi)), v_hi), dynamic_lead_range=(lead_lo, lead_hi),
        static_ahead_range=(ahead_lo, ahead_hi),
        dt=draw(st.floats(0.02, 1.0)), trigger_mode=draw(st.sampled_from(["progress", "time"])),
        dynamic_mode=draw(st.sampled_from(["along", "crossing", "mixed"])),
        trigger_progress_range=(trigger_lo, trigger_hi),
        grid_resolution=grid, route_margin=draw(st.floats(0.0, 2.5)),
        route_spacing=draw(st.floats(0.25, min(1.0, grid))), goal_radius=draw(st.floats(0.5, 5.0)),
        route_lookahead_points=draw(st.integers(1, 8)), route_lookahead_spacing=draw(st.floats(1.0, 8.0)),
        observed_obstacles=draw(st.integers(1, 6)), observed_threats=draw(st.integers(1, 4)),
        num_obstacles_type=draw(st.sampled_from([int, np.int64])))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides=configs(), seed=st.integers(0, 2**31 - 1),
       actions=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=150))
def test_valid_configs_and_actions_keep_observations_in_space(overrides, seed, actions):
    as_type = overrides.pop("num_obstacles_type")
    overrides["num_obstacles"] = as_type(overrides["num_obstacles"])  # numpy integers are accepted too
    cfg = EnvConfig(**overrides)
    # the registered limit counts steps: keep 40 s whatever dt is
    env = gym.make(ENV_ID, config=cfg, max_episode_steps=math.ceil(40.0 / cfg.dt))
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(np.array(a, dtype=np.float32))
        assert env.observation_space.contains(obs), obs
        assert np.isfinite(reward)
        nothing_near = cfg.num_obstacles == 0 and info["visible_threats"] == 0
        assert np.isfinite(info["min_clearance"]) or (nothing_near and info["min_clearance"] == np.inf)
        if terminated or truncated:
            obs, info = env.reset()
    env.close()
