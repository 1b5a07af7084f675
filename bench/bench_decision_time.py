"""Decision time per ``predict()`` of each policy as this thread's CPU time, on training seeds, per suite.

Each policy flies the same N episodes of each suite (training seeds ``--seed-offset`` .. + N, the suite's env
settings and presets), the policies interleaved episode by episode so that a change in the machine's load hits
them alike. A decision is timed with ``time.thread_time()`` (CPU time of this thread: other processes' load does
not inflate it, as it does wall-clock time) and ``time.perf_counter()`` (wall); the figures are percentiles over
all the decisions of a policy on a suite (every step is a decision), and, as ``baselines.bench.benchmark`` reports
it, the p99 over the episodes of each episode's p99; with the episodes' success count.
Run: PYTHONPATH=$PWD .venv/bin/python bench/bench_decision_time.py [--policies paper,paper-multi,dwa,vo]
     [--suites multi] [--episodes 50] [--seed-offset 0]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import uav_threat_env  # noqa: F401
from baselines.agents.policies import make_policy
from baselines.bench.suites import SUITES, TRAIN_SEEDS, get_suite
from uav_threat_env import ENV_ID

DEFAULT_POLICIES = "paper,paper-multi,dwa,vo"


def fly(policy_spec: str, suite_name: str, episode: int, seed: int) -> tuple[bool, np.ndarray, np.ndarray]:
    """One episode: (success, CPU ms per decision, wall ms per decision)."""
    env = gym.make(ENV_ID, **get_suite(suite_name).env_kwargs(episode))
    policy = make_policy(policy_spec, env, seed)
    obs, info = env.reset(seed=seed)
    cpu, wall, state, start = [], [], None, True
    while True:
        c0, w0 = time.thread_time(), time.perf_counter()
        action, state = policy.predict(obs, state=state, episode_start=np.array([start]), deterministic=True)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return bool(info["is_success"]), 1e3 * np.array(cpu), 1e3 * np.array(wall)


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", default=DEFAULT_POLICIES, help="comma-separated policy names")
    parser.add_argument("--suites", default="multi", help="comma-separated suite base names")
    parser.add_argument("--episodes", type=int, default=50, help="episodes per policy and suite (>= 1)")
    parser.add_argument("--seed-offset", type=int, default=0, help="first training seed (>= 0)")
    args = parser.parse_args(argv)
    args.policies, args.suites = args.policies.split(","), args.suites.split(",")
    env = gym.make(ENV_ID)
    for name in args.policies:  # built once here, so that a bad name fails before any episode
        try:
            make_policy(name, env)
        except (ValueError, ImportError, TypeError) as error:
            parser.error(f"--policies: {error}")
    env.close()
    for name in args.suites:
        if name not in SUITES:
            parser.error(f"unknown suite {name!r}; valid: {', '.join(SUITES)}")
    if args.episodes < 1 or args.seed_offset < 0 or args.seed_offset + args.episodes > len(TRAIN_SEEDS):
        parser.error(f"--episodes must be >= 1 and --seed-offset >= 0 within the {len(TRAIN_SEEDS)} training seeds, "
                     f"got {args.episodes} and {args.seed_offset}")
    return args


def main(argv=None) -> None:
    args = parse_args(argv)
    print(f"decision time per predict(), training seeds {args.seed_offset}..{args.seed_offset + args.episodes - 1}, "
          f"policies interleaved per episode; ms")
    print("| policy | suite | success | CPU p50 | CPU p99 | CPU p99 of episode p99 | CPU max | wall p50 | wall p99 | "
          "wall p99 of episode p99 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for suite in args.suites:
        results = {p: ([], [], []) for p in args.policies}
        for episode in range(args.episodes):
            seed = TRAIN_SEEDS[args.seed_offset + episode]
            for policy in args.policies:
                for store, value in zip(results[policy], fly(policy, suite, episode, seed)):
                    store.append(value)
        for policy, (success, cpu, wall) in results.items():
            cpu_worst, wall_worst = (np.percentile([np.percentile(e, 99) for e in x], 99) for x in (cpu, wall))
            cpu, wall = np.concatenate(cpu), np.concatenate(wall)
            print(f"| {policy} | {get_suite(suite).versioned_name} | {sum(success)} / {len(success)} | "
                  f"{np.percentile(cpu, 50):.3f} | {np.percentile(cpu, 99):.2f} | {cpu_worst:.2f} | {cpu.max():.2f} | "
                  f"{np.percentile(wall, 50):.3f} | {np.percentile(wall, 99):.2f} | {wall_worst:.2f} |", flush=True)


if __name__ == "__main__":
    main()
