"""The benchmark harness: runs every policy on every suite, reproducibly, and rejects bad input."""

import csv
import subprocess
import sys

import numpy as np
import pytest

from baselines.agents.policies import POLICIES
from baselines.bench import benchmark
from baselines.bench.suites import SUITES, get_suite


def _strip_timing(rows):
    return [{k: v for k, v in r.items() if k not in benchmark.TIMING_COLUMNS} for r in rows]


def test_every_policy_on_every_suite_writes_outputs(tmp_path):
    results = benchmark.run(["--policies", ",".join(POLICIES), "--suites", ",".join(SUITES), "--episodes", "1",
                             "--workers", "1", "--out", str(tmp_path), "--no-progress"])  # cells of many: other tests
    assert len(results) == len(POLICIES) * len(SUITES)
    with open(tmp_path / "results.csv") as f:
        header = next(csv.reader(f))
    assert tuple(header) == benchmark.RESULT_COLUMNS
    with open(tmp_path / "episodes.csv") as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == len(results)
    assert {e["outcome"] for e in episodes} <= {"success", "collision", "timeout"}
    for name in ("summary.png", "latency.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_results_do_not_depend_on_worker_count():
    args = (["random", "route-follow"], ["static", "mixed"], 4)
    one = benchmark.run_benchmark(*args, workers=1, progress=False)
    two = benchmark.run_benchmark(*args, workers=2, progress=False)
    assert _strip_timing(one) == _strip_timing(two)
    assert _strip_timing(benchmark.aggregate(one)) == _strip_timing(benchmark.aggregate(two))


def test_suites_demand_avoidance():
    rows = benchmark.run_benchmark(["route-follow"], ["clear", "static", "dynamic"], 20, progress=False)
    rate = {r["suite"]: r["success_rate"] for r in benchmark.aggregate(rows)}
    assert rate["clear-v1"] >= 0.95
    assert rate["static-v1"] <= 0.2 and rate["dynamic-v1"] <= 0.2


def test_suite_seeds_are_disjoint_and_outside_training_ranges():
    from baselines.bench.suites import EVAL_SEEDS, TRAIN_SEEDS

    seen = set()
    for suite in SUITES.values():
        seeds = set(suite.seeds(1000))
        assert not seeds & seen
        assert min(seeds) >= max(EVAL_SEEDS) + 1 > max(TRAIN_SEEDS) + 1
        seen |= seeds


def test_wilson_interval():
    lo, hi = benchmark.wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-3) and hi == pytest.approx(0.5962, abs=1e-3)
    assert benchmark.wilson_interval(0, 10)[0] == 0.0
    assert benchmark.wilson_interval(10, 10)[1] == 1.0


