"""The batched env interface ``train.fast`` trains on, and its adapters: from a per-copy
``gymnasium.experimental.functional.FuncEnv`` written in JAX (gymnasium's ``phys2d`` CartPole and Pendulum), and
from the functional core of ``UAVSuddenThreat-v0`` (``uav_threat_env.functional``). All pure and jittable.

A ``BatchedEnv`` has ``observation_size``, ``action_space`` (a gymnasium ``Box`` or ``Discrete``),
``max_episode_steps``, the env's arrays ``params`` (passed to every function as a jit argument, not baked into
the program) and pure functions over ``n`` copies::

    reset(params, key, n) -> (state, obs[n, d])
    step(params, key, state, action[n, ...]) -> (state, obs[n, d], reward[n], terminated[n], truncated[n],
                                                 final_obs[n, d], success[n])
    reset_eval(eval_params, n) -> (state, obs[n, d])      the fixed evaluation episodes, copy i the i-th
    step_eval(eval_params, key, state, action)             ``step`` on them

``step`` resets finished copies itself (``obs`` is then the new episode's first observation; ``final_obs`` the
observation it ended on, SB3's ``info["terminal_observation"]``), so a rollout never leaves the device.
``success`` is the env's ``info["is_success"]`` (False where the env has none).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np

#: Key of the fixed evaluation episodes of a ``FuncEnv`` (which has no seed suites).
EVAL_KEY = 1_000_000


@dataclass(frozen=True)
class BatchedEnv:
    """Pure batched ``reset``/``step`` with autoreset (see the module docstring)."""

    observation_size: int
    action_space: gym.spaces.Space
    max_episode_steps: int
    params: Any
    eval_params: Any
    reset: Callable
    step: Callable
    reset_eval: Callable
    step_eval: Callable
    name: str = "env"
    eval_episodes: int | None = None  # the evaluation episodes ``reset_eval`` can give (None: any number)


def from_funcenv(func_env, max_episode_steps: int, name: str | None = None) -> BatchedEnv:
    """A ``BatchedEnv`` of ``func_env`` (a JAX ``FuncEnv`` at its default params) truncated at
    ``max_episode_steps``, as gymnasium's ``FunctionalJaxVectorEnv`` serves it, with the final observation kept."""
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int) or max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be an integer >= 1, got {max_episode_steps!r}")
    space = func_env.observation_space
    if not (isinstance(space, gym.spaces.Box) and len(space.shape) == 1):
        raise ValueError(f"train.fast takes flat Box observations, {type(func_env).__name__} has {space}")

    def one_reset(key):
        state = func_env.initial(key)
        return (state, jnp.zeros((), jnp.int32)), func_env.observation(state, key).astype(jnp.float32)

    def one_step(key, carry, action):
        state, t = carry
        k_step, k_reset = jax.random.split(key)
        next_state = func_env.transition(state, action, k_step)
        reward = jnp.asarray(func_env.reward(state, action, next_state, k_step), jnp.float32)
        terminated = jnp.asarray(func_env.terminal(next_state, k_step), bool)
        t = t + 1
        truncated = (t >= max_episode_steps) & ~terminated
        final_obs = func_env.observation(next_state, k_step).astype(jnp.float32)
        info = func_env.transition_info(state, action, next_state) or {}
        success = jnp.asarray(info.get("is_success", False), bool)
        done = terminated | truncated
        fresh, fresh_obs = one_reset(k_reset)
        carry = jax.tree_util.tree_map(lambda a, b: jnp.where(done, a, b), fresh, (next_state, t))
        return carry, jnp.where(done, fresh_obs, final_obs), reward, terminated, truncated, final_obs, success

    def reset(params, key, n):
        return jax.vmap(one_reset)(jax.random.split(key, n))

    def step(params, key, carry, action):
        return jax.vmap(one_step)(jax.random.split(key, action.shape[0]), carry, action)

    def reset_eval(eval_params, n):
        return reset(None, jax.random.PRNGKey(EVAL_KEY), n)

    return BatchedEnv(int(space.shape[0]), func_env.action_space, max_episode_steps, None, None, reset, step,
                      reset_eval, step, name or type(func_env).__name__)


def suite_episodes(env_kwargs: dict | Sequence[dict], seeds: Sequence[int]) -> list:
    """``(EnvConfig, seed)`` of each seed: one config, or for a suite mix the one ``train.envs.SuiteMix``
    picks for the seed (``np.random.default_rng(seed)``), so a bank row is the episode SB3 training would fly."""
    import gymnasium as gym

    import uav_threat_env  # noqa: F401  (registers the id)
    from uav_threat_env.config import ENV_ID, EnvConfig

    mix = [env_kwargs] if isinstance(env_kwargs, dict) else list(env_kwargs)
    registered = dict(gym.spec(ENV_ID).kwargs)
    configs = [EnvConfig.from_kwargs(**{**registered, **kwargs}) for kwargs in mix]
    pick = (lambda s: 0) if len(configs) == 1 else (lambda s: int(np.random.default_rng(s).integers(len(configs))))
    return [(configs[pick(int(s))], int(s)) for s in seeds]


def from_core(train_episodes: list, eval_episodes: list, dtype=jnp.float32, cache_dir=None,
              verbose: bool = False) -> BatchedEnv:
    """A ``BatchedEnv`` of ``uav_threat_env.functional``'s core over the bank of ``train_episodes``
    (``(EnvConfig, seed)``; a reset draws a row uniformly), evaluating on the bank of ``eval_episodes`` in order.
    Banks come from the on-disk cache (built once with the reference env)."""
    from uav_threat_env.functional.bank import cached_bank
    from uav_threat_env.functional.core import Core

    core = Core(cached_bank(train_episodes, cache_dir, verbose=verbose), dtype=dtype)
    eval_core = Core(cached_bank(eval_episodes, cache_dir, verbose=verbose), dtype=dtype)
    if eval_core.obs_size != core.obs_size:
        raise ValueError(f"evaluation episodes observe {eval_core.obs_size} values, training ones {core.obs_size}")

    def reset(params, key, n):
        return core.reset_batch(key, params, n)

    def stepper(of):
        def step(params, key, state, action):
            state, obs, reward, terminated, truncated, info = of.step_batch(state, action, key, params)
            return (state, obs, reward.astype(jnp.float32), terminated, truncated, info["final_obs"],
                    info["is_success"])
        return step

    def reset_eval(eval_params, n):
        return jax.vmap(eval_core.reset_to, in_axes=(0, None))(jnp.arange(n, dtype=jnp.int32), eval_params)

    space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    return BatchedEnv(core.obs_size, space, int(core.max_episode_steps), core.params, eval_core.params, reset,
                      stepper(core), reset_eval, stepper(eval_core), "UAVSuddenThreat-core", eval_core.bank_size)
