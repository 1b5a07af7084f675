"""python -m train.fast: PPO jitted end to end with the functional JAX core of UAVSuddenThreat-v0.

    python -m train.fast --out runs/NAME [--config train/configs/ppo.yaml] [--set section.key=value ...]
                         [--timesteps N] [--n-envs K] [--seed S] [--bank-size B] [--bank-cache DIR] [--verbose 0|1]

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
``successes``, as SB3's EvalCallback), ``progress.csv`` (one row per update) and ``summary.yaml``. Settings
that do not apply here: ``vec_env`` and ``torch_threads`` (the core is the vectorisation, XLA picks its
threads), ``init_from`` and ``--resume`` (not implemented: refused). Bad input exits with status 2 before
anything starts.

Why not rejax (0.1.3): its PPO takes a gymnax env, but it always clips the value loss, steps actor and critic
with two optimisers whose gradients are clipped elementwise (``optax.clip``, not by global norm), halves the
value loss, fixes the initial log-std at 0, has no learning-rate schedule and treats truncation as termination;
SB3's PPO, which the project's configs were tuned with, does none of these, so the loop is written here with
``jax`` + ``optax`` (``train.fast_ppo``).
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from train.config import ConfigError, check_out, resolve

#: PPO hyperparameters ``train.fast_ppo`` implements (the rest of SB3's are refused by name).
HYPERPARAMS = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "learning_rate", "clip_range",
               "clip_range_vf", "normalize_advantage", "ent_coef", "vf_coef", "max_grad_norm", "target_kl")
POLICY_KWARGS = ("net_arch", "activation_fn", "log_std_init", "ortho_init")
DEFAULT_BANK_SIZE = 4096
#: JAX's persistent compilation cache (compiling the core takes a minute or more on a busy CPU).
JAX_CACHE_ENV = "UAV_THREAT_JAX_CACHE"


def _schedule(value):
    return ("lin", float(value[4:])) if isinstance(value, str) and value.startswith("lin_") else value


def fast_settings(config: dict):
    """``train.fast_ppo.PPOSettings`` of a resolved config; ConfigError naming what ``train.fast`` does not do."""
    from train.fast_ppo import PPOSettings

    if config["algo"] != "ppo" or config["action"] != "continuous":
        raise ConfigError(f"train.fast trains ppo / continuous only, got {config['algo']} / {config['action']}")
    if config["policy"] != "MlpPolicy":
        raise ConfigError(f"train.fast builds MlpPolicy only, got policy={config['policy']!r}")
    if config["init_from"] is not None:
        raise ConfigError("train.fast cannot start from init_from (not implemented); set init_from=null")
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
        from train.trainer import _atomic

        self.timesteps.append(int(timesteps))
        self.results.append(np.asarray(returns, np.float64))
        self.lengths.append(np.asarray(lengths, np.int64))
        self.successes.append(np.asarray(successes, bool))
        self.path.parent.mkdir(parents=True, exist_ok=True)

        def write(tmp):
            with open(tmp, "wb") as f:
                np.savez(f, timesteps=np.array(self.timesteps), results=np.array(self.results),
                         ep_lengths=np.array(self.lengths), successes=np.array(self.successes))
        _atomic(self.path, write)

    @property
    def last_success_rate(self) -> float | None:
        return float(np.mean(self.successes[-1])) if self.successes else None

    @property
    def last_mean_reward(self) -> float:
        return float(np.mean(self.results[-1])) if self.results else float("nan")


def train_fast(config: dict, out: str | Path, env=None, *, export: bool = True, verbose: int = 0,
               bank_size: int = DEFAULT_BANK_SIZE, bank_cache=None, log=sys.stderr) -> dict:
    """Train per ``config`` (``train.config.resolve``, checked by ``fast_settings``) into ``out``; returns the
    final ``{"params", "obs_rms", "ret_rms", "settings", "timesteps", "evaluations"}``. ``env`` is a
    ``train.fast_env.BatchedEnv`` (default: the core of the config's suites); ``export`` writes the SB3 zips
    (the UAV env only)."""
    import jax

    from train import fast_ppo
    from train.trainer import _append_summary, versions, write_config

    started = time.perf_counter()
    out = Path(out)
    settings = fast_settings(config)
    if env is None:
        env = core_env(config, bank_size, bank_cache, verbose=bool(verbose))
    n_eval = config["eval"]["episodes"]
    if env.eval_episodes is not None and env.eval_episodes < n_eval:
        raise ConfigError(f"eval.episodes {n_eval} exceeds the env's {env.eval_episodes} evaluation episodes")
    version_info = {**versions(), "jax": jax.__version__}
    write_config(out, {**config, "trainer": "train.fast", "bank_size": bank_size if env.name.startswith("UAV")
                       else None, "fast_env": env.name}, version_info)

    rollout = jax.jit(fast_ppo.make_rollout(settings, env), donate_argnums=0)
    update = jax.jit(fast_ppo.make_update(settings, env), donate_argnums=0)
    evaluate = jax.jit(fast_ppo.make_evaluate(settings, env, n_eval))
    state = fast_ppo.init_state(jax.random.PRNGKey(config["seed"]), settings, env)
    evaluations = EvalLog(out / "eval" / "evaluations.npz")
    every_eval, every_ckpt = config["eval"]["freq"], config["checkpoint"]["freq"]

    def run_eval(at: int, params, obs_rms):
        returns, lengths, successes = jax.device_get(evaluate(params, obs_rms, env.eval_params))
        evaluations.add(at, returns, lengths, successes)
        print(f"train.fast: {at} / {settings.total_timesteps} timesteps, eval success {np.mean(successes):.2f}, "
              f"mean reward {np.mean(returns):.1f}", file=log)
        return at

    def save(stem: Path, steps: int) -> None:
        if export:
            from train.fast_export import export_model

            export_model(config, jax.device_get(state.params), jax.device_get(state.obs_rms),
                         jax.device_get(state.ret_rms), settings, stem, steps, version_info)

    progress_path = out / "progress.csv"
    fields = ["timesteps", "time_s", "steps_per_s", "ep_rew_mean", "ep_len_mean", "success_rate", "episodes",
              "loss", "policy_gradient_loss", "value_loss", "entropy_loss", "approx_kl", "clip_fraction",
              "explained_variance", "learning_rate", "clip_range", "std"]
    timesteps, last_eval, last_ckpt, train_time, compile_time = 0, 0, 0, 0.0, 0.0
    with open(progress_path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        for i in range(settings.n_updates):
            if every_ckpt > 0 and timesteps // every_ckpt > last_ckpt // every_ckpt:
                save(out / "checkpoints" / f"model_{timesteps}_steps", timesteps)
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
            if i == 0:
                compile_time = elapsed
            else:
                train_time += elapsed
            timesteps = end
            n_episodes = int(episodes["episodes"])
            row = {k: float(v) for k, v in metrics.items()}
            row.update(timesteps=timesteps, time_s=round(time.perf_counter() - started, 2), episodes=n_episodes,
                       steps_per_s=round(settings.rollout_size / elapsed) if i else "",  # the first compiles
                       ep_rew_mean=float(episodes["return_sum"]) / n_episodes if n_episodes else "",
                       ep_len_mean=float(episodes["length_sum"]) / n_episodes if n_episodes else "",
                       success_rate=float(episodes["success_sum"]) / n_episodes if n_episodes else "")
            writer.writerow(row)
            handle.flush()
            if verbose:
                print(f"train.fast: {timesteps} timesteps, {row['steps_per_s']} steps/s, ep_rew_mean "
                      f"{row['ep_rew_mean']}, loss {row['loss']:.4f}", file=log)
    if timesteps != last_eval or not evaluations.timesteps:
        run_eval(timesteps, state.params, state.obs_rms)
    save(out / "checkpoints" / f"model_{timesteps}_steps", timesteps)  # as the trainer's final save_now()
    save(out / "model", timesteps)
    wall = time.perf_counter() - started
    measured = settings.rollout_size * (settings.n_updates - 1)
    _append_summary(out, {"start_timesteps": 0, "end_timesteps": int(timesteps), "wall_time_s": round(wall, 1),
                          "first_update_with_compile_s": round(compile_time, 1),
                          "train_steps_per_s": round(measured / train_time) if train_time > 0 else None,
                          "resumed_from": None, "eval_success_rate": evaluations.last_success_rate,
                          "eval_mean_reward": evaluations.last_mean_reward, "command": " ".join(sys.argv)})
    return {"params": jax.device_get(state.params), "obs_rms": jax.device_get(state.obs_rms),
            "ret_rms": jax.device_get(state.ret_rms), "settings": settings, "timesteps": timesteps,
            "evaluations": evaluations}


def parse_args(argv: list[str] | None = None):
    parser = argparse.ArgumentParser(prog="python -m train.fast", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="run folder, e.g. runs/NAME")
    parser.add_argument("--config", help="YAML file in the layout of train/configs/ppo.yaml (its continuous section)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. n_envs=1024 or hyperparams.n_steps=32")
    parser.add_argument("--timesteps", type=int, help="total env steps")
    parser.add_argument("--n-envs", type=int, help="copies of the core stepped together")
    parser.add_argument("--seed", type=int, default=0, help="seed of the model and of the training maps (default 0)")
    parser.add_argument("--bank-size", type=int, default=DEFAULT_BANK_SIZE,
                        help=f"distinct training maps (default {DEFAULT_BANK_SIZE}; built once, cached)")
    parser.add_argument("--bank-cache", type=Path, help="bank cache folder (default $UAV_THREAT_BANK_CACHE or "
                        "~/.cache/uav_threat_env/banks)")
    parser.add_argument("--verbose", type=int, default=0, choices=(0, 1), help="a line per update (1)")
    args = parser.parse_args(argv)
    try:
        check_out(args.out)
        used = [name for name in ("config.yaml", "model.zip", "checkpoints") if (args.out / name).exists()]
        if used:
            raise ConfigError(f"--out {str(args.out)!r} already holds a run ({', '.join(used)}); choose another --out "
                              "(train.fast does not resume)")
        check_bank_size(args.bank_size)
        args.config_dict = resolve("ppo", "continuous", config_file=args.config, timesteps=args.timesteps,
                                   n_envs=args.n_envs, seed=args.seed, sets=args.set)
        fast_settings(args.config_dict)
        check_core_options(args.config_dict)
        from train.model import check_buildable

        with warnings.catch_warnings():  # SB3's batch_size advice is for its rollout buffer, unused here
            warnings.simplefilter("ignore", UserWarning)
            check_buildable(args.config_dict)  # the export builds this SB3 model at the end
    except ConfigError as error:
        parser.error(str(error))
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    enable_compilation_cache()
    try:
        result = train_fast(args.config_dict, args.out, verbose=args.verbose, bank_size=args.bank_size,
                            bank_cache=args.bank_cache)
    except ConfigError as error:
        print(f"python -m train.fast: error: {error}", file=sys.stderr)
        sys.exit(2)
    from train.trainer import closing_line

    print(closing_line(args.out, "ppo / continuous (train.fast)", result["timesteps"]), file=sys.stderr)


if __name__ == "__main__":
    main()
