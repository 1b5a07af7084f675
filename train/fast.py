"""python -m train.fast: PPO jitted end to end with the functional JAX core of UAVSuddenThreat-v0.

    python -m train.fast --out runs/NAME [--config train/configs/ppo.yaml] [--set section.key=value ...]
                         [--timesteps N] [--n-envs K] [--seed S] [--bank-size B] [--bank-cache DIR] [--verbose 0|1]
    python -m train.fast --out runs/NAME --resume [the same options, or none]

The configuration is ``python -m train --algo ppo --action continuous``'s (the ``continuous`` section of the
YAML file, the same keys, ``--set`` overrides and checks, ``train.config``), trained on ``n_envs`` copies of
``uav_threat_env.functional``'s core instead of a VecEnv, with SB3 PPO's semantics (``train.fast_ppo``).
Training episodes are ``--bank-size`` distinct maps drawn from TRAIN_SEEDS by a stream the seed starts (for a
suite mix, each seed's suite as ``train.envs.SuiteMix`` picks it), built once by the reference env and cached
on disk; evaluation flies the deterministic policy on the core over the fixed evaluation suite (the first
``eval.episodes`` seeds of EVAL_SEEDS, the episodes ``python -m train`` evaluates on) every ``eval.freq``
timesteps and at the end.

The run folder has ``python -m train``'s layout: ``config.yaml``, ``model.zip`` (an SB3 PPO zip: ``sb3:`` spec
of ``uav-threat-bench`` and ``python -m baselines.bench.record``) with ``model.vecnormalize.pkl`` and the same
statistics as plain arrays in ``model.vecnormalize.npz``, ``checkpoints/model_<N>_steps.zip`` every
``checkpoint.freq`` timesteps, ``eval/evaluations.npz`` (``timesteps``, ``results``, ``ep_lengths``,
``successes``, as SB3's EvalCallback), ``progress.csv`` (one row per update) and ``summary.yaml`` (a row per
session). Beside each checkpoint zip, ``model_<N>_steps.state.npz`` holds the whole training state (parameters,
Adam moments, normaliser statistics, every copy's env state and last observation, RNG key, counters, the
evaluation history and the run's config as JSON; the newest two are kept), written atomically and read with
``allow_pickle=False``.

``--resume`` continues from the newest state that loads (damaged ones are skipped, saying why) to the run's
``n_timesteps``, with the run's ``config.yaml``: options given with it must equal the run's (status 2 naming
each difference), and a folder without a state is refused. A resumed run computes what the uninterrupted run
would have (same seeds and RNG stream; ``tests/test_fast_resume.py``), drops the interrupted session's rows and
evaluations after its checkpoint, and appends a session to ``summary.yaml``; a complete run is left as it is
(status 0). ``init_from`` (``--set init_from=ZIP``) starts from an SB3 PPO model zip of the same network
(``train.fast``'s ``model.zip`` or a checkpoint, ``python -m train.imitate``'s, ``python -m train``'s): its policy
weights but not ``log_std``, and its observation statistics, as ``python -m train``'s ``init_from``
(``train.fast_export.import_model``; pickles are refused unless ``trust_pickle=true``). Settings that do not
apply here: ``vec_env`` and ``torch_threads`` (the core is the vectorisation, XLA picks its threads). Bad input
exits with status 2 before anything starts.

Why not rejax (0.1.3): its PPO takes a gymnax env, but it always clips the value loss, steps actor and critic
with two optimisers whose gradients are clipped elementwise (``optax.clip``, not by global norm), halves the
value loss, fixes the initial log-std at 0, has no learning-rate schedule and treats truncation as termination;
SB3's PPO, which the project's configs were tuned with, does none of these, so the loop is written here with
``jax`` + ``optax`` (``train.fast_ppo``).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from train.config import ConfigError, check_out, numbered_files, read_run_config, resolve

#: PPO hyperparameters ``train.fast_ppo`` implements (the rest of SB3's are refused by name).
HYPERPARAMS = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "learning_rate", "clip_range",
               "clip_range_vf", "normalize_advantage", "ent_coef", "vf_coef", "max_grad_norm", "target_kl")
POLICY_KWARGS = ("net_arch", "activation_fn", "log_std_init", "ortho_init")
DEFAULT_BANK_SIZE = 4096
#: JAX's persistent compilation cache (compiling the core takes a minute or more on a busy CPU).
JAX_CACHE_ENV = "UAV_THREAT_JAX_CACHE"
#: A checkpoint's training state beside its zip: ``checkpoints/model_<N>_steps.state.npz``.
STATE_SUFFIX = ".state.npz"
STATE_NAME = re.compile(r"^model_(\d+)_steps\.state\.npz$")
STATE_FORMAT = 1
#: Training states kept (the newest; one older in case the newest is damaged). The zips are all kept.
KEEP_STATES = 2
#: The ``progress.csv`` columns.
PROGRESS_FIELDS = ["timesteps", "time_s", "steps_per_s", "ep_rew_mean", "ep_len_mean", "success_rate", "episodes",
                   "loss", "policy_gradient_loss", "value_loss", "entropy_loss", "approx_kl", "clip_fraction",
                   "explained_variance", "learning_rate", "clip_range", "std"]


def _schedule(value):
    return ("lin", float(value[4:])) if isinstance(value, str) and value.startswith("lin_") else value


def fast_settings(config: dict):
    """``train.fast_ppo.PPOSettings`` of a resolved config; ConfigError naming what ``train.fast`` does not do."""
    from train.fast_ppo import PPOSettings

    if config["algo"] != "ppo" or config["action"] != "continuous":
        raise ConfigError(f"train.fast trains ppo / continuous only, got {config['algo']} / {config['action']}")
    if config["policy"] != "MlpPolicy":
        raise ConfigError(f"train.fast builds MlpPolicy only, got policy={config['policy']!r}")
    hyper = config["hyperparams"]
    bad = sorted(set(hyper) - set(HYPERPARAMS))
    if bad:
        raise ConfigError(f"train.fast does not implement hyperparams {bad}; it takes: {', '.join(HYPERPARAMS)}")
    kwargs = config["policy_kwargs"]
    bad = sorted(set(kwargs) - set(POLICY_KWARGS))
    if bad:
        raise ConfigError(f"train.fast does not implement policy_kwargs {bad}; it takes: {', '.join(POLICY_KWARGS)}")
    arch = kwargs.get("net_arch", {"pi": [64, 64], "vf": [64, 64]})
    if isinstance(arch, list):
        arch = {"pi": arch, "vf": arch}
    if not (isinstance(arch, dict) and set(arch) == {"pi", "vf"} and all(
            isinstance(v, list) and all(isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in v)
            for v in arch.values())):
        raise ConfigError(f"policy_kwargs.net_arch must be a list of layer widths >= 1 or {{pi: [...], vf: [...]}}, "
                          f"got {kwargs.get('net_arch')!r}")
    if not isinstance(kwargs.get("ortho_init", True), bool):
        raise ConfigError(f"policy_kwargs.ortho_init must be true or false, got {kwargs.get('ortho_init')!r}")
    normalize = config["normalize"] or {}
    defaults = PPOSettings()
    settings = PPOSettings(
        n_envs=config["n_envs"], total_timesteps=config["n_timesteps"],
        **{k: _schedule(v) for k, v in hyper.items()},
        pi_arch=tuple(arch["pi"]), vf_arch=tuple(arch["vf"]), activation=kwargs.get("activation_fn", "tanh"),
        log_std_init=float(kwargs.get("log_std_init", 0.0)), ortho_init=bool(kwargs.get("ortho_init", True)),
        norm_obs=bool(normalize.get("norm_obs", True)) if config["normalize"] else False,
        norm_reward=bool(normalize.get("norm_reward", True)) if config["normalize"] else False,
        clip_obs=float(normalize.get("clip_obs", defaults.clip_obs)),
        clip_reward=float(normalize.get("clip_reward", defaults.clip_reward)),
        epsilon=float(normalize.get("epsilon", defaults.epsilon)))
    return settings


def check_bank_size(bank_size) -> None:
    if isinstance(bank_size, bool) or not isinstance(bank_size, int) or not 1 <= bank_size <= len(_train_seeds()):
        raise ConfigError(f"--bank-size must be an integer in [1, {len(_train_seeds())}], got {bank_size!r}")


def _train_seeds():
    from baselines.bench.suites import TRAIN_SEEDS

    return TRAIN_SEEDS


def bank_seeds(seed: int, bank_size: int) -> list[int]:
    """``bank_size`` distinct training seeds from TRAIN_SEEDS, drawn by ``np.random.default_rng(seed)``."""
    seeds = _train_seeds()
    picked = np.random.default_rng(seed).choice(len(seeds), size=bank_size, replace=False)
    return [int(seeds[i]) for i in picked]


def core_env(config: dict, bank_size: int, cache_dir=None, verbose: bool = False):
    """The ``train.fast_env.BatchedEnv`` of a config: its training suites' bank and its evaluation suite's."""
    from train.config import env_kwargs, training_env_kwargs
    from train.envs import eval_seeds
    from train.fast_env import from_core, suite_episodes

    train = suite_episodes(training_env_kwargs(config), bank_seeds(config["seed"], bank_size))
    evaluate = suite_episodes(env_kwargs(config), eval_seeds(config["eval"]["episodes"]))
    try:
        return from_core(train, evaluate, cache_dir=cache_dir, verbose=verbose)
    except ValueError as error:  # options the core refuses (lidar, time triggers), suites it cannot mix
        raise ConfigError(f"the functional core cannot run this env: {error}") from error


def check_core_options(config: dict) -> None:
    """ConfigError when the core cannot run the config's training or evaluation env (options it refuses,
    suites whose step constants differ), found from the configs alone (no bank is built)."""
    from train.config import env_kwargs, training_env_kwargs
    from train.fast_env import suite_episodes
    from uav_threat_env.functional.bank import check_compatible
    from uav_threat_env.functional.core import UNSUPPORTED

    mix = training_env_kwargs(config)
    configs = [c for c, _ in suite_episodes(mix, [0])] if isinstance(mix, dict) else \
        [suite_episodes(kwargs, [0])[0][0] for kwargs in mix]
    configs.append(suite_episodes(env_kwargs(config), [0])[0][0])
    for cfg in configs:
        refused = [f"{name}={getattr(cfg, name)!r}" for name in UNSUPPORTED if getattr(cfg, name)]
        if refused:
            raise ConfigError(f"the functional core does not compute {', '.join(refused)}; train it with "
                              "python -m train, or set them off")
    try:
        check_compatible(configs)
    except ValueError as error:
        raise ConfigError(f"the functional core cannot mix these suites: {error}") from error


def observation_size(config: dict) -> int:
    """The length of the observation of the config's env (the core's is the reference env's)."""
    from train.config import env_kwargs
    from train.envs import build_env

    env = build_env("continuous", env_kwargs(config), {})
    try:
        return int(np.prod(env.observation_space.shape))
    finally:
        env.close()


