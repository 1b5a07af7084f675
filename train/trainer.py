"""One training run: build (or resume) the model and its envs, learn, save the model zip with its metadata.

Layout of ``out/``: ``config.yaml`` (resolved configuration and versions), ``model.zip`` and
``model.vecnormalize.pkl`` (the final model), ``checkpoints/`` (``model_<N>_steps.zip`` with its
``.vecnormalize.pkl`` and, off-policy, ``.replay_buffer.pkl``), ``eval/evaluations.npz``, ``tb/``
(TensorBoard), ``summary.yaml`` (timesteps and wall time of each session).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from baselines.sb3_policy import FORMAT, METADATA_KEY, algo_class
from train.callbacks import RolloutCheckpointCallback, SuiteEvalCallback, checkpoint_stem, checkpoints
from train.config import ConfigError, env_kwargs
from train.envs import eval_seeds, make_venv

MODEL = "model.zip"
VECNORMALIZE_SUFFIX = ".vecnormalize.pkl"
REPLAY_BUFFER_SUFFIX = ".replay_buffer.pkl"


def versions() -> dict:
    """Versions of what a trained model depends on, and the package's git commit when known."""
    import gymnasium
    import stable_baselines3
    import torch

    def dist(name):
        try:
            return importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            return None

    found = {"python": platform.python_version(), "stable_baselines3": stable_baselines3.__version__,
             "torch": torch.__version__, "gymnasium": gymnasium.__version__, "numpy": np.__version__,
             "pymunk": dist("pymunk"), "uav_threat_env": dist("uav-threat-env")}
    found = {k: None if v is None else str(v) for k, v in found.items()}
    try:
        root = Path(__file__).resolve().parent.parent
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=5)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain"], capture_output=True, text=True,
                               timeout=5)
        if commit.returncode == 0:
            found["git_commit"] = commit.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return found


def model_metadata(config: dict, wrapper_settings: dict | None, version_info: dict) -> dict:
    """The ``uav_threat_env`` attribute a saved model carries (see ``baselines.sb3_policy``)."""
    return {"format": FORMAT, "algo": config["algo"], "action": config["action"], "wrapper": wrapper_settings,
            "env": env_kwargs(config), "vecnormalize": None, "versions": version_info}


def save_model(model, stem: Path, replay_buffer: bool = False) -> Path:
    """``stem.zip`` with the metadata (naming ``stem.vecnormalize.pkl`` when normalising), the statistics,
    and ``stem.replay_buffer.pkl`` when asked and off-policy. The zip is written last and atomically."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    normalizer = model.get_vec_normalize_env()
    metadata = dict(getattr(model, METADATA_KEY))
    metadata["vecnormalize"] = stem.name + VECNORMALIZE_SUFFIX if normalizer is not None else None
    if normalizer is not None:
        normalizer.save(str(stem) + VECNORMALIZE_SUFFIX)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(str(stem) + REPLAY_BUFFER_SUFFIX)
    setattr(model, METADATA_KEY, metadata)
    tmp = stem.with_name(stem.name + ".partial.zip")
    model.save(tmp)
    os.replace(tmp, str(stem) + ".zip")
    return Path(str(stem) + ".zip")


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


def stream_seed(seed: int, start_timesteps: int) -> int:
    """Seed of the training envs' episode-seed streams; a resumed session draws fresh episodes."""
    if start_timesteps == 0:
        return seed
    return int(np.random.SeedSequence([seed, start_timesteps]).generate_state(1)[0] % 1_000_000)


