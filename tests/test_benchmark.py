"""The benchmark harness: runs every policy on every suite, reproducibly, and rejects bad input."""

import csv
import subprocess
import sys

import pytest

from baselines import benchmark
from baselines.policies import POLICIES
from baselines.suites import SUITES, get_suite


def _strip_timing(rows):
    return [{k: v for k, v in r.items() if k not in benchmark.TIMING_COLUMNS} for r in rows]


def test_every_policy_on_every_suite_writes_outputs(tmp_path):
    results = benchmark.run(["--policies", ",".join(POLICIES), "--suites", ",".join(SUITES), "--episodes", "2",
                             "--workers", "1", "--out", str(tmp_path), "--no-progress"])
    assert len(results) == len(POLICIES) * len(SUITES)
    with open(tmp_path / "results.csv") as f:
        header = next(csv.reader(f))
    assert tuple(header) == benchmark.RESULT_COLUMNS
    with open(tmp_path / "episodes.csv") as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == 2 * len(results)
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
    from baselines.suites import EVAL_SEEDS, TRAIN_SEEDS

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
    done = subprocess.run([sys.executable, "-m", "baselines.benchmark", *args, "--out", str(tmp_path / "x")],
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
