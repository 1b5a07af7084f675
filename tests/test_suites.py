"""The suites: sealed seed splits, frozen versioned definitions, and episodes that are what their names promise."""

import math

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.bench.suites import (
    BENCHMARK_SEED_BASE,
    EVAL_SEEDS,
    SEEDS_PER_SUITE,
    SPLITS,
    SUITE_VERSIONS,
    SUITES,
    TRAIN_SEEDS,
    get_suite,
)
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


def test_disturbed_suites_are_multi_v1_with_their_disturbance_and_the_same_maps_and_threats():
    multi = get_suite("multi")
    for name, on in (("windy", "wind_speed"), ("noisy", "threat_position_noise"), ("late", "detection_latency")):
        suite = get_suite(name)
        assert suite.versioned_name == f"{name}-v1" and suite.index == {"windy": 9, "noisy": 10, "late": 11}[name]
        assert {k: v for k, v in suite.overrides.items() if k in multi.overrides} == multi.overrides
        env, clean = (gym.make(ENV_ID, **kwargs).unwrapped for kwargs in (suite.env_kwargs(0), multi.env_kwargs(0)))
        assert getattr(env.config, on) > 0
        for seed in suite.seeds(3):
            env.reset(seed=seed)
            clean.reset(seed=seed)
            assert len(env.schedule) == 4
            if name != "late":  # late-v1 shortens the moving threats' lead for its 30 m sensor range
                assert np.array_equal(env.schedule.spawn, clean.schedule.spawn)
    late = gym.make(ENV_ID, **get_suite("late").env_kwargs(0)).unwrapped.config
    assert late.sensor_range == 30.0 and late.sensor_fov == pytest.approx(math.pi / 4)
    assert late.detection_latency == 0.75
    windy = gym.make(ENV_ID, **get_suite("windy").env_kwargs(0)).unwrapped
    windy.reset(seed=get_suite("windy").seeds(1)[0])
    steady = 2.0 * np.array((math.cos(math.pi / 2), math.sin(math.pi / 2)))
    assert windy.config.wind_speed == 2.0 and np.all(np.array(windy.wind.velocity) != steady)  # and gusts on it


def test_new_suites_have_their_own_indices_and_disjoint_seeds():
    indices = [suite.index for suite in SUITES.values()]
    assert len(set(indices)) == len(indices)
    assert {get_suite(n).index for n in ("crossing", "fast", "dense")} == {6, 7, 8}
    spans = sorted((suite.block("validation").start, suite.block("test").stop - 1) for suite in SUITES.values())
    assert spans[0][0] == BENCHMARK_SEED_BASE
    assert all(last < first for (_, last), (first, _) in zip(spans, spans[1:]))


#: Every suite version's definition, pinned: a change to one fails here until it gets a new version (and a new
#: line), the old line staying as it is.
FROZEN = {
    "clear-v1": "d86dc4bdb736cbd8",
    "static-v1": "c79477931a4d64dc",
    "dynamic-v1": "c9eb4a181c7c4e8e",
    "mixed-v1": "58a5655c377afb66",
    "multi-v1": "f580ea21de1916cb",
    "paper-v1": "d94dcb17bf53c899",
    "paper-v2": "92cac6a08caddcbd",
    "crossing-v1": "43bdbe5c72b86562",
    "fast-v1": "c0598c7c63276f53",
    "dense-v1": "0c84fa0ff127865f",
    "dense-v2": "06e62ffecb216157",
    "windy-v1": "63763a125acf7220",
    "noisy-v1": "92b0d231efb0d206",
    "late-v1": "405f8b6b938af87c",
}


def test_every_suite_definition_is_frozen_under_its_version():
    assert {name: suite.fingerprint() for name, suite in SUITE_VERSIONS.items()} == FROZEN


def test_a_changed_definition_changes_the_fingerprint():
    import dataclasses

    suite = get_suite("multi")
    changed = dataclasses.replace(suite, overrides={**suite.overrides, "num_static_threats": 3})
    assert changed.fingerprint() != suite.fingerprint()
    assert dataclasses.replace(suite, description="reworded").fingerprint() == suite.fingerprint()


