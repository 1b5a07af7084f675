"""The environment's Gymnasium contract: checkers, determinism, copying, vectorisation, bad actions."""

import copy
import dataclasses
import pickle
import warnings
from decimal import Decimal

import gymnasium as gym
import numpy as np
import pytest
from episodes import fly_episode
from gymnasium.utils.env_checker import check_env

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID, PlannerView

MIXED = dict(num_static_threats=1, num_dynamic_threats=1)


def test_gymnasium_check_env_passes_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gym.make included: no "v0 is out of date" (the lidar variant is no v1)
        env = gym.make(ENV_ID, **MIXED)
        check_env(env.unwrapped, skip_render_check=True)
        env.reset(seed=0)
        env.step(env.action_space.sample())  # through gym.make's PassiveEnvChecker
    env.close()


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for env in (gym.make(ENV_ID, **MIXED), gym.make(ENV_ID).unwrapped):
            sb3_check_env(env, warn=True)
            env.close()


def test_registered_with_time_limit_and_module_prefix():
    env = gym.make("uav_threat_env:UAVSuddenThreat-v0")
    assert env.spec.max_episode_steps == uav_threat_env.MAX_EPISODE_STEPS
    env.close()


def _rollout(seed, steps, **overrides):
    env = gym.make(ENV_ID, **overrides)
    rng = np.random.default_rng(123)
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        trace.append(np.append(obs, reward))
        if terminated or truncated:
            obs, _ = env.reset()
            trace.append(obs)
    env.close()
    return trace


def test_same_seed_and_actions_give_identical_observations_over_1000_steps():
    a = _rollout(7, 1000, **MIXED)
    b = _rollout(7, 1000, **MIXED)
    assert len(a) == len(b)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_different_seeds_give_different_maps():
    env = gym.make(ENV_ID)
    maps = []
    for seed in range(5):
        env.reset(seed=seed)
        maps.append(env.unwrapped.world.obstacles.copy())
    assert all(not np.array_equal(maps[i], maps[j]) for i in range(5) for j in range(i + 1, 5))
    env.close()


@pytest.mark.parametrize("clone", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))])
def test_copied_env_continues_identically(clone):
    env = gym.make(ENV_ID, **MIXED).unwrapped
    env.reset(seed=3)
    policy = RouteFollowPolicy(env)
    for _ in range(60):  # past the first threat's appearance
        env.step(policy.predict(None)[0])
    twin = clone(env)
    assert twin.physics.position == env.physics.position
    assert np.array_equal(twin.appear_time, env.appear_time, equal_nan=True)
    for _ in range(40):
        action = policy.predict(None)[0]
        a, b = env.step(action), twin.step(action)
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        if a[2]:
            break


def test_async_vector_env_runs():
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="async")
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, envs.single_observation_space.shape[0])
    for _ in range(20):
        obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert np.all(np.isfinite(obs)) and envs.single_observation_space.contains(obs[0])
    envs.close()


@pytest.mark.parametrize("action, fragment", [
    (np.array([np.nan, 0.0]), "finite"),
    (np.array([0.0, np.inf]), "finite"),
    (np.array([1.5, 0.0]), r"\[-1, 1\]"),
    (np.array([0.0, 0.0, 0.0]), "shape"),
])
def test_bad_actions_raise_clear_errors(action, fragment):
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=fragment):
        env.step(action)


@pytest.mark.parametrize("action", [
    np.array([0.5 + 0j, -0.25]), np.array(["0.5", "-0.25"]), ["0.5", "-0.25"], np.array([b"0.5", b"0"]),
    np.array([Decimal("0.5"), Decimal("-0.25")], dtype=object), np.array([1, 0], dtype="timedelta64[s]"),
    np.array(["2026-01-01", "2026-01-02"], dtype="datetime64[D]"), np.array([True, False]), [True, False],
])
def test_non_real_action_dtypes_raise_type_error(action):
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    with pytest.raises(TypeError, match="action must hold real numbers .*got dtype"):
        env.step(action)
    assert env.steps == 0  # refused before any work


