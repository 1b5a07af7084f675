"""The suites that separate planners (crossing, fast, dense): their episodes are what their names promise."""

import math

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.suites import BENCHMARK_SEED_BASE, SEEDS_PER_SUITE, SUITES, get_suite
from uav_threat_env import ENV_ID

EPISODES = 8


def _episodes(name):
    suite = get_suite(name)
    env = gym.make(ENV_ID, **suite.env_kwargs(0)).unwrapped
    for seed in suite.seeds(EPISODES):
        env.reset(seed=seed)
        yield env


def test_crossing_threats_cross_at_30_to_150_degrees():
    angles = []
    for env in _episodes("crossing"):
        route = env.world.route
        assert set(env.schedule.kind) == {"crossing"}
        for spec, velocity in zip(env.schedule.specs, env.schedule.velocity):
            tangent = route.tangent_at(spec.s_trigger + spec.distance)
            angles.append(math.degrees(math.acos(np.clip(velocity @ tangent / np.linalg.norm(velocity), -1, 1))))
    assert 30 - 1e-6 <= min(angles) and max(angles) <= 150 + 1e-6
    assert min(angles) < 60 and max(angles) > 120  # both ways of crossing, not only near-perpendicular


def test_fast_threats_outrun_the_uav_and_appear_inside_the_sensor_range():
    speeds = []
    for env in _episodes("fast"):
        cfg, schedule = env.config, env.schedule
        assert np.all(schedule.dynamic)
        for spec, spawn, velocity, radius in zip(schedule.specs, schedule.spawn, schedule.velocity, schedule.radius):
            speed = float(np.linalg.norm(velocity))
            assert cfg.cruise_speed < speed <= 2 * cfg.cruise_speed + 1e-9
            speeds.append(speed)
            trigger_point = env.world.route.point_at(spec.s_trigger)
            assert np.linalg.norm(spawn - trigger_point) - radius <= cfg.sensor_range  # visible when it appears
    assert max(speeds) > 1.8 * env.config.cruise_speed


def test_dense_scenes_have_six_threats_and_twenty_obstacles_or_more():
    for env in _episodes("dense"):
        assert len(env.schedule) >= 6 and len(env.world.obstacles) >= 20
        static = env.schedule.kind.count("static")
        assert static == env.config.num_static_threats and len(env.schedule) - static == env.config.num_dynamic_threats


def test_new_suites_have_their_own_indices_and_disjoint_seeds():
    indices = [suite.index for suite in SUITES.values()]
    assert len(set(indices)) == len(indices)
    assert {get_suite(n).index for n in ("crossing", "fast", "dense")} == {6, 7, 8}
    spans = sorted((suite.seeds(1)[0], suite.seeds(1, SEEDS_PER_SUITE - 1)[0]) for suite in SUITES.values())
    assert spans[0][0] == BENCHMARK_SEED_BASE
    assert all(last < first for (_, last), (first, _) in zip(spans, spans[1:]))


@pytest.mark.parametrize("name", ["crossing", "fast", "dense"])
def test_route_follow_hits_a_threat(name):
    from baselines.benchmark import run_episode

    for episode, seed in enumerate(get_suite(name).seeds(3)):
        row = run_episode("route-follow", name, episode, seed)
        assert row["outcome"] == "collision" and row["collision"] == "threat"