def enable_compilation_cache() -> None:
    """JAX's persistent compilation cache in ``$UAV_THREAT_JAX_CACHE`` (default ``~/.cache/uav_threat_env/jax``)."""
    import jax

    path = os.environ.get(JAX_CACHE_ENV) or str(Path.home() / ".cache" / "uav_threat_env" / "jax")
    jax.config.update("jax_compilation_cache_dir", path)


def _crossings(start: int, last: int, n_steps: int, n_envs: int, every: int) -> list[int]:
    """The timesteps of a rollout from ``start`` at which SB3's ``SuiteEvalCallback`` (called after every step
    of ``n_envs`` copies, last evaluation at ``last``) evaluates: where ``num_timesteps // every`` grows."""
    found = []
    for j in range(1, n_steps + 1):
        now = start + j * n_envs
        if every > 0 and now // every > last // every:
            found.append(now)
            last = now
    return found


class EvalLog:
    """``evaluations.npz`` as SB3's EvalCallback writes it (atomically, after every evaluation)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.timesteps, self.results, self.lengths, self.successes = [], [], [], []

    def add(self, timesteps: int, returns, lengths, successes) -> None:
        self.timesteps.append(int(timesteps))
        self.results.append(np.asarray(returns, np.float64))
        self.lengths.append(np.asarray(lengths, np.int64))
        self.successes.append(np.asarray(successes, bool))
        self.write()

    def write(self) -> None:
        from train.trainer import _atomic

        self.path.parent.mkdir(parents=True, exist_ok=True)
        _atomic(self.path, lambda tmp: _savez(tmp, self.arrays()))

    def arrays(self) -> dict:
        """``evaluations.npz``'s arrays (a checkpoint keeps them too)."""
        return {"timesteps": np.array(self.timesteps, np.int64), "results": np.array(self.results, np.float64),
                "ep_lengths": np.array(self.lengths, np.int64), "successes": np.array(self.successes, bool)}

    def restore(self, arrays: dict) -> None:
        """The history of ``arrays`` (``arrays()``'s) in place of this one's."""
        self.timesteps = [int(t) for t in arrays["timesteps"]]
        self.results = [np.asarray(r, np.float64) for r in arrays["results"]]
        self.lengths = [np.asarray(n, np.int64) for n in arrays["ep_lengths"]]
        self.successes = [np.asarray(x, bool) for x in arrays["successes"]]

    @property
    def last_success_rate(self) -> float | None:
        return float(np.mean(self.successes[-1])) if self.successes else None

    @property
    def last_mean_reward(self) -> float:
        return float(np.mean(self.results[-1])) if self.results else float("nan")


