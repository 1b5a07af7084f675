"""The SB3 model of a training configuration: its policy keywords, hyperparameters and schedules, the torch
threads it runs on, and a dry build that checks what only SB3 knows before anything is written."""

from __future__ import annotations

import inspect
import io
from pathlib import Path

import numpy as np

from baselines.agents.sb3_policy import ALGOS, algo_class
from train.config import ConfigError, training_env_kwargs
from train.envs import build_env


def _schedule(value):
    """``lin_X`` → linear schedule from X to 0; anything else as is."""
    from stable_baselines3.common.utils import LinearSchedule

    if isinstance(value, str) and value.startswith("lin_"):
        return LinearSchedule(float(value[4:]), 0.0, 1.0)
    return value


def _hyperparams(config: dict, action_shape: tuple[int, ...]) -> dict:
    hyper = {}
    for key, value in config["hyperparams"].items():
        if isinstance(value, str) and value.startswith("normal_"):
            from stable_baselines3.common.noise import NormalActionNoise

            sigma = float(value[len("normal_"):])
            value = NormalActionNoise(np.zeros(action_shape), sigma * np.ones(action_shape))
        elif key == "train_freq" and isinstance(value, list):
            value = tuple(value)
        hyper[key] = _schedule(value)
    return hyper


def _policy_kwargs(config: dict) -> dict:
    import torch.nn as nn

    kwargs = dict(config["policy_kwargs"])
    if "activation_fn" in kwargs:
        kwargs["activation_fn"] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU,
                                   "gelu": nn.GELU, "silu": nn.SiLU}[kwargs["activation_fn"]]
    return kwargs


def set_torch_threads(config: dict) -> None:
    """The process's torch CPU threads per ``config["torch_threads"]``; called before any model is built or
    loaded (evaluation runs in the same process; SubprocVecEnv workers run no torch)."""
    from baselines.agents.sb3_policy import set_torch_threads as set_threads

    set_threads(config["torch_threads"])


def build_model(config: dict, venv, **kwargs):
    """A new model of ``config`` on ``venv``; ``kwargs`` (seed, tensorboard_log, verbose) to the constructor."""
    set_torch_threads(config)
    return algo_class(config["algo"])(config["policy"], venv, device="cpu", policy_kwargs=_policy_kwargs(config),
                                      **kwargs, **_hyperparams(config, venv.action_space.shape))


def check_buildable(config: dict) -> None:
    """Build the envs and the model once as the trainer would (a dry run: replay buffer of 1, no files);
    ConfigError naming the settings SB3 refused."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    kwargs = training_env_kwargs(config)
    try:
        envs = [build_env(config["action"], kwargs, config["wrapper"]) for _ in range(min(config["n_envs"], 2))]
    except (TypeError, ValueError) as error:
        raise ConfigError(f"bad env or wrapper settings: {error}") from error
    venv = DummyVecEnv([lambda env=env: env for env in envs])
    try:
        if config["normalize"] is not False:
            venv = VecNormalize(venv, gamma=config["hyperparams"].get("gamma", 0.99), **config["normalize"])
        dry = {**config, "hyperparams": {**config["hyperparams"], "buffer_size": 1}}
        if "buffer_size" not in inspect.signature(algo_class(config["algo"]).__init__).parameters:
            dry["hyperparams"].pop("buffer_size")
        model = build_model(dry, venv, verbose=0)
    except (TypeError, ValueError, AssertionError, KeyError) as error:
        raise ConfigError(f"{ALGOS[config['algo']]} cannot be built with these policy, policy_kwargs and "
                          f"hyperparams settings: {type(error).__name__}: {error}") from error
    try:
        if config["init_from"] is not None:
            start_from(model, config["algo"], config["init_from"], bool(config.get("trust_pickle")))
    finally:
        venv.close()


#: Policy parameters ``start_from`` leaves at the new model's initial values: the exploration noise is the
#: run's own choice (``policy_kwargs.log_std_init``), not the source's.
NOT_COPIED = ("log_std",)


def start_from(model, algo: str, path: str, trust_pickle: bool = False) -> None:
    """Copy the policy weights (all but ``NOT_COPIED``) of the ``algo`` model zip ``path`` into ``model``, and its
    VecNormalize observation statistics into ``model``'s VecNormalize env when both have one; ConfigError
    when the networks differ or (without ``trust_pickle``) a file would need unpickling. The weights are
    ``policy.pth`` read by ``torch.load(weights_only=True)``; with ``trust_pickle``, ``ALGO.load``."""
    from baselines.agents.sb3_policy import UntrustedFileError, check_model, check_untrusted, load_vecnormalize

    try:
        if trust_pickle:
            state = algo_class(algo).load(path, device="cpu").policy.state_dict()
        else:
            import zipfile

            import torch

            check_untrusted(path)
            with zipfile.ZipFile(path) as archive:
                state = torch.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu", weights_only=True)
        stats = check_model(path).get("vecnormalize")
        normalizer = model.get_vec_normalize_env()
        obs_rms = load_vecnormalize(Path(path).parent / stats, trust_pickle).obs_rms \
            if stats is not None and normalizer is not None else None
    except UntrustedFileError as error:
        raise ConfigError(f"init_from: {error}") from None
    except (KeyError, RuntimeError, ValueError, OSError) as error:
        raise ConfigError(f"init_from {path!r} cannot be read: {type(error).__name__}: {error}") from None
    weights = {k: v for k, v in state.items() if k not in NOT_COPIED}
    try:
        missing, unexpected = model.policy.load_state_dict(weights, strict=False)
    except RuntimeError as error:
        raise ConfigError(f"init_from {path!r} has another network than this run's policy_kwargs: "
                          f"{str(error).splitlines()[-1].strip()}") from None
    if set(missing) - set(NOT_COPIED) or unexpected:
        raise ConfigError(f"init_from {path!r} has another network than this run's policy_kwargs: missing "
                          f"{sorted(set(missing) - set(NOT_COPIED))}, unexpected {sorted(unexpected)}")
    if obs_rms is not None:
        normalizer.obs_rms = obs_rms
