"""python -m train.sweep: training sweeps on Ray Tune, one trial per (seed, configuration).

    python -m train.sweep --algo ppo --action continuous --seeds 0,1,2 --timesteps N --out DIR
                          [--grid hyperparams.learning_rate=3e-4,1e-4 ...] [--set KEY=VALUE ...]
                          [--config FILE] [--n-envs K] [--search grid|optuna] [--samples N]
                          [--scheduler none|asha] [--cpus-per-trial C] [--address auto|HOST:PORT]
    python -m train.sweep --resume --out DIR [--address ...]

Every trial runs ``train.trainer.train`` (the trainer of ``python -m train``) into its own run folder
``DIR/trials/TRIAL_ID`` (config.yaml, checkpoints, TensorBoard, model.zip with its metadata) and reports
each evaluation of the run's ``SuiteEvalCallback`` to Tune (metric ``eval_success_rate``, time attribute
``timesteps``). ``--grid KEY=V1,V2`` takes the keys of ``train.config`` (``--set``'s), each value YAML
(``3e-4`` is read as a number); ``--search grid`` (default) runs every combination for every seed,
``--search optuna`` lets Optuna pick ``--samples`` configurations from the grid's values, each run for
every seed (Tune's ``Repeater``; Optuna sees the mean over seeds). ``--scheduler asha`` stops weak trials
early (ASHA over timesteps, grace period one evaluation). ``--resume`` restores an interrupted sweep
(``Tuner.restore``): finished trials are kept, the others (interrupted or failed) continue from their
run folder's newest checkpoint (``python -m train --resume``). Ctrl-C lets Tune save its state, writes the
tables and (without ASHA, which stops trials itself) exits with status 130. Without ``--address`` a local
Ray is started.

Writes ``DIR/results.csv`` and ``DIR/results.md`` (one row per trial: status, seed, grid values, final and
best evaluation success, wall time, run folder) and ``DIR/sweep.png``, each atomically; Tune's own state
is in ``DIR/tune``. On a cluster ``DIR`` must be a folder every node sees at the same path (as Tune's
storage path must be). Bad input exits with status 2 before any trial starts.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import os
import sys
from pathlib import Path

import numpy as np
import yaml

from train.config import ConfigError, apply_set, check_out, parse_set, resolve, validate

SEARCHES = ("grid", "optuna")
SCHEDULERS = ("none", "asha")
METRIC = "eval_success_rate"
TIME_ATTR = "timesteps"
SWEEP_FILE = "sweep.yaml"
EXPERIMENT = "tune"


# --- the sweep's definition -------------------------------------------------------------------------
def parse_seeds(text: str) -> list[int]:
    """``0,1,2`` → [0, 1, 2]; ConfigError for none, a non-integer, a negative or a repeated seed."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    if not items:
        raise ConfigError(f"--seeds names no seed (got {text!r}); give e.g. --seeds 0,1,2")
    seeds = []
    for item in items:
        try:
            seed = int(item)
        except ValueError:
            raise ConfigError(f"--seeds: {item!r} is not an integer seed") from None
        if seed < 0 or seed in seeds:
            raise ConfigError(f"--seeds: {item!r} is {'negative' if seed < 0 else 'repeated'}")
        seeds.append(seed)
    return seeds


def _split_values(text: str) -> list[str]:
    """Split at the commas outside brackets and braces (``[16],[32,32]`` is two values)."""
    values, depth, current = [], 0, ""
    for char in text:
        depth += char in "[{"
        depth -= char in "]}"
        if char == "," and depth == 0:
            values.append(current)
            current = ""
        else:
            current += char
    return [*values, current]


def grid_value(key: str, text: str):
    """One ``--grid`` value, read as ``--set`` reads it (``train.config.parse_set``)."""
    return parse_set(f"{key}={text}")[1]