def test_base_names_mean_the_newest_version_and_old_versions_stay():
    assert get_suite("paper").versioned_name == "paper-v2" and get_suite("dense").versioned_name == "dense-v2"
    assert get_suite("paper-v1").scenarios and get_suite("dense-v1").overrides == get_suite("dense-v2").overrides
    assert get_suite("static") is get_suite("static-v1")
    with pytest.raises(ValueError, match=r"unknown suite 'paper-v3'; valid: clear, .* paper-v1, paper-v2"):
        get_suite("paper-v3")


@pytest.mark.parametrize("name", sorted(SUITE_VERSIONS))
def test_the_three_splits_are_disjoint_and_apart_from_training_and_evaluation(name):
    suite = get_suite(name)
    blocks = {split: suite.block(split) for split in SPLITS}
    assert blocks["train"] == TRAIN_SEEDS
    validation, test = blocks["validation"], blocks["test"]
    assert validation.stop == test.start and len(validation) == len(test) == SEEDS_PER_SUITE // 2
    assert validation.start == BENCHMARK_SEED_BASE + suite.index * SEEDS_PER_SUITE
    for block in (validation, test):
        assert block.start >= EVAL_SEEDS.stop > TRAIN_SEEDS.stop
    # the published 0.4 seeds (offsets 0-99 of each block) and later checks are validation seeds
    assert suite.seeds(100) == list(range(validation.start, validation.start + 100))
    assert suite.seeds(3, split="test") == [test.start, test.start + 1, test.start + 2]
    assert [suite.split_of(seed) for seed in (5, validation.start + 5009, test.start, test.stop)] == \
        ["train", "validation", "test", None]
    others = [s for s in SUITES.values() if s.index != suite.index]
    assert all(not set(suite.seeds(50, split="test")) & set(o.seeds(50, split="test")) for o in others)


def test_seeds_reject_an_unknown_split_and_a_range_past_the_split():
    suite = get_suite("static")
    with pytest.raises(ValueError, match=r"unknown split 'holdout'; valid: train, validation, test"):
        suite.seeds(1, split="holdout")
    with pytest.raises(ValueError, match="50000 seeds of the suite's test split"):
        suite.seeds(2, offset=SEEDS_PER_SUITE // 2 - 1, split="test")
    assert len(suite.seeds(1, offset=len(TRAIN_SEEDS) - 1, split="train")) == 1


def _obstacles(name, seeds):
    suite = get_suite(name)
    out = []
    for i, seed in enumerate(seeds):
        env = gym.make(ENV_ID, **suite.env_kwargs(i)).unwrapped
        env.reset(seed=seed)
        out.append((env.world.obstacles.round(6).tobytes(), env.schedule.spawn.round(6).tobytes()))
        env.close()
    return out


def test_paper_v1_has_six_episodes_whatever_the_seed_and_v2_draws_one_per_seed():
    v1 = get_suite("paper-v1")
    assert v1.distinct_episodes == 6 and get_suite("paper-v2").distinct_episodes is None
    # episode i of training seed 7 is episode i of the test split: the seed changes nothing
    assert _obstacles("paper-v1", [7] * 6) == _obstacles("paper-v1", v1.seeds(6, split="test"))
    assert len(set(_obstacles("paper-v1", v1.seeds(12)))) == 6
    drawn = _obstacles("paper-v2", get_suite("paper-v2").seeds(6, split="test"))
    assert len(set(drawn)) == 6 and not set(drawn) & set(_obstacles("paper-v2", get_suite("paper-v2").seeds(6)))


def test_paper_v2_episodes_hold_the_papers_setting():
    env = gym.make(ENV_ID, **get_suite("paper-v2").env_kwargs(0)).unwrapped
    for seed in get_suite("paper-v2").seeds(8, split="test"):
        env.reset(seed=seed)
        assert len(env.world.obstacles) == 8 and env.schedule.kind in (("static", "along"), ("along", "static"))
        static = env.schedule.kind.index("static")
        assert env.schedule.specs[static].lateral == 0.0  # centred on the route
        assert np.linalg.norm(env.world.goal - env.world.start) >= 100.0
        speed = np.linalg.norm(env.schedule.velocity[1 - static])
        assert 3.0 <= speed <= 5.0


@pytest.mark.parametrize("name", ["crossing", "fast", "dense"])
def test_route_follow_hits_a_threat(name):
    from baselines.bench.benchmark import run_episode

    for episode, seed in enumerate(get_suite(name).seeds(3)):
        row = run_episode("route-follow", name, episode, seed)
        assert row["outcome"] == "collision" and row["collision"] == "threat"
