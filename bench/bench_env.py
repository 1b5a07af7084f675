"""Environment throughput and reset time, beside references measured in the same run.

    python bench/bench_env.py [--duration SECONDS] [--repeats N]

Prints, as medians over repeats:
* steps/s through ``gym.make`` with ``gymnasium.utils.performance.benchmark_step`` (random actions from
  ``action_space.sample()``, resets included) for UAVSuddenThreat-v0, CartPole-v1 and Pendulum-v1 (the
  latter has the same kind of ``Box`` action space, whose ``sample()`` alone costs ~20 µs here), and the
  ratio of ours to each;
* steps/s of ``env.step`` alone (actions drawn beforehand, resets excluded), the env's own cost;
* init + first reset (``benchmark_init``) and the median ``reset()`` time;
* the cost of one step with 10, 100 and 500 known obstacles (500: the most ``EnvConfig`` allows; map area
  scaled to keep density) and the default threats, flown by the route-follower so episodes last.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
from gymnasium.utils.performance import benchmark_init, benchmark_step

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID


def median_of(fn, repeats: int) -> float:
    return statistics.median(fn() for _ in range(repeats))


def step_only_rate(env: gym.Env, seconds: float, seed: int) -> float:
    """Steps/s of env.step alone: actions pre-drawn, reset time excluded."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(4096, 2)).astype(np.float32)
    env.reset(seed=seed)
    steps, spent, i = 0, 0.0, 0
    while spent < seconds:
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(actions[i % len(actions)])
        spent += time.perf_counter() - t0
        steps += 1
        i += 1
        if terminated or truncated:
            env.reset()
    return steps / spent


def reset_ms(env: gym.Env, n: int = 100, clock=time.perf_counter) -> float:
    """Median ms of ``reset(seed=s)`` over seeds 0..n-1, by ``clock`` (wall time by default)."""
    times = []
    for seed in range(n):
        t0 = clock()
        env.reset(seed=seed)
        times.append(clock() - t0)
    return 1e3 * statistics.median(times)


def step_cost_us(num_obstacles: int, episodes: int = 5) -> float:
    """Mean µs per env.step, route-follower flying, with ``num_obstacles`` at the default density."""
    scale = (num_obstacles / 12) ** 0.5
    env = gym.make(ENV_ID, num_obstacles=num_obstacles, world_size=100.0 * scale,
                   start_goal_min_distance=80.0 * scale, num_dynamic_threats=1)
    policy = RouteFollowPolicy(env)
    spent, steps = 0.0, 0
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        for _ in range(200):
            action, _ = policy.predict(obs)
            t0 = time.perf_counter()
            obs, _, terminated, truncated, _ = env.step(action)
            spent += time.perf_counter() - t0
            steps += 1
            if terminated or truncated:
                break
    env.close()
    return 1e6 * spent / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=2.0, help="seconds per throughput measurement")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per figure (median reported)")
    args = parser.parse_args()

    rates = {}
    for env_id in (ENV_ID, "CartPole-v1", "Pendulum-v1"):
        env = gym.make(env_id)
        rates[env_id] = median_of(lambda env=env: benchmark_step(env, target_duration=args.duration, seed=0),
                                  args.repeats)
        env.close()
    ours = rates[ENV_ID]
    print(f"benchmark_step (gym.make, random actions, resets included), median of {args.repeats}:")
    for env_id, rate in rates.items():
        ratio = "" if env_id == ENV_ID else f"   ours/this = {ours / rate:.3f}"
        print(f"  {env_id:22s} {rate:10,.0f} steps/s{ratio}")

    env = gym.make(ENV_ID)
    rate = median_of(lambda: step_only_rate(env, args.duration, 0), args.repeats)
    print(f"env.step alone (actions pre-drawn, resets excluded): {rate:,.0f} steps/s = {1e6 / rate:.1f} us/step")
    init = median_of(lambda: benchmark_init(lambda: gym.make(ENV_ID), target_duration=args.duration, seed=0),
                     args.repeats)
    print(f"benchmark_init (make + first reset): {init:,.0f} /s = {1e3 / init:.2f} ms")
    print(f"reset(): median {median_of(lambda: reset_ms(env), args.repeats):.2f} ms over 100 seeds")
    env.close()

    print("step cost vs known obstacles (default density, route-follower flying, 1 static + 1 moving threat):")
    for n in (10, 100, 500):  # EnvConfig bounds num_obstacles to [0, 500]
        print(f"  {n:5d} obstacles: {median_of(lambda n=n: step_cost_us(n), args.repeats):7.1f} us/step")


if __name__ == "__main__":
    main()