def parse_grid(items: list[str]) -> dict[str, list]:
    """``["KEY=V1,V2", ...]`` → {KEY: [V1, V2]}; ConfigError for a malformed, empty or repeated entry."""
    grid: dict[str, list] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise ConfigError(f"--grid takes KEY=V1,V2,... (e.g. hyperparams.learning_rate=3e-4,1e-4), got {item!r}")
        if key in grid:
            raise ConfigError(f"--grid {key} is given twice")
        values = [grid_value(key, value.strip()) for value in _split_values(text)]
        if any(value is None for value in values):
            raise ConfigError(f"--grid {item!r} has an empty value")
        grid[key] = values
    return grid


def configure(base: dict, overrides: dict, seed: int) -> dict:
    """The run configuration of a trial: ``base`` with the grid ``overrides`` (``train.config`` keys) and
    ``seed``, validated (ConfigError naming the key)."""
    config = copy.deepcopy(base)
    for key, value in overrides.items():
        try:
            apply_set(config, f"{key}={json.dumps(value)}")
        except ConfigError as error:
            raise ConfigError(f"--grid {key}: {error}") from None
    config["seed"] = seed
    try:
        validate(config)
    except ConfigError as error:
        raise ConfigError(f"--grid {', '.join(f'{k}={v!r}' for k, v in overrides.items())}: {error}") from None
    return config


def check_sweep(sweep: dict) -> None:
    """Resolve and build every configuration of the grid once (``train.model.check_buildable``), so a bad
    key or value stops the sweep before any trial: ConfigError naming it."""
    from train.model import check_buildable

    base, grid = sweep["base"], sweep["grid"]
    for key in grid:  # one value at a time first: the error names the value, not a combination
        for value in grid[key]:
            configure(base, {key: value}, sweep["seeds"][0])
    for values in itertools.product(*grid.values()):
        overrides = dict(zip(grid, values))
        try:
            check_buildable(configure(base, overrides, sweep["seeds"][0]))
        except ConfigError as error:
            raise ConfigError(f"--grid {overrides}: {error}") from None