@pytest.mark.parametrize("action", [
    [0.5, -0.25], (0.5, -0.25), np.array([0.5, -0.25], dtype=np.float32),
    np.array([0.5, -0.25], dtype=np.longdouble), np.array([0.5, -0.25], dtype=np.float16),
])
def test_any_real_array_is_taken_as_float64(action):
    """Whatever the array's dtype, the step is the one of the float64 action: same state, float reward."""
    reference, env = gym.make(ENV_ID).unwrapped, gym.make(ENV_ID).unwrapped
    reference.reset(seed=0)
    env.reset(seed=0)
    expected = reference.step(np.array([0.5, -0.25]))
    obs, reward, *_ = env.step(action)
    assert type(reward) is float and type(env.physics.speed) is float
    assert reward == pytest.approx(expected[1], rel=1e-6)
    np.testing.assert_allclose(obs, expected[0], atol=1e-6)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        env.step(np.array([2, 0]))  # integers are checked like floats
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        env.step(np.array([0, 255], dtype=np.uint8))


def test_reset_options_are_rejected_by_name():
    env = gym.make(ENV_ID).unwrapped
    with pytest.raises(ValueError, match="scenario"):
        env.reset(seed=0, options={"scenario": 1})
    with pytest.raises(TypeError, match=r"reset options must be None or a dict, got list: \[1, 2\]"):
        env.reset(seed=0, options=[1, 2])


def test_info_keys_keep_one_type_from_reset_through_collision_and_goal():
    """Batched consumers stack info per key: each key has one type whatever happens (collision a name, ""
    for none, never None)."""
    types, kinds = {}, set()
    for seed, overrides in [(4, dict(num_static_threats=0)), (0, MIXED), (3, MIXED)]:
        env = gym.make(ENV_ID, **overrides)
        policy = RouteFollowPolicy(env)
        obs, info = env.reset(seed=seed)
        infos = [info]
        for _ in range(uav_threat_env.MAX_EPISODE_STEPS):
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
            infos.append(info)
            if terminated or truncated:
                break
        for info in infos:
            terms = info.pop("rewards")
            flat = {**info, **{"rewards/" + k: v for k, v in terms.items()}}
            for key, value in flat.items():
                assert types.setdefault(key, type(value)) is type(value), (key, value)
        kinds.add("success" if info["is_success"] else info["collision"])
    assert types["collision"] is str and types["visible_threats"] is int and types["is_success"] is bool
    assert "success" in kinds and kinds - {"success"} and "" not in kinds - {"success"}


def test_a_closed_env_refuses_to_step_or_reset():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.close()
    with pytest.raises(gym.error.ClosedEnvironmentError, match="closed"):
        env.step(np.zeros(2))
    with pytest.raises(gym.error.ClosedEnvironmentError, match="closed"):
        env.reset(seed=0)
    env.close()  # closing twice is allowed
    assert env.unwrapped.planner_view().time == 0.0  # the last snapshot stays readable


def test_version_comes_from_the_installed_distribution_and_py_typed_ships():
    import importlib.metadata
    from pathlib import Path

    assert uav_threat_env.__version__ == importlib.metadata.version("uav-threat-env")
    assert uav_threat_env._version("no-such-distribution-uav") == "0+unknown"
    package = Path(uav_threat_env.__file__).parent
    assert (package / "py.typed").is_file()
    package_data = (package.parent / "pyproject.toml").read_text().split("[tool.setuptools.package-data]")[1]
    assert 'uav_threat_env = ["py.typed"]' in package_data.split("\n[")[0]


def test_info_and_reward_terms():
    env = gym.make(ENV_ID, **MIXED).unwrapped
    obs, info = env.reset(seed=5)
    policy = RouteFollowPolicy(env)
    for _ in range(uav_threat_env.MAX_EPISODE_STEPS):
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        assert set(info["rewards"]) == set(uav_threat_env.env.REWARD_TERMS)
        assert reward == pytest.approx(sum(info["rewards"].values()))
        assert info["cost"] == float(info["min_clearance"] < env.config.safety_margin)
        assert 0.0 <= info["route_progress"] <= 1.0
        if terminated:
            break
    assert terminated
    assert info["collision"] in ("", "obstacle", "threat", "boundary")
    assert info["is_success"] == (info["collision"] == "")


