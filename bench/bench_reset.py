"""Reset and step cost of UAVSuddenThreat-v0 (issue #15), beside CartPole-v1 measured in the same run.

    PYTHONPATH=$PWD python bench/bench_reset.py [--repeats 5] [--duration 2.0] [--resets 200]

Measures the ``uav_threat_env`` that Python imports (printed first: run it with PYTHONPATH set to the
worktree to measure; without, the venv's installed package). The figures of one repeat are taken one after
the other, the repeats interleaved, and each figure is the median over repeats:

* ``reset()``: the median over ``--resets`` seeds of one ``reset(seed=s)`` through ``gym.make`` (ms), in
  wall time and in the process's CPU time (less inflated when other processes share the cores), and in
  CartPole-v1 ``benchmark_step`` steps (the same machine's speed in the same repeat);
* ``env.step`` alone: µs per step, actions drawn beforehand, resets excluded;
* ``benchmark_step``: gymnasium's steps/s (``action_space.sample()`` each step, resets included) of ours and
  of CartPole-v1, and their ratio;
* where ``benchmark_step``'s time per step goes: ``action_space.sample()``, the step, and a reset spread
  over the mean length of a random-action episode.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
from bench_env import reset_ms, step_only_rate
from gymnasium.utils.performance import benchmark_step

import uav_threat_env
from uav_threat_env import ENV_ID

REFERENCE = "CartPole-v1"


def sample_us(env: gym.Env, calls: int = 20000) -> float:
    """µs per ``env.action_space.sample()``."""
    space = env.action_space
    t0 = time.perf_counter()
    for _ in range(calls):
        space.sample()
    return 1e6 * (time.perf_counter() - t0) / calls


def episode_length(env: gym.Env, episodes: int = 50) -> float:
    """Mean steps of a random-action episode (``benchmark_step``'s episodes)."""
    env.action_space.seed(0)
    steps = 0
    for seed in range(episodes):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            done = terminated or truncated
            steps += 1
    return steps / episodes


def repeat(env: gym.Env, reference: gym.Env, args: argparse.Namespace) -> dict[str, float]:
    """One repeat of every figure."""
    return {
        "reset_ms": reset_ms(env, args.resets),
        "reset_cpu_ms": reset_ms(env, args.resets, clock=time.process_time),
        "step_us": 1e6 / step_only_rate(env, args.duration, seed=0),
        "sample_us": sample_us(env),
        "ours": benchmark_step(env, target_duration=args.duration, seed=0),
        "reference": benchmark_step(reference, target_duration=args.duration, seed=0),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5, help="repeats per figure (median reported)")
    parser.add_argument("--duration", type=float, default=2.0, help="seconds per throughput measurement")
    parser.add_argument("--resets", type=int, default=200, help="seeds timed per reset median")
    args = parser.parse_args()
    for name in ("repeats", "duration", "resets"):
        if not getattr(args, name) > 0:
            parser.error(f"--{name} must be > 0, got {getattr(args, name)}")

    print(f"uav_threat_env from {uav_threat_env.__file__}")
    env, reference = gym.make(ENV_ID), gym.make(REFERENCE)
    length = episode_length(env)
    runs = [repeat(env, reference, args) for _ in range(args.repeats)]
    env.close()
    reference.close()
    med = {key: statistics.median(run[key] for run in runs) for key in runs[0]}
    ratio = statistics.median(run["ours"] / run["reference"] for run in runs)
    reset_steps = statistics.median(run["reset_ms"] * run["reference"] / 1e3 for run in runs)

    print(f"medians of {args.repeats} repeats ({args.resets} seeds per reset median, {args.duration:g} s per rate)")
    print("| figure | value |")
    print("|---|---|")
    print(f"| reset() median, wall / CPU time | {med['reset_ms']:.3f} ms / {med['reset_cpu_ms']:.3f} ms |")
    print(f"| reset() median in {REFERENCE} benchmark steps | {reset_steps:.0f} |")
    print(f"| env.step alone (gym.make wrappers, resets excluded) | {med['step_us']:.1f} us |")
    print(f"| benchmark_step {ENV_ID} | {med['ours']:,.0f} steps/s |")
    print(f"| benchmark_step {REFERENCE} | {med['reference']:,.0f} steps/s |")
    print(f"| ratio ours / {REFERENCE} (median of per-repeat ratios) | {ratio:.3f}x |")
    per_step = 1e6 / med["ours"]
    spread = 1e3 * med["reset_ms"] / length
    print(f"benchmark_step per step: {per_step:.1f} us = action_space.sample() {med['sample_us']:.1f} us + step "
          f"{med['step_us']:.1f} us + reset spread over a {length:.1f}-step random episode {spread:.1f} us "
          f"(sum {med['sample_us'] + med['step_us'] + spread:.1f} us); {REFERENCE}: {1e6 / med['reference']:.1f} us")


if __name__ == "__main__":
    main()
