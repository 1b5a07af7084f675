"""The functional core behind gymnasium's standard API: ``UAVFuncEnv`` (a ``gymnasium.experimental.functional.
FuncEnv``, as ``gymnasium.envs.phys2d``'s CartPole is) served by ``FunctionalJaxEnv`` (``make_env``) and by
``FunctionalJaxVectorEnv`` (``make_vector_env``)."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import jax.random as jrng
import numpy as np
from gymnasium import spaces
from gymnasium.envs.functional_jax_env import FunctionalJaxEnv, FunctionalJaxVectorEnv
from gymnasium.experimental.functional import FuncEnv
from gymnasium.wrappers import TimeLimit

from uav_threat_env.env import MAX_EPISODE_STEPS
from uav_threat_env.functional.bank import Bank
from uav_threat_env.functional.core import Core, Params, State


class UAVFuncEnv(FuncEnv):
    """``UAVSuddenThreat-v0`` as a ``FuncEnv`` over a bank: ``initial`` draws a bank row, ``transition`` is the
    env's step (no time limit: the wrappers add it), ``params`` the bank on the device (``Core.params``)."""

    def __init__(self, bank: Bank, dtype=jnp.float64):
        self.core = Core(bank, dtype=dtype, max_episode_steps=None)
        super().__init__()
        self.observation_space = self.core.layout.space()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def transform(self, func):
        """``FuncEnv.transform``, and ``transition_info`` too: gymnasium's assigns its transform to ``step_info``,
        which its envs do not call, so a vmapped env would get unbatched infos."""
        transition_info = self.transition_info
        super().transform(func)
        self.transition_info = func(transition_info)

    def get_default_params(self, **kwargs) -> Params:
        return self.core.params

    def initial(self, rng, params: Params | None = None) -> State:
        return self.core.reset(rng, self.default_params if params is None else params)[0]

    def transition(self, state: State, action, rng, params: Params | None = None) -> State:
        return self.core.transition(state, jnp.asarray(action), self.default_params if params is None else params)

    def observation(self, state: State, rng, params: Params | None = None):
        return self.core.observation(state, self.default_params if params is None else params)

    def reward(self, state: State, action, next_state: State, rng, params: Params | None = None):
        return next_state.reward

    def terminal(self, state: State, rng, params: Params | None = None):
        return state.terminated

    def state_info(self, state: State, params: Params | None = None) -> dict:
        return self.core.info(state, self.default_params if params is None else params)

    def transition_info(self, state: State, action, next_state: State, params: Params | None = None) -> dict:
        return self.core.info(next_state, self.default_params if params is None else params)


class UAVFunctionalJaxVectorEnv(FunctionalJaxVectorEnv):
    """gymnasium's ``FunctionalJaxVectorEnv`` (NEXT_STEP autoreset) for a state that is a pytree: its ``step``
    writes new initial states with ``state.at[...]``, which only an array state has, and into ``self.state``
    (the state before the step); this one selects per copy with ``jnp.where`` on every leaf of the stepped
    state."""

    def step(self, action):
        self.steps += 1
        rng, self.rng = jrng.split(self.rng)
        rng = jrng.split(rng, self.num_envs)
        next_state = self.func_env.transition(self.state, action, rng)
        reward = self.func_env.reward(self.state, action, next_state, rng)
        terminated = self.func_env.terminal(next_state, rng)
        truncated = self.steps >= self.time_limit if self.time_limit > 0 else jnp.zeros_like(terminated)
        info = self.func_env.transition_info(self.state, action, next_state)
        if jnp.any(self.prev_done):
            rng, self.rng = jrng.split(self.rng)
            fresh = self.func_env.initial(jrng.split(rng, self.num_envs))
            done = self.prev_done
            next_state = jax.tree.map(lambda new, old: jnp.where(done.reshape((-1,) + (1,) * (old.ndim - 1)),
                                                                 new, old), fresh, next_state)
            self.steps = jnp.where(done, 0, self.steps)
            terminated, truncated = terminated & ~done, truncated & ~done
            reward = jnp.where(done, 0.0, reward)
        self.prev_done = terminated | truncated
        observation = self.func_env.observation(next_state, jrng.split(self.rng, self.num_envs))
        self.state = next_state
        return observation, reward, terminated, truncated, info


def make_env(bank: Bank, dtype=jnp.float64, max_episode_steps: int = MAX_EPISODE_STEPS) -> TimeLimit:
    """One env over the bank with the standard API: ``FunctionalJaxEnv`` in gymnasium's ``TimeLimit``."""
    func_env = UAVFuncEnv(bank, dtype)
    func_env.transform(jax.jit)  # as gymnasium's CartPoleJaxEnv does
    env = FunctionalJaxEnv(func_env, metadata={"render_modes": [], "jax": True})
    return TimeLimit(env, max_episode_steps=max_episode_steps)


def make_vector_env(bank: Bank, num_envs: int, dtype=jnp.float64,
                    max_episode_steps: int = MAX_EPISODE_STEPS, **kwargs: Any) -> UAVFunctionalJaxVectorEnv:
    """``num_envs`` copies over the bank as a gymnasium ``VectorEnv`` (NEXT_STEP autoreset, jax arrays)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    func_env = UAVFuncEnv(bank, dtype)
    func_env.transform(jax.jit)  # then vmapped by the vector env, as gymnasium's CartPoleJaxVectorEnv does
    return UAVFunctionalJaxVectorEnv(func_env, num_envs=int(num_envs), max_episode_steps=max_episode_steps,
                                     **kwargs)
