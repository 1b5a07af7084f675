"""The batched vector env against gymnasium's sync vector env of the single env: same seeds, same episodes
(observations bit for bit, rewards, terminations, truncations, every info entry, planner views, episode
logs, frames), in every autoreset mode; and its own promises (errors, spaces, seeding, pickling)."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import uav_threat_env  # registers the env
from baselines.bench.suites import SUITES
from uav_threat_env import ENV_ID
from uav_threat_env.vector import UAVSuddenThreatVectorEnv

CONFIGS = {
    "static": {},
    "along": dict(num_static_threats=0, num_dynamic_threats=1, dynamic_mode="along"),
    "crossing": dict(num_static_threats=1, num_dynamic_threats=1, dynamic_mode="crossing"),
    "multi": dict(num_static_threats=2, num_dynamic_threats=2, dynamic_mode="mixed",
                  trigger_progress_range=(0.15, 0.4)),
    "time-triggers": dict(num_static_threats=1, num_dynamic_threats=2, trigger_mode="time"),
    "preset": dict(scenario="paper-1-left"),
    "crossing-v1": SUITES["crossing"].overrides,
    "fast-v1": SUITES["fast"].overrides,
    "dense-v1": SUITES["dense"].overrides,
    "observation-range": dict(num_static_threats=1, num_dynamic_threats=2, sensor_range=30.0, observation_range=40.0,
                              dynamic_lead_range=(12.0, 16.5)),
    "observation-speed-range": {**SUITES["fast"].overrides, "observation_speed_range": 18.0},
}


def _pair(n, seed, mode=AutoresetMode.NEXT_STEP, **kwargs):
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode},
                        **kwargs)
    batched = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode,
                           **kwargs)
    a, b = sync.reset(seed=seed), batched.reset(seed=seed)
    _assert_same(a, b)
    return sync, batched


def _actions(rng, obs):
    """Route-following with noise (so that episodes also end at the goal and at the time limit), or noise."""
    noise = rng.uniform(-1, 1, (len(obs), 2))
    follow = np.column_stack([0.3 * noise[:, 0], np.clip(-2.0 * obs[:, 1] - 6.0 * obs[:, 3] + 0.3 * noise[:, 1],
                                                        -1, 1)])
    return np.where(rng.random((len(obs), 1)) < 0.7, follow, noise).astype(np.float32)


def _assert_same(a, b, path="result"):
    if isinstance(a, (tuple, list)):
        assert len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{path}[{k}]")
    elif isinstance(a, dict):
        assert sorted(a) == sorted(b), (path, list(a), list(b))
        for key in a:
            _assert_same(a[key], b[key], f"{path}[{key!r}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, (path, a.dtype, b.dtype, a.shape, b.shape)
        if a.dtype == object:
            assert all(_same_item(x, y) for x, y in zip(a, b)), (path, a, b)
        else:
            assert np.array_equal(a, b), (path, a, b)
    else:
        assert _same_item(a, b), (path, a, b)


def _same_item(x, y):
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        return isinstance(x, np.ndarray) and isinstance(y, np.ndarray) and np.array_equal(x, y)
    return type(x) is type(y) and x == y


def _run(sync, batched, steps, seed):
    rng = np.random.default_rng(seed)
    obs = sync.reset(seed=seed)[0]
    batched.reset(seed=seed)
    ends = {"terminated": 0, "truncated": 0, "success": 0, "obstacle": 0, "threat": 0, "boundary": 0}
    for _ in range(steps):
        action = _actions(rng, obs)
        a, b = sync.step(action), batched.step(action)
        _assert_same(a, b)
        obs, info = a[0], a[4]
        ends["terminated"] += int(a[2].sum())
        ends["truncated"] += int(a[3].sum())
        ends["success"] += int(info["is_success"].sum())
        for kind in info["collision"][a[2]]:
            if kind:
                ends[kind] += 1
    return ends


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_same_episodes_as_the_sync_vector_env(name):
    sync, batched = _pair(3, 11, **CONFIGS[name])
    ends = _run(sync, batched, 1000 if name in ("static", "multi") else 250, seed=11)
    assert ends["terminated"] > 3, ends  # the comparison saw episodes end and restart
    if name in ("multi", "crossing", "along", "crossing-v1", "fast-v1", "dense-v1"):
        assert ends["threat"], ends


def test_episodes_end_every_way_in_the_comparison():
    """Without threats the route follower reaches goals; 140 steps cut the longer routes short."""
    sync, batched = _pair(4, 5, num_static_threats=0, max_episode_steps=140)
    ends = _run(sync, batched, 600, seed=5)
    assert ends["success"] and ends["truncated"] and ends["terminated"] > ends["success"], ends


def test_planner_views_episode_logs_and_clearances_match_per_copy():
    sync, batched = _pair(3, 2, **CONFIGS["multi"])
    rng = np.random.default_rng(2)
    obs = sync.reset(seed=2)[0]
    batched.reset(seed=2)
    seen_threats = 0
    for step in range(120):
        action = _actions(rng, obs)
        obs = sync.step(action)[0]
        batched.step(action)
        if step % 10 == 0:
            for name in ("planner_view", "episode_log", "min_clearance"):
                a, b = sync.call(name), batched.call(name)
                for x, y in zip(a, b):
                    _assert_same(vars(x) if name != "min_clearance" else x,
                                 vars(y) if name != "min_clearance" else y, name)
            seen_threats += sum(len(v.threat_ids) for v in batched.call("planner_view"))
    assert seen_threats
    views = batched.unwrapped.planner_views()
    assert len(views) == 3 and all(type(v).__name__ == "PlannerView" for v in views)
    with pytest.raises(ValueError, match="valid: planner_view, episode_log, min_clearance"):
        batched.call("reset")


def test_same_step_autoreset_matches_sync_with_final_obs_and_info():
    sync, batched = _pair(3, 4, AutoresetMode.SAME_STEP, max_episode_steps=40)
    assert batched.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    rng = np.random.default_rng(4)
    finals = 0
    for _ in range(150):
        action = rng.uniform(-1, 1, (3, 2))
        a, b = sync.step(action), batched.step(action)
        _assert_same(a, b)
        finals += int(b[4].get("_final_obs", np.zeros(3, bool)).sum())
    assert finals >= 4


def test_disabled_autoreset_resets_by_mask_and_refuses_ended_copies():
    sync, batched = _pair(3, 8, AutoresetMode.DISABLED, max_episode_steps=15)
    rng = np.random.default_rng(8)
    masked_resets = 0
    for _ in range(60):
        action = rng.uniform(-1, 1, (3, 2))
        a, b = sync.step(action), batched.step(action)
        _assert_same(a, b)
        done = a[2] | a[3]
        if done.any():
            with pytest.raises(gym.error.ResetNeeded, match=r"copies \["):
                batched.step(action)
            seeds = [int(s) for s in rng.integers(0, 1000, 3)]
            _assert_same(sync.reset(seed=seeds, options={"reset_mask": done}),
                         batched.reset(seed=seeds, options={"reset_mask": done}))
            masked_resets += 1
    assert masked_resets >= 3


def test_next_step_autoreset_gives_the_reset_observation_with_zero_reward():
    envs = UAVSuddenThreatVectorEnv(num_envs=3, max_episode_steps=5)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    envs.reset(seed=0)
    for _ in range(5):
        obs, reward, terminated, truncated, info = envs.step(np.zeros((3, 2)))
    assert (terminated | truncated).all()
    obs, reward, terminated, truncated, info = envs.step(np.full((3, 2), np.nan))  # ignored while resetting
    assert not terminated.any() and not truncated.any() and (reward == 0).all()
    assert (info["time"] == 0).all() and info["_time"].all()


def test_bad_actions_name_the_env_and_change_nothing():
    sync, batched = _pair(3, 1)
    good = np.zeros((3, 2))
    for bad, error, message in [
        (np.array([[0, 0], [0, 1.5], [0, 0]]), ValueError, r"action of env 1 must lie in \[-1, 1\]"),
        (np.array([[0, 0], [0, 0], [np.nan, 0]]), ValueError, "action of env 2 must be finite"),
        (np.array([[2, 0], [0, 0], [0, np.inf]]), ValueError, r"action of env 0 .*also envs \[2\]"),
        (np.zeros((2, 2)), ValueError, r"shape \(3, 2\)"),
        (np.zeros((3, 2), dtype=bool), TypeError, "real numbers"),
        (np.array([["a", "b"]] * 3), TypeError, "real numbers"),
    ]:
        with pytest.raises(error, match=message):
            batched.step(bad)
    _assert_same(sync.step(good), batched.step(good))  # nothing was stepped by the refused calls
    _assert_same(sync.step(np.ones((3, 2), dtype=np.int64)), batched.step(np.ones((3, 2), dtype=np.int64)))


def test_config_keywords_spaces_and_errors():
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", num_obstacles=5,
                        observed_threats=2)
    single = gym.make(ENV_ID, num_obstacles=5, observed_threats=2)
    assert isinstance(envs.unwrapped, UAVSuddenThreatVectorEnv)
    assert isinstance(gym.make_vec(ENV_ID, num_envs=2), UAVSuddenThreatVectorEnv)  # gymnasium's default mode
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space.shape == (3, *single.observation_space.shape)
    obs, info = envs.reset(seed=0)
    assert obs.dtype == np.float32 and envs.observation_space.contains(obs)
    assert all(len(v.obstacles) == 5 for v in envs.call("planner_view"))
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    assert reward.dtype == np.float64 and terminated.dtype == truncated.dtype == np.bool_
    with pytest.raises(TypeError, match="num_obstacle"):
        UAVSuddenThreatVectorEnv(num_envs=2, num_obstacle=3)
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        UAVSuddenThreatVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="autoreset_mode must be"):
        UAVSuddenThreatVectorEnv(num_envs=2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="render_mode='human' is not supported"):
        UAVSuddenThreatVectorEnv(num_envs=2, render_mode="human")
    with pytest.raises(ValueError, match="reset options"):
        envs.reset(options={"speed": 1})
    with pytest.raises(gym.error.ResetNeeded):
        UAVSuddenThreatVectorEnv(num_envs=2).step(np.zeros((2, 2)))


def test_seeding_is_deterministic_and_copies_differ():
    a, b = UAVSuddenThreatVectorEnv(num_envs=3), UAVSuddenThreatVectorEnv(num_envs=3)
    oa, ob = a.reset(seed=9)[0], b.reset(seed=9)[0]
    assert np.array_equal(oa, ob) and not np.array_equal(oa[0], oa[1])
    for _ in range(30):
        action = np.random.default_rng(0).uniform(-1, 1, (3, 2))
        _assert_same(a.step(action), b.step(action))
    copy_of_1 = UAVSuddenThreatVectorEnv(num_envs=1).reset(seed=10)[0]
    assert np.array_equal(copy_of_1[0], oa[1])  # copy i is seeded with seed + i


def test_pickled_env_continues_identically():
    envs = UAVSuddenThreatVectorEnv(num_envs=3, **CONFIGS["crossing"])
    envs.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(25):
        envs.step(rng.uniform(-1, 1, (3, 2)))
    clone = pickle.loads(pickle.dumps(envs))
    for _ in range(60):
        action = rng.uniform(-1, 1, (3, 2))
        _assert_same(envs.step(action), clone.step(action))


def test_render_draws_copy_zero_as_its_single_env_does():
    sync, batched = _pair(2, 6, render_mode="rgb_array")
    for _ in range(12):
        sync.step(np.full((2, 2), 0.2))
        batched.step(np.full((2, 2), 0.2))
    frame = batched.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3
    assert np.array_equal(frame, sync.envs[0].render())
    unrendered = UAVSuddenThreatVectorEnv(num_envs=2)
    unrendered.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert unrendered.render() is None


def test_a_replayed_contact_is_the_one_pymunk_reports():
    """Contacts of several kinds in one sub-step are asked of pymunk by a replay; here a real single-kind
    contact checks that the replay reproduces the batch's episode and contact."""
    envs = UAVSuddenThreatVectorEnv(num_envs=3, autoreset_mode=AutoresetMode.DISABLED)
    envs.reset(seed=21)
    rng = np.random.default_rng(21)
    while True:
        _, _, terminated, truncated, info = envs.step(rng.uniform(-1, 1, (3, 2)))
        collided = np.flatnonzero(terminated & (info["collision"] != ""))
        if len(collided):
            break
    i = int(collided[0])
    code, single = envs._replayed_contact(i, int(envs._steps[i]))
    assert info["collision"][i] == ("obstacle", "threat", "boundary")[code - 1] and envs.replays == 1
    assert single.steps == envs._steps[i] and single.physics.position == tuple(envs._pos[i])
    assert single.world.obstacles.tobytes() == envs.planner_view(i).obstacles.tobytes()


