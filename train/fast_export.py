"""A policy trained by ``train.fast`` as an SB3 PPO model zip that the benchmark and the recorder fly on the
reference env: an SB3 ``PPO`` is built on ``UAVSuddenThreat-v0`` from the run's config (``train.model.build_model``,
the same constructor ``python -m train`` uses, so the network is the one the config names), the JAX weights are
copied into its policy's ``state_dict`` (strict: every tensor, same shapes) and it is saved with the run's
metadata by ``train.trainer.save_model``.

Beside ``STEM.zip`` (whose ``policy.pth`` loads with torch's ``weights_only``): the observation statistics twice,
``STEM.vecnormalize.npz`` (plain arrays in the layout of the safe loader's statistics files: ``format`` = 1,
``obs_mean``, ``obs_var``, ``obs_count``, ``ret_mean``, ``ret_var``, ``ret_count``, ``clip_obs``, ``clip_reward``,
``gamma``, ``epsilon``, ``norm_obs``, ``norm_reward``; load with ``allow_pickle=False``) and, for loaders that
read SB3's own format, ``STEM.vecnormalize.pkl``.

The other way, ``import_model`` reads a model zip (``train.fast``'s, ``train.imitate``'s, ``python -m train``'s
PPO) into the JAX parameters and statistics of a run's ``init_from``.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from train.trainer import VECNORMALIZE_SUFFIX

STATS_SUFFIX = ".vecnormalize.npz"


def torch_state_dict(params: dict) -> dict:
    """The JAX parameters as the SB3 policy's ``state_dict``: torch tensors, ``Linear`` weights [out, in]."""
    import torch

    out = {}
    for name, value in params.items():
        array = np.asarray(value, dtype=np.float32)
        if name.endswith(".weight"):
            array = array.T
        out[name] = torch.from_numpy(np.array(array, copy=True, order="C"))
    return out


def stats_arrays(obs_rms, ret_rms, settings) -> dict:
    """The statistics file's arrays (float64, as SB3's ``RunningMeanStd`` keeps them)."""
    return {"format": np.int64(1), "obs_mean": np.asarray(obs_rms.mean, np.float64),
            "obs_var": np.asarray(obs_rms.var, np.float64), "obs_count": np.float64(obs_rms.count),
            "ret_mean": np.float64(ret_rms.mean), "ret_var": np.float64(ret_rms.var),
            "ret_count": np.float64(ret_rms.count), "clip_obs": np.float64(settings.clip_obs),
            "clip_reward": np.float64(settings.clip_reward), "gamma": np.float64(settings.gamma),
            "epsilon": np.float64(settings.epsilon), "norm_obs": np.bool_(settings.norm_obs),
            "norm_reward": np.bool_(settings.norm_reward)}


def load_stats(path: str | Path) -> dict:
    """The arrays of a ``STEM.vecnormalize.npz`` (never unpickles)."""
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def normalize(stats: dict, obs: np.ndarray) -> np.ndarray:
    """``VecNormalize.normalize_obs`` with the statistics of a ``STEM.vecnormalize.npz``."""
    if not bool(stats["norm_obs"]):
        return obs
    scaled = (obs - stats["obs_mean"]) / np.sqrt(stats["obs_var"] + stats["epsilon"])
    return np.clip(scaled, -stats["clip_obs"], stats["clip_obs"]).astype(np.float32)


