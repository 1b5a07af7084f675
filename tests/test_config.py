"""EnvConfig: defaults valid, every bad value gets an error naming the field and the allowed range."""

import dataclasses
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401  (registers the env)
from uav_threat_env import ENV_ID, EnvConfig


def test_defaults_are_valid_and_frozen():
    cfg = EnvConfig()
    assert cfg.cruise_speed == 8.0  # the paper's v0
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.dt = 0.2


def test_overrides_reach_the_env():
    env = gym.make(ENV_ID, num_obstacles=3, dt=0.05, world_size=80.0, start_goal_min_distance=60.0)
    cfg = env.unwrapped.config
    assert (cfg.num_obstacles, cfg.dt, cfg.world_size) == (3, 0.05, 80.0)
    assert env.unwrapped.metadata["render_fps"] == 20
    assert type(env.unwrapped).metadata["render_fps"] == 10  # class-level metadata untouched
    env.close()


def test_unknown_keyword_lists_valid_names():
    with pytest.raises(TypeError, match="num_obstacle.*valid names:.*num_obstacles"):
        gym.make(ENV_ID, num_obstacle=3)


def test_unknown_keywords_say_unexpected_keyword_argument_as_python_does_with_the_closest_field():
    """Wrappers such as torchrl's GymEnv pass optional keywords (``frameskip``) and retry without them only on
    Python's own message; the closest field helps a typo."""
    with pytest.raises(TypeError) as error:
        EnvConfig.from_kwargs(frameskip=1)
    assert "got an unexpected keyword argument 'frameskip'; valid names: world_size," in str(error.value)
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'max_yawrate' \(did you mean 'max_yaw_rate'\?\), "
                                        r"and 'zzz'; valid names"):
        EnvConfig.from_kwargs(zzz=1, max_yawrate=1.0)


def test_the_largest_yaw_rate_is_a_full_turn_per_second():
    assert EnvConfig(max_yaw_rate=2 * math.pi).max_yaw_rate == 2 * math.pi


