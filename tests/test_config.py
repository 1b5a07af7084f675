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
        ("num_static_threats", 1.5, "an integer"),
        ("num_obstacles", True, "integer >= 0"),
        ("dt", "0.1", "a real number"),
        ("world_size", 15.0, ">= 20"),
        ("goal_radius", 30.0, "start_goal_min_distance / 4"),
        ("uav_radius", 1e-4, ">= 0.05"),
        ("route_margin", 50.0, "world_size/10"),
        ("route_spacing", 5.0, "clearance is verified at the samples"),
        ("route_lookahead_spacing", 0.1, "route_spacing"),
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
        ("static_ahead_range", (1.0, 20.0), "uav_radius \\+ threat_radius_range"),
        ("dynamic_lead_range", (12.0, 35.0), "spawns inside the sensor range"),
        ("trigger_progress_range", (0.2, 0.95), "0.9"),
        ("static_lateral_fraction", 1.0, "cover the route"),
        ("start_goal_min_distance", 500.0, "diagonal of the area"),
        ("reward_goal", float("inf"), "finite"),
        ("max_map_attempts", 0, "integer >= 1"),
        ("render_size", (600, 10), "integers in \\[32, 8192\\]"),
    ],
)
def test_bad_values_name_field_and_range(field, value, fragment):
    extra = {"num_dynamic_threats": 1} if field == "dynamic_lead_range" else {}
    with pytest.raises(ValueError, match=rf"EnvConfig\.{field}=.*allowed: .*{fragment}"):
        EnvConfig(**{field: value}, **extra)


def test_lists_become_tuples_from_kwargs():
    cfg = EnvConfig.from_kwargs(threat_radius_range=[2.0, 3.0])
    assert cfg.threat_radius_range == (2.0, 3.0)


def test_numpy_numbers_are_accepted_as_python_numbers():
    import numpy as np

    cfg = EnvConfig(num_obstacles=np.int64(3), dt=np.float32(0.1), world_size=np.int32(90))
    assert type(cfg.num_obstacles) is int and type(cfg.dt) is float and type(cfg.world_size) is float
    assert cfg.num_obstacles == 3 and abs(cfg.dt - 0.1) < 1e-7


def test_moving_threat_ranges_are_checked_only_when_there_are_moving_threats():
    EnvConfig(cruise_speed=2.0, num_dynamic_threats=0)  # the lead range is irrelevant without moving threats
    with pytest.raises(ValueError, match="dynamic_lead_range.*cruise_speed"):
        EnvConfig(cruise_speed=2.0, num_dynamic_threats=1)


def test_config_object_and_overrides_combine():
    base = EnvConfig(num_obstacles=2)
    env = uav_threat_env.UAVSuddenThreatEnv(config=base, num_static_threats=0)
    assert (env.config.num_obstacles, env.config.num_static_threats) == (2, 0)
    with pytest.raises(TypeError, match="EnvConfig"):
        uav_threat_env.UAVSuddenThreatEnv(config={"num_obstacles": 2})
