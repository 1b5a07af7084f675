"""EnvConfig: defaults valid, every bad value gets an error naming the field and the allowed range."""

import dataclasses

import gymnasium as gym
import pytest

import uav_threat_env  # noqa: F401  (registers the env)
from uav_threat_env import EnvConfig


def test_defaults_are_valid_and_frozen():
    cfg = EnvConfig()
    assert cfg.cruise_speed == 8.0  # the paper's v0
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.dt = 0.2


def test_overrides_reach_the_env():
    env = gym.make("UAVSuddenThreat-v0", num_obstacles=3, dt=0.05, world_size=80.0, start_goal_min_distance=60.0)
    cfg = env.unwrapped.config
    assert (cfg.num_obstacles, cfg.dt, cfg.world_size) == (3, 0.05, 80.0)
    assert env.unwrapped.metadata["render_fps"] == 20
    assert type(env.unwrapped).metadata["render_fps"] == 10  # class-level metadata untouched
    env.close()


def test_unknown_keyword_lists_valid_names():
    with pytest.raises(TypeError, match="num_obstacle.*valid names:.*num_obstacles"):
        gym.make("UAVSuddenThreat-v0", num_obstacle=3)


@pytest.mark.parametrize(
    "field, value, fragment",
    [
        ("num_obstacles", -1, "integer >= 0"),
        ("num_static_threats", 1.5, "integer >= 0"),
        ("dt", 0.0, "> 0"),
        ("dt", float("nan"), "> 0"),
        ("world_size", -5.0, "> 0"),
        ("obstacle_radius_range", (5.0, 2.0), "lo <= hi"),
        ("obstacle_radius_range", (1.0, 60.0), "world_size/4"),
        ("threat_radius_range", (0.0, 2.0), "0 < lo"),
        ("uav_radius", 20.0, "world_size/10"),
        ("cruise_speed", 20.0, "max_speed"),
        ("trigger_mode", "sometimes", "progress"),
        ("dynamic_mode", "zigzag", "along"),
        ("static_ahead_range", (16.0, 60.0), "sensor_range"),
        ("static_ahead_range", (1.0, 20.0), "uav_radius \\+ max threat radius"),
        ("dynamic_lead_range", (12.0, 35.0), "spawns inside the sensor range"),
        ("trigger_progress_range", (0.2, 0.95), "0.9"),
        ("static_lateral_fraction", 1.0, "cover the route"),
        ("start_goal_min_distance", 500.0, "world diagonal"),
        ("reward_goal", float("inf"), "finite"),
        ("max_map_attempts", 0, "integer >= 1"),
        ("render_size", (600, 10), "integers in \\[32, 8192\\]"),
    ],
)
def test_bad_values_name_field_and_range(field, value, fragment):
    with pytest.raises(ValueError, match=rf"EnvConfig\.{field}=.*allowed: .*{fragment}"):
        EnvConfig(**{field: value})


def test_lists_become_tuples_from_kwargs():
    cfg = EnvConfig.from_kwargs(threat_radius_range=[2.0, 3.0])
    assert cfg.threat_radius_range == (2.0, 3.0)


def test_substeps_bound_relative_displacement():
    cfg = EnvConfig()
    worst = (cfg.max_speed + cfg.dynamic_speed_range[1]) * cfg.dt / cfg.substeps
    assert worst <= cfg.uav_radius
    assert EnvConfig(dt=0.4).substeps > cfg.substeps


def test_config_object_and_overrides_combine():
    base = EnvConfig(num_obstacles=2)
    env = uav_threat_env.UAVSuddenThreatEnv(config=base, num_static_threats=0)
    assert (env.config.num_obstacles, env.config.num_static_threats) == (2, 0)
    with pytest.raises(TypeError, match="EnvConfig"):
        uav_threat_env.UAVSuddenThreatEnv(config={"num_obstacles": 2})
