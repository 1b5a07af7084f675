"""The benchmark protocol's command line: ``--split`` chooses the seeds, says which, and rejects what is not one."""

import csv
import subprocess
import sys
from pathlib import Path

from baselines import benchmark
from baselines.suites import get_suite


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
    done = subprocess.run([sys.executable, "-m", "baselines.benchmark", "--split", "holdout", "--out",
                           str(tmp_path / "x")], capture_output=True, text=True)
    assert done.returncode == 2 and "invalid choice: 'holdout'" in done.stderr
    assert "'train', 'validation', 'test'" in done.stderr and not (tmp_path / "x").exists()


def test_run_benchmark_refuses_an_unknown_split_before_any_episode():
    import pytest

    with pytest.raises(ValueError, match="unknown split 'dev'; valid: train, validation, test"):
        benchmark.run_benchmark(["route-follow"], ["static"], 1, progress=False, split="dev")


def test_tuning_never_reads_the_test_split(tmp_path):
    import pytest

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
    import tune_reactive

    with pytest.raises(SystemExit) as stop:
        tune_reactive.main(["dwa", "--grid", "horizon=2", "--split", "test", "--episodes", "1"])
    assert stop.value.code == 2
    with pytest.raises(ValueError, match="test is sealed"):
        tune_reactive.evaluate("dwa", None, ["static"], 1, split="test")