def test_a_map_that_cannot_be_drawn_raises_the_single_envs_error():
    kwargs = dict(trigger_progress_range=(0.85, 0.9), max_map_attempts=2)
    with pytest.raises(uav_threat_env.ScenarioError) as single:
        gym.make(ENV_ID, **kwargs).reset(seed=1)
    with pytest.raises(uav_threat_env.ScenarioError) as batched:
        UAVSuddenThreatVectorEnv(num_envs=2, **kwargs).reset(seed=1)
    assert str(batched.value) == str(single.value) and "max_map_attempts=2" in str(single.value)


def test_saturated_speeds_match_bit_for_bit():
    """Full throttle to max_speed, full brake to a stop, throttle again: the sub-steps where a speed saturates."""
    sync, batched = _pair(3, 4)
    obs = sync.reset(seed=4)[0]
    batched.reset(seed=4)
    speeds = []
    for accel in [1.0] * 15 + [-1.0] * 35 + [1.0] * 10:
        yaw = np.clip(-2.0 * obs[:, 1] - 6.0 * obs[:, 3], -1, 1)
        action = np.column_stack([np.full(3, accel), yaw]).astype(np.float32)
        a, b = sync.step(action), batched.step(action)
        _assert_same(a, b)
        assert np.array_equal(a[0].view(np.uint32), b[0].view(np.uint32))  # the sign of zero too
        obs = a[0]
        speeds.append(obs[:, 0])
    assert (np.array(speeds) == 1.0).any() and (np.array(speeds) == 0.0).any()


