"""Grid search of a reactive anchor's parameters (``dwa``: ``DWAParameters``, ``vo``: ``VOParameters``) on
TRAINING seeds only (``baselines.suites.TRAIN_SEEDS``) with the benchmark suites' env overrides, so no
benchmark episode (seeds from 2 000 000) is ever used to choose them.

Every grid point flies the same episodes (``--episodes`` seeds from ``--seed-offset`` in TRAIN_SEEDS per
suite); the score is the mean success rate over the suites, ties broken by fewer collisions, then by the
larger mean (over episodes) of the episode's smallest clearance. Preset suites
(fixed maps, e.g. ``paper``) are refused: their maps are the benchmark's. Prints one row per grid point as it
finishes and rewrites ``--out`` (CSV, atomically) after each, so an interrupted search keeps what it did.

    python bench/tune_reactive.py dwa --grid heading_weight=0.5,1,2 --grid clearance_weight=0.2,0.5 \\
        [--set horizon=2.5] [--suites static,dynamic,mixed,multi] [--episodes 30] [--out tune.csv]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
from pathlib import Path

import gymnasium as gym

import uav_threat_env  # noqa: F401
from baselines.benchmark import run_episode, write_csv
from baselines.dwa import DWAParameters, DynamicWindowPolicy
from baselines.suites import TRAIN_SEEDS, get_suite
from baselines.vo import VelocityObstaclePolicy, VOParameters
from uav_threat_env import ENV_ID

PLANNERS = {"dwa": (DynamicWindowPolicy, DWAParameters), "vo": (VelocityObstaclePolicy, VOParameters)}


def _assignment(text: str, fields: dict, option: str) -> tuple[str, list]:
    name, sep, values = text.partition("=")
    if not sep or name not in fields:
        raise ValueError(f"{option} {text!r} must be NAME=V1[,V2...] with NAME one of {', '.join(fields)}")
    kind = int if fields[name].type in (int, "int") else float
    try:
        return name, [kind(v) for v in values.split(",")]
    except ValueError:
        raise ValueError(f"{option} {text!r}: values of {name} must be {kind.__name__}s") from None


def evaluate(planner: str, parameters, suites: list[str], seeds: list[int]) -> dict:
    """Success, collision and timeout counts of ``planner`` with ``parameters`` on ``seeds`` of each suite."""
    policy_class, _ = PLANNERS[planner]
    out = {}
    for name in suites:
        suite = get_suite(name)
        env = gym.make(ENV_ID, **suite.env_kwargs(0))
        policy = policy_class(env, parameters, overlay=False)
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
    parser.add_argument("--seed-offset", type=int, default=0, help="first seed's index in TRAIN_SEEDS")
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
        if not (args.episodes >= 1 and 0 <= args.seed_offset and args.seed_offset + args.episodes <= len(TRAIN_SEEDS)):
            raise ValueError(f"--episodes >= 1 and --seed-offset >= 0 must fit TRAIN_SEEDS ({len(TRAIN_SEEDS)}), "
                             f"got {args.episodes}, {args.seed_offset}")
        points = [dict(zip(grid, values)) | fixed for values in itertools.product(*grid.values())]
        parameters = [parameter_class(**point) for point in points]  # bad values fail here, before any episode
    except ValueError as error:
        parser.error(str(error))
    seeds = list(TRAIN_SEEDS[args.seed_offset : args.seed_offset + args.episodes])
    rows = []
    for point, params in zip(points, parameters):
        counts = evaluate(args.planner, params, suites, seeds)
        row = dict(point)
        for name in suites:
            row.update({f"{name}_{k}": counts[name][k] for k in ("success", "collision", "timeout")})
        row["success_rate"] = sum(c["success"] for c in counts.values()) / (len(suites) * len(seeds))
        row["collision_rate"] = sum(c["collision"] for c in counts.values()) / (len(suites) * len(seeds))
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