def write_config(out: Path, config: dict, version_info: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    resolved = {**config, "env_kwargs": env_kwargs(config), "versions": version_info}
    (out / "config.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False, default_flow_style=None))


def read_config(out: Path) -> dict:
    path = Path(out) / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"--resume: {str(path)!r} does not exist; {str(out)!r} is not a training run")
    config = yaml.safe_load(path.read_text())
    for derived in ("versions", "env_kwargs"):
        config.pop(derived, None)
    return config


def train(config: dict, out: str | Path, *, resume: bool = False, progress_bar: bool = False, verbose: int = 0,
          callbacks: tuple = ()):
    """Train per ``config`` (``train.config.resolve``) into ``out``; returns the model. With ``resume``,
    continue from the newest checkpoint in ``out/checkpoints`` (timestep counter, VecNormalize statistics,
    replay buffer) up to ``config["n_timesteps"]`` in total. Extra SB3 ``callbacks`` are appended."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    started = time.perf_counter()
    out = Path(out)
    torch.set_num_threads(config["torch_threads"])
    cls = algo_class(config["algo"])
    found = checkpoints(out / "checkpoints") if resume else []
    start_steps, checkpoint = found[-1] if found else (0, None)
    if resume and checkpoint is None:
        print(f"--resume: no checkpoint in {out / 'checkpoints'}; starting from scratch", file=sys.stderr)
    version_info = versions()
    write_config(out, config, version_info)

    kwargs = env_kwargs(config)
    venv = make_venv(config["action"], kwargs, config["wrapper"], config["n_envs"],
                     stream_seed(config["seed"], start_steps), config["vec_env"])
    wrapper_settings = venv.get_attr("settings", indices=0)[0] if config["action"] == "candidate" else None
    eval_env = make_venv(config["action"], kwargs, config["wrapper"], 1, None, "dummy",
                         seeds=eval_seeds(config["eval"]["episodes"]))
    normalize = config["normalize"]
    gamma = config["hyperparams"].get("gamma", 0.99)
    if normalize is not False:
        if checkpoint is not None:
            venv = VecNormalize.load(str(checkpoint_stem(checkpoint.parent, start_steps)) + VECNORMALIZE_SUFFIX, venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, gamma=gamma, **normalize)
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, gamma=gamma,
                                **{k: v for k, v in normalize.items() if k not in ("norm_reward",)})

    tensorboard = str(out / "tb")
    if checkpoint is not None:
        model = cls.load(checkpoint, env=venv, device="cpu", tensorboard_log=tensorboard, verbose=verbose)
        buffer = Path(str(checkpoint_stem(checkpoint.parent, start_steps)) + REPLAY_BUFFER_SUFFIX)
        if getattr(model, "replay_buffer", None) is not None:
            if not buffer.is_file():
                raise FileNotFoundError(f"--resume: checkpoint {str(checkpoint)!r} has no replay buffer "
                                        f"{str(buffer)!r}")
            model.load_replay_buffer(buffer)
        model.set_random_seed(stream_seed(config["seed"], start_steps))
    else:
        model = cls(config["policy"], venv, seed=config["seed"], device="cpu", tensorboard_log=tensorboard,
                    verbose=verbose, policy_kwargs=_policy_kwargs(config),
                    **_hyperparams(config, venv.action_space.shape))
    setattr(model, METADATA_KEY, model_metadata(config, wrapper_settings, version_info))

    evaluation = SuiteEvalCallback(eval_env, config["eval"]["freq"], config["eval"]["episodes"], out / "eval",
                                   resume_from=start_steps if checkpoint is not None else None)
    checkpointing = RolloutCheckpointCallback(config["checkpoint"]["freq"], out / "checkpoints", save_model,
                                              config["checkpoint"]["keep_replay_buffers"])
    remaining = config["n_timesteps"] - model.num_timesteps
    session = {"start_timesteps": int(model.num_timesteps)}
    if remaining > 0:
        model.learn(remaining, callback=CallbackList([evaluation, checkpointing, *callbacks]),
                    reset_num_timesteps=checkpoint is None, progress_bar=progress_bar, tb_log_name="run")
        checkpointing.save_now()
    save_model(model, out / Path(MODEL).stem)
    venv.close()
    eval_env.close()
    wall = time.perf_counter() - started
    session.update(end_timesteps=int(model.num_timesteps), wall_time_s=round(wall, 1),
                   resumed_from=str(checkpoint) if checkpoint else None,
                   eval_success_rate=evaluation.last_success_rate,
                   eval_mean_reward=float(evaluation.last_mean_reward), command=" ".join(sys.argv))
    _append_summary(out, session)
    return model


def _append_summary(out: Path, session: dict) -> None:
    path = out / "summary.yaml"
    sessions = (yaml.safe_load(path.read_text()) or {}).get("sessions", []) if path.is_file() else []
    sessions.append(session)
    path.write_text(yaml.safe_dump({"sessions": sessions}, sort_keys=False))