@pytest.mark.parametrize("option", [dict(lidar_rays=8), dict(approach_threats=2), dict(shaping_progress=0.5)])
def test_options_only_the_single_env_computes_are_refused_by_name(option):
    (name, value), = option.items()
    with pytest.raises(ValueError, match=f"does not compute {name} \\(set to {value}\\).*vectorization_mode='sync'"):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", **option)


def test_the_lidar_variant_vectorises_through_the_sync_env():
    envs = gym.make_vec("UAVSuddenThreatLidar-v0", num_envs=2)
    single = gym.make("UAVSuddenThreatLidar-v0")
    assert isinstance(envs, gym.vector.SyncVectorEnv)
    assert envs.single_observation_space == single.observation_space
    envs.close()
    single.close()


def test_info_arrays_hold_one_type_per_key_and_no_none():
    """A vector info of Python objects with None breaks batched consumers: every key keeps its dtype at every
    step, and ``collision`` holds names ("" for none), in the sync and the batched env alike."""
    sync, batched = _pair(3, 5, **CONFIGS["multi"])
    rng, obs = np.random.default_rng(5), sync.reset(seed=5)[0]
    batched.reset(seed=5)
    dtypes, kinds = {}, set()
    for _ in range(150):
        action = _actions(rng, obs)
        for envs in (sync, batched):
            obs, _, _, _, info = envs.step(action)
            terms = info.pop("rewards")
            flat = {**info, **{"rewards/" + k: v for k, v in terms.items()}}
            for key, value in flat.items():
                assert dtypes.setdefault(key, value.dtype) == value.dtype, key
                assert value.dtype != object or key == "collision", key
            assert all(type(kind) is str for kind in info["collision"])
            kinds.update(info["collision"].tolist())
    assert "" in kinds and len(kinds) > 1 and kinds <= {"", "obstacle", "threat", "boundary"}  # some collided


