"""The functional JAX core (``uav_threat_env.functional``) against gymnasium's sync vector env of
``UAVSuddenThreat-v0`` and against CartPole-v1, measured in the same run, interleaved repeats, medians (the
machine is shared: read the ratios).

    XLA_FLAGS=--xla_force_host_platform_device_count=1 OMP_NUM_THREADS=1 \\
        python bench/bench_functional.py [--envs 1,32,1024,16384] [--steps 200] [--repeats 3]
                                         [--bank 1024] [--dtype float32] [--sync-envs 32] [--against REV]

Core: ``--steps`` batch steps of ``Core.step_batch`` inside one ``jax.jit(jax.lax.scan)`` (the bank an argument),
random actions drawn inside the scan, every observation read (summed), autoreset on termination and at 400 steps
(resets included, as a gather of a bank row), default config, a bank of ``--bank`` maps (training seeds, cached
on disk; its build time is reported when it is built).
Sync: ``gym.make_vec(ENV_ID, num_envs=--sync-envs, vectorization_mode="sync")`` with pre-drawn random actions.
CartPole: ``gym.make("CartPole-v1")`` stepped with pre-drawn random actions, reset on episode end. Memory per
copy: the bytes of one copy's ``State`` plus its observation (the bank is shared by all copies). Ratios are
medians of per-repeat ratios. Pinned to one core (``--cpu``) by default.
``--against REV``: also the ``uav_threat_env/functional/core.py`` of that git revision of this repository, on the
same bank, timed in the same repeats (a before/after figure for a change to the core).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import time
import types
from functools import partial
from pathlib import Path

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")

import gymnasium as gym  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import uav_threat_env  # noqa: E402,F401  (registers the env)
from uav_threat_env import ENV_ID, EnvConfig  # noqa: E402
from uav_threat_env.functional import Core, build_bank, cached_bank  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CORE_PATH = "uav_threat_env/functional/core.py"


def core_source(revision: str) -> str | None:
    """The source of ``CORE_PATH`` at a git revision of this repository (None: git cannot show it)."""
    done = subprocess.run(["git", "show", f"{revision}:{CORE_PATH}"], cwd=ROOT, capture_output=True, text=True)
    return done.stdout if done.returncode == 0 else None


def core_class(source: str, revision: str) -> type:
    """The ``Core`` class of another revision's core module (this repository's own code, from its history)."""
    module = types.ModuleType(f"core_at_{revision}")
    exec(compile(source, f"{revision}:{CORE_PATH}", "exec"), module.__dict__)
    return module.Core


def core_runner(core: Core, n: int, steps: int):
    """A jitted rollout of ``steps`` batch steps of ``n`` copies (the bank passed as an argument, as a trainer
    does, not folded into the program as constants), and its first carry. Every observation is read (summed),
    as a policy would: an unread observation is not computed at all."""

    def body(carry, _, params):
        state, key = carry
        key, k_action, k_reset = jax.random.split(key, 3)
        action = jax.random.uniform(k_action, (n, 2), core.dtype, -1.0, 1.0)
        state, obs, reward, terminated, truncated, _ = core.step_batch(state, action, k_reset, params)
        return (state, key), (reward.sum() + obs.sum(), (terminated | truncated).sum())

    @jax.jit
    def rollout(state, key, params):
        (state, key), (rewards, ends) = jax.lax.scan(lambda c, x: body(c, x, params), (state, key), None,
                                                     length=steps)
        return state, key, rewards.sum(), ends.sum()

    state, _ = core.reset_batch(jax.random.PRNGKey(0), core.params, n)
    return partial(rollout, params=core.params), (state, jax.random.PRNGKey(1))


def compiled_runners(core: Core, counts: list[int], steps: int, name: str) -> dict:
    """N -> [rollout, carry] for each batch size, each compiled by one untimed rollout."""
    runners = {}
    for n in counts:
        start = time.perf_counter()
        rollout, carry = core_runner(core, n, steps)
        _, carry, _ = core_rate(rollout, carry, n, steps)  # compiles
        runners[n] = [rollout, carry]
        print(f"  compiled N={n} ({name} core) in {time.perf_counter() - start:.1f} s", flush=True)
    return runners


def core_rate(rollout, carry, n: int, steps: int) -> tuple[float, tuple, int]:
    """(copy-steps/s, the next carry, episodes ended) of one timed rollout."""
    start = time.perf_counter()
    state, key, _, ends = jax.block_until_ready(rollout(*carry))
    return n * steps / (time.perf_counter() - start), (state, key), int(ends)


def sync_rate(n: int, steps: int, seed: int) -> float:
    """copy-steps/s of the sync vector env of the reference env, random actions, resets included."""
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync")
    envs.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    start = time.perf_counter()
    for action in actions:
        envs.step(action)
    elapsed = time.perf_counter() - start
    envs.close()
    return n * steps / elapsed


def cartpole_rate(steps: int, seed: int) -> float:
    """steps/s of one CartPole-v1 through gym.make, random actions, reset on episode end."""
    env = gym.make("CartPole-v1")
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(0, 2, steps).tolist()
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def per_copy_bytes(core: Core) -> int:
    state, obs = core.reset_to(0, core.params)
    return sum(leaf.nbytes for leaf in jax.tree.leaves(state)) + obs.nbytes


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", default="1,32,1024,16384")
    parser.add_argument("--steps", type=int, default=200, help="batch steps per timed rollout")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--bank", type=int, default=1024, help="maps in the bank (training seeds 0..bank-1)")
    parser.add_argument("--dtype", default="float32", choices=("float32", "float64"))
    parser.add_argument("--sync-envs", type=int, default=32)
    parser.add_argument("--cache-dir", default=None, help="bank cache directory (default: the bank module's)")
    parser.add_argument("--time-bank", type=int, default=200, help="maps built uncached to time the bank build")
    parser.add_argument("--cpu", type=int, default=0, help="pin the run to this one CPU core (-1: no pinning)")
    parser.add_argument("--against", metavar="REV", default=None,
                        help="also time the core of this git revision (tag, branch or commit) in the same repeats")
    args = parser.parse_args(argv)
    source = None
    if args.against is not None:
        source = core_source(args.against)
        if source is None:
            parser.error(f"--against {args.against!r}: git cannot show {CORE_PATH} at that revision; give a "
                         f"commit, tag or branch of this repository (e.g. HEAD~1)")
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})  # every thread, XLA's included, on one core
    counts = [int(n) for n in args.envs.split(",")]
    if not counts or min(counts) < 1 or args.repeats < 1 or args.steps < 1 or args.bank < 1:
        parser.error(f"--envs must be integers >= 1, --repeats, --steps and --bank >= 1; got {args.envs!r}, "
                     f"{args.repeats}, {args.steps}, {args.bank}")
    if args.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    cfg = EnvConfig()
    start = time.perf_counter()
    build_bank([(cfg, seed) for seed in range(args.time_bank)])
    build_seconds = (time.perf_counter() - start) / args.time_bank * 1000
    bank = cached_bank([(cfg, seed) for seed in range(args.bank)], cache_dir=args.cache_dir)
    print(f"bank: {len(bank)} maps, {bank.nbytes / 1e6:.1f} MB on disk arrays ({bank.nbytes / len(bank) / 1e3:.1f} kB "
          f"per map); building costs {build_seconds:.1f} s per 1,000 maps (timed on {args.time_bank})", flush=True)
    core = Core(bank, dtype=getattr(jnp, args.dtype))
    runners = compiled_runners(core, counts, args.steps, "this")
    other = (compiled_runners(core_class(source, args.against)(bank, dtype=core.dtype), counts, args.steps,
                              args.against) if source else {})
    rates = {n: [] for n in counts}
    other_rates = {n: [] for n in other}
    ends = dict.fromkeys(counts, 0)
    sync, cartpole = [], []
    cart_steps = max(2000, args.steps * 50)
    for r in range(args.repeats):  # interleaved, so load changes hit every column alike
        cartpole.append(cartpole_rate(cart_steps, seed=r))
        sync.append(sync_rate(args.sync_envs, max(20, args.steps // 4), seed=r))
        for n in counts:
            rate, runners[n][1], ended = core_rate(*runners[n], n, args.steps)
            rates[n].append(rate)
            ends[n] += ended
            if n in other:
                rate, other[n][1], _ = core_rate(*other[n], n, args.steps)
                other_rates[n].append(rate)
        print(f"  repeat {r + 1}: CartPole {cartpole[-1]:,.0f}/s, sync {sync[-1]:,.0f}/s, core "
              + ", ".join(f"N={n} {rates[n][-1]:,.0f}/s" for n in counts), flush=True)
    cart, sync_median = statistics.median(cartpole), statistics.median(sync)
    copy_bytes = per_copy_bytes(core)
    pinned = f"pinned to core {args.cpu}" if args.cpu >= 0 else "not pinned"
    print(f"\nCopy-steps/s, default config, random actions, autoreset (resets included), {args.dtype}, median of "
          f"{args.repeats} x {args.steps} steps, {pinned}; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")
    print("| env | N | copy-steps/s | x CartPole-v1 | x sync | episodes ended | memory per copy |")
    print("|---|---|---|---|---|---|---|")
    print(f"| CartPole-v1 (gym.make) | 1 | {cart:,.0f} | 1.00 | | | |")
    sync_to_cart = statistics.median(a / b for a, b in zip(sync, cartpole))
    print(f"| UAVSuddenThreat-v0 sync vector env | {args.sync_envs} | {sync_median:,.0f} | {sync_to_cart:.3f} "
          f"| 1.00 | | |")
    for n in counts:  # ratios: medians of the per-repeat ratios (each repeat measures both under one load)
        median = statistics.median(rates[n])
        to_cart = statistics.median(a / b for a, b in zip(rates[n], cartpole))
        to_sync = statistics.median(a / b for a, b in zip(rates[n], sync))
        print(f"| functional core (jit + lax.scan) | {n:,} | {median:,.0f} | {to_cart:.2f} | "
              f"{to_sync:.1f} | {ends[n]:,} | {copy_bytes} B |")
    print(f"\nbank on the device: {sum(x.nbytes for x in jax.tree.leaves(core.params)) / 1e6:.1f} MB, shared")
    if other:
        print(f"\nThis core against the core at {args.against} (same bank, same repeats; speed-up: median of the "
              f"per-repeat ratios)")
        print(f"| N | this core, copy-steps/s | {args.against}, copy-steps/s | speed-up |")
        print("|---|---|---|---|")
        for n in counts:
            ratio = statistics.median(a / b for a, b in zip(rates[n], other_rates[n]))
            print(f"| {n:,} | {statistics.median(rates[n]):,.0f} | {statistics.median(other_rates[n]):,.0f} | "
                  f"{ratio:.2f}x |")


if __name__ == "__main__":
    main()
