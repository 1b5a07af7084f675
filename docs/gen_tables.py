"""The leaderboard, speed tables and result figures of the README and the docs, from the committed results.

    python docs/gen_tables.py           # rewrite the generated blocks and figures
    python docs/gen_tables.py --check   # exit 1, naming the files, if any block differs from the results

Reads the benchmark runs under ``docs/results/<run>/`` (``results.csv`` and ``episodes.csv.gz``, as
``uav-threat-bench`` writes them; the runs and their commands are listed in ``RUNS``), then rewrites the text
between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` in ``README.md`` (``leaderboard``),
``docs/leaderboard.md`` (``full-table``) and ``docs/performance.md`` (``speed-table``), and draws
``docs/figures/leaderboard.png`` (success heatmap and the collision / time-out split) and
``docs/figures/decision_time.png`` (per-episode decision time, log scale). It also rewrites
``docs/seed_stats.md`` from ``models/seeds.csv`` (``python -m train.seed_stats table``), so one command
refreshes every generated table.

The tables are built from a *results frame*: one mapping per policy × suite with at least ``RESULT_COLUMNS``.
Today's frame is the benchmark's own ``results.csv`` (success with its 95 % Wilson interval). Another interval
plugs in without touching the tables: ``with_intervals(frame, interval)`` recomputes the interval columns with
any ``interval(successes, n) -> (low, high)`` (an exact one, say), and a frame built elsewhere (a bootstrap over
training seeds and episodes) goes to the same functions as it is; ``leaderboard_markdown``'s ``interval_name``
says which interval the caption names.
"""

from __future__ import annotations

import argparse
import csv
import gzip
import math
import os
import re
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
FIGURES = ROOT / "docs" / "figures"
SEEDS = ROOT / "models" / "seeds.csv"
#: The committed benchmark runs, in table order, with the command each ran (``--workers 1``; the rows do not
#: depend on the worker count).
RUNS = {
    "classical": "--policies random,route-follow,paper,paper-literal,dwa,vo",
    "paper-multi": "--policies paper-multi",
    "models": "--policies sb3:models/ppo_continuous.zip,sb3:models/ppo_lidar.zip,"
              "sb3:models/ppo_candidate.zip,sb3:models/ppo_candidate_choice.zip",
    "models-0.4": "--policies sb3:models/ppo_lidar_mix.zip,sb3:models/ppo_candidate_multi.zip,"
                  "sb3:models/dagger_paper_multi.zip,sb3:models/ppo_dagger_finetune.zip",
}
#: The columns of the committed files that the generator reads: those ``uav-threat-bench`` 0.4 wrote. They are a
#: record of those runs, so the generator formats them itself rather than with the benchmark's current tables.
RESULT_COLUMNS = ("policy", "suite", "episodes", "complete", "success_rate", "success_ci_low", "success_ci_high",
                  "threat_collision_rate", "obstacle_boundary_collision_rate", "timeout_rate", "mean_min_clearance",
                  "p5_min_clearance", "mean_path_length_ratio", "mean_curvature_sq", "decision_ms_p50",
                  "decision_ms_p99")
EPISODE_COLUMNS = ("policy", "suite", "episode", "outcome", "collision", "steps", "decision_ms_p50",
                   "decision_ms_p99", "decision_ms_mean", "episode_s")
#: How the committed results.csv computed ``success_ci_low`` / ``success_ci_high``.
WILSON = "95 % Wilson interval"
_TEXT_COLUMNS = {"policy", "suite", "outcome", "collision", "complete"}
_INT_COLUMNS = {"episodes", "episode", "seed", "steps"}


# --- reading ------------------------------------------------------------------------------------------
def _typed(row: Mapping[str, str]) -> dict:
    """A CSV row with the benchmark's types back: ints, floats, ``complete`` as bool, ``collision`` None."""
    out: dict = {}
    for key, value in row.items():
        if key == "complete":
            out[key] = value == "True"
        elif key == "collision":
            out[key] = value or None
        elif key in _TEXT_COLUMNS:
            out[key] = value
        elif key in _INT_COLUMNS:
            out[key] = int(value)
        else:
            out[key] = float(value)
    return out


def _read_csv(path: Path) -> list[dict]:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", newline="", encoding="utf-8") as f:
        return [_typed(row) for row in csv.DictReader(f)]