@pytest.mark.parametrize("args, fragment", [
    (["--policies", "telepathy"], "unknown policy 'telepathy'; valid: random"),
    (["--suites", "lunar"], "unknown suite 'lunar'; valid: clear"),
    (["--episodes", "0"], "--episodes must be >= 1, got 0"),
    (["--workers", "0"], "--workers must be >= 1"),
    (["--policies", "sb3:/nonexistent/model.zip"], "/nonexistent/model.zip"),
])
def test_bad_input_exits_2_with_a_clear_message(args, fragment, tmp_path):
    done = subprocess.run([sys.executable, "-m", "baselines.bench.benchmark", *args, "--out", str(tmp_path / "x")],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert fragment in done.stderr
    assert not (tmp_path / "x").exists()  # stopped before any work


def test_unknown_suite_by_name():
    with pytest.raises(ValueError, match="valid: clear, static"):
        get_suite("nope")


def test_paper_policy_beats_route_follow_by_a_wide_margin():
    rows = benchmark.run_benchmark(["route-follow", "paper"], ["static", "dynamic"], 30, workers=2, progress=False)
    rate = {(r["policy"], r["suite"]): r for r in benchmark.aggregate(rows)}
    for suite in ("static-v1", "dynamic-v1"):
        paper, route = rate[("paper", suite)], rate[("route-follow", suite)]
        assert paper["success_rate"] - route["success_rate"] >= 0.6
        assert paper["success_ci_low"] > route["success_ci_high"]  # the intervals do not overlap


# --- aggregation, metrics and tables on hand-made data -----------------------------------------------
def _row(policy, suite, outcome, collision, clearance, k):
    """An episode row whose metrics are distinct, known functions of ``k``."""
    return {"policy": policy, "suite": suite, "episode": k, "seed": 100 + k, "outcome": outcome,
            "collision": collision, "steps": 10 + k, "return": float(k), "min_clearance": clearance,
            "episode_cost": 2.0 * k, "path_length_ratio": 1.0 + k / 10, "curvature_sq": k ** 2 / 100,
            "max_curvature": 0.5 * k, "route_deviation": 3.0 - k / 4, "rms_jerk": 7.0 * k,
            "decision_ms_p50": 0.1 * (k + 1), "decision_ms_p99": float(k * k + 1), "decision_ms_max": 50.0,
            "decision_ms_mean": 0.2 * (k + 1), "episode_s": 0.5 + k}


def _linear_percentile(values, q):
    """The q-th percentile with linear interpolation between closest ranks, by hand."""
    xs = sorted(values)
    pos = q / 100 * (len(xs) - 1)
    lo = int(pos)
    return xs[lo] + (pos - lo) * (xs[min(lo + 1, len(xs) - 1)] - xs[lo])


def _wilson_by_roots(successes, n, z=1.959963984540054):
    """The Wilson interval as the roots of (p̂ - p)² = z² p (1 - p) / n."""
    p_hat = successes / n
    a, b, c = 1 + z * z / n, -(2 * p_hat + z * z / n), p_hat * p_hat
    return tuple(sorted(np.roots([a, b, c]).real))


HAND = [  # policy A on suite s: 2 successes, 3 threat hits, an obstacle and a boundary hit, a timeout
    ("A", "s", "success", "", 3.0), ("A", "s", "collision", "threat", -0.4), ("A", "s", "collision", "threat", 2.0),
    ("A", "s", "timeout", "", 1.5), ("A", "s", "collision", "obstacle", 0.0), ("A", "s", "success", "", 4.0),
    ("A", "s", "collision", "boundary", 0.2), ("A", "s", "collision", "threat", 2.5),
    ("B", "s", "timeout", "", 1.0), ("B", "s", "timeout", "", 0.0), ("B", "s", "success", "", 5.0),
]


def test_aggregate_gives_exact_rates_interval_and_percentiles():
    rows = [_row(*spec, k) for k, spec in enumerate(HAND)]
    results = benchmark.aggregate(rows, requested=8)
    assert [(r["policy"], r["suite"]) for r in results] == [("A", "s"), ("B", "s")]
    for result, group in zip(results, (rows[:8], rows[8:])):
        assert set(result) == set(benchmark.RESULT_COLUMNS)
        n = len(group)
        successes = sum(r["outcome"] == "success" for r in group)
        low, high = _wilson_by_roots(successes, n)
        clearance = [r["min_clearance"] for r in group]
        expected = {
            "policy": group[0]["policy"], "suite": "s", "episodes": n, "complete": n == 8,
            "success_rate": successes / n, "success_ci_low": low, "success_ci_high": high,
            "collision_rate": sum(r["outcome"] == "collision" for r in group) / n,
            "threat_collision_rate": sum(r["collision"] == "threat" for r in group) / n,
            "obstacle_boundary_collision_rate": sum(r["collision"] in ("obstacle", "boundary") for r in group) / n,
            "timeout_rate": sum(r["outcome"] == "timeout" for r in group) / n,
            "mean_min_clearance": sum(clearance) / n, "p5_min_clearance": _linear_percentile(clearance, 5),
            "decision_ms_p50": _linear_percentile([r["decision_ms_p50"] for r in group], 50),
            "decision_ms_p99": _linear_percentile([r["decision_ms_p99"] for r in group], 99),
            **{f"mean_{key}": sum(r[key] for r in group) / n
               for key in ("path_length_ratio", "curvature_sq", "max_curvature", "route_deviation", "rms_jerk",
                           "episode_cost")},
        }
        for key, value in expected.items():
            if isinstance(value, float):
                assert result[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key
            else:
                assert result[key] == value, key
    a, b = results
    assert (a["success_rate"], a["collision_rate"], a["threat_collision_rate"]) == (0.25, 0.625, 0.375)
    assert (a["obstacle_boundary_collision_rate"], a["timeout_rate"]) == (0.25, 0.125)
    assert a["p5_min_clearance"] < a["mean_min_clearance"]
    assert b["success_rate"] == pytest.approx(1 / 3) and b["complete"] is False


def test_aggregate_without_requested_counts_every_row_complete():
    rows = [_row(*spec, k) for k, spec in enumerate(HAND)]
    assert [r["complete"] for r in benchmark.aggregate(rows)] == [True, True]


def test_wilson_interval_matches_the_quadratic_roots():
    for successes, n in ((1, 7), (3, 8), (17, 40), (6, 7)):
        assert benchmark.wilson_interval(successes, n) == pytest.approx(_wilson_by_roots(successes, n), abs=1e-12)


def _metrics(positions, route, dt=0.1):
    positions = np.asarray(positions, dtype=float)
    steps = np.diff(positions, axis=0)
    headings = np.concatenate([[np.arctan2(steps[0, 1], steps[0, 0])], np.arctan2(steps[:, 1], steps[:, 0])])
    velocities = np.vstack([steps[:1], steps]) / dt
    return benchmark._path_metrics(positions, headings, velocities, dt, np.asarray(route, dtype=float))


def test_path_metrics_of_a_straight_line():
    positions = np.stack([np.linspace(0, 10, 21), np.zeros(21)], axis=1)  # 10 m at constant speed
    # 20 m, 2 m to the side; every other vertex (the ones the deviation uses) beside a flown point
    route = np.stack([np.linspace(0, 20, 81), np.full(81, 2.0)], axis=1)
    m = _metrics(positions, route)
    assert m["path_length_ratio"] == pytest.approx(0.5)
    assert m["curvature_sq"] == 0.0 and m["max_curvature"] == 0.0
    assert m["route_deviation"] == pytest.approx(2.0)
    assert m["rms_jerk"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("start", [0.0, np.pi / 4], ids=["heading-pi/2-to-pi", "heading-crosses-pi"])
def test_path_metrics_of_a_circle_arc(start):
    radius, n = 5.0, 200
    theta = start + np.linspace(0, np.pi / 2, n + 1)  # a quarter circle, flown with the heading along its chords
    positions = radius * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    route = np.stack([np.linspace(0, 2 * np.pi * radius, 101), np.zeros(101)], axis=1)
    m = _metrics(positions, route)
    chord = 2 * radius * np.sin(np.pi / 4 / n)
    assert m["path_length_ratio"] == pytest.approx(n * chord / (2 * np.pi * radius))  # 1/4 of the route
    # the chords turn by pi/(2n) each: kappa = 1/R up to the chord/arc ratio, int kappa^2 ds = (pi/2)/R
    assert m["max_curvature"] == pytest.approx(1 / radius, rel=1e-4)
    assert m["curvature_sq"] == pytest.approx((np.pi / 2) / radius, rel=1e-2)


def test_markdown_table_prints_the_readme_columns():
    rows = [_row(*spec, k) for k, spec in enumerate(HAND)]
    table = benchmark.markdown_table(benchmark.aggregate(rows, requested=8)).splitlines()
    assert table[0] == ("| policy | suite | n | success [95% CI] | threat hit | obstacle/edge hit | timeout | "
                        "min clearance m (p5) | path length ratio | ∫κ² ds | decision ms p50 / p99 |")
    assert table[1] == "|" + "---|" * 11
    cells = [c.strip() for c in table[2].strip("|").split("|")]
    assert cells[:7] == ["A", "s", "8", "0.25 [0.07, 0.59]", "0.38", "0.25", "0.12"]
    assert cells[7] == "1.60 (-0.26)"  # mean 12.8 / 8; p5 at rank 0.35 between -0.4 and 0.0
    assert [c.strip() for c in table[3].strip("|").split("|")][2] == "3 (partial)"


def test_speed_report_per_policy():
    rows = [_row(*spec, k) for k, spec in enumerate(HAND)]
    a, b = benchmark.speed(rows)
    group = rows[:8]
    seconds = sum(0.5 + k for k in range(8))
    deciding = sum(0.2 * (k + 1) * (10 + k) for k in range(8)) / 1e3
    assert (a["policy"], a["episodes"], a["steps"]) == ("A", 8, sum(10 + k for k in range(8)))
    assert a["episode_s"] == pytest.approx(seconds / 8) and a["episodes_per_s"] == pytest.approx(8 / seconds)
    assert a["decision_ms_mean"] == pytest.approx(1e3 * deciding / a["steps"])
    assert a["decision_ms_p50"] == pytest.approx(_linear_percentile([r["decision_ms_p50"] for r in group], 50))
    assert a["decision_ms_p99"] == pytest.approx(_linear_percentile([r["decision_ms_p99"] for r in group], 99))
    assert a["policy_share"] == pytest.approx(deciding / seconds)
    assert b["episodes"] == 3
    table = benchmark.speed_table(rows).splitlines()
    assert table[0] == "| " + " | ".join(benchmark.SPEED_COLUMNS) + " |" and len(table) == 4


def test_wilson_interval_of_an_array_of_counts_matches_the_scalar_one():
    counts = np.arange(21)
    low, high = benchmark.wilson_interval(counts, 20)
    assert [(float(lo), float(hi)) for lo, hi in zip(low, high)] == [benchmark.wilson_interval(int(k), 20)
                                                                     for k in counts]
