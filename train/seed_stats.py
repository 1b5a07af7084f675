"""Across-seed statistics of trained configurations on the benchmark: ``models/seeds.csv`` and its table.

    python -m train.seed_stats seeds --episodes DIR/episodes.csv [...] --model SPEC=CONFIG:SEED [...] \\
                                     --out models/seeds.csv
    python -m train.seed_stats table [--seeds models/seeds.csv] [--out docs/seed_stats.md]

``seeds`` turns benchmark episode rows (``baselines.bench.benchmark``'s ``episodes.csv``) into one row per
(configuration, training seed, suite): episodes, successes, success, collision rate, mean minimum
clearance, mean ∫κ². ``table`` writes Markdown: per configuration and suite the mean success over seeds
and episodes with a 95 % two-level bootstrap interval (training seeds resampled, then each drawn seed's
episodes; never narrower than the exact interval of one seed's episodes at that rate: the seeds fly the same
episodes), the per-seed rates, and per configuration the interquartile mean (IQM, Agarwal et al. 2021) and
mean of the (seed × suite) success rates with 95 % intervals resampling seeds and, within each drawn seed,
each suite's episodes (rliable's stratified bootstrap, written out in ``baselines.bench.stats``: rliable's ``arch``
dependency does not import with this project's pandas). Every bootstrap is seeded.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import stats

from baselines.bench.stats import iqm, seeds_success_interval
from baselines.bench.suites import SUITE_VERSIONS

SEED_COLUMNS = ("configuration", "training_seed", "model", "suite", "episodes", "successes", "success_rate",
                "collision_rate", "mean_min_clearance", "mean_curvature_sq")
RESAMPLES = 9999
RANDOM_SEED = 0


__all__ = ["aggregate", "iqm", "seed_rows", "suite_interval", "table"]


def seed_rows(episodes: list[dict], models: dict[str, tuple[str, int]]) -> list[dict]:
    """One ``SEED_COLUMNS`` row per (model, suite) of ``episodes`` whose policy is a key of ``models``
    (spec → (configuration, training seed)); ValueError naming a spec with no episodes."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for row in episodes:
        if row["policy"] in models:
            groups[row["policy"], row["suite"]].append(row)
    missing = sorted(set(models) - {policy for policy, _ in groups})
    if missing:
        raise ValueError(f"no benchmark episodes of {missing}; policies in the CSVs: "
                         f"{sorted({row['policy'] for row in episodes})}")
    suite_order = {suite: i for i, suite in enumerate(dict.fromkeys(row["suite"] for row in episodes))}
    out = []
    for (policy, suite), rows in sorted(groups.items(), key=lambda item: (models[item[0][0]], suite_order[item[0][1]])):
        configuration, seed = models[policy]
        success = np.array([row["outcome"] == "success" for row in rows])
        out.append({"configuration": configuration, "training_seed": seed, "model": policy.removeprefix("sb3:"),
                    "suite": suite, "episodes": len(rows), "successes": int(success.sum()),
                    "success_rate": round(float(success.mean()), 4),
                    "collision_rate": round(float(np.mean([row["outcome"] == "collision" for row in rows])), 4),
                    "mean_min_clearance": round(float(np.mean([float(row["min_clearance"]) for row in rows])), 4),
                    "mean_curvature_sq": round(float(np.mean([float(row["curvature_sq"]) for row in rows])), 4)})
    return out


def suite_interval(successes: list[int], episodes: list[int],
                   distinct_episodes: int | None = None) -> tuple[float, float, float]:
    """(mean success over seeds, 95 % low, high) of one configuration and suite, seed i having ``successes[i]``
    of ``episodes[i]``: the two-level bootstrap (seeds, then each drawn seed's episodes), widened to the exact
    interval of ``distinct_episodes`` (default one seed's episodes; ``paper-v1``: 6) at that rate
    (``baselines.bench.stats.seeds_success_interval``)."""
    per_seed = [np.r_[np.ones(s), np.zeros(n - s)] for s, n in zip(successes, episodes)]
    return seeds_success_interval(per_seed, distinct_episodes, shared_episodes=False)


def aggregate(matrix: np.ndarray, episodes: np.ndarray | None = None) -> dict[str, tuple[float, float, float]]:
    """IQM and mean of a (seeds × suites) success-rate matrix, each (point, 95 % low, high): resampling seeds
    (whole rows) and, with ``episodes`` (the matrix's episode counts, or one count for every cell), each drawn
    seed's episodes of every suite (a binomial draw at the cell's rate: rliable's stratified bootstrap)."""
    matrix = np.asarray(matrix, dtype=float)
    rng = np.random.default_rng(RANDOM_SEED)
    rows = rng.integers(len(matrix), size=(RESAMPLES, len(matrix)))
    drawn = matrix[rows]  # (B, seeds, suites)
    if episodes is not None:
        n = np.broadcast_to(np.asarray(episodes, dtype=np.int64), matrix.shape)[rows]
        drawn = rng.binomial(n, drawn) / n
    out = {}
    for name, func in (("iqm", lambda v, axis: stats.trim_mean(v, 0.25, axis=axis)), ("mean", np.mean)):
        point = float(func(matrix.ravel(), axis=-1))
        if len(matrix) < 2 and episodes is None:
            out[name] = (point, point, point)
            continue
        samples = func(drawn.reshape(RESAMPLES, -1), axis=-1)
        low, high = np.quantile(samples, [0.025, 0.975])
        out[name] = (point, min(float(low), point), max(float(high), point))
    return out


