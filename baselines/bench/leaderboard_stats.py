"""The published tables from committed benchmark result files: rows with intervals, and paired verdicts.

    python -m baselines.bench.leaderboard_stats DIR_OR_EPISODES_CSV [...] [--pair A B ...]
                                               [--config NAME=SPEC,SPEC,... ...] [--out FILE.md]

``leaderboard_rows`` gives one row per (policy, suite) of benchmark episode rows (``episodes.csv``): success with
its exact (Clopper-Pearson) interval over the suite's distinct episodes (``paper-v1``: 6), or, for a
configuration flown by several training seeds, the two-level bootstrap of ``baselines.bench.stats``; failure rates;
smoothness, path length and clearance as medians over successful episodes; CPU decision times; the share of
steps a hybrid's guard flew. ``pairwise_verdicts`` gives, per pair of policies and suite, the exact McNemar test
on the episodes both flew, Holm-corrected across the pair's suites, the verdict ("A beats B", "B beats A" or
"tie" in the policies' names), and the medians of the metrics on the episodes both succeeded in. ``main`` writes
both as Markdown. Reads CSV only (nothing is unpickled).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from baselines.bench.stats import ALPHA, compare, paired_episodes, seeds_success_interval, success_interval
from baselines.bench.suites import SUITE_VERSIONS

#: ``leaderboard_rows`` columns.
LEADERBOARD_COLUMNS = ("policy", "suite", "split", "seeds", "episodes", "distinct_episodes", "success",
                       "success_low", "success_high", "interval", "threat_hit", "obstacle_edge_hit", "timeout",
                       "median_success_curvature_sq", "median_success_path_length_ratio",
                       "median_success_min_clearance", "decision_cpu_ms_p50", "decision_cpu_ms_p99_pooled",
                       "decision_cpu_ms_p99_episode_median", "guard_share")
#: The metrics ``pairwise_verdicts`` gives as medians on the episodes both policies succeeded in.
BOTH_SUCCEEDED_METRICS = ("curvature_sq", "path_length_ratio", "min_clearance")
#: ``pairwise_verdicts`` columns.
VERDICT_COLUMNS = ("a", "b", "suite", "pairs", "a_success", "b_success", "a_only", "b_only", "p", "p_holm",
                   "verdict", "both_succeeded",
                   *(f"{who}_median_{m}" for m in BOTH_SUCCEEDED_METRICS for who in ("a", "b")))


def read_csv(path: str | Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def load_results(paths: Iterable[str | Path]) -> tuple[list[dict], list[dict]]:
    """(episode rows, result rows) of benchmark outputs: each path an ``episodes.csv`` or a folder holding one
    (and its ``results.csv``, whose pooled decision-time p99 the episodes cannot give). ValueError naming a
    path with no episodes.csv."""
    episodes, results = [], []
    for path in map(Path, paths):
        folder = path if path.is_dir() else path.parent
        file = path / "episodes.csv" if path.is_dir() else path
        if not file.is_file():
            raise ValueError(f"{str(path)!r} is not an episodes.csv nor a folder holding one")
        episodes += read_csv(file)
        if (folder / "results.csv").is_file():
            results += read_csv(folder / "results.csv")
    return episodes, results


def _float(value) -> float:
    return math.nan if value in ("", None) else float(value)


def _median(values) -> float:
    values = [v for v in values if not math.isnan(v)]
    return float(np.median(values)) if values else math.nan


def _distinct(suite: str) -> int | None:
    suite_def = SUITE_VERSIONS.get(suite)
    return suite_def.distinct_episodes if suite_def is not None else None


def _success_cell(rows: list[dict], distinct: int | None) -> tuple[int, int, float]:
    """(successes, n, rate) over the distinct episodes: a suite whose presets ignore the seed counts each
    preset once (its success the majority of its repeats)."""
    won = [r["outcome"] == "success" for r in rows]
    if not distinct:
        return sum(won), len(won), float(np.mean(won))
    presets: dict[int, list[bool]] = {}
    for row, ok in zip(rows, won):
        presets.setdefault(int(row["episode"]) % distinct, []).append(ok)
    k = sum(np.mean(v) >= 0.5 for v in presets.values())
    return int(k), len(presets), float(np.mean([np.mean(v) for v in presets.values()]))


def leaderboard_rows(results: Sequence[Mapping], configurations: Mapping[str, tuple[str, int]] | None = None,
                     result_rows: Sequence[Mapping] = (), alpha: float = ALPHA) -> list[dict]:
    """One ``LEADERBOARD_COLUMNS`` row per (policy, suite) of benchmark episode rows ``results`` (first-appearance
    order). ``configurations`` maps policy specs to (configuration, training seed): those rows are pooled into one
    row per (configuration, suite) whose interval is the two-level bootstrap over seeds then episodes (seeds fly
    the same episodes). ``result_rows`` (results.csv) supply the pooled CPU p99 of single policies."""
    configurations = dict(configurations or {})
    groups: dict[tuple[str, str], dict[str, list[dict]]] = {}
    for row in results:
        name, _ = configurations.get(row["policy"], (row["policy"], 0))
        groups.setdefault((name, row["suite"]), {}).setdefault(row["policy"], []).append(row)
    pooled = {(r["policy"], r["suite"]): _float(r.get("decision_cpu_ms_p99_pooled", "")) for r in result_rows}
    out = []
    for (name, suite), by_policy in groups.items():
        rows = [r for group in by_policy.values() for r in group]
        n_rows = len(rows)
        distinct = _distinct(suite)
        if len(by_policy) == 1:
            k, n, rate = _success_cell(next(iter(by_policy.values())), distinct)
            low, high = success_interval(k, n, "exact", alpha)
            interval, p99 = "clopper-pearson", pooled.get((next(iter(by_policy)), suite), math.nan)
        else:
            per_seed = [[r["outcome"] == "success" for r in sorted(g, key=lambda r: int(r["episode"]))]
                        for g in by_policy.values()]
            shared = len({tuple(int(r["seed"]) for r in sorted(g, key=lambda r: int(r["episode"])))
                          for g in by_policy.values()}) == 1
            rate, low, high = seeds_success_interval(per_seed, distinct, shared_episodes=shared, alpha=alpha)
            n, interval, p99 = distinct or max(map(len, per_seed)), "two-level bootstrap", math.nan
        won = [r for r in rows if r["outcome"] == "success"]
        guarded = [r for r in rows if r.get("guard_steps", "") != ""]
        out.append({
            "policy": name, "suite": suite, "split": "+".join(dict.fromkeys(r.get("split", "") for r in rows)),
            "seeds": len(by_policy), "episodes": n_rows, "distinct_episodes": n, "success": rate,
            "success_low": low, "success_high": high, "interval": interval,
            "threat_hit": sum(r["collision"] == "threat" for r in rows) / n_rows,
            "obstacle_edge_hit": sum(r["collision"] in ("obstacle", "boundary") for r in rows) / n_rows,
            "timeout": sum(r["outcome"] == "timeout" for r in rows) / n_rows,
            **{f"median_success_{m}": _median([_float(r[m]) for r in won]) for m in BOTH_SUCCEEDED_METRICS},
            "decision_cpu_ms_p50": _median([_float(r.get("decision_cpu_ms_p50", "")) for r in rows]),
            "decision_cpu_ms_p99_pooled": p99,
            "decision_cpu_ms_p99_episode_median": _median([_float(r.get("decision_cpu_ms_p99", "")) for r in rows]),
            "guard_share": (sum(int(r["guard_steps"]) for r in guarded) / sum(int(r["steps"]) for r in guarded)
                            if guarded else math.nan),
        })
    return out


def pairwise_verdicts(results: Sequence[Mapping], pairs: Sequence[tuple[str, str]] | None = None,
                      alpha: float = ALPHA) -> list[dict]:
    """``VERDICT_COLUMNS`` rows: per pair of policies (default every pair, in first-appearance order) and suite
    both flew, ``baselines.bench.stats.compare`` on success (exact McNemar, Holm across the pair's suites) and the
    medians of ``BOTH_SUCCEEDED_METRICS`` on the episodes both succeeded in. ValueError for a pair that
    shares no episodes."""
    policies = list(dict.fromkeys(r["policy"] for r in results))
    pairs = list(itertools.combinations(policies, 2)) if pairs is None else list(pairs)
    out = []
    for a, b in pairs:
        comparison = compare(a, b, results, "success", alpha)
        shared = paired_episodes(a, b, results)
        for verdict in comparison.suites:
            both = [(x, y) for x, y in shared[verdict.suite] if x["outcome"] == y["outcome"] == "success"]
            row = {"a": a, "b": b, "suite": verdict.suite, "pairs": verdict.pairs, "a_success": verdict.a_value,
                   "b_success": verdict.b_value, "a_only": verdict.a_only, "b_only": verdict.b_only, "p": verdict.p,
                   "p_holm": verdict.p_holm, "verdict": verdict.verdict, "both_succeeded": len(both)}
            for m in BOTH_SUCCEEDED_METRICS:
                row[f"a_median_{m}"] = _median([_float(x[m]) for x, _ in both])
                row[f"b_median_{m}"] = _median([_float(y[m]) for _, y in both])
            out.append(row)
    return out


def _cell(value) -> str:
    if isinstance(value, float):
        return "–" if math.isnan(value) else f"{value:.3g}" if abs(value) < 1e-3 and value else f"{value:.3f}"
    return str(value)


def markdown(rows: Sequence[Mapping], columns: Sequence[str]) -> str:
    """``rows`` as a Markdown table of ``columns`` (floats to 3 decimals, NaN as –)."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_cell(row[c]) for c in columns) + " |" for row in rows]
    return "\n".join(lines)


def parse_configurations(texts: Sequence[str], known: Iterable[str]) -> dict[str, tuple[str, int]]:
    """``--config NAME=SPEC,SPEC,...`` values as ``leaderboard_rows``' configurations (spec -> (NAME, seed index)).
    ValueError naming the value for a malformed one, a spec with no episodes or a spec given twice."""
    known, out = set(known), {}
    for text in texts:
        name, sep, specs = text.partition("=")
        members = [s for s in specs.split(",") if s]
        if not sep or not name or not members:
            raise ValueError(f"--config {text!r}: expected NAME=SPEC,SPEC,... (policies as in episodes.csv)")
        for seed, spec in enumerate(members):
            if spec not in known:
                raise ValueError(f"--config {text!r} names {spec!r}, which has no episodes; policies: {sorted(known)}")
            if spec in out:
                raise ValueError(f"--config {text!r}: {spec!r} is already in configuration {out[spec][0]!r}")
            out[spec] = (name, seed)
    return out


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(prog="python -m baselines.bench.leaderboard_stats", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("paths", nargs="+", help="benchmark output folders or episodes.csv files")
    parser.add_argument("--pair", nargs=2, action="append", metavar=("A", "B"),
                        help="a pair of policies (as in episodes.csv) to test, repeatable (default: every pair)")
    parser.add_argument("--config", action="append", default=[], metavar="NAME=SPEC,SPEC,...",
                        help="pool these policies (one per training seed, in seed order) into one leaderboard row "
                             "NAME with the two-level bootstrap, repeatable; pairs still name single policies")
    parser.add_argument("--out", type=Path, help="write the Markdown here too")
    args = parser.parse_args(argv)
    try:
        episodes, results = load_results(args.paths)
        pairs = [tuple(pair) for pair in args.pair] if args.pair else None
        known = {r["policy"] for r in episodes}
        for pair in pairs or ():
            for name in pair:
                if name not in known:
                    raise ValueError(f"--pair names {name!r}, which has no episodes; policies: {sorted(known)}")
        configurations = parse_configurations(args.config, known)
    except ValueError as error:
        parser.error(str(error))
    text = (markdown(leaderboard_rows(episodes, configurations, result_rows=results), LEADERBOARD_COLUMNS) + "\n\n"
            + markdown(pairwise_verdicts(episodes, pairs), VERDICT_COLUMNS) + "\n")
    if args.out:
        tmp = args.out.with_name(f".{args.out.name}.tmp")
        tmp.write_text(text)
        tmp.replace(args.out)
    print(text)
    return text


if __name__ == "__main__":
    main()
