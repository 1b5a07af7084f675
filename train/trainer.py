"""One training run: build (or resume) the model and its envs, learn, save the model zip with its metadata.

Layout of ``out/``: ``config.yaml`` (resolved configuration and versions), ``model.zip`` with
``model.vecnormalize.npz`` (the statistics as plain arrays, which loaders read) and ``model.vecnormalize.pkl``
(the same, pickled, for SB3 and rl-zoo3 tools), ``checkpoints/`` (``model_<N>_steps.zip`` with its
``.vecnormalize.npz`` / ``.pkl`` and, off-policy, ``.replay_buffer.npz``), ``eval/evaluations.npz``,
``tb/run_1`` (TensorBoard; a resumed session continues it after its checkpoint's step), ``summary.yaml``
(timesteps and wall time of each session). Files are written atomically (a temporary name, then renamed).
``--resume`` unpickles nothing unless the session trusts pickles (``--trust-pickle``): a checkpoint with only
``.pkl`` files (before 0.5) is then refused.
"""

from __future__ import annotations

import importlib.metadata
import inspect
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

from baselines.agents.sb3_policy import (
    FORMAT,
    METADATA_KEY,
    UntrustedFileError,
    algo_class,
    check_untrusted,
    load_statistics,
    load_vecnormalize,
    refuse,
    running_stats,
    save_statistics,
    space_fits,
    stored_space,
)
from train.callbacks import (
    RolloutCheckpointCallback,
    SuiteEvalCallback,
    TrainingProgressBar,
    checkpoint_stem,
    checkpoints,
)
from train.config import ConfigError, env_kwargs, read_run_config, training_env_kwargs
from train.envs import build_env, eval_seeds, make_venv
from train.model import _hyperparams, _policy_kwargs, build_model, set_torch_threads, start_from

MODEL = "model.zip"
VECNORMALIZE_SUFFIX = ".vecnormalize.pkl"
STATISTICS_SUFFIX = ".vecnormalize.npz"
REPLAY_BUFFER_SUFFIX = ".replay_buffer.npz"
#: What SB3's ``save_replay_buffer`` writes (read on ``--resume`` only with trust_pickle).
PICKLED_REPLAY_BUFFER_SUFFIX = ".replay_buffer.pkl"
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
    """The ``uav_threat_env`` attribute a saved model carries (see ``baselines.agents.sb3_policy``)."""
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


#: The arrays of an SB3 ``ReplayBuffer`` that ``save_replay_buffer`` keeps (``next_observations`` is None
#: with ``optimize_memory_usage``), and its two counters.
REPLAY_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_replay_buffer(buffer, path: str) -> None:
    """An SB3 ``ReplayBuffer``'s arrays and ``pos`` / ``full`` as an ``.npz`` to exactly ``path``."""
    arrays = {name: getattr(buffer, name) for name in REPLAY_ARRAYS if getattr(buffer, name, None) is not None}
    with open(path, "wb") as f:
        np.savez(f, pos=np.asarray(buffer.pos), full=np.asarray(buffer.full), **arrays)


def load_replay_buffer(buffer, path: Path) -> None:
    """Fill ``buffer`` (the model's own, built from the run's config) from ``save_replay_buffer``'s ``.npz``;
    ValueError when an array is missing or has another shape or type."""
    with np.load(path, allow_pickle=False) as archive:
        saved = {key: archive[key] for key in archive.files}
    for name in REPLAY_ARRAYS:
        own = getattr(buffer, name, None)
        if own is None:
            continue
        if name not in saved or saved[name].shape != own.shape or saved[name].dtype != own.dtype:
            found = (saved[name].shape, saved[name].dtype) if name in saved else "nothing"
            raise ValueError(f"{path.name}: {name} must be {own.shape} {own.dtype}, got {found}")
        setattr(buffer, name, saved[name])
    buffer.pos, buffer.full = int(saved["pos"]), bool(saved["full"])


