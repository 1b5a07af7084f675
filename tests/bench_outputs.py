"""Shared test helper: a benchmark output folder's rows, without the columns that vary between runs."""

import csv
from pathlib import Path

from baselines.bench import benchmark


def episodes(out: Path) -> list[dict]:
    """``out/episodes.csv`` without the timing columns."""
    with open(out / "episodes.csv") as f:
        return [{k: v for k, v in row.items() if k not in benchmark.TIMING_COLUMNS} for row in csv.DictReader(f)]


def results(out: Path) -> list[dict]:
    """``out/results.csv`` without the decision-time columns (wall and CPU)."""
    with open(out / "results.csv") as f:
        return [{k: v for k, v in row.items() if not k.startswith("decision_")} for row in csv.DictReader(f)]