def test_planner_view_is_immutable_snapshot():
    env = gym.make(ENV_ID, **MIXED).unwrapped
    env.reset(seed=2)
    view = env.planner_view()
    assert isinstance(view, PlannerView)
    assert view.route.shape[1] == 2 and view.obstacles.shape[1] == 3 and view.threats.shape == (0, 5)
    for array in (view.uav_position, view.route, view.obstacles, view.threats, view.goal):
        with pytest.raises(ValueError):
            array[...] = 0
    with pytest.raises(AttributeError):
        view.time = 1.0
    env.step(np.zeros(2, dtype=np.float32))
    assert view.time == 0.0  # the snapshot does not follow the env


def test_goal_reached_without_threats_is_success():
    env = gym.make(ENV_ID, num_static_threats=0)
    info, total, terminated = fly_episode(env, RouteFollowPolicy(env), seed=11)
    assert info["is_success"] and terminated
    assert info["rewards"]["goal"] == env.unwrapped.config.reward_goal
    assert total > env.unwrapped.world.route.length * 0.9  # progress reward ~ route length, plus goal


def test_step_before_reset_needs_reset():
    env = uav_threat_env.UAVSuddenThreatEnv()
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(gym.error.ResetNeeded):
        env.planner_view()


def test_planner_view_cannot_be_made_writeable_again():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    view = env.planner_view()
    for array in (view.route, view.obstacles, view.goal):
        with pytest.raises(ValueError):
            array.flags.writeable = True
    assert view.route is env.planner_view().route  # stable within an episode (policies detect new episodes)


def test_collision_step_stops_the_uav_at_the_contact():
    env = gym.make(ENV_ID, num_static_threats=1).unwrapped
    worst = 0.0
    for seed in range(20):
        info, _, _ = fly_episode(env, RouteFollowPolicy(env), seed)
        if info["collision"] in ("obstacle", "threat"):
            worst = min(worst, info["min_clearance"])
    assert worst > -env.config.uav_radius  # at most one sub-step (<= uav_radius of relative motion) deep


@pytest.mark.parametrize("k, m_o, m_t", [(5, 4, 3), (2, 1, 6)])
def test_observation_layout_matches_the_documented_table(k, m_o, m_t):
    from uav_threat_env.observation import OBSERVATION_TABLE

    env = gym.make(ENV_ID, route_lookahead_points=k, observed_obstacles=m_o, observed_threats=m_t).unwrapped
    assert env.observation_space.shape == (8 + 2 * k + 5 * m_o + 8 * m_t,)
    assert "62 slots" in OBSERVATION_TABLE and "{observation_table}" not in type(env).__doc__


def test_planner_view_and_episode_log_are_read_only_snapshots_with_route_arc_and_threat_kinds():
    from uav_threat_env.route import arc_lengths

    env = gym.make(ENV_ID, num_static_threats=1, num_dynamic_threats=1, trigger_progress_range=(0.0, 0.0))
    env.reset(seed=4)
    u = env.unwrapped
    for _ in range(5):
        env.step(np.zeros(2, dtype=np.float32))
    view, log = u.planner_view(), u.episode_log()
    assert np.array_equal(view.route_arc, arc_lengths(view.route)) and view.route_arc is u.planner_view().route_arc
    assert len(view.threat_kinds) == len(view.threats)
    assert view.threat_kinds == tuple(u.schedule.kind[i] for i in view.threat_ids)
    assert log.trail.shape == (6, 2) and log.steps == 5 and log.time == u.time
    assert np.array_equal(log.trail[-1], view.uav_position) and np.array_equal(log.start, u.world.start)
    assert log.episode_return == u.cumulative_reward and log.min_clearance == u.min_clearance()
    assert len(log.appear_times) == len(log.threats) == len(log.threat_kinds) == 2
    for array in (view.route_arc, log.trail, log.appear_times, log.threats, log.start, log.raw_route):
        with pytest.raises(ValueError):
            array[0] = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        log.steps = 0
    env.close()
