"""End-to-end PPO throughput: ``train.fast`` (PPO jitted with the functional core) against SB3 PPO on the sync
env (4 DummyVecEnv envs, ``train/configs/ppo.yaml``'s continuous section), measured in the same run.

    python bench/bench_fast_ppo.py [--repeats 3] [--updates 3] [--sb3-timesteps 4096]
                                   ['--cell NAME:KEY=VALUE;KEY=VALUE' ...] [--bank-size 1024]

A fast cell is the config's continuous section with the cell's ``--set`` items; it is timed over ``--updates``
whole updates (rollout of ``n_envs x n_steps`` env steps and the PPO epochs on it) after a first, compiling one,
``--repeats`` times; the SB3 cell trains a fresh model for ``--sb3-timesteps`` (whole 2048-step rollouts) per
repeat. Env steps/s are medians of the repeats, and the speed-up is the ratio of medians. Default cells: the
project's network and epochs on 1,024 copies (``ppo-config``), a throughput setting (``throughput``: 2
epochs of 8,192-sample minibatches) and the same with 64x64 networks (``small-net``). The machine is shared:
read the ratio, not the absolute figures.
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
)


def parse_cell(text: str) -> tuple[str, list[str]]:
    name, sep, items = text.partition(":")
    if not sep or not name:
        raise SystemExit(f"--cell takes NAME:KEY=VALUE;KEY=VALUE, got {text!r}")
    return name, [item for item in items.split(";") if item]


def fast_cell(sets: list[str], updates: int, repeats: int, bank_size: int, bank_cache) -> tuple[list[float], dict]:
    """(env steps/s of each repeat, the cell's settings) of ``train.fast``'s update loop on the core."""
    import jax

    from train import fast, fast_ppo
    from train.config import resolve

    config = resolve("ppo", "continuous", sets=sets)
    settings = fast.fast_settings(config)
    env = fast.core_env(config, bank_size, bank_cache)
    rollout = jax.jit(fast_ppo.make_rollout(settings, env), donate_argnums=0)
    update = jax.jit(fast_ppo.make_update(settings, env), donate_argnums=0)
    rates = []
    for repeat in range(repeats):
        state = fast_ppo.init_state(jax.random.PRNGKey(repeat), settings, env)
        state, batch, last_value, _ = rollout(state, env.params)  # compiles on the first repeat
        state, metrics = update(state, batch, last_value)
        jax.block_until_ready(metrics)
        start = time.perf_counter()
        for _ in range(updates):
            state, batch, last_value, _ = rollout(state, env.params)
            state, metrics = update(state, batch, last_value)
        jax.block_until_ready(metrics)
        rates.append(updates * settings.rollout_size / (time.perf_counter() - start))
    return rates, {"n_envs": settings.n_envs, "n_steps": settings.n_steps, "batch_size": settings.batch_size,
                   "n_epochs": settings.n_epochs, "net": f"{settings.pi_arch}/{settings.vf_arch}"}


def sb3_cell(timesteps: int, repeats: int) -> list[float]:
    """Env steps/s of SB3 PPO (the config's continuous section, 4 DummyVecEnv envs) of each repeat."""
    from functools import partial

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    from bench.bench_train import timed_env, timed_learn
    from train.config import env_kwargs, resolve

    rates = []
    for seed in range(repeats):
        config = resolve("ppo", "continuous", n_envs=4, seed=seed)
        venv = make_vec_env(partial(timed_env, env_kwargs(config)), n_envs=4, seed=seed, vec_env_cls=DummyVecEnv)
        rate, _ = timed_learn(config, venv, timesteps, seed)
        venv.close()
        rates.append(rate)
    return rates


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--updates", type=int, default=3, help="timed updates per repeat of a fast cell")
    parser.add_argument("--sb3-timesteps", type=int, default=4096)
    parser.add_argument("--cell", action="append", help="NAME:KEY=VALUE;... (repeatable; default: three cells)")
    parser.add_argument("--bank-size", type=int, default=1024, help="distinct training maps of the core")
    parser.add_argument("--bank-cache", help="bank cache folder")
    args = parser.parse_args(argv)
    from train.fast import enable_compilation_cache

    enable_compilation_cache()
    cells = [parse_cell(text) for text in (args.cell or DEFAULT_CELLS)]
    sb3 = sb3_cell(args.sb3_timesteps, args.repeats)
    reference = statistics.median(sb3)
    print(f"  sb3 dummy x4: {reference:8.0f} env steps/s (median of {args.repeats})", flush=True)
    rows = []
    for name, sets in cells:
        rates, shape = fast_cell(sets, args.updates, args.repeats, args.bank_size, args.bank_cache)
        rows.append((name, shape, statistics.median(rates), min(rates), max(rates)))
        print(f"  {name}: {rows[-1][2]:8.0f} env steps/s, {rows[-1][2] / reference:.1f}x SB3", flush=True)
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
