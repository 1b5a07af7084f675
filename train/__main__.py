"""python -m train: train a Stable-Baselines3 agent on UAVSuddenThreat-v0.

    python -m train --algo {ppo,sac,td3,a2c,dqn} --action {continuous,candidate} --out runs/NAME
                    [--timesteps N] [--n-envs K] [--vec {dummy,subproc,batched}] [--seed S]
                    [--config train/configs/FILE.yaml]
                    [--set section.key=value ...] [--no-progress-bar] [--verbose 0|1]
    python -m train --resume --out runs/NAME [--timesteps N] [--trust-pickle]

``continuous`` trains on the raw Box action (ppo, a2c, sac, td3); ``candidate`` on
``baselines.agents.wrappers.CandidateActionWrapper`` (Discrete: ppo, a2c, dqn). Hyperparameters come from
``train/configs/<algo>.yaml`` (section per action type; see ``train.config``). The final model is
``runs/NAME/model.zip`` (+ ``model.vecnormalize.pkl``), ready for ``uav-threat-bench --policies sb3:...``.
``--vec batched`` steps the K envs in one batched call (``continuous`` only; ``train.batched_vec_env``).
``--resume`` continues a run from its newest intact checkpoint with its saved ``config.yaml``
(``--timesteps`` may raise the total); a run already at its total is left as it is (status 0). Bad input
exits with status 2 before anything starts. Nothing is unpickled (``init_from``'s files, checkpoints)
unless ``--trust-pickle`` is given for this invocation (``--resume`` ignores a ``trust_pickle`` in
``config.yaml``). PPO and A2C train whole rollouts of ``n_steps`` x ``n_envs`` steps, so a run may train a few
more timesteps than asked; the trainer says so when it starts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from baselines.agents.sb3_policy import TRUST_FLAG
from train.config import SUPPORTED, VEC_ENVS, ConfigError, check_out, resolve, validate

ACTION_CHOICES = ("continuous", "candidate", "residual")


def parse_args(argv: list[str] | None = None):
    from train.config import DEFAULTS

    parser = argparse.ArgumentParser(prog="python -m train", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", help="one of " + ", ".join(SUPPORTED) + " (required unless --resume)")
    parser.add_argument("--action", help="one of " + ", ".join(ACTION_CHOICES) + " (required unless --resume)")
    parser.add_argument("--timesteps", type=int, help="total agent steps (decisions for candidate); default: the "
                        f"config's n_timesteps ({DEFAULTS['n_timesteps']} unless the config file sets it)")
    parser.add_argument("--n-envs", type=int, help="parallel training envs; default: the config's n_envs "
                        f"({DEFAULTS['n_envs']} unless the config file sets it)")
    parser.add_argument("--vec", help="vectorisation: one of " + ", ".join(VEC_ENVS) + "; default: the config's "
                        f"vec_env ({DEFAULTS['vec_env']} unless the config file sets it)")
    parser.add_argument("--seed", type=int, help="seed of the model and of the training episode stream (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="run folder, e.g. runs/NAME (required)")
    parser.add_argument("--resume", action="store_true", help="continue --out from its newest checkpoint")
    parser.add_argument("--config", help="YAML file in the layout of train/configs/<algo>.yaml; default: "
                        "train/configs/<algo>.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. hyperparams.gamma=0.98 or env.num_dynamic_threats=2 "
                        "(repeatable; default: none)")
    parser.add_argument(TRUST_FLAG, dest="trust_pickle", action="store_true",
                        help="let init_from and --resume unpickle their files (only files from a source you "
                        "trust; default: refuse them)")
    parser.add_argument("--no-progress-bar", action="store_true", help="no SB3 progress bar (e.g. in a log file)")
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1; default 0)")
    args = parser.parse_args(argv)
    try:
        args.config_dict = _config(args)
        from train.model import check_buildable

        check_buildable(args.config_dict)
    except ConfigError as error:
        parser.error(str(error))  # usage and message on stderr, exit status 2
    return args


def _config(args) -> dict:
    out = args.out
    check_out(out)
    if args.resume:
        from train.trainer import read_config

        config = read_config(out)
        given = {"--algo": (args.algo, config["algo"]), "--action": (args.action, config["action"]),
                 "--n-envs": (args.n_envs, config["n_envs"]), "--seed": (args.seed, config["seed"]),
                 "--vec": (args.vec, config["vec_env"])}
        for flag, (value, saved) in given.items():
            if value is not None and value != saved:
                raise ConfigError(f"--resume: {flag} {value} differs from the run's {saved} ({out}/config.yaml)")
        if args.config or args.set:
            raise ConfigError("--resume uses the run's config.yaml; --config and --set are not allowed with it")
        if args.timesteps is not None:
            config["n_timesteps"] = args.timesteps
        config["trust_pickle"] = args.trust_pickle  # trust is the invocation's, never config.yaml's
        validate(config)
        return config
    if args.algo is None or args.action is None:
        raise ConfigError("--algo and --action are required (unless --resume)")
    used = [name for name in ("config.yaml", "model.zip", "checkpoints") if (out / name).exists()]
    if used:
        raise ConfigError(f"--out {str(out)!r} already holds a run ({', '.join(used)}); pass --resume to continue "
                          "it or choose another --out")
    sets = [*args.set, "trust_pickle=true"] if args.trust_pickle else args.set
    return resolve(args.algo, args.action, config_file=args.config, timesteps=args.timesteps, n_envs=args.n_envs,
                   seed=0 if args.seed is None else args.seed, sets=sets, vec_env=args.vec)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    from train.trainer import NothingToTrain, train

    config = args.config_dict
    try:
        model = train(config, args.out, resume=args.resume, progress_bar=not args.no_progress_bar,
                      verbose=args.verbose)
    except ConfigError as error:
        print(f"python -m train: error: {error}", file=sys.stderr)  # as argparse's errors: status 2
        sys.exit(2)
    except NothingToTrain as done:
        print(done, file=sys.stderr)
        return
    from train.trainer import closing_line

    print(closing_line(args.out, f"{config['algo']} / {config['action']}", model.num_timesteps), file=sys.stderr)


if __name__ == "__main__":
    main()
