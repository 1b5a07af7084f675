"""BatchedVecEnv: Stable-Baselines3's ``VecEnv`` over the batched ``UAVSuddenThreatVectorEnv`` (all copies
stepped in one call), for ``python -m train --vec batched``.

SB3 resets a copy in the step that ends it and hands its last observation over as
``infos[i]["terminal_observation"]``; gymnasium's default autoreset does it one step later. So the batched
env runs with ``autoreset_mode=DISABLED`` and this class resets the ended copies itself with
``reset(seed=..., options={"reset_mask": done})``, each episode seeded as ``train.envs.TrainSeeds`` seeds the
copy's episodes under ``make_vec_env`` (copy i's stream starts at ``seed + i``): the same episodes as the
DummyVecEnv of ``train.envs.make_venv``. Each ended episode's ``infos[i]["episode"]`` (return, length,
time) is written here as SB3's ``Monitor`` writes it inside ``make_vec_env``: a ``VecMonitor`` on top would
make the training stack differ from the DummyVecEnv evaluation env, which ``sync_envs_normalization``
(EvalCallback with VecNormalize) refuses.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from baselines.bench.suites import TRAIN_SEEDS
from uav_threat_env.vector import UAVSuddenThreatVectorEnv


class BatchedVecEnv(VecEnv):
    """``n_envs`` copies of ``UAVSuddenThreat-v0`` with ``env_kwargs`` (config keywords, ``max_episode_steps``)
    as one SB3 VecEnv; episodes seeded from ``seeds`` (default TRAIN_SEEDS)."""

    def __init__(self, n_envs: int, env_kwargs: dict | None = None, seeds: range = TRAIN_SEEDS) -> None:
        self.venv = UAVSuddenThreatVectorEnv(num_envs=n_envs, autoreset_mode=AutoresetMode.DISABLED,
                                             **dict(env_kwargs or {}))
        self.seeds = seeds
        self._streams: list[np.random.Generator | None] = [None] * n_envs
        self.episode_seeds: list[int | None] = [None] * n_envs
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._returns, self._lengths = np.zeros(n_envs), np.zeros(n_envs, dtype=np.int64)
        self._t_start = time.time()

    def _episode_seeds(self, which: Sequence[int], restart: Sequence[int | None] | None = None) -> list[int | None]:
        """The next episode seed of each copy in ``which`` (``TrainSeeds``: a stream per copy, started again
        from ``restart[i]`` when given or when it has none); None for the others."""
        out: list[int | None] = [None] * self.num_envs
        for i in which:
            seed = None if restart is None else restart[i]
            if seed is not None or self._streams[i] is None:
                self._streams[i] = np.random.default_rng(seed)
            out[i] = self.episode_seeds[i] = int(self._streams[i].integers(self.seeds.start, self.seeds.stop))
        return out

    def reset(self):
        seeds = self._episode_seeds(range(self.num_envs), self._seeds)
        obs, info = self.venv.reset(seed=seeds)
        self.reset_infos = _per_copy(info, self.num_envs)
        self._returns[:], self._lengths[:] = 0.0, 0
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        self._returns += reward
        self._lengths += 1
        infos = _per_copy(info, self.num_envs)
        for i, late in enumerate((truncated & ~terminated).tolist()):
            infos[i]["TimeLimit.truncated"] = late
        if dones.any():
            ended = np.flatnonzero(dones).tolist()
            elapsed = round(time.time() - self._t_start, 6)
            for i in ended:
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["episode"] = {"r": round(float(self._returns[i]), 6), "l": int(self._lengths[i]),
                                       "t": elapsed}
            self._returns[dones], self._lengths[dones] = 0.0, 0
            new_obs, reset_info = self.venv.reset(seed=self._episode_seeds(ended), options={"reset_mask": dones})
            obs[dones] = new_obs[dones]
            fresh = _per_copy(reset_info, self.num_envs)
            for i in ended:
                self.reset_infos[i] = fresh[i]
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """Attributes the copies share (``render_mode``, ``config``, spaces) for every index asked."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"the batched env's copies share their attributes; cannot set {attr_name!r} per copy")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        """``planner_view``, ``episode_log`` or ``min_clearance`` of the copies asked."""
        calls = self.venv.call(method_name, *method_args, **method_kwargs)
        return [calls[i] for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [self.venv.render()]


def _per_copy(info: dict, n: int) -> list[dict]:
    """The vector ``info`` (arrays with ``_key`` masks) as one dict per copy, holding the keys its mask sets."""
    out: list[dict] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info[f"_{key}"].tolist()
        if isinstance(value, dict):
            for i, nested in enumerate(_per_copy(value, n)):
                if mask[i]:
                    out[i][key] = nested
            continue
        for i, item in enumerate(value.tolist()):
            if mask[i]:
                out[i][key] = item
    return out
