"""Property tests: any valid config and any valid actions keep observations finite and inside the space."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uav_threat_env import EnvConfig, UAVSuddenThreatEnv


@st.composite
def configs(draw):
    world = draw(st.floats(80.0, 150.0))
    sensor = draw(st.floats(30.0, 60.0))
    uav_r = draw(st.floats(0.3, 1.0))
    r_lo = draw(st.floats(1.0, 3.0))
    r_hi = draw(st.floats(r_lo, 4.0))
    cruise = draw(st.floats(4.0, 10.0))
    v_hi = draw(st.floats(1.0, 8.0))
    lead_hi = (sensor - uav_r) / (1.0 + v_hi / cruise)
    lead_lo = draw(st.floats(uav_r + r_hi, lead_hi))
    ahead_lo = draw(st.floats(uav_r + r_hi, sensor * 0.8))
    return EnvConfig(
        world_size=world, start_goal_min_distance=0.7 * world, sensor_range=sensor, uav_radius=uav_r,
        num_obstacles=draw(st.integers(0, 14)), obstacle_radius_range=(2.0, draw(st.floats(2.0, 6.0))),
        num_static_threats=draw(st.integers(0, 2)), num_dynamic_threats=draw(st.integers(0, 2)),
        threat_radius_range=(r_lo, r_hi), cruise_speed=cruise, max_speed=cruise + draw(st.floats(0.0, 6.0)),
        dynamic_speed_range=(draw(st.floats(0.5, v_hi)), v_hi), dynamic_lead_range=(lead_lo, lead_hi),
        static_ahead_range=(ahead_lo, draw(st.floats(ahead_lo, sensor))),
        dt=draw(st.floats(0.02, 0.3)), trigger_mode=draw(st.sampled_from(["progress", "time"])),
        dynamic_mode=draw(st.sampled_from(["along", "crossing", "mixed"])),
        route_lookahead_points=draw(st.integers(1, 8)), observed_obstacles=draw(st.integers(1, 6)),
        observed_threats=draw(st.integers(1, 4)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cfg=configs(), seed=st.integers(0, 2**31 - 1),
       actions=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=120))
def test_valid_configs_and_actions_keep_observations_in_space(cfg, seed, actions):
    env = UAVSuddenThreatEnv(config=cfg)
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(np.array(a, dtype=np.float32))
        assert env.observation_space.contains(obs), obs
        assert np.isfinite(reward)
        nothing_near = cfg.num_obstacles == 0 and info["visible_threats"] == 0
        assert np.isfinite(info["min_clearance"]) or (nothing_near and info["min_clearance"] == np.inf)
        if terminated:
            obs, info = env.reset()