def _savez(path, arrays: dict) -> None:
    with open(path, "wb") as f:  # a file object: np.savez would append .npz to a name
        np.savez(f, **arrays)


def run_record(config: dict, bank_size, env_name: str) -> dict:
    """What ``config.yaml`` holds of a run besides ``versions`` and ``env_kwargs``, as plain JSON values."""
    record = {**config, "trainer": "train.fast", "bank_size": bank_size if env_name.startswith("UAV") else None,
              "fast_env": env_name}
    return json.loads(json.dumps(record))


def read_record(out: Path) -> dict:
    """``out/config.yaml``'s run record (``train.config.read_run_config``); ConfigError when ``out`` holds no
    ``train.fast`` run."""
    record = read_run_config(out)
    if record.get("trainer") != "train.fast":
        raise ConfigError(f"--resume: {str(Path(out) / 'config.yaml')!r} is not a train.fast run's config "
                          "(python -m train --resume continues python -m train's runs)")
    return json.loads(json.dumps(record))


def differences(given, saved, prefix: str = "") -> list[str]:
    """``key: given X, saved Y`` for every (dotted) key whose values differ."""
    if isinstance(given, dict) and isinstance(saved, dict):
        found = []
        for key in sorted(set(given) | set(saved), key=str):
            name = f"{prefix}{key}"
            if key not in given or key not in saved:
                found.append(f"{name}: given {given.get(key, '(absent)')!r}, saved {saved.get(key, '(absent)')!r}")
            else:
                found.extend(differences(given[key], saved[key], name + "."))
        return found
    return [] if given == saved else [f"{prefix.rstrip('.')}: given {given!r}, saved {saved!r}"]


