"""The published tables' generator on hand-made episode rows: exact intervals over distinct episodes, seeds pooled
by the two-level bootstrap, paired verdicts and medians on the episodes both policies succeeded in."""

import math

import pytest

from baselines.bench import benchmark, leaderboard_stats
from baselines.bench.stats import success_interval


def _rows(policy, suite, outcomes, curvature=1.0, seeds=None, guard=""):
    return [{"policy": policy, "suite": suite, "split": "test", "episode": i,
             "seed": (seeds[i] if seeds else 2_550_000 + i), "outcome": "success" if ok else "collision",
             "collision": "" if ok else "threat", "steps": 100, "curvature_sq": curvature * (1 + i),
             "path_length_ratio": 1.0, "min_clearance": 2.0, "decision_cpu_ms_p50": 1.0, "decision_cpu_ms_p99": 3.0,
             "guard_steps": guard} for i, ok in enumerate(outcomes)]


def test_a_cell_interval_is_exact_over_its_distinct_episodes():
    (row,) = leaderboard_stats.leaderboard_rows(_rows("paper", "static-v1", [1] * 18 + [0] * 2))
    assert (row["episodes"], row["distinct_episodes"], row["success"]) == (20, 20, 0.9)
    assert (row["success_low"], row["success_high"]) == success_interval(18, 20)
    assert row["interval"] == "clopper-pearson"
    # paper-v1: 18 episodes are its six presets three times over; presets 0-2 won, 3-5 lost
    (preset,) = leaderboard_stats.leaderboard_rows(_rows("paper", "paper-v1", [i % 6 < 3 for i in range(18)]))
    assert (preset["episodes"], preset["distinct_episodes"], preset["success"]) == (18, 6, 0.5)
    assert (preset["success_low"], preset["success_high"]) == success_interval(3, 6)


def test_medians_are_over_successful_episodes_and_the_guard_share_over_steps():
    rows = _rows("paper-multi", "crossing-v1", [1, 1, 1, 0], guard=5)
    rows[3]["curvature_sq"] = 1e4  # a failure cut short or an outlier does not move the median
    (row,) = leaderboard_stats.leaderboard_rows(rows)
    assert row["median_success_curvature_sq"] == 2.0 and row["guard_share"] == 0.05
    assert row["threat_hit"] == 0.25 and math.isnan(row["decision_cpu_ms_p99_pooled"])
    (plain,) = leaderboard_stats.leaderboard_rows(_rows("dwa", "crossing-v1", [1, 0]))
    assert math.isnan(plain["guard_share"])


def test_training_seeds_pool_into_one_row_with_the_two_level_interval():
    seeds = {f"sb3:m{k}.zip": ("ppo-x", k) for k in range(3)}
    rows = [r for k, rate in enumerate((0.4, 0.7, 1.0))
            for r in _rows(f"sb3:m{k}.zip", "multi-v1", [i < rate * 50 for i in range(50)])]
    (row,) = leaderboard_stats.leaderboard_rows(rows, seeds)
    assert (row["policy"], row["seeds"], row["episodes"], row["interval"]) == ("ppo-x", 3, 150, "two-level bootstrap")
    assert row["success"] == pytest.approx(0.7)
    pooled = success_interval(105, 150)  # as if 150 independent episodes
    assert row["success_high"] - row["success_low"] > 2 * (pooled[1] - pooled[0])
    assert len(leaderboard_stats.leaderboard_rows(rows)) == 3  # without the mapping: one row per model


def test_pairwise_verdicts_are_exact_mcnemar_holm_corrected_across_the_pairs_suites():
    a = _rows("A", "s-v1", [1] * 8 + [0] * 1 + [1] * 11 + [0] * 5) + _rows("A", "t-v1", [1] * 5)
    b = _rows("B", "s-v1", [0] * 8 + [1] * 1 + [1] * 11 + [0] * 5, curvature=2.0) + _rows("B", "t-v1", [1] * 5)
    s, t = leaderboard_stats.pairwise_verdicts(a + b)
    assert (s["a"], s["b"], s["pairs"], s["a_only"], s["b_only"]) == ("A", "B", 25, 8, 1)
    assert s["p"] == pytest.approx(20 / 512) and s["p_holm"] == pytest.approx(40 / 512) and s["verdict"] == "tie"
    assert t["p"] == 1.0 and t["verdict"] == "tie"
    # medians on the 11 episodes both won (episodes 9-19)
    assert s["both_succeeded"] == 11
    assert s["a_median_curvature_sq"] == 15.0 and s["b_median_curvature_sq"] == 30.0
    (alone,) = leaderboard_stats.pairwise_verdicts(a[:25] + b[:25])
    assert alone["p_holm"] == pytest.approx(20 / 512) and alone["verdict"] == "A beats B"
    assert set(alone) == set(leaderboard_stats.VERDICT_COLUMNS)


def test_the_command_line_writes_both_tables_from_result_files(tmp_path, capsys):
    rows = _rows("A", "s-v1", [1] * 20) + _rows("B", "s-v1", [0] * 20)
    benchmark.write_csv(tmp_path / "episodes.csv", rows, tuple(rows[0]))
    out = tmp_path / "tables.md"
    text = leaderboard_stats.main([str(tmp_path), "--pair", "A", "B", "--out", str(out)])
    assert out.read_text() == text and "| A | B | s-v1 | 20 |" in text and "A beats B" in text
    assert "| A | s-v1 | test | 1 | 20 | 20 | 1.000 | 0.832 | 1.000 | clopper-pearson |" in text
    for argv, message in (([str(tmp_path / "nowhere")], "is not an episodes.csv"),
                          ([str(tmp_path), "--pair", "A", "C"], "--pair names 'C'")):
        with pytest.raises(SystemExit) as stop:
            leaderboard_stats.main(argv)
        assert stop.value.code == 2 and message in capsys.readouterr().err


def test_the_command_line_pools_a_configurations_seeds(tmp_path, capsys):
    rows = [r for k, rate in enumerate((0.5, 1.0))
            for r in _rows(f"sb3:m{k}.zip", "s-v1", [i < rate * 20 for i in range(20)])]
    rows += _rows("B", "s-v1", [0] * 20)
    benchmark.write_csv(tmp_path / "episodes.csv", rows, tuple(rows[0]))
    text = leaderboard_stats.main([str(tmp_path), "--config", "ppo-x=sb3:m0.zip,sb3:m1.zip",
                                   "--pair", "sb3:m1.zip", "B"])
    assert "| ppo-x | s-v1 | test | 2 | 40 | 20 | 0.750 |" in text and "two-level bootstrap" in text
    assert "sb3:m1.zip beats B" in text
    for argv, message in ((["--config", "ppo-x"], "expected NAME=SPEC"),
                          (["--config", "ppo-x=sb3:m9.zip"], "names 'sb3:m9.zip'"),
                          (["--config", "x=sb3:m0.zip", "--config", "y=sb3:m0.zip"], "already in configuration 'x'")):
        with pytest.raises(SystemExit) as stop:
            leaderboard_stats.main([str(tmp_path), *argv])
        assert stop.value.code == 2 and message in capsys.readouterr().err
