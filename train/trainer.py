"""One training run: build (or resume) the model and its envs, learn, save the model zip with its metadata.

Layout of ``out/``: ``config.yaml`` (resolved configuration and versions), ``model.zip`` and
``model.vecnormalize.pkl`` (the final model), ``checkpoints/`` (``model_<N>_steps.zip`` with its
``.vecnormalize.pkl`` and, off-policy, ``.replay_buffer.pkl``), ``eval/evaluations.npz``, ``tb/run_1``
(TensorBoard; a resumed session continues it after its checkpoint's step), ``summary.yaml`` (timesteps and
wall time of each session). Files are written atomically (a temporary name, then renamed).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
import sys
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml
from stable_baselines3.common.logger import TensorBoardOutputFormat

from baselines.sb3_policy import FORMAT, METADATA_KEY, algo_class
from train.callbacks import RolloutCheckpointCallback, SuiteEvalCallback, checkpoint_stem, checkpoints
from train.config import ConfigError, env_kwargs, training_env_kwargs
from train.envs import eval_seeds, make_venv
from train.model import build_model, set_torch_threads, start_from

MODEL = "model.zip"
VECNORMALIZE_SUFFIX = ".vecnormalize.pkl"
REPLAY_BUFFER_SUFFIX = ".replay_buffer.pkl"
OFF_POLICY = ("sac", "td3", "dqn")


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


def _atomic(path: str | Path, write: Callable[[str], object]) -> Path:
    """``write(tmp)`` then rename ``tmp`` to ``path``: a kill leaves the old file or the new one, never a part."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    try:
        write(str(tmp))
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    return path


def save_model(model, stem: Path, replay_buffer: bool = False) -> Path:
    """``stem.zip`` with the metadata (naming ``stem.vecnormalize.pkl`` when normalising), the statistics,
    and ``stem.replay_buffer.pkl`` when asked and off-policy; each written atomically, the zip last."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    normalizer = model.get_vec_normalize_env()
    metadata = dict(getattr(model, METADATA_KEY))
    metadata["vecnormalize"] = stem.name + VECNORMALIZE_SUFFIX if normalizer is not None else None
    if normalizer is not None:
        _atomic(str(stem) + VECNORMALIZE_SUFFIX, normalizer.save)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        _atomic(str(stem) + REPLAY_BUFFER_SUFFIX, model.save_replay_buffer)
    setattr(model, METADATA_KEY, metadata)
    return _atomic(str(stem) + ".zip", model.save)


def stream_seed(seed: int, start_timesteps: int) -> int:
    """Seed of the training envs' episode-seed streams; a resumed session draws fresh episodes."""
    if start_timesteps == 0:
        return seed
    return int(np.random.SeedSequence([seed, start_timesteps]).generate_state(1)[0] % 1_000_000)


def _write_text(path: Path, text: str) -> None:
    _atomic(path, lambda tmp: Path(tmp).write_text(text))


def write_config(out: Path, config: dict, version_info: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    resolved = {**config, "env_kwargs": env_kwargs(config), "versions": version_info}
    _write_text(out / "config.yaml", yaml.safe_dump(resolved, sort_keys=False, default_flow_style=None))


def read_config(out: Path) -> dict:
    path = Path(out) / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"--resume: {str(path)!r} does not exist; {str(out)!r} is not a training run")
    try:
        config = yaml.safe_load(path.read_text())
    except (UnicodeDecodeError, yaml.YAMLError) as error:
        raise ConfigError(f"--resume: {str(path)!r} is not a readable config: {error}") from None
    if not isinstance(config, dict):
        raise ConfigError(f"--resume: {str(path)!r} is not a run configuration")
    for derived in ("versions", "env_kwargs"):
        config.pop(derived, None)
    config.setdefault("init_from", None)  # runs from before 0.4 have no init_from
    return config


class NothingToTrain(Exception):
    """A resumed run's checkpoint has reached ``n_timesteps`` already; nothing was written."""


def _load_checkpoint(cls, config: dict, stem: Path, verbose: int):
    """(model without env, VecNormalize statistics or None) of checkpoint ``stem``; raises if any part the
    run needs is missing or unreadable."""
    import pickle

    with zipfile.ZipFile(str(stem) + ".zip") as archive:
        damaged = archive.testzip()
    if damaged is not None:
        raise ValueError(f"{damaged!r} in the zip fails its CRC check")
    normalizer = None
    if config["normalize"] is not False:
        with open(str(stem) + VECNORMALIZE_SUFFIX, "rb") as f:
            normalizer = pickle.load(f)
    model = cls.load(str(stem) + ".zip", device="cpu", verbose=verbose)
    if getattr(model, "replay_buffer", None) is not None:
        buffer = Path(str(stem) + REPLAY_BUFFER_SUFFIX)
        if not buffer.is_file():
            raise FileNotFoundError(f"no replay buffer {buffer.name} (kept for the newest "
                                    f"{config['checkpoint']['keep_replay_buffers']} checkpoint(s) only)")
        model.load_replay_buffer(buffer)
    return model, normalizer


