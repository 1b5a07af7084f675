"""python -m train.evaluate: a model's success per suite on evaluation seeds (``EVAL_SEEDS``), for
ablations and model selection — never on the benchmark's seeds.

    python -m train.evaluate runs/NAME/model.zip [--suites static,dynamic,mixed,multi] [--episodes 50]
                             [--out runs/NAME/ablation.csv]

Episodes are ``baselines.bench.benchmark.run_episode`` rows on the suites' env settings, seeded from
``EVAL_SEEDS[EVAL_OFFSET + 1000 × suite index + i]`` (past the training callback's fixed seeds). For a
candidate-action model it also prints how often its choice was the cost selector's (``selector_agreement``).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from baselines.agents.sb3_policy import TRUST_FLAG, UntrustedFileError
from baselines.bench.suites import EVAL_SEEDS, get_suite

#: Where the seeds of this evaluation start within EVAL_SEEDS (the EvalCallback uses the first ones).
EVAL_OFFSET = 50_000
SUITES = ("static", "dynamic", "mixed", "multi")


def eval_seed(suite: str, episode: int) -> int:
    return EVAL_SEEDS[EVAL_OFFSET + 1000 * get_suite(suite).index + episode]


def evaluate(model: str, suites=SUITES, episodes: int = 50, decisions: list | None = None,
             trust_pickle: bool = False) -> list[dict]:
    """``run_episode`` rows of ``model`` (a zip, an ``sb3:`` spec or a built-in policy name such as
    ``paper``) on each suite's evaluation seeds; a candidate model's decision records (``SB3Policy.decisions``)
    are appended to ``decisions`` when it is given. ``trust_pickle``: as ``baselines.agents.sb3_policy.SB3Policy``."""
    import gymnasium as gym

    from baselines.agents.policies import POLICIES, env_kwargs_for, make_policy
    from baselines.bench.benchmark import run_episode
    from uav_threat_env import ENV_ID

    spec = model if model.startswith("sb3:") or model in POLICIES else f"sb3:{model}"
    rows = []
    for name in suites:
        suite = get_suite(name)
        env = gym.make(ENV_ID, **env_kwargs_for(spec, suite.env_kwargs(0)))
        policy = make_policy(spec, env, eval_seed(name, 0), 1, trust_pickle)
        for i in range(episodes):
            rows.append(run_episode(spec, name, i, eval_seed(name, i), policy=policy, env=env))
        env.close()
        if decisions is not None:
            decisions.extend(getattr(policy, "decisions", []))
    return rows


def selector_agreement(decisions: list[dict]) -> float | None:
    """Share of decision records whose ``chosen`` candidate is the cost selector's; None without any."""
    return sum(d["chosen"] == d["selector"] for d in decisions) / len(decisions) if decisions else None


def summary(rows: list[dict]) -> dict[str, float]:
    """Success rate per suite (versioned name)."""
    out: dict[str, list[int]] = {}
    for row in rows:
        out.setdefault(row["suite"], []).append(row["outcome"] == "success")
    return {suite: sum(v) / len(v) for suite, v in out.items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m train.evaluate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model")
    parser.add_argument("--suites", default=",".join(SUITES))
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--out", type=Path)
    parser.add_argument(TRUST_FLAG, dest="trust_pickle", action="store_true",
                        help="let the model be unpickled (only files from a source you trust)")
    args = parser.parse_args(argv)
    suites = [s for s in args.suites.split(",") if s]
    for name in suites:
        try:
            get_suite(name)
        except ValueError as error:
            parser.error(str(error))
    if not 1 <= args.episodes <= 1000:
        parser.error(f"--episodes must be in [1, 1000], got {args.episodes}")
    decisions: list[dict] = []
    try:
        rows = evaluate(args.model, suites, args.episodes, decisions, args.trust_pickle)
    except UntrustedFileError as error:  # refused when the first suite's policy is built, before any episode
        parser.error(str(error))
    rates = summary(rows)
    print(" ".join(f"{k}={v:.2f}" for k, v in rates.items()), f"mean={sum(rates.values()) / len(rates):.3f}")
    agreement = selector_agreement(decisions)
    if agreement is not None:
        print(f"selector agreement={agreement:.3f} over {len(decisions)} decisions")
    if args.out:
        tmp = args.out.with_name(args.out.name + ".partial")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        tmp.replace(args.out)


if __name__ == "__main__":
    sys.exit(main())