def test_a_reset_that_raises_part_way_asks_for_a_reset_instead_of_crashing():
    kwargs = dict(num_obstacles=30, max_map_attempts=1)  # seed 0 draws a map in one attempt, seed 1 does not
    envs = UAVSuddenThreatVectorEnv(num_envs=2, **kwargs)
    with pytest.raises(uav_threat_env.ScenarioError, match="max_map_attempts=1"):
        envs.reset(seed=0)
    for call, message in [(lambda: envs.step(np.zeros((2, 2))), "before step"),
                          (lambda: envs.reset(options={"reset_mask": np.array([True, False])}), "without reset_mask"),
                          (lambda: envs.planner_view(0), "before planner_view")]:
        with pytest.raises(gym.error.ResetNeeded, match=rf"last reset\(\) raised part-way.*{message}"):
            call()
    obs = envs.reset(seed=4)[0]  # seeds 4 and 5 draw maps
    assert np.array_equal(obs, UAVSuddenThreatVectorEnv(num_envs=2, **kwargs).reset(seed=4)[0])
    assert envs.step(np.zeros((2, 2)))[0].shape == obs.shape


@pytest.mark.parametrize("actions, copy", [([[0, 0], [0], [0, 0]], 1), ([[0, 0], [0, 0], [0, 0, 0]], 2),
                                           ([[0, 0], [[0, 0]], [0]], 1)])
