"""The functional core behind gymnasium's API (``make_env``: ``FunctionalJaxEnv`` in ``TimeLimit``;
``make_vector_env``: ``FunctionalJaxVectorEnv``, NEXT_STEP autoreset) and the trainer's ``Core.step_batch``
(autoreset in the same step), float32."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uav_threat_env import EnvConfig
from uav_threat_env.functional import Core, build_bank, make_env, make_vector_env

SEEDS = range(4)


@pytest.fixture(scope="module")
def bank():
    return build_bank([(EnvConfig(), seed) for seed in SEEDS])


@pytest.fixture(scope="module")
def batch(bank):
    """A float32 core with a 30-step limit and its jitted ``step_batch``, shared by the tests of ``step_batch``
    (one compile of each)."""
    core = Core(bank, dtype=jnp.float32, max_episode_steps=30)
    return core, jax.jit(core.step_batch)


def _first_row(obs, core):
    """The bank row whose first observation ``obs`` is (within 1e-5), or None."""
    hits = np.flatnonzero(np.all(np.abs(np.asarray(core.params.first_obs) - np.asarray(obs)) <= 1e-5, axis=1))
    return int(hits[0]) if len(hits) else None


def test_make_env_steps_the_core_and_ends_at_the_time_limit(bank):
    env = make_env(bank, dtype=jnp.float32, max_episode_steps=40)
    core = env.unwrapped.func_env.core
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(np.asarray(obs)) and _first_row(obs, core) is not None
    assert set(info) >= {"rewards", "cost", "min_clearance", "visible_threats"}
    state = env.unwrapped.state
    obs, reward, terminated, truncated, info = env.step(np.array([0.2, -0.1], np.float32))
    expected = jax.jit(core.transition)(state, jnp.array([0.2, -0.1]), core.params)  # jitted: eager runs op by op
    np.testing.assert_allclose(reward, float(expected.reward), atol=1e-5)
    np.testing.assert_allclose(obs, jax.jit(core.observation)(expected, core.params), atol=1e-5)
    steps = 1
    while not (terminated or truncated):  # braking to a stop: the episode runs into the time limit
        obs, reward, terminated, truncated, info = env.step(np.array([-1.0, 0.0], np.float32))
        steps += 1
    assert (steps, terminated, truncated) == (40, False, True)


def test_make_vector_env_resets_ended_copies_on_the_next_step(bank):
    envs = make_vector_env(bank, num_envs=4, dtype=jnp.float32)
    core = envs.func_env.core
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, core.obs_size) and all(_first_row(o, core) is not None for o in obs)
    rng = np.random.default_rng(0)
    done = np.zeros(4, bool)
    for _ in range(200):
        obs, reward, terminated, truncated, _ = envs.step(rng.uniform(-1, 1, (4, 2)).astype(np.float32))
        done = np.asarray(terminated | truncated)
        if done.any():
            break
    assert done.any(), "random flights end within 200 steps"
    obs, reward, terminated, truncated, _ = envs.step(np.zeros((4, 2), np.float32))
    for i in np.flatnonzero(done):
        assert _first_row(obs[i], core) is not None
        assert float(reward[i]) == 0.0 and not terminated[i] and not truncated[i]
    assert np.asarray(envs.steps)[done].tolist() == [0] * done.sum()
    with pytest.raises(ValueError, match="num_envs"):
        make_vector_env(bank, num_envs=0)


def test_step_batch_autoresets_in_the_same_step(batch):
    core, step = batch
    p, n = core.params, 32
    transition = jax.jit(jax.vmap(core.transition, in_axes=(0, 0, None)))
    observation = jax.jit(jax.vmap(core.observation, in_axes=(0, None)))
    state, obs = core.reset_batch(jax.random.PRNGKey(0), p, n)
    key = jax.random.PRNGKey(1)
    ended = 0
    for _ in range(60):
        key, k_action, k_step = jax.random.split(key, 3)
        action = jax.random.uniform(k_action, (n, 2), minval=-1, maxval=1)
        moved = transition(state, action, p)
        state, obs, reward, terminated, truncated, info = step(state, action, k_step, p)
        done = np.asarray(terminated | truncated)
        np.testing.assert_allclose(info["final_obs"], observation(moved, p), atol=1e-5)  # compiled apart:
        np.testing.assert_allclose(reward, moved.reward, atol=1e-5)  # float32 rounding may differ
        assert (np.asarray(truncated) == (np.asarray(moved.steps) >= 30)).all()
        for i in np.flatnonzero(done):
            row = int(state.row[i])
            np.testing.assert_array_equal(obs[i], p.first_obs[row])
            assert int(state.steps[i]) == 0 and float(state.time[i]) == 0.0
        for i in np.flatnonzero(~done):
            np.testing.assert_array_equal(obs[i], info["final_obs"][i])
        ended += done.sum()
    assert ended >= n  # every copy ended at least once (30-step limit)


def test_step_batch_resets_the_ended_copies_as_step_to_does(batch):
    """``step_batch`` writes only the ended copies' next episodes when at most N/16 end (its usual path) and
    selects over every copy when more do (all copies reach the time limit together here): both give what
    ``step_to`` gives per copy with the same next rows."""
    core, step = batch
    p, n = core.params, 32  # at most 2 ended copies take the write path
    per_copy = jax.jit(jax.vmap(core.step_to, in_axes=(0, 0, 0, None)))
    state, _ = core.reset_batch(jax.random.PRNGKey(0), p, n)
    key, ends = jax.random.PRNGKey(2), set()
    for _ in range(65):
        key, k_action, k_step = jax.random.split(key, 3)
        action = jax.random.uniform(k_action, (n, 2), minval=-1, maxval=1)
        got = step(state, action, k_step, p)
        want = per_copy(state, action, core._row(k_step, (n,)), p)
        for a, b in zip(jax.tree.leaves(got[:5]), jax.tree.leaves(want[:5])):
            if jnp.issubdtype(a.dtype, jnp.floating):  # compiled apart: float32 rounding may differ
                np.testing.assert_allclose(a, b, atol=1e-5)
            else:
                np.testing.assert_array_equal(a, b)
        ends.add(int((got[3] | got[4]).sum()))
        state = got[0]
    assert any(0 < k <= n // 16 for k in ends) and any(k > n // 16 for k in ends), ends
