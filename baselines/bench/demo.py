"""`make demo`: the quick comparison — every built-in policy and every shipped model on every default suite
(``uav-threat-bench``, 3 episodes per cell: about two minutes on two cores; the published table has 100 per cell),
its table, then a GIF of one `multi` episode for the main planners and the best agent. ``make demo-full``:
30 episodes per cell and a GIF for every policy (about 15 minutes on two cores).

    python -m baselines.bench.demo [--out DIR] [--episodes N] [--workers K] [--gifs main|all]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import gymnasium as gym

import uav_threat_env  # noqa: F401
from baselines.agents.policies import POLICIES, make_policy
from baselines.bench import benchmark
from baselines.bench.suites import get_suite
from uav_threat_env import ENV_ID
from uav_threat_env.record import record_episode

MODELS = Path(__file__).resolve().parents[2] / "models"
#: Episodes per policy and suite of ``make demo`` (``make demo-full``: 30).
EPISODES = 3
#: The policies ``--gifs main`` records: the route it starts from, the planners, and the best shipped agent.
MAIN_GIFS = ("route-follow", "paper", "paper-multi", "dwa", "vo", "ppo_candidate_multi")


def demo_policies() -> list[str]:
    """The built-in policies and every model shipped under models/."""
    return [*POLICIES, *(f"sb3:{os.path.relpath(path)}" for path in sorted(MODELS.glob("*.zip")))]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("bench/out/demo"), help="folder of the tables and GIFs")
    parser.add_argument("--episodes", type=int, default=EPISODES, help="episodes per policy and suite (>= 1)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (>= 1)")
    parser.add_argument("--gifs", choices=("main", "all"), default="main",
                        help="GIFs of the main planners and the best agent, or of every policy")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    policies = demo_policies()
    benchmark.run(["--policies", ",".join(policies), "--episodes", str(args.episodes), "--workers",
                   str(args.workers), "--out", str(args.out)])
    suite = get_suite("multi")
    seed = suite.seeds(1)[0]
    for policy_name in policies:
        name = Path(policy_name.removeprefix("sb3:")).stem if policy_name.startswith("sb3:") else policy_name
        if args.gifs == "main" and name not in MAIN_GIFS:
            continue
        env = gym.make(ENV_ID, **suite.env_kwargs(0))
        summary = record_episode(env, make_policy(policy_name, env, seed), args.out / f"{name}.gif", seed=seed,
                                 size=(360, 360), progress=False)
        env.close()
        outcome = "success" if summary.is_success else summary.collision or "timeout"
        print(f"{summary.path}: {policy_name}, {summary.steps} steps, {outcome}")


if __name__ == "__main__":
    main()