def save_model(model, stem: Path, replay_buffer: bool = False) -> Path:
    """``stem.zip`` with the metadata (naming ``stem.vecnormalize.npz`` when normalising), the statistics
    (``.npz``, and the ``.pkl`` SB3 tools read), and ``stem.replay_buffer.npz`` when asked and off-policy; each
    written atomically, the zip last."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    normalizer = model.get_vec_normalize_env()
    metadata = dict(getattr(model, METADATA_KEY))
    metadata["vecnormalize"] = stem.name + STATISTICS_SUFFIX if normalizer is not None else None
    if normalizer is not None:  # the .npz, which loaders read, just before the zip
        _atomic(str(stem) + VECNORMALIZE_SUFFIX, normalizer.save)
        _atomic(str(stem) + STATISTICS_SUFFIX, lambda tmp: save_statistics(normalizer, tmp))
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        _atomic(str(stem) + REPLAY_BUFFER_SUFFIX, lambda tmp: save_replay_buffer(model.replay_buffer, tmp))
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
    """``python -m train --resume``'s configuration: the run's saved one (``train.config.read_run_config``), with
    the keys older runs lack and no pickle trust."""
    config = read_run_config(out)
    config.setdefault("init_from", None)  # runs from before 0.4 have no init_from
    config["trust_pickle"] = False  # trust is given per invocation (--trust-pickle), never by a file
    return config


class NothingToTrain(Exception):
    """A resumed run's checkpoint has reached ``n_timesteps`` already; nothing was written."""


#: Pickled ``data`` entries of a checkpoint that SB3's ``_setup_model`` rebuilds, or that only describe
#: the last rollout (``learn`` after ``set_env`` resets the envs): loaded as these values, never decoded.
REBUILT = {"lr_schedule": None, "_last_obs": None, "_last_episode_starts": None, "_last_original_obs": None,
           "ep_info_buffer": None, "ep_success_buffer": None, "rollout_buffer_class": None,
           "replay_buffer_class": None, "rollout_buffer_kwargs": {}, "replay_buffer_kwargs": {},
           "exploration_schedule": None, "_episode_storage": None}


def _checkpoint_objects(cls, config: dict, zip_path: Path, spaces: tuple) -> dict:
    """SB3 ``custom_objects`` for every pickled ``data`` entry of checkpoint ``zip_path``, rebuilt from the
    run's config and its env's ``spaces`` (observation, action): ``cls.load`` then decodes none of them.
    UntrustedFileError for an entry SB3 does not write; ValueError when the spaces do not fit."""
    import json

    from baselines.agents.sb3_policy import pickled_entries

    with zipfile.ZipFile(zip_path) as archive:
        data = json.loads(archive.read("data"))
    check_untrusted(zip_path, data)
    observation_space, action_space = spaces
    stored_obs, stored_action = stored_space(data, "observation_space"), stored_space(data, "action_space")
    if stored_obs.get("shape") != tuple(observation_space.shape) or not space_fits(stored_action, action_space):
        raise ValueError(f"its spaces ({stored_obs.get('shape')}, {stored_action}) are not the run's env's "
                         f"({observation_space.shape}, {action_space})")
    hyper = _hyperparams(config, action_space.shape)
    defaults = {name: p.default for name, p in inspect.signature(cls.__init__).parameters.items()}
    known = {"policy_class": cls.policy_aliases[config["policy"]], "policy_kwargs": _policy_kwargs(config),
             "observation_space": observation_space, "action_space": action_space}
    objects = {}
    for key in pickled_entries(data):
        if key in known:
            objects[key] = known[key]
        elif key in REBUILT:
            objects[key] = REBUILT[key]
        elif key in hyper:
            objects[key] = hyper[key]
        elif key in defaults:
            objects[key] = defaults[key]
        else:
            raise refuse("checkpoint", zip_path, f"its data entry {key!r} is a pickled object the run's config "
                         "does not rebuild")
    return objects