def read_csv(path: str | Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def table(rows: list[dict]) -> str:
    """Markdown of ``seeds.csv`` rows: per configuration × suite, then per configuration."""
    by_config: dict[str, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        by_config[row["configuration"]][row["suite"]].append(row)
    lines = ["| configuration | suite | seeds | episodes | success (mean over seeds × episodes) [95% bootstrap] "
             "| per seed | collision | mean clearance m | ∫κ² |", "|---|---|---|---|---|---|---|---|---|"]
    summary = ["| configuration | suites | seeds | IQM success [95% CI over seeds] "
               "| mean success [95% CI over seeds] |",
               "|---|---|---|---|---|"]
    for configuration, suites in by_config.items():
        seeds = sorted({int(r["training_seed"]) for group in suites.values() for r in group})
        for suite, group in suites.items():
            group = sorted(group, key=lambda r: int(r["training_seed"]))
            distinct = SUITE_VERSIONS[suite].distinct_episodes if suite in SUITE_VERSIONS else None
            mean, low, high = suite_interval([int(r["successes"]) for r in group], [int(r["episodes"]) for r in group],
                                             distinct)
            per_seed = " / ".join(f"{float(r['success_rate']):.2f}" for r in group)
            lines.append(f"| {configuration} | {suite} | {len(group)} | {sum(int(r['episodes']) for r in group)} | "
                         f"{mean:.3f} [{low:.3f}, {high:.3f}] | {per_seed} | "
                         f"{np.mean([float(r['collision_rate']) for r in group]):.3f} | "
                         f"{np.mean([float(r['mean_min_clearance']) for r in group]):.2f} | "
                         f"{np.mean([float(r['mean_curvature_sq']) for r in group]):.3f} |")
        complete = [seed for seed in seeds if all(any(int(r["training_seed"]) == seed for r in g)
                                                  for g in suites.values())]
        matrix = np.array([[next(float(r["success_rate"]) for r in suites[suite] if int(r["training_seed"]) == seed)
                            for suite in suites] for seed in complete])
        counts = np.array([[next(int(r["episodes"]) for r in suites[suite] if int(r["training_seed"]) == seed)
                            for suite in suites] for seed in complete])
        result = aggregate(matrix, counts)
        cells = [f"{p:.3f} [{lo:.3f}, {hi:.3f}]" for p, lo, hi in (result["iqm"], result["mean"])]
        summary.append(f"| {configuration} | {', '.join(suites)} | {len(complete)} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines) + "\n\n" + "\n".join(summary) + "\n"


def _atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    write(tmp)
    tmp.replace(path)


def parse_model(text: str) -> tuple[str, tuple[str, int]]:
    """``SPEC=CONFIG:SEED`` → (spec, (configuration, seed)); ValueError naming the text and the syntax."""
    spec, sep, rest = text.rpartition("=")
    configuration, colon, seed = rest.rpartition(":")
    if not (sep and colon and spec and configuration and seed.isdigit()):
        raise ValueError(f"--model {text!r} must look like SPEC=CONFIG:SEED, e.g. sb3:models/x.zip=ppo-lidar:0")
    return spec, (configuration, int(seed))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m train.seed_stats", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    seeds = sub.add_parser("seeds", help="episodes.csv → models/seeds.csv")
    seeds.add_argument("--episodes", nargs="+", required=True, type=Path)
    seeds.add_argument("--model", action="append", required=True, metavar="SPEC=CONFIG:SEED")
    seeds.add_argument("--out", type=Path, default=Path("models/seeds.csv"))
    tab = sub.add_parser("table", help="models/seeds.csv → Markdown")
    tab.add_argument("--seeds", type=Path, default=Path("models/seeds.csv"))
    tab.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    try:
        if args.command == "seeds":
            models = dict(parse_model(text) for text in args.model)
            for path in args.episodes:
                if not path.is_file():
                    raise ValueError(f"--episodes {str(path)!r} does not exist")
            rows = seed_rows([row for path in args.episodes for row in read_csv(path)], models)

            def write(tmp):
                with open(tmp, "w", newline="") as f:
                    writer = csv.DictWriter(f, fieldnames=SEED_COLUMNS)
                    writer.writeheader()
                    writer.writerows(rows)

            _atomic_write(args.out, write)
            print(f"wrote {args.out} ({len(rows)} rows)")
            return
        if not args.seeds.is_file():
            raise ValueError(f"--seeds {str(args.seeds)!r} does not exist")
        text = table(read_csv(args.seeds))
    except ValueError as error:
        parser.error(str(error))
    if args.out:
        _atomic_write(args.out, lambda tmp: Path(tmp).write_text(text))
    print(text)


if __name__ == "__main__":
    sys.exit(main())
