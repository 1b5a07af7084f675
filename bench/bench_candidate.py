"""Why candidate-action training is slower per timestep than continuous control: where one agent step's time goes.

    python bench/bench_candidate.py [--steps N] [--repeats R] [--pilot paper|paper-multi]

A candidate agent's timestep is a semi-MDP step (``CandidateActionWrapper``): it flies a whole segment of env
steps, and each decision evaluates a cluster of candidate paths. This flies random candidates for ``--steps``
agent steps and prints, as medians over repeats: agent steps/s beside continuous env steps/s (random actions,
same run), env steps per agent step, and the share of time in the env's ``step``, the pilot's path following
(``action``), the env's ``planner_view`` snapshots the pilot reads every env step, and its decisions
(``pending``: conflict checks, cluster generation and evaluation).
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import uav_threat_env  # noqa: F401
from baselines.agents.wrappers import PILOTS, CandidateActionWrapper
from uav_threat_env import ENV_ID


def _timed(obj, name: str, spent: dict) -> None:
    """Replace ``obj.name`` by a wrapper that adds its wall time to ``spent[name]``."""
    inner = getattr(obj, name)

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[name] += time.perf_counter() - t0

    setattr(obj, name, timed)


def candidate_run(steps: int, pilot: str, seed: int) -> dict:
    """Agent steps/s, env steps per agent step and the time split of ``steps`` random-candidate agent steps."""
    env = CandidateActionWrapper(gym.make(ENV_ID), pilot=pilot)
    spent = {"step": 0.0, "planner_view": 0.0, "action": 0.0, "pending": 0.0}
    _timed(env.env, "step", spent)
    _timed(env.unwrapped, "planner_view", spent)
    _timed(env.pilot, "action", spent)
    _timed(env.pilot, "pending", spent)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    env_steps, t0 = 0, time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        env_steps += info.get("env_steps", 0)
        if terminated or truncated:
            env.reset(seed=int(rng.integers(2**31)))
    total = time.perf_counter() - t0
    env.close()
    return {"agent_rate": steps / total, "env_per_agent": env_steps / steps,
            **{f"share_{k}": v / total for k, v in spent.items()}}


def continuous_rate(steps: int, seed: int) -> float:
    """Env steps/s of ``UAVSuddenThreat-v0`` with random continuous actions, resets included."""
    env = gym.make(ENV_ID)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(steps, 2)).astype(np.float32)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--steps", type=int, default=200, help="agent steps per repeat (>= 1)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats, the median is reported (>= 1)")
    parser.add_argument("--pilot", choices=PILOTS, default="paper", help="the decision loop")
    args = parser.parse_args()
    if args.steps < 1 or args.repeats < 1:
        parser.error(f"--steps and --repeats must be >= 1, got {args.steps}, {args.repeats}")
    runs = [candidate_run(args.steps, args.pilot, seed) for seed in range(args.repeats)]
    figure = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    continuous = statistics.median(continuous_rate(20 * args.steps, seed) for seed in range(args.repeats))
    print(f"candidate agent ({args.pilot} pilot): {figure['agent_rate']:,.0f} agent steps/s, "
          f"{figure['env_per_agent']:.1f} env steps per agent step")
    print(f"continuous control:  {continuous:,.0f} env steps/s (same run); continuous / candidate per timestep = "
          f"{continuous / figure['agent_rate']:.1f}x")
    shares = {k.removeprefix("share_"): v for k, v in figure.items() if k.startswith("share_")}
    print("share of a candidate agent step: " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in shares.items()))


if __name__ == "__main__":
    main()