def _load_runs(results_dir: Path, name: str, columns) -> list[dict]:
    """The rows of file ``name`` of every run in ``RUNS``, in order; ValueError naming a file that lacks
    ``columns``."""
    rows = []
    for run in RUNS:
        part = _read_csv(results_dir / run / name)
        missing = set(columns) - set(part[0]) if part else set(columns)
        if missing:
            raise ValueError(f"{results_dir / run / name} lacks columns {sorted(missing)}")
        rows += part
    return rows


def load_results(results_dir: Path = RESULTS) -> list[dict]:
    """The results frame of every run in ``RUNS`` (their ``results.csv`` rows, in order)."""
    return _load_runs(results_dir, "results.csv", RESULT_COLUMNS)


def load_episodes(results_dir: Path = RESULTS) -> list[dict]:
    """The episode rows of every run in ``RUNS`` (their ``episodes.csv.gz``), in order."""
    return _load_runs(results_dir, "episodes.csv.gz", EPISODE_COLUMNS)


# --- intervals ----------------------------------------------------------------------------------------
def with_intervals(results: Iterable[Mapping], interval) -> list[dict]:
    """``results`` with ``success_ci_low`` / ``success_ci_high`` recomputed as ``interval(successes, n)`` from each
    row's ``success_rate`` and ``episodes`` (e.g. an exact interval instead of the committed Wilson one)."""
    out = []
    for row in results:
        n = int(row["episodes"])
        low, high = interval(round(row["success_rate"] * n), n)
        out.append({**row, "success_ci_low": float(low), "success_ci_high": float(high)})
    return out


# --- tables -------------------------------------------------------------------------------------------
def label(policy: str) -> str:
    """A short policy name: ``sb3:models/NAME.zip`` -> ``NAME``; built-in names as they are."""
    match = re.fullmatch(r"sb3:(?:.*/)?([^/:]+)\.zip(?::.*)?", policy)
    return match.group(1) if match else policy


def _grid(results: Iterable[Mapping]) -> tuple[list[str], list[str], dict]:
    """Policies sorted by mean success over their suites (best first, ties in table order), suites in table
    order, and the rows by (policy, suite)."""
    results = list(results)
    by = {(r["policy"], r["suite"]): r for r in results}
    policies = list(dict.fromkeys(r["policy"] for r in results))
    suites = list(dict.fromkeys(r["suite"] for r in results))
    gaps = [(p, s) for p in policies for s in suites if (p, s) not in by]
    if gaps:
        raise ValueError(f"the results frame has no row for {gaps[:3]} (and {max(0, len(gaps) - 3)} more)")
    mean = {p: float(np.mean([by[p, s]["success_rate"] for s in suites])) for p in policies}
    policies.sort(key=lambda p: -mean[p])
    return policies, suites, by


def leaderboard_markdown(results: Iterable[Mapping], interval_name: str = WILSON) -> str:
    """Policy × suite success with its interval (``interval_name`` says which), policies by mean success (best
    first), as a Markdown table."""
    policies, suites, by = _grid(results)
    lines = ["| policy | " + " | ".join(s.removesuffix("-v1") for s in suites) + " | mean |",
             "|---|" + "---|" * (len(suites) + 1)]
    for p in policies:
        cells = [f"{by[p, s]['success_rate']:.2f} [{by[p, s]['success_ci_low']:.2f}, "
                 f"{by[p, s]['success_ci_high']:.2f}]" for s in suites]
        mean = np.mean([by[p, s]["success_rate"] for s in suites])
        lines.append(f"| `{label(p)}` | " + " | ".join(cells) + f" | {mean:.2f} |")
    n = sorted({int(r["episodes"]) for r in by.values()})
    lines.append("")
    lines.append(f"Success rate over {'/'.join(map(str, n))} episodes per cell [{interval_name}]; "
                 "suites are the `-v1` suites on their **validation** seeds (the seeds every run before 0.5 used, "
                 "development included); policies sorted by mean success.")
    return "\n".join(lines)


def full_table_markdown(results: Iterable[Mapping]) -> str:
    """Every headline column of every policy × suite, in run order: the benchmark's own Markdown table
    (``baselines.bench.benchmark.markdown_table``), whose columns the committed 0.4 results all have."""
    from baselines.bench.benchmark import markdown_table

    return markdown_table(list(results))


