"""`make demo`: the quick comparison — every built-in policy and every shipped model on every default suite
(``uav-threat-bench``, 30 episodes per cell by default; the README's table has 100), then a GIF of one
`multi` episode per policy.

    python -m baselines.demo [--out DIR] [--episodes N] [--workers K]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import gymnasium as gym

import uav_threat_env  # noqa: F401
from baselines import benchmark
from baselines.policies import POLICIES, make_policy
from baselines.suites import get_suite
from uav_threat_env import ENV_ID
from uav_threat_env.record import record_episode

MODELS = Path(__file__).resolve().parent.parent / "models"


def demo_policies() -> list[str]:
    """The built-in policies and every model shipped under models/."""
    return [*POLICIES, *(f"sb3:{os.path.relpath(path)}" for path in sorted(MODELS.glob("*.zip")))]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("bench/out/demo"))
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    policies = demo_policies()
    benchmark.run(["--policies", ",".join(policies), "--episodes", str(args.episodes), "--workers",
                   str(args.workers), "--out", str(args.out)])
    suite = get_suite("multi")
    seed = suite.seeds(1)[0]
    for policy_name in policies:
        env = gym.make(ENV_ID, **suite.env_kwargs(0))
        name = Path(policy_name.removeprefix("sb3:")).stem if policy_name.startswith("sb3:") else policy_name
        summary = record_episode(env, make_policy(policy_name, env, seed), args.out / f"{name}.gif", seed=seed,
                                 size=(360, 360), progress=False)
        env.close()
        outcome = "success" if summary.is_success else summary.collision or "timeout"
        print(f"{summary.path}: {policy_name}, {summary.steps} steps, {outcome}")


if __name__ == "__main__":
    main()
