"""End-to-end PPO throughput: ``train.fast`` (PPO jitted with the functional core) against SB3 PPO on the sync
env (4 DummyVecEnv envs, ``train/configs/ppo.yaml``'s continuous section), measured in the same run.

    python bench/bench_fast_ppo.py [--repeats 3] [--updates 3] [--sb3-timesteps 4096]
                                   ['--cell NAME:KEY=VALUE;KEY=VALUE' ...] [--bank-size 1024]

A fast cell is the config's continuous section with the cell's ``--set`` items, compiled once; it is timed over
``--updates`` whole updates (rollout of ``n_envs x n_steps`` env steps and the PPO epochs on it) after an untimed
one; the SB3 cell trains a fresh model for ``--sb3-timesteps`` (whole 2048-step rollouts). Each of ``--repeats``
rounds times SB3 then every fast cell, interleaved so that the machine's changing load hits all of them. Env
steps/s are medians of the repeats, and the speed-up is the ratio of medians. Default cells: the
project's network and epochs on 1,024 copies (``ppo-config``), a throughput setting (``throughput``: 2
epochs of 8,192-sample minibatches), the same with 64x64 networks (``small-net``), and the settings
``models/fast_ppo_10m.zip`` was trained with (``fast-ppo-10m``: 64x64, 2 epochs of 4,096-sample minibatches;
``models/README.md``). The machine is shared: read the ratio, not the absolute figures.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

DEFAULT_CELLS = (
    "ppo-config:n_envs=1024;hyperparams.n_steps=16;hyperparams.batch_size=4096",
    "throughput:n_envs=2048;hyperparams.n_steps=16;hyperparams.batch_size=8192;hyperparams.n_epochs=2",
    "small-net:n_envs=2048;hyperparams.n_steps=16;hyperparams.batch_size=8192;hyperparams.n_epochs=2;"
    "policy_kwargs.net_arch=[64, 64]",
    "fast-ppo-10m:n_envs=2048;hyperparams.n_steps=16;hyperparams.batch_size=4096;hyperparams.n_epochs=2;"
    "policy_kwargs.net_arch=[64, 64]",
)


def parse_cell(text: str) -> tuple[str, list[str]]:
    name, sep, items = text.partition(":")
    if not sep or not name:
        raise SystemExit(f"--cell takes NAME:KEY=VALUE;KEY=VALUE, got {text!r}")
    return name, [item for item in items.split(";") if item]


class FastCell:
    """``train.fast``'s update loop on the core for one cell's settings, compiled once (``build``)."""

    def __init__(self, sets: list[str], bank_size: int, bank_cache) -> None:
        import jax

        from train import fast, fast_ppo
        from train.config import resolve

        config = resolve("ppo", "continuous", sets=sets)
        self.settings = settings = fast.fast_settings(config)
        self.env = fast.core_env(config, bank_size, bank_cache)
        self.rollout = jax.jit(fast_ppo.make_rollout(settings, self.env), donate_argnums=0)
        self.update = jax.jit(fast_ppo.make_update(settings, self.env), donate_argnums=0)
        self.init = lambda key: fast_ppo.init_state(jax.random.PRNGKey(key), settings, self.env)
        self.shape = {"n_envs": settings.n_envs, "n_steps": settings.n_steps, "batch_size": settings.batch_size,
                      "n_epochs": settings.n_epochs, "net": f"{settings.pi_arch}/{settings.vf_arch}"}

    def rate(self, updates: int, repeat: int) -> float:
        """Env steps/s over ``updates`` updates after an untimed first one (which compiles on the first call)."""
        import jax

        state = self.init(repeat)
        state, batch, last_value, _ = self.rollout(state, self.env.params)
        state, metrics = self.update(state, batch, last_value)
        jax.block_until_ready(metrics)
        start = time.perf_counter()
        for _ in range(updates):
            state, batch, last_value, _ = self.rollout(state, self.env.params)
            state, metrics = self.update(state, batch, last_value)
        jax.block_until_ready(metrics)
        return updates * self.settings.rollout_size / (time.perf_counter() - start)


def sb3_rate(timesteps: int, seed: int) -> float:
    """Env steps/s of SB3 PPO (the config's continuous section, 4 DummyVecEnv envs) for one fresh model."""
    from functools import partial

    from bench_train import timed_env, timed_learn  # bench/ is on the path when run as a script
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    from train.config import env_kwargs, resolve

    config = resolve("ppo", "continuous", n_envs=4, seed=seed)
    venv = make_vec_env(partial(timed_env, env_kwargs(config)), n_envs=4, seed=seed, vec_env_cls=DummyVecEnv)
    rate, _ = timed_learn(config, venv, timesteps, seed)
    venv.close()
    return rate


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--updates", type=int, default=3, help="timed updates per repeat of a fast cell")
    parser.add_argument("--sb3-timesteps", type=int, default=4096)
    parser.add_argument("--cell", action="append", help="NAME:KEY=VALUE;... (repeatable; default: four cells)")
    parser.add_argument("--bank-size", type=int, default=1024, help="distinct training maps of the core")
    parser.add_argument("--bank-cache", help="bank cache folder")
    args = parser.parse_args(argv)
    from train.fast import enable_compilation_cache

    enable_compilation_cache()
    cells = [(name, FastCell(sets, args.bank_size, args.bank_cache)) for name, sets in
             (parse_cell(text) for text in (args.cell or DEFAULT_CELLS))]
    for _, cell in cells:  # compile before anything is timed
        cell.rate(0, 0)
    sb3, fast_rates = [], {name: [] for name, _ in cells}
    for repeat in range(args.repeats):  # interleaved, so that a change of the machine's load hits every cell
        sb3.append(sb3_rate(args.sb3_timesteps, repeat))
        for name, cell in cells:
            fast_rates[name].append(cell.rate(args.updates, repeat))
        print(f"  repeat {repeat}: sb3 {sb3[-1]:.0f}, " + ", ".join(f"{n} {r[-1]:.0f}" for n, r in fast_rates.items())
              + " env steps/s", flush=True)
    reference = statistics.median(sb3)
    rows = [(name, cell.shape, statistics.median(fast_rates[name]), min(fast_rates[name]), max(fast_rates[name]))
            for name, cell in cells]
    threads = os.environ.get("XLA_FLAGS", "") or "default"
    print(f"\nEnd-to-end PPO, env steps/s, median of {args.repeats} (XLA_FLAGS: {threads})")
    print("| trainer | n_envs x n_steps | batch_size x n_epochs | net (pi/vf) | env steps/s | min–max | vs SB3 |")
    print("|---|---|---|---|---|---|---|")
    print(f"| SB3 PPO, 4 DummyVecEnv (sync env) | 4 x 512 | 256 x 10 | (128, 128)/(128, 128) | {reference:.0f} | "
          f"{min(sb3):.0f}–{max(sb3):.0f} | 1.0x |")
    for name, shape, median, lo, hi in rows:
        print(f"| train.fast {name} | {shape['n_envs']} x {shape['n_steps']} | {shape['batch_size']} x "
              f"{shape['n_epochs']} | {shape['net']} | {median:.0f} | {lo:.0f}–{hi:.0f} | {median / reference:.1f}x |")


if __name__ == "__main__":
    main()