#: The columns of the speed table.
SPEED_COLUMNS = ("policy", "episodes", "steps", "s per episode", "episodes/s", "decision ms mean",
                 "decision ms p50 / p99", "policy share of episode time")


def speed_markdown(episodes: list[dict]) -> str:
    """Per policy (run order), over all its episodes: wall time per episode in its worker process, the mean
    decision time, the median of the per-episode p50 and the 99th percentile of the per-episode p99 decision
    times, and the share of the episode time spent in ``predict`` (the table ``uav-threat-bench`` 0.4 prints)."""
    lines = ["| " + " | ".join(SPEED_COLUMNS) + " |", "|" + "---|" * len(SPEED_COLUMNS)]
    for policy in dict.fromkeys(r["policy"] for r in episodes):
        group = [r for r in episodes if r["policy"] == policy]
        steps = sum(r["steps"] for r in group)
        seconds = sum(r["episode_s"] for r in group)
        deciding = sum(r["decision_ms_mean"] * r["steps"] for r in group) / 1e3
        p50 = float(np.median([r["decision_ms_p50"] for r in group]))
        p99 = float(np.percentile([r["decision_ms_p99"] for r in group], 99))
        lines.append("| " + " | ".join([
            policy, str(len(group)), str(steps), f"{seconds / len(group):.3f}", f"{len(group) / seconds:.1f}",
            f"{1e3 * deciding / steps:.3f}", f"{p50:.3f} / {p99:.2f}", f"{100 * deciding / seconds:.0f} %"]) + " |")
    return "\n".join(lines)


def demo_time_markdown(episodes: list[dict], per_cell: int | None = None, workers: int = 2) -> str:
    """What ``make demo``'s benchmark costs: the episode time of the first ``per_cell`` episodes of every
    policy × suite in the committed runs (``baselines.bench.demo.EPISODES`` by default), spread over ``workers``
    processes."""
    if per_cell is None:
        from baselines.bench.demo import EPISODES as per_cell
    seconds = sum(r["episode_s"] for r in episodes if r["episode"] < per_cell)
    cells = len({(r["policy"], r["suite"]) for r in episodes})
    return (f"its {cells * per_cell:,} episodes took {seconds / workers / 60:.1f} min on {workers} workers in the "
            f"committed runs (the first {per_cell} episodes of each cell, on the project's shared 2-core machine "
            "under load), plus the model loads and the GIFs.")


# --- figures ------------------------------------------------------------------------------------------
def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path) -> None:
    """Write ``fig`` as a PNG and close it."""
    fig.savefig(path, dpi=100, format="png")
    _pyplot().close(fig)


def leaderboard_figure(results: Iterable[Mapping],
                       title: str = "success rate [95 % interval], sorted by mean over suites"):
    """Heatmap of success (its interval printed in each cell), policies by mean success, and beside it each
    policy's outcomes over all suites: success, threat hit, obstacle/edge hit, time-out."""
    plt = _pyplot()

    policies, suites, by = _grid(results)
    success = np.array([[by[p, s]["success_rate"] for s in suites] for p in policies])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(16, 0.48 * len(policies) + 1.8),
                                 gridspec_kw={"width_ratios": [len(suites), 3.2]})
    image = ax.imshow(success, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    for i, p in enumerate(policies):
        for j, s in enumerate(suites):
            r = by[p, s]
            ax.text(j, i, f"{r['success_rate']:.2f}\n[{r['success_ci_low']:.2f}, {r['success_ci_high']:.2f}]",
                    ha="center", va="center", fontsize=7,
                    color="white" if not 0.12 <= r["success_rate"] <= 0.88 else "black")
    ax.set_xticks(range(len(suites)), [s.rsplit("-", 1)[0] for s in suites])
    ax.set_yticks(range(len(policies)), [label(p) for p in policies])
    ax.xaxis.tick_top()
    ax.set_title(title, pad=22)
    fig.colorbar(image, ax=ax, fraction=0.025, pad=0.01)

    parts = (("success_rate", "success", "#4caf50"), ("threat_collision_rate", "threat hit", "#e53935"),
             ("obstacle_boundary_collision_rate", "obstacle / edge hit", "#8e24aa"),
             ("timeout_rate", "time-out", "#fb8c00"))
    left = np.zeros(len(policies))
    y = np.arange(len(policies))
    for key, name, colour in parts:
        share = np.array([np.mean([by[p, s][key] for s in suites]) for p in policies])
        bx.barh(y, share, left=left, color=colour, label=name, height=0.7)
        left += share
    bx.set_yticks(y, [])  # the rows of the heatmap beside it
    bx.set_ylim(len(policies) - 0.5, -0.5)
    bx.set_xlim(0, 1)
    bx.set_title("outcomes, mean over suites", pad=22)
    bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=2, fontsize=8, frameon=False)
    fig.tight_layout()
    return fig