def check_same_run(record: dict, saved: dict, where: str, skip: tuple = ()) -> None:
    """ConfigError naming each setting in which ``record`` differs from the run's ``saved`` one."""
    found = differences({k: v for k, v in record.items() if k not in skip},
                        {k: v for k, v in saved.items() if k not in skip})
    if found:
        raise ConfigError(f"--resume: the config differs from the run's ({where}) in {'; '.join(found)}; "
                          "resume with the run's own settings (or none: --out and --resume alone), or train "
                          "afresh into another --out")


def check_resumable(out: Path, config: dict, bank_size) -> dict:
    """The run record of ``out/config.yaml`` when ``config`` and ``bank_size`` are its run's and ``out`` has a
    checkpoint state; ConfigError otherwise (read from the files alone: nothing is built)."""
    saved = read_record(out)
    check_same_run(run_record(config, bank_size, saved.get("fast_env", "")), saved, f"{out}/config.yaml",
                   skip=("fast_env",))
    if not states(Path(out) / "checkpoints"):
        raise ConfigError(f"--resume: nothing to resume: no checkpoint state (model_<N>_steps{STATE_SUFFIX}) in "
                          f"{Path(out) / 'checkpoints'}; train afresh (delete {out} or choose another --out)")
    return saved


def states(directory: Path) -> list[tuple[int, Path]]:
    """(timesteps, path) of the checkpoint training states in ``directory``, oldest first."""
    return numbered_files(directory, STATE_NAME)