@pytest.mark.parametrize(
    "field, value, fragment",
    [
        ("num_obstacles", -1, r"integer in \[0, 500\]"),
        ("num_obstacles", 501, r"integer in \[0, 500\]"),
        ("num_static_threats", 101, r"integer in \[0, 100\]"),
        ("num_dynamic_threats", 101, r"integer in \[0, 100\]"),
        ("max_map_attempts", 101, r"integer in \[1, 100\]"),
        ("route_lookahead_points", 101, r"integer in \[1, 100\]"),
        ("observed_obstacles", 501, r"integer in \[1, 500\]"),
        ("observed_threats", 201, r"integer in \[1, 200\]"),
        ("world_size", 1001.0, "<= 1000"),
        ("world_size", 1e5, "<= 1000"),
        ("dt", 1.01, "<= 1"),
        ("dt", 1e5, "<= 1"),
        ("max_speed", 101.0, "<= 100"),
        ("max_yaw_rate", 1e9, r"<= 2π = 6.28319 rad/s"),
        ("max_yaw_rate", 6.3, r"<= 2π = 6.28319 rad/s"),
        ("grid_resolution", 0.19, "500 A\\* cells per side"),
        ("route_spacing", 0.019, "bounds the route's samples"),
        ("reward_control", -1e308, "reward stays finite"),
        ("reward_progress", 1.1e6, "reward stays finite"),
        ("start_goal_min_distance", 114.5, "0.8 × diagonal"),
        ("world_size", 15.0, ">= 20"),
        ("goal_radius", 30.0, "start_goal_min_distance / 4"),
        ("uav_radius", 1e-4, ">= 0.05"),
        ("route_margin", 50.0, "world_size/10"),
        ("route_spacing", 5.0, "clearance is verified at the samples"),
        ("route_lookahead_spacing", 0.1, "route_spacing"),
        ("route_lookahead_spacing", 1e19, "<= world_size"),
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
        ("max_map_attempts", 0, r"integer in \[1, 100\]"),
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


@pytest.mark.parametrize("field, value", [
    ("dt", "0.1"), ("dt", None), ("dt", 1 + 2j), ("world_size", np.bool_(True)), ("num_obstacles", True),
    ("num_static_threats", 1.5), ("num_obstacles", np.float64(3.0)), ("trigger_mode", 3), ("scenario", 1),
    ("obstacle_radius_range", "37"), ("obstacle_radius_range", 5.0), ("obstacle_radius_range", (3.0, None)),
    ("obstacle_radius_range", (True, 7.0)), ("obstacle_radius_range", (3.0, 5.0, 7.0)),
    ("obstacle_radius_range", np.array([[3.0, 7.0]])), ("render_size", (600.0, 600.0)), ("reward_goal", "50"),
])
def test_wrong_types_raise_type_error_naming_field_and_type(field, value):
    with pytest.raises(TypeError, match=rf"EnvConfig\.{field}=.*wrong type .*; expected "):
        EnvConfig(**{field: value})


@pytest.mark.parametrize("pair", [(np.float32(3), np.float32(7)), np.array([3.0, 7.0]), [3, 7],
                                  np.array([3, 7], dtype=np.int16), (3, np.float64(7.0))])
def test_pairs_of_any_real_numbers_become_tuples_of_floats(pair):
    cfg = EnvConfig(obstacle_radius_range=pair)
    reference = EnvConfig(obstacle_radius_range=(3.0, 7.0))
    assert cfg.obstacle_radius_range == (3.0, 7.0) and type(cfg.obstacle_radius_range) is tuple
    assert all(type(v) is float for v in cfg.obstacle_radius_range)
    assert cfg == reference and hash(cfg) == hash(reference) and pickle.loads(pickle.dumps(cfg)) == reference


def test_render_size_array_becomes_a_tuple_of_ints():
    cfg = EnvConfig(render_size=np.array([640, 480]))
    assert cfg.render_size == (640, 480) and all(type(v) is int for v in cfg.render_size)


def test_extreme_reward_weights_within_bounds_give_finite_rewards():
    weights = {name: value for name in ("reward_progress", "reward_goal", "reward_collision", "reward_control",
                                        "reward_deviation") for value in [-uav_threat_env.config.MAX_REWARD_WEIGHT]}
    env = gym.make(ENV_ID, **weights).unwrapped
    env.reset(seed=0)
    for _ in range(50):
        _, reward, terminated, _, _ = env.step(np.array([1.0, 1.0]))
        assert math.isfinite(reward) and reward < 0.0
        if terminated:
            break
    assert terminated  # the circling UAV leaves its route and crashes: the collision term counted too


def test_start_and_goal_edge_margin_has_one_source():
    from uav_threat_env import world

    assert world.ENDPOINT_EDGE_MARGIN is uav_threat_env.config.ENDPOINT_EDGE_MARGIN


def test_largest_start_goal_distance_is_drawn_at_every_reset():
    largest = uav_threat_env.config.START_GOAL_FRACTION * (40.0 - 10.0) * math.sqrt(2)
    cfg = EnvConfig(world_size=40.0, start_goal_min_distance=largest, num_obstacles=0, num_static_threats=0)
    env = gym.make(ENV_ID, config=cfg).unwrapped
    for seed in range(30):
        env.reset(seed=seed)
        assert np.linalg.norm(env.world.goal - env.world.start) >= largest
    with pytest.raises(ValueError, match="start_goal_min_distance"):
        dataclasses.replace(cfg, start_goal_min_distance=largest * 1.001)


def test_scenario_without_a_route_for_the_margin_is_refused_when_the_env_is_made():
    with pytest.raises(ValueError, match=r"EnvConfig\.route_margin=5\.0 .*scenario 'paper-2' has a route"):
        gym.make(ENV_ID, scenario="paper-2", route_margin=5.0)
    gym.make(ENV_ID, scenario="paper-2", route_margin=2.0).close()  # a route at this margin


@pytest.mark.parametrize("overrides, fields", [
    (dict(num_obstacles=200), "num_obstacles, obstacle_radius_range, route_margin, uav_radius, grid_resolution"),
    (dict(num_static_threats=100, trigger_progress_range=(0.9, 0.9), max_map_attempts=2),
     "num_static_threats, num_dynamic_threats, threat_radius_range, trigger_progress_range"),
])
def test_maps_that_cannot_be_drawn_raise_scenario_error_naming_fields(overrides, fields):
    env = gym.make(ENV_ID, **overrides)
    with pytest.raises(uav_threat_env.ScenarioError, match=rf"max_map_attempts={env.unwrapped.config.max_map_attempts}"
                       rf" draws .*change .*{fields}.*, or raise max_map_attempts"):
        env.reset(seed=0)
    assert issubclass(uav_threat_env.ScenarioError, RuntimeError)  # callers catching RuntimeError still work


def test_moving_threat_lead_bound_keeps_the_spawn_inside_the_sensor_range():
    """A moving threat spawns lead × (1 + speed / cruise_speed) ahead of the UAV's centre, which must be
    within sensor_range - uav_radius: the largest lead is accepted, one just beyond it refused."""
    largest = (40.0 - 0.5) / (1.0 + 6.0 / 8.0)
    EnvConfig(num_dynamic_threats=1, dynamic_lead_range=(12.0, largest))
    with pytest.raises(ValueError, match="dynamic_lead_range"):
        EnvConfig(num_dynamic_threats=1, dynamic_lead_range=(12.0, largest + 0.01))
