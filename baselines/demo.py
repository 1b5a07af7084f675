"""`make demo`: fly one seeded episode per built-in policy and print its summary.

    python -m baselines.demo [--seed S] [--static N] [--dynamic N]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

import uav_threat_env  # noqa: F401
from baselines.policies import POLICIES, make_policy
from uav_threat_env import ENV_ID


def run_episode(policy_name: str, seed: int, **overrides) -> dict:
    """One episode; returns its outcome, length, return and the smallest clearance met."""
    env = gym.make(ENV_ID, **overrides)
    policy = make_policy(policy_name, env, seed=seed)
    obs, info = env.reset(seed=seed)
    total, steps, clearance, start = 0.0, 0, info["min_clearance"], time.perf_counter()
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total, steps = total + reward, steps + 1
        clearance = min(clearance, info["min_clearance"])
        if terminated or truncated:
            break
    env.close()
    outcome = "success" if info["is_success"] else f"collision ({info['collision']})" if info["collision"] \
        else "timeout"
    return {"policy": policy_name, "outcome": outcome, "steps": steps, "return": total,
            "min_clearance": clearance, "progress": info["route_progress"],
            "wall_ms": 1e3 * (time.perf_counter() - start)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--static", type=int, default=1, help="static sudden threats")
    parser.add_argument("--dynamic", type=int, default=1, help="moving sudden threats")
    args = parser.parse_args()
    print(f"{ENV_ID}, seed {args.seed}, {args.static} static + {args.dynamic} moving threats")
    print(f"{'policy':14s} {'outcome':22s} {'steps':>5s} {'return':>8s} {'min clear m':>11s} {'progress':>8s}")
    for name in POLICIES:
        r = run_episode(name, args.seed, num_static_threats=args.static, num_dynamic_threats=args.dynamic)
        print(f"{r['policy']:14s} {r['outcome']:22s} {r['steps']:5d} {r['return']:8.1f} "
              f"{r['min_clearance']:11.2f} {r['progress']:8.2f}")


if __name__ == "__main__":
    main()