def decision_time_figure(episodes: list[dict], results: Iterable[Mapping]):
    """Per-episode median and 99th-percentile decision time of every policy as box plots with the episodes as
    points (log scale), policies in the leaderboard's order."""
    plt = _pyplot()

    policies, _, _ = _grid(results)
    extra = sorted({r["policy"] for r in episodes} - set(policies))
    if extra:
        raise ValueError(f"episodes of policies not in the results frame: {extra}")
    empty = [p for p in policies if not any(r["policy"] == p for r in episodes)]
    if empty:
        raise ValueError(f"no episodes for {empty}")
    fig, ax = plt.subplots(figsize=(9, 0.5 * len(policies) + 1.6))
    y = np.arange(len(policies))
    rng = np.random.default_rng(0)  # jitter of the points only
    for key, shift, colour, name in (("decision_ms_p50", -0.19, "#1e88e5", "per-episode median"),
                                     ("decision_ms_p99", 0.19, "#e53935", "per-episode 99th percentile")):
        data = [np.array([r[key] for r in episodes if r["policy"] == p]) for p in policies]
        for i, d in enumerate(data):
            ax.scatter(d, i + shift + rng.uniform(-0.12, 0.12, d.size), s=2, alpha=0.25, color=colour,
                       linewidths=0)
        ax.boxplot(data, positions=y + shift, widths=0.3, orientation="horizontal", showfliers=False,
                   medianprops={"color": colour}, boxprops={"color": "#333333"})
        ax.scatter([], [], s=12, color=colour, label=name)
    ax.set_yticks(y, [label(p) for p in policies])
    ax.set_ylim(len(policies) - 0.5, -0.5)
    ax.set_xscale("log")
    ax.set_xlabel("decision time per predict() [ms], wall clock, log scale")
    ax.set_title(f"decision time, {math.floor(len(episodes) / len(policies))} episodes per policy")
    ax.grid(axis="x", alpha=0.3, which="both")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


# --- the sealed test split ------------------------------------------------------------------------------
#: The benchmark run on the sealed test seeds that the headline table comes from.
TEST_RUN = ROOT / "results" / "test-0.5-300"
#: The comparisons the headline states, each an exact McNemar test on the same episodes, Holm across suites.
TEST_PAIRS = (("paper-multi", "dwa"), ("paper-multi", "paper-multi-noguard"), ("paper-multi", "paper"),
              ("dwa", "vo"))


def _success_cell(row: Mapping) -> str:
    """A ``leaderboard_rows`` row's success as "0.97 [0.94, 0.99]"."""
    return f"{float(row['success']):.2f} [{float(row['success_low']):.2f}, {float(row['success_high']):.2f}]"


