"""Grid search of a reactive anchor's parameters (``dwa``: ``DWAParameters``, ``vo``: ``VOParameters``) on the
suites' ``train`` split (``baselines.bench.suites.TRAIN_SEEDS``, the default) or ``validation`` split, never ``test``
(the published tables' sealed seeds: refused), with the benchmark suites' env overrides.

Every grid point flies the same episodes (``--episodes`` seeds from ``--seed-offset`` of ``--split`` per
suite); the score is the mean success rate over the suites, ties broken by fewer collisions, then by the
larger mean (over episodes) of the episode's smallest clearance. Preset suites
(fixed maps, e.g. ``paper``) are refused: their maps are the benchmark's. Prints one row per grid point as it
finishes and rewrites ``--out`` (CSV, atomically) after each, so an interrupted search keeps what it did.

    python bench/tune_reactive.py dwa --grid heading_weight=0.5,1,2 --grid clearance_weight=0.2,0.5 \\
        [--set horizon=2.5] [--suites static,dynamic,mixed,multi] [--episodes 30] [--split train|validation]
        [--out tune.csv]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
from pathlib import Path

import gymnasium as gym

import uav_threat_env  # noqa: F401
from baselines.bench.benchmark import run_episode, write_csv
from baselines.bench.suites import get_suite
from baselines.planners.dwa import DWAParameters, DynamicWindowPolicy
from baselines.planners.vo import VelocityObstaclePolicy, VOParameters
from uav_threat_env import ENV_ID

PLANNERS = {"dwa": (DynamicWindowPolicy, DWAParameters), "vo": (VelocityObstaclePolicy, VOParameters)}
#: The splits tuning may read: never ``test``.
TUNING_SPLITS = ("train", "validation")


def _assignment(text: str, fields: dict, option: str) -> tuple[str, list]:
    name, sep, values = text.partition("=")
    if not sep or name not in fields:
        raise ValueError(f"{option} {text!r} must be NAME=V1[,V2...] with NAME one of {', '.join(fields)}")
    kind = int if fields[name].type in (int, "int") else float
    try:
        return name, [kind(v) for v in values.split(",")]
    except ValueError:
        raise ValueError(f"{option} {text!r}: values of {name} must be {kind.__name__}s") from None


def evaluate(planner: str, parameters, suites: list[str], episodes: int, seed_offset: int = 0,
             split: str = "train") -> dict:
    """Success, collision and timeout counts of ``planner`` with ``parameters`` on ``episodes`` seeds after
    ``seed_offset`` of each suite's ``split`` (one of ``TUNING_SPLITS``)."""
    if split not in TUNING_SPLITS:
        raise ValueError(f"tuning reads split {split!r}; valid: {', '.join(TUNING_SPLITS)} (test is sealed)")
    policy_class, _ = PLANNERS[planner]
    out = {}
    for name in suites:
        suite = get_suite(name)
        env = gym.make(ENV_ID, **suite.env_kwargs(0))
        policy = policy_class(env, parameters, overlay=False)
        seeds = suite.seeds(episodes, seed_offset, split)
        rows = [run_episode(planner, name, i, seed, policy=policy, env=env) for i, seed in enumerate(seeds)]
        env.close()
        out[name] = {k: sum(r["outcome"] == k for r in rows) for k in ("success", "collision", "timeout")}
        out[name]["clearance"] = sum(r["min_clearance"] for r in rows) / len(rows)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("planner", choices=sorted(PLANNERS))
    parser.add_argument("--grid", action="append", default=[], help="NAME=V1,V2,... (repeatable)")
    parser.add_argument("--set", action="append", default=[], help="NAME=V fixed for every grid point")
    parser.add_argument("--suites", default="static,dynamic,mixed,multi")
    parser.add_argument("--episodes", type=int, default=30, help="training episodes per suite and grid point")
    parser.add_argument("--seed-offset", type=int, default=0, help="first seed's index in the split")
    parser.add_argument("--split", default="train", choices=TUNING_SPLITS,
                        help="seeds to tune on: train (default) or validation; test is sealed")
    parser.add_argument("--out", type=Path, default=None, help="CSV of every grid point")
    args = parser.parse_args(argv)
    _, parameter_class = PLANNERS[args.planner]
    fields = {f.name: f for f in dataclasses.fields(parameter_class)}
    try:
        grid = dict(_assignment(g, fields, "--grid") for g in args.grid)
        fixed = {}
        for s in args.set:
            name, values = _assignment(s, fields, "--set")
            if len(values) != 1:
                raise ValueError(f"--set {s!r} takes one value")
            fixed[name] = values[0]
        suites = args.suites.split(",")
        for name in suites:
            if get_suite(name).scenarios:
                raise ValueError(f"suite {name!r} has fixed maps (the benchmark's); tune on drawn suites only")
        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        for name in suites:
            get_suite(name).seeds(args.episodes, args.seed_offset, args.split)  # fits the split, or ValueError
        points = [dict(zip(grid, values)) | fixed for values in itertools.product(*grid.values())]
        parameters = [parameter_class(**point) for point in points]  # bad values fail here, before any episode
    except ValueError as error:
        parser.error(str(error))
    rows = []
    for point, params in zip(points, parameters):
        counts = evaluate(args.planner, params, suites, args.episodes, args.seed_offset, args.split)
        row = dict(point)
        for name in suites:
            row.update({f"{name}_{k}": counts[name][k] for k in ("success", "collision", "timeout")})
        row["success_rate"] = sum(c["success"] for c in counts.values()) / (len(suites) * args.episodes)
        row["collision_rate"] = sum(c["collision"] for c in counts.values()) / (len(suites) * args.episodes)
        row["mean_min_clearance"] = sum(c["clearance"] for c in counts.values()) / len(suites)
        rows.append(row)
        print(" ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
        if args.out is not None:
            write_csv(args.out, rows, tuple(row))
    best = max(rows, key=lambda r: (r["success_rate"], -r["collision_rate"], r["mean_min_clearance"]))
    print("best:", {k: best[k] for k in points[0]}, f"success {best['success_rate']:.3f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