def write_state(stem: Path, state, progress: dict, record: dict, evaluations: EvalLog) -> Path:
    """``stem.state.npz`` (atomically; never pickled): every array of the ``TrainState`` (``state.<path>``), the
    loop's counters and the run record as JSON (``meta``), the evaluation history (``eval.<name>``). Then only
    the newest ``KEEP_STATES`` states are kept."""
    from train import fast_ppo
    from train.trainer import _atomic

    arrays = {f"state{name}": value for name, value in fast_ppo.state_arrays(state).items()}
    arrays["meta"] = np.array(json.dumps({"format": STATE_FORMAT, **progress, "config": record}))
    arrays.update({f"eval.{name}": value for name, value in evaluations.arrays().items()})
    Path(stem).parent.mkdir(parents=True, exist_ok=True)
    path = _atomic(str(stem) + STATE_SUFFIX, lambda tmp: _savez(tmp, arrays))
    for _, old in states(path.parent)[:-KEEP_STATES]:
        old.unlink(missing_ok=True)
    return path


def read_state(path: Path, template, record: dict):
    """(``TrainState``, meta, evaluation arrays) of a ``write_state`` file, loaded with ``allow_pickle=False``;
    ValueError when it is damaged or not this run's (another config, other shapes)."""
    from train import fast_ppo

    with np.load(path, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    meta = json.loads(str(arrays.pop("meta")))
    if meta.get("format") != STATE_FORMAT:
        raise ValueError(f"format {meta.get('format')!r}, this train.fast reads {STATE_FORMAT}")
    found = differences(record, meta["config"])
    if found:
        raise ValueError(f"saved by another config: {'; '.join(found)}")
    evaluation = {name[len("eval."):]: arrays.pop(name) for name in list(arrays) if name.startswith("eval.")}
    state = fast_ppo.restore_state({name[len("state"):]: value for name, value in arrays.items()}, template)
    if int(state.timesteps) != meta["timesteps"]:
        raise ValueError(f"its state is at {int(state.timesteps)} timesteps, its name says {meta['timesteps']}")
    return state, meta, evaluation


def complete_state(out: Path, n_updates: int) -> Path | None:
    """The newest checkpoint state of ``out`` when it is after the last of ``n_updates`` and ``out/model.zip``
    exists (its ``meta`` alone is read); None otherwise."""
    from train.trainer import MODEL

    found = states(Path(out) / "checkpoints")
    if not found or not (Path(out) / MODEL).is_file():
        return None
    try:
        with np.load(found[-1][1], allow_pickle=False) as archive:
            meta = json.loads(str(archive["meta"]))
    except Exception:  # damaged: resume_point says so and takes an older one
        return None
    return found[-1][1] if isinstance(meta, dict) and meta.get("update", -1) >= n_updates else None


def resume_point(out: Path, template, record: dict):
    """(path, ``TrainState``, meta, evaluation arrays) of the newest checkpoint state of ``out`` that loads,
    saying on stderr which newer ones were skipped and why; ConfigError when there is none, or none loads."""
    reasons = []
    for _, path in reversed(states(out / "checkpoints")):
        try:
            state, meta, evaluation = read_state(path, template, record)
        except Exception as error:  # any damage: truncated, flipped bytes, a missing array, another run's
            reasons.append(f"{path.name}: {type(error).__name__}: {error}")
            print(f"--resume: skipping checkpoint {path} ({reasons[-1]})", file=sys.stderr)
            continue
        return path, state, meta, evaluation
    raise ConfigError(f"--resume: no checkpoint state in {out / 'checkpoints'} can be resumed "
                      f"({'; '.join(reasons)}); nothing was changed; train afresh into another --out")


def _keep_progress(path: Path, up_to: int) -> None:
    """``progress.csv`` without the rows after ``up_to`` timesteps (an interrupted session's)."""
    from train.trainer import _atomic

    rows = []
    if path.is_file():
        with open(path, newline="") as f:
            rows = [row for row in csv.DictReader(f) if row.get("timesteps", "").isdigit()
                    and int(row["timesteps"]) <= up_to]

    def write(tmp):
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=PROGRESS_FIELDS, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
    _atomic(path, write)


def jitted(settings, env, n_eval: int) -> tuple:
    """The jitted ``(rollout, update, evaluate)`` of ``train.fast_ppo`` for ``settings`` on ``env`` with ``n_eval``
    evaluation episodes (compiled at their first call; ``train_fast(programs=...)`` reuses them)."""
    import jax

    from train import fast_ppo

    return (jax.jit(fast_ppo.make_rollout(settings, env), donate_argnums=0),
            jax.jit(fast_ppo.make_update(settings, env), donate_argnums=0),
            jax.jit(fast_ppo.make_evaluate(settings, env, n_eval)))


def train_fast(config: dict, out: str | Path, env=None, *, resume: bool = False, export: bool = True,
               verbose: int = 0, bank_size: int = DEFAULT_BANK_SIZE, bank_cache=None, log=sys.stderr,
               on_update=None, programs: tuple | None = None) -> dict:
    """Train per ``config`` (``train.config.resolve``, checked by ``fast_settings``) into ``out``; returns the
    final ``{"params", "obs_rms", "ret_rms", "settings", "timesteps", "evaluations"}``. ``env`` is a
    ``train.fast_env.BatchedEnv`` (default: the core of the config's suites); ``export`` writes the SB3 zips
    (the UAV env only). With ``resume``, continue from the newest checkpoint state of ``out`` (the same config:
    ConfigError naming what differs, or when there is nothing to resume; ``train.trainer.NothingToTrain`` when
    the run is complete); without, ``config["init_from"]`` (a model zip) gives the initial weights and
    observation statistics. ``on_update(timesteps, progress_row)`` is called after each update; ``programs`` are
    ``jitted(settings, env, eval.episodes)`` of the same settings and env, shared by several runs."""
    import jax

    from train import fast_ppo
    from train.trainer import MODEL, NothingToTrain, _append_summary, versions, write_config

    started = time.perf_counter()
    out = Path(out)
    settings = fast_settings(config)
    saved = check_resumable(out, config, bank_size) if resume else None
    finished = complete_state(out, settings.n_updates) if resume else None
    if finished is not None:  # found before the env is built (building a large bank takes minutes)
        raise NothingToTrain(f"--resume: nothing is left to train: checkpoint {finished} is at the run's end, "
                             f"n_timesteps is {config['n_timesteps']}")
    if env is None:
        env = core_env(config, bank_size, bank_cache, verbose=bool(verbose))
    record = run_record(config, bank_size, env.name)
    if saved is not None:
        check_same_run(record, saved, f"{out}/config.yaml")
    n_eval = config["eval"]["episodes"]
    if env.eval_episodes is not None and env.eval_episodes < n_eval:
        raise ConfigError(f"eval.episodes {n_eval} exceeds the env's {env.eval_episodes} evaluation episodes")
    evaluations = EvalLog(out / "eval" / "evaluations.npz")
    timesteps, last_eval, last_ckpt, first_update, time_offset, resumed_from = 0, 0, 0, 0, 0.0, None
    if resume:
        resumed_from, state, meta, history = resume_point(out, fast_ppo.state_template(settings, env), record)
        timesteps, last_eval, last_ckpt = meta["timesteps"], meta["last_eval"], meta["timesteps"]
        first_update, time_offset = meta["update"], meta["time_s"]
        evaluations.restore(history)
        if first_update >= settings.n_updates and (out / MODEL).is_file():
            raise NothingToTrain(f"--resume: nothing is left to train: checkpoint {resumed_from} is at {timesteps} "
                                 f"timesteps, n_timesteps is {config['n_timesteps']}")
        print(f"--resume: continuing from {resumed_from} ({timesteps} timesteps)", file=log)
    else:
        start_params, start_rms = None, None
        if config["init_from"] is not None:
            from train.fast_export import import_model

            template = fast_ppo.state_template(settings, env).params
            start_params, start_rms = import_model(config, settings, template, env.observation_size)
        state = fast_ppo.init_state(jax.random.PRNGKey(config["seed"]), settings, env, start_params, start_rms)
    version_info = {**versions(), "jax": jax.__version__}
    write_config(out, record, version_info)
    if resume:  # the interrupted session's evaluations and progress rows after the checkpoint are dropped
        evaluations.write()
        _keep_progress(out / "progress.csv", timesteps)

    rollout, update, evaluate = programs or jitted(settings, env, n_eval)
    every_eval, every_ckpt = config["eval"]["freq"], config["checkpoint"]["freq"]

    def run_eval(at: int, params, obs_rms):
        returns, lengths, successes = jax.device_get(evaluate(params, obs_rms, env.eval_params))
        evaluations.add(at, returns, lengths, successes)
        print(f"train.fast: {at} / {settings.total_timesteps} timesteps, eval success {np.mean(successes):.2f}, "
              f"mean reward {np.mean(returns):.1f}", file=log)
        return at

    def save(stem: Path, steps: int, update_index: int) -> None:
        if export:
            from train.fast_export import export_model

            export_model(config, jax.device_get(state.params), jax.device_get(state.obs_rms),
                         jax.device_get(state.ret_rms), settings, stem, steps, version_info)
        if stem.parent.name == "checkpoints":  # the state last: a state on disk has its zip beside it
            progress = {"timesteps": int(steps), "update": int(update_index), "last_eval": int(last_eval),
                        "time_s": round(time_offset + time.perf_counter() - started, 2)}
            write_state(stem, state, progress, record, evaluations)

    train_time, compile_time = 0.0, 0.0
    progress_path = out / "progress.csv"
    with open(progress_path, "a" if resume else "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=PROGRESS_FIELDS, extrasaction="ignore")
        if not resume:
            writer.writeheader()
        for i in range(first_update, settings.n_updates):
            if every_ckpt > 0 and timesteps // every_ckpt > last_ckpt // every_ckpt:
                save(out / "checkpoints" / f"model_{timesteps}_steps", timesteps, i)
                last_ckpt = timesteps
            tick = time.perf_counter()
            state, batch, last_value, episodes = rollout(state, env.params)
            end = timesteps + settings.rollout_size
            crossings = _crossings(timesteps, last_eval, settings.n_steps, settings.n_envs, every_eval)
            if crossings:  # SB3 evaluates inside the rollout, with the parameters the rollout acts with
                jax.block_until_ready(batch)
                pause = time.perf_counter()
                for at in crossings:
                    last_eval = run_eval(at, state.params, state.obs_rms)
                tick += time.perf_counter() - pause
            state, metrics = update(state, batch, last_value)
            metrics, episodes = jax.device_get((metrics, episodes))
            elapsed = time.perf_counter() - tick
            if i == first_update:  # a session's first update compiles
                compile_time = elapsed
            else:
                train_time += elapsed
            timesteps = end
            n_episodes = int(episodes["episodes"])
            row = {k: float(v) for k, v in metrics.items()}
            row.update(timesteps=timesteps, time_s=round(time_offset + time.perf_counter() - started, 2),
                       episodes=n_episodes, steps_per_s=round(settings.rollout_size / elapsed)
                       if i != first_update else "",
                       ep_rew_mean=float(episodes["return_sum"]) / n_episodes if n_episodes else "",
                       ep_len_mean=float(episodes["length_sum"]) / n_episodes if n_episodes else "",
                       success_rate=float(episodes["success_sum"]) / n_episodes if n_episodes else "")
            writer.writerow(row)
            handle.flush()
            if verbose:
                print(f"train.fast: {timesteps} timesteps, {row['steps_per_s']} steps/s, ep_rew_mean "
                      f"{row['ep_rew_mean']}, loss {row['loss']:.4f}", file=log)
            if on_update is not None:
                on_update(timesteps, row)
    if timesteps != last_eval or not evaluations.timesteps:
        last_eval = run_eval(timesteps, state.params, state.obs_rms)
    save(out / "checkpoints" / f"model_{timesteps}_steps", timesteps, settings.n_updates)  # the final save_now()
    save(out / "model", timesteps, settings.n_updates)
    wall = time.perf_counter() - started
    n_session = settings.n_updates - first_update
    measured = settings.rollout_size * (n_session - 1)
    _append_summary(out, {"start_timesteps": int(meta["timesteps"]) if resume else 0,
                          "end_timesteps": int(timesteps), "wall_time_s": round(wall, 1),
                          "first_update_with_compile_s": round(compile_time, 1) if n_session else None,
                          "train_steps_per_s": round(measured / train_time) if train_time > 0 else None,
                          "resumed_from": None if resumed_from is None else str(resumed_from),
                          "eval_success_rate": evaluations.last_success_rate,
                          "eval_mean_reward": evaluations.last_mean_reward, "command": " ".join(sys.argv)})
    return {"params": jax.device_get(state.params), "obs_rms": jax.device_get(state.obs_rms),
            "ret_rms": jax.device_get(state.ret_rms), "settings": settings, "timesteps": timesteps,
            "evaluations": evaluations}


#: The options that make a run's config (with ``--resume``: given, they must equal the run's).
CONFIG_OPTIONS = ("config", "set", "timesteps", "n_envs", "seed", "bank_size")


def parse_args(argv: list[str] | None = None):
    parser = argparse.ArgumentParser(prog="python -m train.fast", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="run folder, e.g. runs/NAME")
    parser.add_argument("--resume", action="store_true", help="continue --out from its newest checkpoint, with its "
                        "config.yaml (options given must equal it)")
    parser.add_argument("--config", help="YAML file in the layout of train/configs/ppo.yaml (its continuous section)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. n_envs=1024, hyperparams.n_steps=32 or "
                        "init_from=models/NAME.zip")
    parser.add_argument("--timesteps", type=int, help="total env steps")
    parser.add_argument("--n-envs", type=int, help="copies of the core stepped together")
    parser.add_argument("--seed", type=int, help="seed of the model and of the training maps (default 0)")
    parser.add_argument("--bank-size", type=int, help=f"distinct training maps (default {DEFAULT_BANK_SIZE}; built "
                        "once, cached)")
    parser.add_argument("--bank-cache", type=Path, help="bank cache folder (default $UAV_THREAT_BANK_CACHE or "
                        "~/.cache/uav_threat_env/banks)")
    parser.add_argument("--verbose", type=int, default=0, choices=(0, 1), help="a line per update (1)")
    args = parser.parse_args(argv)
    try:
        check_out(args.out)
        given = [name for name in CONFIG_OPTIONS if getattr(args, name) not in (None, [])]
        if args.resume and not given:  # the run's own settings
            saved = read_record(args.out)
            args.bank_size = saved["bank_size"]
            config = {k: v for k, v in saved.items() if k not in ("trainer", "bank_size", "fast_env")}
            from train.config import validate

            validate({**config, "init_from": None})  # the checkpoint holds the weights
        else:
            if not args.resume:
                used = [name for name in ("config.yaml", "model.zip", "checkpoints") if (args.out / name).exists()]
                if used:
                    raise ConfigError(f"--out {str(args.out)!r} already holds a run ({', '.join(used)}); pass "
                                      "--resume to continue it or choose another --out")
            args.bank_size = DEFAULT_BANK_SIZE if args.bank_size is None else args.bank_size
            check_bank_size(args.bank_size)
            config = resolve("ppo", "continuous", config_file=args.config, timesteps=args.timesteps,
                             n_envs=args.n_envs, seed=0 if args.seed is None else args.seed, sets=args.set)
        if args.resume:
            check_resumable(args.out, config, args.bank_size)
        args.config_dict = config
        fast_settings(config)
        check_core_options(config)
        from train.model import check_buildable

        if config["init_from"] is not None and not args.resume:
            from train.fast_export import check_init_from

            check_init_from(config, observation_size(config))

        with warnings.catch_warnings():  # SB3's batch_size advice is for its rollout buffer, unused here
            warnings.simplefilter("ignore", UserWarning)
            # the export builds this SB3 model at the end; init_from is read here (not on resume: the
            # checkpoint holds the weights)
            check_buildable({**config, "init_from": None} if args.resume else config)
    except ConfigError as error:
        parser.error(str(error))
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    enable_compilation_cache()
    from train.trainer import NothingToTrain, closing_line

    try:
        result = train_fast(args.config_dict, args.out, resume=args.resume, verbose=args.verbose,
                            bank_size=args.bank_size, bank_cache=args.bank_cache)
    except ConfigError as error:
        print(f"python -m train.fast: error: {error}", file=sys.stderr)
        sys.exit(2)
    except NothingToTrain as done:
        print(done, file=sys.stderr)
        return
    print(closing_line(args.out, "ppo / continuous (train.fast)", result["timesteps"]), file=sys.stderr)


if __name__ == "__main__":
    main()
