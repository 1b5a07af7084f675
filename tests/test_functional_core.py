"""The functional JAX core against ``gym.make("UAVSuddenThreat-v0")`` on every suite of ``baselines.bench.suites``:
for the same seeds the bank holds the reference env's maps, routes and threat schedules (exactly), and for the
same actions (random, route-following with noise, and a stop that runs into the time limit) whole episodes
agree: observations, rewards and every reward term, termination, collision kind, success and the info entries.

The core runs in float64 without fused multiply-adds (``tests/functional_replay.py``, in a subprocess); tolerances:
1e-9 on floats (m, s, rewards), 1e-6 on the float32 observation, exact on counts, flags and collision kinds. One
bank holds every suite's episodes (padded), so the core compiles once for the module.
"""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from functional_replay import replay_in_subprocess

import uav_threat_env  # noqa: F401  (registers the env)
from baselines.bench.suites import SUITES
from uav_threat_env import ENV_ID, EnvConfig
from uav_threat_env.functional import COLLISION_NAMES, build_bank, save_bank
from uav_threat_env.sensing import disturbances_on

ROOT = Path(__file__).resolve().parent.parent
EPISODES_PER_SUITE = 2
POLICIES = ("random", "follow")
#: Longest replay: the time limit.
STEPS = 400
#: The suites the core computes: not those with wind or sensing options, which it refuses by name
#: (``tests/test_disturbances.py``).
CORE_SUITES = {name: suite for name, suite in SUITES.items() if not disturbances_on(EnvConfig(**suite.env_kwargs(0)))}
ATOL = 1e-9
OBS_ATOL = 1e-6
INFO_FLOATS = ("cost", "min_clearance", "route_progress", "time")


def _episodes():
    """(suite name, config, seed, policy) of every replayed episode; the paper suite cycles its scenarios."""
    out = []
    for name, suite in CORE_SUITES.items():
        for i, seed in enumerate(suite.seeds(EPISODES_PER_SUITE)):
            config = EnvConfig(**suite.env_kwargs(i))
            for policy in POLICIES:
                out.append((name, config, seed, policy))
    out.append(("static", EnvConfig(**SUITES["static"].overrides), SUITES["static"].seeds(1)[0], "stop"))
    return out