@contextmanager
def _sb3_model(config: dict, settings, arrays: dict | None = None):
    """The SB3 ``PPO`` of ``config`` (``train.model.build_model``) on one reference env, behind a ``VecNormalize``
    holding the statistics ``arrays`` (``stats_arrays``) when the run normalises."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from train.config import env_kwargs
    from train.envs import build_env
    from train.model import build_model

    venv = DummyVecEnv([lambda: build_env("continuous", env_kwargs(config), {}, seeds=[0])])
    try:
        if settings.norm_obs or settings.norm_reward:
            venv = VecNormalize(venv, training=False, norm_obs=settings.norm_obs, norm_reward=settings.norm_reward,
                                clip_obs=settings.clip_obs, clip_reward=settings.clip_reward, gamma=settings.gamma,
                                epsilon=settings.epsilon)
            if arrays is not None:
                venv.obs_rms.mean, venv.obs_rms.var, venv.obs_rms.count = arrays["obs_mean"], arrays["obs_var"], \
                    float(arrays["obs_count"])
                venv.ret_rms.mean, venv.ret_rms.var, venv.ret_rms.count = arrays["ret_mean"], arrays["ret_var"], \
                    float(arrays["ret_count"])
        with warnings.catch_warnings():  # SB3's batch_size advice is for its rollout buffer, unused here
            warnings.simplefilter("ignore", UserWarning)
            yield build_model(config, venv, seed=config["seed"], verbose=0)
    finally:
        venv.close()


def export_model(config: dict, params: dict, obs_rms, ret_rms, settings, stem: str | Path, timesteps: int,
                 version_info: dict | None = None) -> Path:
    """Write ``stem.zip`` (+ statistics) for the run ``config`` (``train.config.resolve``) and return its path."""
    from baselines.agents.sb3_policy import METADATA_KEY
    from train.trainer import _atomic, model_metadata, save_model, versions

    stem = Path(stem)
    normalizing = settings.norm_obs or settings.norm_reward
    arrays = stats_arrays(obs_rms, ret_rms, settings) if normalizing else None
    with _sb3_model(config, settings, arrays) as model:
        model.policy.load_state_dict(torch_state_dict(params), strict=True)
        model.num_timesteps = int(timesteps)
        setattr(model, METADATA_KEY, model_metadata(config, None, version_info or versions()))
        stem.parent.mkdir(parents=True, exist_ok=True)
        if normalizing:
            _atomic(str(stem) + STATS_SUFFIX, lambda tmp: _savez(tmp, arrays))
        return save_model(model, stem)


def check_init_from(config: dict, obs_size: int) -> None:
    """ConfigError when ``config["init_from"]``'s zip records another observation shape than ``(obs_size,)``
    (its ``data`` entry, read as JSON: nothing is unpickled); the networks are compared by ``import_model``."""
    import json
    import zipfile

    from baselines.agents.sb3_policy import stored_space
    from train.config import ConfigError

    path = config["init_from"]
    try:
        with zipfile.ZipFile(path) as archive:
            shape = stored_space(json.loads(archive.read("data")), "observation_space").get("shape")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as error:
        raise ConfigError(f"init_from {path!r} cannot be read: {type(error).__name__}: {error}") from None
    if shape and tuple(shape) != (obs_size,):
        raise ConfigError(f"init_from {path!r} observes {tuple(shape)} values, this run's env observes "
                          f"({obs_size},) (its env options differ: the zip's metadata names them)")


def import_model(config: dict, settings, template: dict, obs_size: int) -> tuple[dict, object]:
    """``config["init_from"]``'s policy weights as ``train.fast_ppo`` parameters, and its observation statistics
    (a ``train.fast_ppo.RunningMeanStd``, or None when the zip has none or the run does not normalise), read as
    ``python -m train`` reads them (``train.model.start_from``: ``policy.pth`` with torch's ``weights_only``, every
    weight but ``log_std``, the statistics' ``.npz``). ``template`` is the run's initial parameters; ConfigError
    naming the weights or statistics whose shapes differ from the run's network and observation."""
    from train.config import ConfigError
    from train.fast_ppo import RunningMeanStd
    from train.model import NOT_COPIED, start_from

    path = config["init_from"]
    check_init_from(config, obs_size)
    with _sb3_model(config, settings) as model:
        normalizer = model.get_vec_normalize_env()
        initial = None if normalizer is None else normalizer.obs_rms
        start_from(model, "ppo", path, bool(config.get("trust_pickle")))
        state = {name: value.detach().numpy() for name, value in model.policy.state_dict().items()}
        obs_rms = None if normalizer is None or normalizer.obs_rms is initial else normalizer.obs_rms
    params = {}
    for name, value in template.items():
        if name in NOT_COPIED:
            continue
        array = state[name].T if name.endswith(".weight") else state[name]
        if array.shape != tuple(value.shape):
            raise ConfigError(f"init_from {path!r}: {name} is {array.shape}, this run's network has "
                              f"{tuple(value.shape)}")
        params[name] = np.array(array, np.float32)
    if obs_rms is None:
        return params, None
    if np.shape(obs_rms.mean) != (obs_size,):
        raise ConfigError(f"init_from {path!r}: its observation statistics are for {np.shape(obs_rms.mean)} "
                          f"observations, this run observes ({obs_size},)")
    return params, RunningMeanStd(np.asarray(obs_rms.mean, np.float32), np.asarray(obs_rms.var, np.float32),
                                  np.asarray(obs_rms.count, np.float32))


def _savez(path: str, arrays: dict) -> None:
    with open(path, "wb") as f:  # a file object: np.savez would append .npz to a name
        np.savez(f, **arrays)


__all__ = ["STATS_SUFFIX", "VECNORMALIZE_SUFFIX", "export_model", "import_model", "load_stats", "normalize",
           "torch_state_dict"]