def test_ragged_actions_get_the_sync_envs_message_naming_the_copy(actions, copy):
    sync, batched = _pair(3, 2)
    with pytest.raises(ValueError) as single:
        sync.step(actions)
    with pytest.raises(ValueError) as batch:
        batched.step(actions)
    assert str(batch.value) == str(single.value).replace("action must", f"action of env {copy} must")
    assert not batched._steps.any()  # refused before any copy stepped


@pytest.mark.parametrize("options", [[1, 2], ("speed",)])
def test_reset_options_that_are_no_dict_are_refused_alike(options):
    sync, batched = _pair(2, 0)
    messages = []
    for envs in (sync, batched):
        with pytest.raises(TypeError, match="reset options must be None or a dict") as error:
            envs.reset(options=options)
        messages.append(str(error.value))
    assert messages[0] == messages[1] and repr(options) in messages[0]


def test_seed_true_is_seed_one_in_the_sync_and_the_batched_env():
    sync, batched = _pair(2, True)  # _pair compares the two resets
    _assert_same(batched.reset(seed=True), batched.reset(seed=1))


def test_steps_and_resets_after_close_are_refused():
    sync, batched = _pair(2, 0)
    for envs in (sync, batched):
        envs.close()
        with pytest.raises(gym.error.ClosedEnvironmentError, match="closed"):
            envs.step(np.zeros((2, 2)))
        with pytest.raises(gym.error.ClosedEnvironmentError, match="closed"):
            envs.reset(seed=0)
        envs.close()  # closing twice is allowed


def test_make_vec_with_wrappers_works_in_sync_mode_and_the_batched_env_takes_vector_wrappers():
    """gymnasium refuses ``wrappers=`` for a vector entry point (the default); the documented ways work."""
    with pytest.raises(gym.error.Error, match="Cannot use `vector_entry_point` vectorization mode with the wrappers"):
        gym.make_vec(ENV_ID, num_envs=2, wrappers=[gym.wrappers.RecordEpisodeStatistics])
    sync = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync",
                        wrappers=[lambda env: gym.wrappers.TransformReward(env, lambda r: 2.0 * r)])
    batched = gym.wrappers.vector.TransformReward(gym.make_vec(ENV_ID, num_envs=2), lambda r: 2.0 * r)
    plain = gym.make_vec(ENV_ID, num_envs=2)
    for envs in (sync, batched, plain):
        envs.reset(seed=3)
    action = np.full((2, 2), 0.1)
    rewards = [envs.step(action)[1] for envs in (sync, batched, plain)]
    assert np.array_equal(rewards[0], rewards[1]) and np.array_equal(rewards[1], 2.0 * rewards[2])