def _action(policy: str, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    noise = rng.uniform(-1, 1, 2)
    if policy == "stop":  # brake to a standstill and wait for the time limit
        return np.array([-1.0, 0.0], dtype=np.float32)
    if policy == "random" or rng.random() < 0.1:
        return noise.astype(np.float32)
    yaw = np.clip(-2.0 * obs[1] - 6.0 * obs[3] + 0.2 * noise[1], -1.0, 1.0)
    return np.array([0.2 * noise[0], yaw], dtype=np.float32)


def _reference(config: EnvConfig, seed: int, policy: str) -> dict:
    """One episode on the reference env: per step the action, observation, reward, flags and info."""
    env = gym.make(ENV_ID, config=config)
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    record = {"obs0": obs, "info0": info, "actions": [], "obs": [], "reward": [], "terminated": [], "truncated": [],
              "infos": []}
    for _ in range(STEPS):
        action = _action(policy, obs, rng)
        obs, reward, terminated, truncated, info = env.step(action)
        for key, value in zip(("actions", "obs", "reward", "terminated", "truncated", "infos"),
                              (action, obs, reward, terminated, truncated, info)):
            record[key].append(value)
        if terminated or truncated:
            break
    env.close()
    return record


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    """Every episode on the reference env, the bank of their seeds, and the core's replay of their actions (in a
    subprocess: float64 and no fused multiply-adds, see ``tests/functional_replay.py``)."""
    episodes = _episodes()
    references = [_reference(config, seed, policy) for _, config, seed, policy in episodes]
    bank = build_bank([(config, seed) for _, config, seed, _ in episodes])
    actions = np.zeros((len(episodes), STEPS, 2), np.float32)
    for i, ref in enumerate(references):
        actions[i, : len(ref["actions"])] = ref["actions"]
    folder = tmp_path_factory.mktemp("replay")
    save_bank(bank, folder / "bank.npz")
    np.save(folder / "actions.npy", actions)
    return episodes, references, bank, replay_in_subprocess(folder), folder


@pytest.fixture(scope="module")
def replayed32(replayed):
    """The same replays on a float32 core (the training dtype; default XLA flags, fused multiply-adds allowed)."""
    return replay_in_subprocess(replayed[4], "float32")


def test_bank_rows_are_the_reference_episodes(replayed):
    episodes, _, bank, _, _ = replayed
    for i, (name, config, seed, _) in enumerate(episodes):
        env = gym.make(ENV_ID, config=config).unwrapped
        obs, _ = env.reset(seed=seed)
        world, schedule = env.world, env.schedule
        k, m, t = len(world.obstacles), len(world.route.points), len(schedule)
        assert (bank.n_obstacles[i], bank.n_points[i], bank.n_threats[i]) == (k, m, t), name
        np.testing.assert_array_equal(bank.obstacles[i, :k], world.obstacles)
        np.testing.assert_array_equal(bank.start[i], world.start)
        np.testing.assert_array_equal(bank.goal[i], world.goal)
        np.testing.assert_array_equal(bank.points[i, :m], world.route.points)
        np.testing.assert_array_equal(bank.headings[i, :m], world.route.headings)
        np.testing.assert_array_equal(bank.s[i, :m], world.route.s)
        np.testing.assert_array_equal(bank.trigger[i, :t], schedule.trigger)
        np.testing.assert_array_equal(bank.spawn[i, :t], schedule.spawn)
        np.testing.assert_array_equal(bank.velocity[i, :t], schedule.velocity)
        np.testing.assert_array_equal(bank.threat_radius[i, :t], schedule.radius)
        np.testing.assert_array_equal(bank.dynamic[i, :t], schedule.dynamic)
        assert np.isinf(bank.trigger[i, t:]).all() and not bank.obstacles[i, k:].any()
        np.testing.assert_array_equal(bank.first_obs[i], obs)  # the reset's observation and the state it leaves
        assert (bank.first_s[i], bank.first_cross[i], bank.first_index[i], bank.first_threats[i]) == (
            env.route_s, env.cross_track, env._route_index, env._next_threat), name


def _compare(i, ref, out):
    obs0 = out["obs0"][i]
    np.testing.assert_allclose(obs0, ref["obs0"], rtol=0, atol=OBS_ATOL)
    assert bool(out["info0/threat_appeared"][i]) == ref["info0"]["threat_appeared"]
    assert int(out["info0/visible_threats"][i]) == ref["info0"]["visible_threats"]
    n = len(ref["reward"])
    np.testing.assert_allclose(out["obs"][i, :n], np.array(ref["obs"]), rtol=0, atol=OBS_ATOL)
    np.testing.assert_allclose(out["reward"][i, :n], ref["reward"], rtol=0, atol=ATOL)
    np.testing.assert_array_equal(out["terminated"][i, :n], ref["terminated"])
    np.testing.assert_array_equal(out["truncated"][i, :n], ref["truncated"])
    terms = sorted(key.split("/")[-1] for key in out if key.startswith("info/rewards/"))
    for k, info in enumerate(ref["infos"]):
        assert COLLISION_NAMES[int(out["info/collision"][i, k])] == info["collision"], k
        assert bool(out["info/is_success"][i, k]) == info["is_success"], k
        assert bool(out["info/threat_appeared"][i, k]) == info["threat_appeared"], k
        assert int(out["info/visible_threats"][i, k]) == info["visible_threats"], k
        assert terms == sorted(info["rewards"])
        for term, value in info["rewards"].items():
            np.testing.assert_allclose(out[f"info/rewards/{term}"][i, k], value, rtol=0, atol=ATOL,
                                       err_msg=f"{term} {k}")
        for key in INFO_FLOATS:
            np.testing.assert_allclose(out[f"info/{key}"][i, k], info[key], rtol=0, atol=ATOL, err_msg=f"{key} {k}")


@pytest.mark.parametrize("suite", list(CORE_SUITES))
def test_whole_episodes_match_the_reference_env(replayed, suite):
    episodes, references, _, out, _ = replayed
    compared = 0
    for i, (name, _, _, _) in enumerate(episodes):
        if name == suite:
            _compare(i, references[i], out)
            compared += 1
    assert compared >= EPISODES_PER_SUITE * len(POLICIES)


def test_the_replays_cover_every_way_an_episode_ends(replayed):
    """Success, a collision with a threat and with an obstacle or the boundary, and the time limit all occur
    among the replayed episodes (so the comparisons above exercise each)."""
    _, references, _, _, _ = replayed
    ends = set()
    for ref in references:
        last = ref["infos"][-1]
        ends.add("success" if last["is_success"] else last["collision"] or "truncated")
    assert {"success", "threat", "truncated"} <= ends, ends
    assert ends & {"obstacle", "boundary"}, ends


def test_float32_whole_episodes_stay_within_the_stated_tolerance_of_float64(replayed, replayed32):
    """float32 (for training) against the float64 core over the same whole episodes: every episode ends at the
    same step the same way (termination, truncation, collision kind, success), the largest observation
    difference of an episode is within 1e-4 for most episodes (at most 0.1 where a route-vertex tie goes the
    other way) and rewards within 1e-2."""
    episodes, references, _, out, _ = replayed
    worst = []
    for i in range(len(episodes)):
        n = len(references[i]["reward"])
        for key in ("terminated", "truncated", "info/collision", "info/is_success"):
            np.testing.assert_array_equal(replayed32[key][i, :n], out[key][i, :n], err_msg=f"{key} {i}")
        np.testing.assert_allclose(replayed32["reward"][i, :n], out["reward"][i, :n], rtol=0, atol=1e-2)
        worst.append(float(np.abs(replayed32["obs"][i, :n] - out["obs"][i, :n]).max()))
    assert np.median(worst) <= 1e-4 and max(worst) <= 0.1, worst
