"""The benchmark protocol: ``--split`` chooses the seeds, says which, and rejects what is not one; the metric columns
are medians over successful episodes and CPU decision times."""

import csv
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from baselines.bench import benchmark
from baselines.bench.suites import get_suite


def test_the_default_split_is_test_and_each_row_says_its_split(tmp_path):
    results = benchmark.run(["--policies", "route-follow", "--suites", "static,paper-v1", "--episodes", "2",
                             "--workers", "1", "--out", str(tmp_path), "--no-progress"])
    with open(tmp_path / "episodes.csv") as f:
        episodes = list(csv.DictReader(f))
    assert [int(e["seed"]) for e in episodes[:2]] == get_suite("static").seeds(2, split="test")
    assert {e["split"] for e in episodes} == {"test"} and {r["split"] for r in results} == {"test"}
    assert [r["suite"] for r in results] == ["static-v1", "paper-v1"]


def test_split_validation_flies_the_development_seeds():
    rows = benchmark.run_benchmark(["route-follow"], ["static"], 2, progress=False, split="validation")
    assert [r["seed"] for r in rows] == get_suite("static").seeds(2) and {r["split"] for r in rows} == {"validation"}
    assert benchmark.aggregate(rows)[0]["split"] == "validation"


def test_an_unknown_split_exits_2_naming_the_choices(tmp_path):
    done = subprocess.run([sys.executable, "-m", "baselines.bench.benchmark", "--split", "holdout", "--out",
                           str(tmp_path / "x")], capture_output=True, text=True)
    assert done.returncode == 2 and "invalid choice: 'holdout'" in done.stderr
    assert "'train', 'validation', 'test'" in done.stderr and not (tmp_path / "x").exists()


def test_run_benchmark_refuses_an_unknown_split_before_any_episode():
    with pytest.raises(ValueError, match="unknown split 'dev'; valid: train, validation, test"):
        benchmark.run_benchmark(["route-follow"], ["static"], 1, progress=False, split="dev")