def _load_checkpoint(cls, config: dict, stem: Path, verbose: int, spaces: tuple, trust_pickle: bool = False):
    """(model without env, (obs, return) ``RunningMeanStd`` or None) of checkpoint ``stem``; raises if any
    part the run needs is missing or unreadable (UntrustedFileError if a part would need unpickling and
    ``trust_pickle`` is not given)."""
    zip_path = Path(str(stem) + ".zip")
    with zipfile.ZipFile(zip_path) as archive:
        damaged = archive.testzip()
    if damaged is not None:
        raise ValueError(f"{damaged!r} in the zip fails its CRC check")
    statistics = None
    if config["normalize"] is not False:
        npz, pkl = Path(str(stem) + STATISTICS_SUFFIX), Path(str(stem) + VECNORMALIZE_SUFFIX)
        if npz.is_file():
            arrays = load_statistics(npz)
            statistics = running_stats(arrays, "obs"), running_stats(arrays, "ret")
        elif pkl.is_file() and not trust_pickle:
            raise refuse("checkpoint statistics", pkl, "a pickle, and no .npz of them is next to it")
        else:
            normalizer = load_vecnormalize(pkl, trust_pickle=True)  # FileNotFoundError when missing
            statistics = normalizer.obs_rms, normalizer.ret_rms
        if tuple(np.shape(statistics[0].mean)) != tuple(spaces[0].shape):
            raise ValueError(f"its statistics are for observations of shape {np.shape(statistics[0].mean)}, the "
                             f"run's env gives {spaces[0].shape}")
    objects = None if trust_pickle else _checkpoint_objects(cls, config, zip_path, spaces)
    model = cls.load(zip_path, device="cpu", verbose=verbose, custom_objects=objects)
    if getattr(model, "replay_buffer", None) is not None:
        buffer, pickled = Path(str(stem) + REPLAY_BUFFER_SUFFIX), Path(str(stem) + PICKLED_REPLAY_BUFFER_SUFFIX)
        if buffer.is_file():
            load_replay_buffer(model.replay_buffer, buffer)
        elif pickled.is_file() and not trust_pickle:
            raise refuse("replay buffer", pickled, "a pickle, and no .npz of it is next to it")
        elif pickled.is_file():
            model.load_replay_buffer(pickled)
        else:
            raise FileNotFoundError(f"no replay buffer {buffer.name} (kept for the newest "
                                    f"{config['checkpoint']['keep_replay_buffers']} checkpoint(s) only)")
    return model, statistics


def _env_spaces(config: dict) -> tuple:
    """(observation space, action space) of the run's training env, from one env built and closed."""
    env = build_env(config["action"], env_kwargs(config), config["wrapper"])
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def resume_point(cls, config: dict, out: Path, verbose: int = 0):
    """(timesteps, zip, model, statistics or None) of the newest checkpoint in ``out/checkpoints`` that
    loads completely, saying on stderr which newer ones were skipped and why; (0, None, None, None) without
    checkpoints. ConfigError when none loads, or when one would need unpickling and the session does not
    trust pickles (``config["trust_pickle"]``): nothing is skipped for that, the user decides."""
    found = checkpoints(out / "checkpoints")
    if not found:
        print(f"--resume: no checkpoint in {out / 'checkpoints'}; starting from scratch", file=sys.stderr)
        return 0, None, None, None
    spaces = _env_spaces(config)
    reasons = []
    for steps, path in reversed(found):
        try:
            model, statistics = _load_checkpoint(cls, config, checkpoint_stem(path.parent, steps), verbose, spaces,
                                                 bool(config.get("trust_pickle")))
        except UntrustedFileError as error:
            raise ConfigError(f"--resume: {error}") from None
        except Exception as error:  # any damage: truncated, empty, flipped bytes, a missing part, a wrong object
            reason = f"{type(error).__name__}: {error}"
            reasons.append(f"{path.name}: {reason}")
            print(f"--resume: skipping checkpoint {path} ({reason})", file=sys.stderr)
            continue
        if reasons:
            print(f"--resume: resuming from {path}, the newest intact checkpoint", file=sys.stderr)
        return steps, path, model, statistics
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
    start_steps, checkpoint, model, statistics = resume_point(cls, config, out, verbose) if resume else \
        (0, None, None, None)
    version_info = versions()

    kwargs = env_kwargs(config)
    venv = make_venv(config["action"], training_env_kwargs(config), config["wrapper"], config["n_envs"],
                     stream_seed(config["seed"], start_steps), config["vec_env"])
    wrapper_settings = venv.get_attr("settings", indices=0)[0] if config["action"] != "continuous" else None
    normalize = config["normalize"]
    gamma = config["hyperparams"].get("gamma", 0.99)
    if normalize is not False:
        venv = VecNormalize(venv, gamma=gamma, **normalize)
        if statistics is not None:
            venv.obs_rms, venv.ret_rms = statistics

    if model is not None:
        model.set_env(venv)
        model.set_random_seed(stream_seed(config["seed"], start_steps))
    else:
        model = build_model(config, venv, seed=config["seed"], verbose=verbose)
        if config["init_from"] is not None:
            start_from(model, config["algo"], config["init_from"], bool(config.get("trust_pickle")))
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
    planned = planned_timesteps(model, config)
    if planned != config["n_timesteps"]:
        step = planned_step(model)
        print(f"{config['algo']} collects {step:,} timesteps at a time ({_step_text(model)}): "
              f"n_timesteps {config['n_timesteps']:,} is reached at {planned:,}", file=sys.stderr)
    bar = [TrainingProgressBar(planned)] if progress_bar else []
    model.learn(config["n_timesteps"] - model.num_timesteps, callback=CallbackList([evaluation, checkpointing,
                *bar, *callbacks]), reset_num_timesteps=checkpoint is None)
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