def test_split_markdown(run: Path | Sequence[Path] = TEST_RUN, pairs=TEST_PAIRS) -> str:
    """The headline: success [exact 95 % interval] per policy × suite of the test-split run(s), and every paired
    verdict of ``pairs`` that is not a tie (``baselines.bench.leaderboard_stats``). A cell a policy did not fly
    is "–" (and the policy's mean is over the suites it flew)."""
    from baselines.bench.leaderboard_stats import leaderboard_rows, load_results, pairwise_verdicts

    episodes, results = load_results([run] if isinstance(run, Path) else list(run))
    rows = leaderboard_rows(episodes, result_rows=results)
    suites = list(dict.fromkeys(r["suite"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    cell = {(r["policy"], r["suite"]): r for r in rows}
    mean = {p: float(np.mean([float(cell[p, s]["success"]) for s in suites if (p, s) in cell])) for p in policies}
    policies.sort(key=lambda p: -mean[p])
    lines = ["| policy | " + " | ".join(s.rsplit("-", 1)[0] for s in suites) + " | mean |",
             "|---|" + "---|" * (len(suites) + 1)]
    for p in policies:
        cells = [_success_cell(cell[p, s]) if (p, s) in cell else "–" for s in suites]
        lines.append(f"| `{label(p)}` | " + " | ".join(cells) + f" | {mean[p]:.2f} |")
    n = sorted({int(r["episodes"]) for r in rows})
    lines += ["", f"Success over {'/'.join(map(str, n))} episodes per cell of the sealed **test** split "
              f"[95 % exact Clopper–Pearson interval]; suites {', '.join(f'`{s}`' for s in suites)}. Paired "
              "verdicts (exact McNemar on the same episodes, Holm-corrected across the suites):"]
    verdicts = pairwise_verdicts(episodes, pairs=list(pairs))
    for a, b in pairs:
        won = [v for v in verdicts if (v["a"], v["b"]) == (a, b) and v["verdict"] != "tie"]
        said = "; ".join(f"{v['verdict']} on `{v['suite']}` ({v['a_only']} vs {v['b_only']} episodes only one "
                         f"succeeded in, p_Holm = {float(v['p_holm']):.3g})" for v in won)
        lines.append(f"* `{a}` vs `{b}`: " + (said + "; a tie on every other suite" if won
                                              else "a tie on every suite"))
    return "\n".join(lines)


#: The agents' run on the same test seeds (the first 100 of each suite's test split) and its configurations:
#: each configuration's training seeds, in seed order, pooled with the two-level bootstrap.
AGENT_RUNS = (ROOT / "results" / "test-0.5-agents", ROOT / "results" / "test-0.5-agents-rescaled",
              ROOT / "results" / "test-0.5-agents-cmulti-s34", ROOT / "results" / "test-0.5-agents-dagger-s3",
              ROOT / "results" / "test-0.5-agents-dagger-s4", ROOT / "results" / "test-0.5-agents-fast-s1")
#: Cells a run holds that a later run supersedes (its suites, by run), left out of the tables: the first run flew
#: paper-v2, crossing-v1 and fast-v1 with the relative threat velocities on the suite's scale, not the model's
#: (``observation_speed_range`` fixed it; the second run flew them again).
AGENT_SUPERSEDED = {AGENT_RUNS[0]: ("paper-v2", "crossing-v1", "fast-v1")}
AGENT_CONFIGS = {
    "ppo_candidate_multi": ("sb3:models/ppo_candidate_multi.zip",
                            *(f"sb3:models/seeds/ppo_candidate_multi_s{seed}.zip" for seed in range(1, 5))),
    "ppo_dagger_finetune": ("sb3:models/ppo_dagger_finetune.zip",
                            *(f"sb3:models/seeds/ppo_dagger_finetune_s{seed}.zip" for seed in range(1, 5))),
    "fast_ppo_10m": ("sb3:models/fast_ppo_10m.zip", "sb3:models/seeds/fast_ppo_10m_s1.zip"),
}
#: Each configuration's seeds against the planner it is measured by (paired, on the episodes both flew).
AGENT_PAIRS = (("ppo_candidate_multi", "paper-multi"), ("ppo_dagger_finetune", "paper-multi-noguard"),
               ("ppo_dagger_finetune", "dwa"))


def config_episodes(run: Path | Sequence[Path], configs: Mapping[str, Sequence[str]], superseded=AGENT_SUPERSEDED,
                    suites: Sequence[str] | None = None) -> tuple[dict, list[dict]]:
    """The configurations' members ({model spec: (configuration, training seed)}) and the episode rows of ``run``
    (one run or several) that they flew (on ``suites`` if given), without the suites ``superseded`` drops by run;
    ValueError if two runs hold the same (policy, suite, episode)."""
    from baselines.bench.leaderboard_stats import load_results

    members = {spec: (name, seed) for name, specs in configs.items() for seed, spec in enumerate(specs)}
    episodes = []
    for path in [run] if isinstance(run, Path) else run:
        dropped = superseded.get(path, ())
        episodes += [row for row in load_results([path])[0] if row["suite"] not in dropped
                     and row["policy"] in members and (suites is None or row["suite"] in suites)]
    cells = [(row["policy"], row["suite"], row["episode"]) for row in episodes]
    if len(set(cells)) < len(cells):
        raise ValueError("two runs hold the same (policy, suite, episode): supersede one's suites")
    return members, episodes


def agents_test_markdown(run: Path | Sequence[Path] = AGENT_RUNS, planners: Path = TEST_RUN, configs=AGENT_CONFIGS,
                         pairs=AGENT_PAIRS, superseded=AGENT_SUPERSEDED, suites: Sequence[str] | None = None) -> str:
    """The agents on the test split (one run or several): success [two-level bootstrap over training seeds, then
    episodes; exact for one seed] per configuration × suite, and per training seed the paired verdicts of
    ``pairs`` (exact McNemar on the same episodes, Holm across the suites): against a planner of ``planners``,
    or against another configuration's training seed of the same number. Only the episodes of ``configs``'
    models count (on ``suites`` if given); ``superseded``: the suites of a run that a later run flew again, left
    out."""
    from baselines.bench.leaderboard_stats import leaderboard_rows, load_results, pairwise_verdicts

    members, episodes = config_episodes(run, configs, superseded, suites)
    flown = {(r["suite"], int(r["seed"]), int(r["episode"])) for r in episodes}
    planner_episodes = [r for r in load_results([planners])[0]
                        if (r["suite"], int(r["seed"]), int(r["episode"])) in flown]
    rows = leaderboard_rows(episodes, members)
    from baselines.bench.suites import SUITE_VERSIONS

    suites = sorted(dict.fromkeys(r["suite"] for r in rows), key=lambda s: SUITE_VERSIONS[s].index)
    cell = {(r["policy"], r["suite"]): r for r in rows}
    lines = ["| configuration | seeds | " + " | ".join(s.rsplit("-", 1)[0] for s in suites) + " | mean |",
             "|---|---|" + "---|" * (len(suites) + 1)]
    for name in configs:
        cells = [_success_cell(cell[name, s]) for s in suites]
        mean = float(np.mean([float(cell[name, s]["success"]) for s in suites]))
        lines.append(f"| `{name}` | {cell[name, suites[0]]['seeds']} | " + " | ".join(cells) + f" | {mean:.2f} |")
    n = sorted({int(r["distinct_episodes"]) for r in rows})
    lines += ["", f"Success over the first {'/'.join(map(str, n))} episodes of each suite's **test** split, every "
              "training seed on the same episodes [95 % interval: two-level bootstrap, seeds then episodes; exact "
              "Clopper–Pearson for one seed]. Paired verdicts per training seed against a planner on the same "
              "episodes (exact McNemar, Holm-corrected across the suites):"]
    both = episodes + planner_episodes
    for name, planner in pairs:
        said = []
        for seed, spec in enumerate(configs[name]):
            if planner in configs and seed >= len(configs[planner]):
                continue
            other = configs[planner][seed] if planner in configs else planner
            verdicts = [v for v in pairwise_verdicts(both, pairs=[(spec, other)]) if v["verdict"] != "tie"]
            ways = {way: [f"{v['suite'].rsplit('-', 1)[0]} ({v['a_only']}–{v['b_only']})" for v in verdicts
                          if v["verdict"].startswith(spec) == (way == "wins")] for way in ("wins", "loses")}
            said.append(f"seed {seed} " + ("; ".join(f"{way} {', '.join(got)}" for way, got in ways.items() if got)
                                           or "ties everywhere"))
        against = "its seed of the same number" if planner in configs else "the planner"
        lines.append(f"* `{name}` vs `{planner}` (episodes only the agent / only {against} succeeded in): "
                     + "; ".join(said) + "; a tie on every other suite")
    return "\n".join(lines)


#: The disturbed suites on the test split, against multi-v1 (their clean twin): the planners, and two agents (on
#: late-v1 flown once they could keep their own observation scale, ``observation_range``).
DISTURBED_RUNS = (ROOT / "results" / "test-0.5-disturbed", ROOT / "results" / "test-0.5-disturbed-agents",
                  ROOT / "results" / "test-0.5-disturbed-agents-late")
DISTURBED_PAIRS = (("paper-multi", "dwa"), ("paper-multi", "paper-multi-noguard"), ("dwa", "vo"))

#: ``ppo_candidate_multi`` trained with domain randomisation over the disturbances (``disturbances=[none, wind,
#: noise, latency]``) against the same configuration trained clean, five seeds each, on multi-v1 and its three
#: disturbed twins; seed 0 clean on multi-v1 was flown twice (the agents' run and the disturbed agents' run), the
#: second copy is left out.
DR_SUITES = ("multi-v1", "windy-v1", "noisy-v1", "late-v1")
DR_RUNS = (*AGENT_RUNS, *DISTURBED_RUNS[1:], ROOT / "results" / "test-0.5-disturbed-cmulti-s12",
           ROOT / "results" / "test-0.5-disturbed-cmulti-s34", ROOT / "results" / "test-0.5-disturbed-dr-s012",
           ROOT / "results" / "test-0.5-disturbed-dr-s34")
DR_SUPERSEDED = {DISTURBED_RUNS[1]: ("multi-v1",)}
DR_CONFIGS = {"ppo_candidate_multi_dr": tuple(f"sb3:models/seeds/ppo_candidate_multi_dr_s{seed}.zip"
                                              for seed in range(5)),
              "ppo_candidate_multi": AGENT_CONFIGS["ppo_candidate_multi"]}
DR_PAIRS = (("ppo_candidate_multi_dr", "ppo_candidate_multi"), ("ppo_candidate_multi_dr", "paper-multi"),
            ("ppo_candidate_multi", "paper-multi"))
#: Every agent configuration of the headline table, all its training seeds, on the same four suites (the
#: raw-control agents' seeds 1-4 and fast_ppo_10m flew the disturbed suites in a run of their own, its seed 1
#: in another).
DISTURBED_AGENT_RUNS = (*DR_RUNS, ROOT / "results" / "test-0.5-disturbed-agents-seeds",
                        ROOT / "results" / "test-0.5-disturbed-fast-s1")


# --- the test split's figures ---------------------------------------------------------------------------
def frame(rows: Iterable[Mapping]) -> list[dict]:
    """``leaderboard_stats.leaderboard_rows`` rows as a results frame (the columns ``leaderboard_figure`` draws),
    suites in ``SUITE_VERSIONS`` order; a configuration pooled over training seeds says how many."""
    from baselines.bench.suites import SUITE_VERSIONS

    out = [{"policy": r["policy"] + (f" ({r['seeds']} seeds)" if int(r["seeds"]) > 1 else ""), "suite": r["suite"],
            "episodes": int(r["distinct_episodes"]),
            "success_rate": float(r["success"]), "success_ci_low": float(r["success_low"]),
            "success_ci_high": float(r["success_high"]), "threat_collision_rate": float(r["threat_hit"]),
            "obstacle_boundary_collision_rate": float(r["obstacle_edge_hit"]), "timeout_rate": float(r["timeout"])}
           for r in rows]
    return sorted(out, key=lambda r: SUITE_VERSIONS[r["suite"]].index)


def agents_frame(planners: Path, run: Sequence[Path], configs: Mapping[str, Sequence[str]],
                 superseded=AGENT_SUPERSEDED, suites: Sequence[str] | None = None) -> list[dict]:
    """The frame of the planners of ``planners`` and the configurations ``configs`` (pooled over their training
    seeds, from ``run``: ``config_episodes``)."""
    from baselines.bench.leaderboard_stats import leaderboard_rows, load_results

    members, episodes = config_episodes(run, configs, superseded, suites)
    return frame(leaderboard_rows(load_results([planners])[0]) + leaderboard_rows(episodes, members))


def test_frame() -> list[dict]:
    """The headline figure's frame: the planners of ``TEST_RUN`` and the configurations of ``AGENT_CONFIGS`` on
    the default suites' test split."""
    return agents_frame(TEST_RUN, AGENT_RUNS, AGENT_CONFIGS)


def disturbed_frame() -> list[dict]:
    """The disturbed suites' figure frame: the planners of ``DISTURBED_RUNS`` and every configuration of
    ``AGENT_CONFIGS`` and ``DR_CONFIGS`` on multi-v1 and its disturbed twins' test split."""
    return agents_frame(DISTURBED_RUNS[0], DISTURBED_AGENT_RUNS, {**AGENT_CONFIGS, **DR_CONFIGS}, DR_SUPERSEDED,
                        DR_SUITES)


#: What the test split's figures say their intervals are
TEST_FIGURE_TITLE = ("test split: success [95 % interval: exact, or a two-level bootstrap over training seeds],\n"
                     "sorted by mean over suites")


# --- blocks -------------------------------------------------------------------------------------------
def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the lines between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` replaced by ``body``."""
    pattern = re.compile(rf"(<!-- BEGIN {re.escape(name)} [^>]*-->\n)(.*?)(<!-- END {re.escape(name)} -->)", re.S)
    found = pattern.findall(text)
    if len(found) != 1:
        raise ValueError(f"expected one <!-- BEGIN {name} ... --> / <!-- END {name} --> pair, found {len(found)}")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(3), text)


def blocks(results: list[dict], episodes: list[dict]) -> dict[Path, dict[str, str]]:
    """The generated text of every block, by file and block name."""
    test, agents = test_split_markdown(), agents_test_markdown()  # each shown twice, computed once
    return {
        ROOT / "README.md": {"test-leaderboard": test, "test-agents": agents,
                             "demo-time": demo_time_markdown(episodes)},
        ROOT / "docs" / "leaderboard.md": {"test-leaderboard": test, "test-agents": agents,
                                           "leaderboard": leaderboard_markdown(results),
                                           "full-table": full_table_markdown(results)},
        ROOT / "docs" / "performance.md": {"speed-table": speed_markdown(episodes)},
        ROOT / "docs" / "disturbances.md": {
            "test-disturbed": test_split_markdown(DISTURBED_RUNS, DISTURBED_PAIRS),
            "test-disturbed-agents": agents_test_markdown(DISTURBED_AGENT_RUNS, DISTURBED_RUNS[0], AGENT_CONFIGS,
                                                          AGENT_PAIRS, DR_SUPERSEDED, DR_SUITES),
            "test-dr": agents_test_markdown(DR_RUNS, DISTURBED_RUNS[0], DR_CONFIGS, DR_PAIRS, DR_SUPERSEDED,
                                            DR_SUITES)},
    }


def seed_table(seeds_csv: Path = SEEDS) -> str:
    """``docs/seed_stats.md``: the across-seed table of ``models/seeds.csv`` (``train.seed_stats``'s ``table``)."""
    from train import seed_stats

    return seed_stats.table(seed_stats.read_csv(seeds_csv))


def render(results: list[dict], episodes: list[dict]) -> dict[Path, str]:
    """Every generated file as it should read: the files with generated blocks, and ``docs/seed_stats.md``."""
    out = {}
    for path, named in blocks(results, episodes).items():
        text = path.read_text(encoding="utf-8")
        for name, body in named.items():
            text = replace_block(text, name, body)
        out[path] = text
    out[ROOT / "docs" / "seed_stats.md"] = seed_table()
    return out


def _write_atomically(path: Path, write) -> None:
    """``write(tmp)`` to a temporary file next to ``path``, then rename it onto ``path``."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a block is out of date")
    args = parser.parse_args(argv)
    results, episodes = load_results(), load_episodes()
    stale = []
    for path, text in render(results, episodes).items():
        if path.read_text(encoding="utf-8") != text:
            stale.append(path)
            if not args.check:
                _write_atomically(path, lambda tmp, text=text: tmp.write_text(text, encoding="utf-8"))
    if args.check:
        for path in stale:
            print(f"out of date: {path.relative_to(ROOT)} (run python docs/gen_tables.py)", file=sys.stderr)
        return 1 if stale else 0
    FIGURES.mkdir(exist_ok=True)
    _write_atomically(FIGURES / "leaderboard.png", lambda tmp: save(leaderboard_figure(results), tmp))
    _write_atomically(FIGURES / "decision_time.png", lambda tmp: save(decision_time_figure(episodes, results), tmp))
    for name, rows in (("test_leaderboard.png", test_frame()), ("test_disturbed.png", disturbed_frame())):
        _write_atomically(FIGURES / name, lambda tmp, rows=rows: save(leaderboard_figure(rows, TEST_FIGURE_TITLE), tmp))
    for path in stale:
        print(f"rewrote {path.relative_to(ROOT)}")
    print(f"drew {FIGURES.relative_to(ROOT)}/leaderboard.png, decision_time.png, test_leaderboard.png, "
          "test_disturbed.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