def test_tuning_never_reads_the_test_split(tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
    import tune_reactive

    with pytest.raises(SystemExit) as stop:
        tune_reactive.main(["dwa", "--grid", "horizon=2", "--split", "test", "--episodes", "1"])
    assert stop.value.code == 2
    with pytest.raises(ValueError, match="test is sealed"):
        tune_reactive.evaluate("dwa", None, ["static"], 1, split="test")


# --- metric columns --------------------------------------------------------------------------------
def _row(outcome, curvature, clearance, cpu_samples, k):
    ms = np.asarray(cpu_samples, dtype=float)
    return {"policy": "p", "suite": "s-v1", "split": "test", "episode": k, "seed": k, "outcome": outcome,
            "collision": "" if outcome == "success" else "threat", "steps": 10, "return": 0.0,
            "min_clearance": clearance, "episode_cost": 0.0, "path_length_ratio": 1.0 + k, "curvature_sq": curvature,
            "max_curvature": 0.1, "route_deviation": 0.0, "rms_jerk": 0.0, "decision_ms_p50": 1.0,
            "decision_ms_p99": 2.0, "decision_ms_max": 2.0, "decision_ms_mean": 1.0, "episode_s": 0.1,
            "decision_cpu_ms_p50": float(np.percentile(ms, 50)), "decision_cpu_ms_p99": float(np.percentile(ms, 99)),
            "decision_cpu_ms": ms}


def test_smoothness_path_and_clearance_are_medians_over_successful_episodes():
    rows = [_row("success", 0.2, 1.0, [1], 0), _row("success", 0.4, 2.0, [1], 1), _row("success", 500.0, 3.0, [1], 2),
            _row("collision", 0.0, -0.4, [1], 3), _row("collision", 0.0, -0.3, [1], 4)]
    (result,) = benchmark.aggregate(rows)
    assert result["median_success_curvature_sq"] == 0.4  # the outlier and the cut-short failures left out
    assert result["median_success_min_clearance"] == 2.0 and result["median_success_path_length_ratio"] == 2.0
    assert result["mean_curvature_sq"] == pytest.approx(500.6 / 5)  # the mean it replaces in the tables
    (none,) = benchmark.aggregate(rows[3:])
    assert math.isnan(none["median_success_curvature_sq"])


def test_decision_time_pooled_p99_and_the_median_of_per_episode_p99():
    # one slow episode: the pooled p99 sees its decisions, the median of per-episode p99 does not
    fast = [_row("success", 0.1, 1.0, np.full(100, 1.0), k) for k in range(4)]
    slow = _row("success", 0.1, 1.0, np.r_[np.full(50, 1.0), np.full(50, 9.0)], 4)
    (result,) = benchmark.aggregate(fast + [slow])
    assert result["decision_cpu_ms_p99_episode_median"] == 1.0
    pooled = np.r_[np.full(450, 1.0), np.full(50, 9.0)]
    assert result["decision_cpu_ms_p99_pooled"] == np.percentile(pooled, 99) == 9.0
    assert result["decision_cpu_ms_p50"] == 1.0
    # rows read back from CSV carry no samples: no pooled p99 rather than a wrong one
    for row in fast + [slow]:
        del row["decision_cpu_ms"]
    assert math.isnan(benchmark.aggregate(fast + [slow])[0]["decision_cpu_ms_p99_pooled"])


class _Sleeper:
    """Route-follow that sleeps 20 ms per decision: wall time, not CPU time."""

    def __init__(self, env):
        from baselines.planners.control import RouteFollowPolicy

        self.inner = RouteFollowPolicy(env)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        time.sleep(0.02)
        return self.inner.predict(obs, state, episode_start, deterministic)


def test_decision_time_columns_count_cpu_time_of_the_deciding_thread():
    import gymnasium as gym

    from uav_threat_env import ENV_ID

    suite = get_suite("clear")
    env = gym.make(ENV_ID, **suite.env_kwargs(0), max_episode_steps=5)
    row = benchmark.run_episode("sleeper", "clear", 0, suite.seeds(1)[0], policy=_Sleeper(env), env=env)
    assert row["decision_ms_p50"] >= 20.0  # the sleep is in the wall time
    assert row["decision_cpu_ms_p50"] < 10.0  # but costs no CPU
    assert len(row["decision_cpu_ms"]) == row["steps"] and "decision_cpu_ms" not in benchmark.EPISODE_COLUMNS


# --- honest names: paper-multi's guard ---------------------------------------------------------------
def test_paper_multi_reports_its_guard_steps_per_episode_and_noguard_never_uses_it():
    from baselines.agents.policies import DESCRIPTIONS, POLICIES

    assert "paper-multi-noguard" in POLICIES and set(DESCRIPTIONS) == set(POLICIES)
    seeds = tuple(get_suite("crossing").seeds(2))
    # one policy object over both episodes (as a worker flies them): the counts are per episode
    rows = benchmark.run_task(benchmark.Task("paper-multi", "crossing", (0, 1), seeds))
    alone = benchmark.run_episode("paper-multi", "crossing", 1, seeds[1])
    assert rows[1]["guard_steps"] == alone["guard_steps"] > 0 and rows[0]["guard_steps"] > 0
    bare = benchmark.run_task(benchmark.Task("paper-multi-noguard", "crossing", (0, 1), seeds))
    assert [r["guard_steps"] for r in bare] == [0, 0]
    # on crossing's first validation episode the guard is what keeps the hybrid clear
    assert rows[0]["outcome"] == "success" and bare[0]["outcome"] == "collision"
    shares = {r["policy"]: r["guard_share"] for r in benchmark.aggregate(rows + bare)}
    assert shares["paper-multi"] == pytest.approx(sum(r["guard_steps"] for r in rows) / sum(r["steps"] for r in rows))
    assert shares["paper-multi-noguard"] == 0.0
    (plain,) = benchmark.aggregate([benchmark.run_episode("route-follow", "crossing", 0, seeds[0])])
    assert plain["guard_share"] == ""  # no guard to count