# --- a trial ----------------------------------------------------------------------------------------
def report_callback(npz: Path, until: int):
    """An SB3 callback that reports each new evaluation in the run's ``eval/evaluations.npz`` to Tune, those
    at ``until`` timesteps (the run's total) and later only on ``flush()``.

    It reads the file the run's ``SuiteEvalCallback`` (an ``EvalCallback``) writes after every evaluation
    rather than the callback object, which ``train.trainer.train`` builds itself; it runs after that
    callback in the same ``CallbackList`` step, so each evaluation is reported as soon as it is made. The
    final evaluation waits for ``flush()`` after training: Tune may end a trial at any report (ASHA at its
    ``max_t``), and the trainer saves ``model.zip`` after ``learn`` returns."""
    from ray import tune
    from stable_baselines3.common.callbacks import BaseCallback

    class TuneReport(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.npz = Path(npz)
            self._stamp = None
            self._reported = 0

        def _init_callback(self) -> None:  # a resumed run's evaluations before its checkpoint were reported
            self._reported = int(np.sum(_evaluations(self.npz)[0] <= self.model.num_timesteps))

        def _on_step(self) -> bool:
            self._report_new(until)
            return True

        def flush(self) -> None:
            self._stamp = None
            self._report_new(None)

        def _report_new(self, before: int | None) -> None:
            try:
                stat = os.stat(self.npz)
            except FileNotFoundError:
                return
            if (stat.st_mtime_ns, stat.st_size) == self._stamp:
                return
            self._stamp = (stat.st_mtime_ns, stat.st_size)
            timesteps, success, reward = _evaluations(self.npz)
            for i in range(self._reported, len(timesteps)):
                if before is not None and timesteps[i] >= before:
                    break
                tune.report({METRIC: float(success[i]), TIME_ATTR: int(timesteps[i]),
                             "eval_mean_reward": float(reward[i])})
                self._reported = i + 1

    return TuneReport()


def _evaluations(npz: Path):
    """(timesteps, success rate, mean return) of each evaluation in ``npz`` (empty before the first)."""
    if not Path(npz).is_file():
        return np.zeros(0), np.zeros(0), np.zeros(0)
    with np.load(npz) as data:
        return (np.asarray(data["timesteps"]), np.asarray(data["successes"], dtype=float).mean(axis=1),
                np.asarray(data["results"], dtype=float).mean(axis=1))


def trial_seed(config: dict, seeds: list[int]) -> int:
    """A trial's seed: the grid's, or (``--search optuna``) the one of its repeat of a configuration."""
    from ray.tune.search.repeater import TRIAL_INDEX

    return config["seed"] if "seed" in config else seeds[config[TRIAL_INDEX]]


def run_trial(config: dict, sweep: dict) -> None:
    """Tune's trainable: train one (seed, configuration) into ``OUT/trials/TRIAL_ID``, continuing the run
    there if an earlier session left one."""
    from ray import tune

    from train.trainer import NothingToTrain, train

    run = Path(sweep["out"]) / "trials" / tune.get_context().get_trial_id()
    overrides = config.get("grid", {})
    run_config = configure(sweep["base"], overrides, trial_seed(config, sweep["seeds"]))
    callback = report_callback(run / "eval" / "evaluations.npz", run_config["n_timesteps"])
    try:
        train(run_config, run, resume=(run / "config.yaml").is_file(), callbacks=(callback,))
        callback.flush()
    except NothingToTrain:  # finished before the sweep was interrupted: report its last evaluation again
        timesteps, success, reward = _evaluations(run / "eval" / "evaluations.npz")
        if len(timesteps):
            tune.report({METRIC: float(success[-1]), TIME_ATTR: int(timesteps[-1]),
                         "eval_mean_reward": float(reward[-1])})


# --- the sweep --------------------------------------------------------------------------------------
def _tune_setup(sweep: dict):
    """(trainable, param_space, TuneConfig) of ``sweep``."""
    from ray import tune

    grid, seeds = sweep["grid"], sweep["seeds"]
    trainable = tune.with_resources(tune.with_parameters(run_trial, sweep=sweep), {"cpu": sweep["cpus_per_trial"]})
    scheduler = None
    if sweep["scheduler"] == "asha":
        from ray.tune.schedulers import ASHAScheduler

        every = sweep["base"]["eval"]["freq"] or sweep["base"]["n_timesteps"]
        scheduler = ASHAScheduler(time_attr=TIME_ATTR, max_t=sweep["base"]["n_timesteps"],
                                  grace_period=min(every, sweep["base"]["n_timesteps"]))
    if sweep["search"] == "grid":
        space = {"seed": tune.grid_search(seeds), "grid": {key: tune.grid_search(v) for key, v in grid.items()}}
        config = tune.TuneConfig(metric=METRIC, mode="max", scheduler=scheduler, num_samples=1)
    else:
        from ray.tune.search import Repeater
        from ray.tune.search.optuna import OptunaSearch

        space = {"grid": {key: tune.choice(values) for key, values in grid.items()}}
        search = Repeater(OptunaSearch(seed=seeds[0]), repeat=len(seeds))
        config = tune.TuneConfig(metric=METRIC, mode="max", scheduler=scheduler, search_alg=search,
                                 num_samples=sweep["samples"] * len(seeds))
    return trainable, space, config


def run_sweep(sweep: dict, resume: bool = False):
    """Fit (or, with ``resume``, restore and finish) the sweep's Tuner; returns its ResultGrid."""
    from ray import tune

    experiment = Path(sweep["out"]) / EXPERIMENT
    trainable, space, tune_config = _tune_setup(sweep)
    if resume:
        tuner = tune.Tuner.restore(str(experiment), trainable, resume_unfinished=True, resume_errored=True,
                                   param_space=space)
    else:
        run_config = tune.RunConfig(name=EXPERIMENT, storage_path=str(Path(sweep["out"])), verbose=1,
                                    failure_config=tune.FailureConfig(max_failures=0))
        tuner = tune.Tuner(trainable, param_space=space, tune_config=tune_config, run_config=run_config)
    return tuner.fit()


def summarise(sweep: dict, results) -> list[dict]:
    """The table rows of a ResultGrid, by seed then configuration, and the table and plot written."""
    from train.sweep_results import plot, trial_row, write_tables

    rows = []
    for result in results:
        config, metrics = result.config or {}, result.metrics or {}  # None for a trial that never started
        trial = metrics.get("trial_id") or Path(result.path).name
        run = Path(sweep["out"]) / "trials" / trial
        status = "error" if result.error else "done" if (run / "model.zip").is_file() else "stopped"
        grid = {key: config.get("grid", {}).get(key) for key in sweep["grid"]}
        seed = trial_seed(config, sweep["seeds"]) if config else ""
        rows.append(trial_row(trial, status, seed, grid, run,
                              metrics.get("time_total_s")))
    rows.sort(key=lambda row: (json.dumps([row[key] for key in sweep["grid"]]),
                               -1 if row["seed"] == "" else row["seed"]))
    out = Path(sweep["out"])
    write_tables(rows, list(sweep["grid"]), out / "results.csv", out / "results.md")
    plot(rows, list(sweep["grid"]), out / "sweep.png")
    return rows


# --- command line -----------------------------------------------------------------------------------
def parse_args(argv: list[str] | None = None):
    parser = argparse.ArgumentParser(prog="python -m train.sweep", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", help="as python -m train")
    parser.add_argument("--action", help="as python -m train")
    parser.add_argument("--seeds", help="comma-separated seeds, one trial per seed and configuration")
    parser.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                        help="values of a config key to sweep, e.g. hyperparams.learning_rate=3e-4,1e-4")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a config override for every trial, as python -m train --set")
    parser.add_argument("--config", help="YAML file in the layout of train/configs/<algo>.yaml")
    parser.add_argument("--timesteps", type=int, help="total agent steps per trial")
    parser.add_argument("--n-envs", type=int, help="parallel training envs per trial")
    parser.add_argument("--search", default="grid", help=f"one of {', '.join(SEARCHES)} (default grid)")
    parser.add_argument("--samples", type=int, help="--search optuna: configurations to try (each for every seed)")
    parser.add_argument("--scheduler", default="none", help=f"one of {', '.join(SCHEDULERS)} (default none)")
    parser.add_argument("--cpus-per-trial", type=float, default=1.0, help="Ray CPUs each trial holds (default 1)")
    parser.add_argument("--out", type=Path, required=True, help="sweep folder")
    parser.add_argument("--address", help="join the Ray cluster at auto or HOST:PORT (default: a local Ray)")
    parser.add_argument("--resume", action="store_true", help="restore the interrupted sweep in --out")
    args = parser.parse_args(argv)
    try:
        args.sweep = _sweep(args)
    except ConfigError as error:
        parser.error(str(error))  # usage and message on stderr, exit status 2
    return args


def _sweep(args) -> dict:
    out = args.out.absolute()
    check_out(out)
    if args.address is not None and not args.address.strip():
        raise ConfigError("--address is empty; give auto or HOST:PORT")
    if args.resume:
        given = [flag for flag, value in (("--algo", args.algo), ("--action", args.action), ("--seeds", args.seeds),
                 ("--grid", args.grid), ("--set", args.set), ("--config", args.config),
                 ("--timesteps", args.timesteps), ("--n-envs", args.n_envs), ("--samples", args.samples)) if value]
        if given:
            raise ConfigError(f"--resume uses the sweep's {SWEEP_FILE}; {', '.join(given)} not allowed with it")
        path = out / SWEEP_FILE
        if not path.is_file() or not (out / EXPERIMENT).is_dir():
            raise ConfigError(f"--resume: {str(out)!r} holds no sweep ({SWEEP_FILE} and {EXPERIMENT}/ missing)")
        return yaml.safe_load(path.read_text())
    if args.algo is None or args.action is None or args.timesteps is None or args.seeds is None:
        raise ConfigError("--algo, --action, --seeds and --timesteps are required (unless --resume)")
    if (out / SWEEP_FILE).exists() or (out / EXPERIMENT).exists():
        raise ConfigError(f"--out {str(out)!r} already holds a sweep; pass --resume to continue it or choose "
                          "another --out")
    if args.search not in SEARCHES:
        raise ConfigError(f"unknown --search {args.search!r}; valid: {', '.join(SEARCHES)}")
    if args.scheduler not in SCHEDULERS:
        raise ConfigError(f"unknown --scheduler {args.scheduler!r}; valid: {', '.join(SCHEDULERS)}")
    if args.search == "optuna":
        if args.samples is None or args.samples < 1:
            raise ConfigError(f"--search optuna needs --samples >= 1, got {args.samples}")
        if not args.grid:
            raise ConfigError("--search optuna needs at least one --grid KEY=V1,V2 to choose from")
    elif args.samples is not None:
        raise ConfigError("--samples applies to --search optuna only (grid runs every combination)")
    if not args.cpus_per_trial > 0:
        raise ConfigError(f"--cpus-per-trial must be > 0, got {args.cpus_per_trial}")
    seeds = parse_seeds(args.seeds)
    base = resolve(args.algo, args.action, config_file=args.config, timesteps=args.timesteps, n_envs=args.n_envs,
                   seed=seeds[0], sets=args.set)
    sweep = {"out": str(out), "base": base, "seeds": seeds, "grid": parse_grid(args.grid), "search": args.search,
             "samples": args.samples, "scheduler": args.scheduler, "cpus_per_trial": args.cpus_per_trial}
    check_sweep(sweep)
    return sweep


def _connect(address: str | None) -> None:
    try:
        import ray
        from ray import tune  # noqa: F401 - ray[tune]'s dependencies, checked before anything starts
    except ImportError as error:
        raise ConfigError(f"python -m train.sweep needs Ray Tune, which cannot be imported ({error}); install the "
                          "distributed extra: pip install -e \".[distributed]\"") from error
    if not ray.is_initialized():
        from baselines.bench.ray_backend import check_address

        try:
            check_address(address)
            ray.init(address=address, include_dashboard=False if address is None else None,
                     logging_level="WARNING")
        except (ConnectionError, RuntimeError, ValueError) as error:
            raise ConfigError(f"cannot connect to {'--address ' + repr(address) if address else 'a local Ray'}: "
                              f"{error}") from error


def main(argv: list[str] | None = None) -> list[dict]:
    args = parse_args(argv)
    sweep = args.sweep
    try:
        _connect(args.address)
    except ConfigError as error:
        print(f"python -m train.sweep: error: {error}", file=sys.stderr)
        raise SystemExit(2) from error
    out = Path(sweep["out"])
    if not args.resume:
        out.mkdir(parents=True, exist_ok=True)
        text = yaml.safe_dump(sweep, sort_keys=False, default_flow_style=None)
        from baselines.bench.benchmark import _replace_atomically

        _replace_atomically(out / SWEEP_FILE, lambda tmp: tmp.write_text(text))
    results = run_sweep(sweep, resume=args.resume)
    rows = summarise(sweep, results)
    done = sum(row["status"] == "done" for row in rows)
    failed = [row["trial"] for row in rows if row["status"] == "error"]
    # Tune's Ctrl-C handler saves the state and returns; a trial without its model.zip that did not fail was
    # interrupted then, or stopped early by ASHA
    stopped = len(rows) - done - len(failed)
    print(f"{len(rows)} trial(s): {done} trained to the end, {len(failed)} failed, {stopped} stopped"
          f"{' (by ASHA or interrupted)' if sweep['scheduler'] == 'asha' else ' (interrupted)'}; wrote "
          f"{out}/results.csv, results.md, sweep.png", file=sys.stderr)
    if stopped and sweep["scheduler"] == "none":
        print(f"python -m train.sweep: interrupted; python -m train.sweep --resume --out {out} continues the "
              f"{stopped} unfinished trial(s)", file=sys.stderr)
        raise SystemExit(130)
    if failed:
        raise SystemExit(f"python -m train.sweep: {len(failed)} trial(s) failed: {', '.join(failed)} (Tune's "
                         f"error.txt in {out / EXPERIMENT}/<trial> says why); --resume retries them")
    return rows


if __name__ == "__main__":
    from train.sweep import main as _main  # the importable module, which Tune's workers import too

    _main()