def planned_step(model) -> int:
    """Timesteps ``model.learn`` collects between two checks of its total: a rollout (on-policy), or
    ``train_freq`` steps of every env (off-policy)."""
    n_envs = model.get_env().num_envs if model.get_env() is not None else model.n_envs
    if hasattr(model, "n_steps"):
        return model.n_steps * n_envs
    train_freq = getattr(model, "train_freq", None)
    steps = getattr(train_freq, "frequency", 1) if str(getattr(train_freq, "unit", "step")).endswith("step") else 1
    return int(steps) * n_envs


def _step_text(model) -> str:
    n_envs = model.get_env().num_envs
    if hasattr(model, "n_steps"):
        return f"whole rollouts of n_steps x n_envs = {model.n_steps} x {n_envs}"
    return f"train_freq steps of each of the {n_envs} envs"


def planned_timesteps(model, config: dict) -> int:
    """The timestep count a run ends at: ``n_timesteps`` rounded up to whole ``planned_step`` from the
    model's count."""
    step = planned_step(model)
    remaining = config["n_timesteps"] - model.num_timesteps
    return int(model.num_timesteps + -(-remaining // step) * step)


def closing_line(out: Path, label: str, timesteps: int) -> str:
    """The line ``python -m train`` and ``python -m train.fast`` print when a run ends, from the last session of
    ``out/summary.yaml`` (with its ``train_steps_per_s`` when the session has one)."""
    last = yaml.safe_load((out / "summary.yaml").read_text())["sessions"][-1]
    rate = last["eval_success_rate"]
    speed = (f", {last['train_steps_per_s']} steps/s after the first update" if last.get("train_steps_per_s")
             is not None else "")
    return (f"{label}: {timesteps} timesteps ({last['end_timesteps'] - last['start_timesteps']} this session) in "
            f"{last['wall_time_s']:.1f} s{speed}; eval success {'n/a' if rate is None else f'{rate:.2f}'}, "
            f"mean reward {last['eval_mean_reward']:.1f}; wrote {out}/model.zip")


def _append_summary(out: Path, session: dict) -> None:
    path = out / "summary.yaml"
    sessions = (yaml.safe_load(path.read_text()) or {}).get("sessions", []) if path.is_file() else []
    sessions.append(session)
    _write_text(path, yaml.safe_dump({"sessions": sessions}, sort_keys=False))