def resume_point(cls, config: dict, out: Path, verbose: int = 0):
    """(timesteps, zip, model, VecNormalize or None) of the newest checkpoint in ``out/checkpoints`` that
    loads completely, saying on stderr which newer ones were skipped and why; (0, None, None, None) without
    checkpoints. ConfigError when none loads."""
    found = checkpoints(out / "checkpoints")
    if not found:
        print(f"--resume: no checkpoint in {out / 'checkpoints'}; starting from scratch", file=sys.stderr)
        return 0, None, None, None
    reasons = []
    for steps, path in reversed(found):
        try:
            model, normalizer = _load_checkpoint(cls, config, checkpoint_stem(path.parent, steps), verbose)
        except Exception as error:  # any damage: truncated, empty, flipped bytes, a missing part
            reason = f"{type(error).__name__}: {error}"
            reasons.append(f"{path.name}: {reason}")
            print(f"--resume: skipping checkpoint {path} ({reason})", file=sys.stderr)
            continue
        if reasons:
            print(f"--resume: resuming from {path}, the newest intact checkpoint", file=sys.stderr)
        return steps, path, model, normalizer
    hint = "; off-policy runs resume only from a checkpoint with its replay buffer (checkpoint.keep_replay_buffers " \
        "sets how many are kept)" if config["algo"] in OFF_POLICY else ""
    raise ConfigError(f"--resume: no checkpoint in {out / 'checkpoints'} can be resumed ({'; '.join(reasons)}); "
                      f"nothing was changed; train afresh into another --out{hint}")


class _TensorBoardFrom(TensorBoardOutputFormat):
    """SB3's TensorBoard output with ``SummaryWriter(purge_step=...)``: TensorBoard drops the events an
    interrupted session logged at or after ``purge_step``."""

    def __init__(self, folder: str, purge_step: int | None) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(log_dir=folder, purge_step=purge_step)
        self._is_closed = False


def _logger(out: Path, verbose: int, purge_step: int | None):
    """SB3's logger (stdout when verbose) writing TensorBoard events to ``out/tb/run_1``."""
    from stable_baselines3.common.logger import configure

    folder = str(out / "tb" / "run_1")
    logger = configure(folder, ["stdout"] if verbose else [])
    logger.output_formats.append(_TensorBoardFrom(folder, purge_step))
    return logger


def train(config: dict, out: str | Path, *, resume: bool = False, progress_bar: bool = False, verbose: int = 0,
          callbacks: tuple = ()):
    """Train per ``config`` (``train.config.resolve``) into ``out``; returns the model. With ``resume``,
    continue from the newest intact checkpoint in ``out/checkpoints`` (timestep counter, VecNormalize
    statistics, replay buffer, TensorBoard log) up to ``config["n_timesteps"]`` in total; NothingToTrain
    when it is there already. Nothing is written to ``out`` until the envs and the model are built. Extra
    SB3 ``callbacks`` are appended."""
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    started = time.perf_counter()
    out = Path(out)
    set_torch_threads(config)
    cls = algo_class(config["algo"])
    start_steps, checkpoint, model, normalizer = resume_point(cls, config, out, verbose) if resume else \
        (0, None, None, None)
    version_info = versions()

    kwargs = env_kwargs(config)
    venv = make_venv(config["action"], training_env_kwargs(config), config["wrapper"], config["n_envs"],
                     stream_seed(config["seed"], start_steps), config["vec_env"])
    wrapper_settings = venv.get_attr("settings", indices=0)[0] if config["action"] != "continuous" else None
    normalize = config["normalize"]
    gamma = config["hyperparams"].get("gamma", 0.99)
    if normalize is not False:
        if normalizer is not None:
            normalizer.set_venv(venv)
            normalizer.training = True
            venv = normalizer
        else:
            venv = VecNormalize(venv, gamma=gamma, **normalize)

    if model is not None:
        model.set_env(venv)
        model.set_random_seed(stream_seed(config["seed"], start_steps))
    else:
        model = build_model(config, venv, seed=config["seed"], verbose=verbose)
        if config["init_from"] is not None:
            start_from(model, config["algo"], config["init_from"])
    setattr(model, METADATA_KEY, model_metadata(config, wrapper_settings, version_info))
    if model.num_timesteps >= config["n_timesteps"]:
        message = (f"--resume: nothing is left to train: checkpoint {checkpoint} is at {model.num_timesteps} "
                   f"timesteps, n_timesteps is {config['n_timesteps']}")
        if not (out / MODEL).is_file():
            message += (f"; {out / MODEL} is missing, the checkpoint is the model "
                        f"(python -m train.export {checkpoint} models/NAME.zip copies it)")
        venv.close()
        raise NothingToTrain(message)

    eval_env = make_venv(config["action"], kwargs, config["wrapper"], 1, None, "dummy",
                         seeds=eval_seeds(config["eval"]["episodes"]))
    if normalize is not False:
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, gamma=gamma,
                                **{k: v for k, v in normalize.items() if k not in ("norm_reward",)})
    write_config(out, config, version_info)
    # SB3 logs at step N before a checkpoint at N is taken, and a resumed session's first log is after N;
    # resumed without a checkpoint, it starts again at 0
    purge_step = (start_steps + 1 if checkpoint is not None else 0) if resume else None
    model.set_logger(_logger(out, verbose, purge_step))
    evaluation = SuiteEvalCallback(eval_env, config["eval"]["freq"], config["eval"]["episodes"], out / "eval",
                                   resume_from=start_steps if checkpoint is not None else None)
    checkpointing = RolloutCheckpointCallback(config["checkpoint"]["freq"], out / "checkpoints", save_model,
                                              config["checkpoint"]["keep_replay_buffers"])
    session = {"start_timesteps": int(model.num_timesteps)}
    model.learn(config["n_timesteps"] - model.num_timesteps, callback=CallbackList([evaluation, checkpointing,
                *callbacks]), reset_num_timesteps=checkpoint is None, progress_bar=progress_bar)
    checkpointing.save_now()
    save_model(model, out / Path(MODEL).stem)
    model.logger.close()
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
    _write_text(path, yaml.safe_dump({"sessions": sessions}, sort_keys=False))
