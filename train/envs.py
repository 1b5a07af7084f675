"""Training and evaluation envs: the raw env or the candidate wrapper, seeded from the reserved ranges of
``baselines.bench.suites`` (training episodes from TRAIN_SEEDS, the evaluation suite from EVAL_SEEDS), vectorised
with SB3's ``make_vec_env``."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import gymnasium as gym
import numpy as np

import uav_threat_env  # noqa: F401  (registers the env id, also in subprocesses)
from baselines.bench.suites import EVAL_SEEDS, TRAIN_SEEDS
from uav_threat_env import ENV_ID


class TrainSeeds(gym.Wrapper):
    """Every episode is ``reset(seed=s)`` with ``s`` drawn from ``TRAIN_SEEDS`` by a stream that the first
    seeded reset starts (``make_vec_env`` seeds env ``i`` with ``seed + i``)."""

    def __init__(self, env: gym.Env, seeds: range = TRAIN_SEEDS) -> None:
        super().__init__(env)
        self.seeds = seeds
        self._stream = None
        self.episode_seed: int | None = None

    def reset(self, *, seed=None, options=None):
        if seed is not None or self._stream is None:
            self._stream = np.random.default_rng(seed)
        self.episode_seed = int(self._stream.integers(self.seeds.start, self.seeds.stop))
        return self.env.reset(seed=self.episode_seed, options=options)


class FixedSeeds(gym.Wrapper):
    """Episodes cycle through a fixed seed list; ``rewind()`` starts it again, so that every evaluation
    plays the same episodes."""

    def __init__(self, env: gym.Env, seeds: Sequence[int]) -> None:
        super().__init__(env)
        if not len(seeds):
            raise ValueError("FixedSeeds needs at least one seed")
        self.seeds = [int(s) for s in seeds]
        self._next = 0
        self.episode_seed: int | None = None

    def rewind(self) -> None:
        self._next = 0

    def reset(self, *, seed=None, options=None):
        self.episode_seed = self.seeds[self._next % len(self.seeds)]
        self._next += 1
        return self.env.reset(seed=self.episode_seed, options=options)


class SuiteMix(gym.Wrapper):
    """Several envs of the same spaces (one per training suite); each ``reset(seed=s)`` flies the episode in
    the one ``np.random.default_rng(s)`` picks, so a seed names one (suite, episode) and every copy sees every
    suite."""

    def __init__(self, envs: Sequence[gym.Env]) -> None:
        if not len(envs):
            raise ValueError("SuiteMix needs at least one env")
        for env in envs[1:]:
            if env.observation_space != envs[0].observation_space or env.action_space != envs[0].action_space:
                raise ValueError(f"SuiteMix envs must share their spaces, got {envs[0].observation_space} / "
                                 f"{envs[0].action_space} and {env.observation_space} / {env.action_space}")
        super().__init__(envs[0])
        self.envs = list(envs)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.env = self.envs[int(np.random.default_rng(seed).integers(len(self.envs)))]
        return self.env.reset(seed=seed, options=options)

    def close(self):
        for env in self.envs:
            env.close()


def eval_seeds(episodes: int) -> list[int]:
    """The fixed evaluation suite: the first ``episodes`` seeds of EVAL_SEEDS."""
    return list(EVAL_SEEDS[:episodes])


def build_env(action: str, env_kwargs: dict | Sequence[dict], wrapper: dict,
              seeds: Sequence[int] | None = None) -> gym.Env:
    """One env: ``gym.make`` with ``env_kwargs`` (a list: a ``SuiteMix`` of one env per entry), wrapped in
    ``CandidateActionWrapper(**wrapper)`` for ``candidate``, ``ResidualActionWrapper(**wrapper)`` for
    ``residual``; seeded by ``FixedSeeds(seeds)``, or ``TrainSeeds`` when ``seeds`` is None."""
    if isinstance(env_kwargs, dict):
        env = gym.make(ENV_ID, **env_kwargs)
    else:
        env = SuiteMix([gym.make(ENV_ID, **kwargs) for kwargs in env_kwargs])
    if action == "candidate":
        from baselines.agents.wrappers import CandidateActionWrapper

        env = CandidateActionWrapper(env, **wrapper)
    elif action == "residual":
        from baselines.agents.wrappers import ResidualActionWrapper

        env = ResidualActionWrapper(env, **wrapper)
    return TrainSeeds(env) if seeds is None else FixedSeeds(env, seeds)


def make_venv(action: str, env_kwargs: dict | Sequence[dict], wrapper: dict, n_envs: int, seed: int | None,
              vec_env: str = "dummy", seeds: Sequence[int] | None = None):
    """``make_vec_env`` of ``build_env`` (Monitor inside SB3's wrapping; ``env_kwargs`` a dict, or a list for a
    ``SuiteMix``): DummyVecEnv or SubprocVecEnv; or
    ``batched``: ``train.batched_vec_env.BatchedVecEnv``, the same episodes in one batched call (``continuous``
    training only)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if vec_env == "batched":
        from train.batched_vec_env import BatchedVecEnv

        if action != "continuous" or seeds is not None or not isinstance(env_kwargs, dict):
            extra = (" and fixed seeds" if seeds is not None else "") + \
                ("" if isinstance(env_kwargs, dict) else " and a suite mix")
            raise ValueError(f"vec_env='batched' trains the raw env on TRAIN_SEEDS only, got action={action!r}{extra}")
        venv = BatchedVecEnv(n_envs, env_kwargs)
        venv.seed(seed)
        return venv

    cls = {"dummy": DummyVecEnv, "subproc": SubprocVecEnv}[vec_env]
    kwargs = dict(env_kwargs) if isinstance(env_kwargs, dict) else [dict(k) for k in env_kwargs]
    return make_vec_env(partial(build_env, action, kwargs, dict(wrapper), seeds), n_envs=n_envs,
                        seed=seed, vec_env_cls=cls)
