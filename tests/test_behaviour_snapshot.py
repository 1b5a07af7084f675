"""Refactors change nothing: a prefix of the recorded behaviour snapshot, rerun, is identical bit for bit.

The full comparison (20 episodes per policy × suite, every part):
``python tests/behaviour_snapshot.py --check``. Re-record only for a deliberate change of behaviour.
"""

import behaviour_snapshot as snap
import pytest

EPISODES = 2


@pytest.fixture(scope="module")
def recorded():
    return snap.load()


def test_benchmark_prefix_is_identical(recorded):
    expected = [row for row in recorded["benchmark"] if row["episode"] < EPISODES]
    actual = snap.benchmark_rows(recorded["policies"], episodes=EPISODES, workers=1)
    assert len(actual) == len(recorded["policies"]) * len(snap._suites()) * EPISODES
    assert snap.differences(expected, snap.json.loads(snap._json(actual))) == []


def test_the_0_3_part_prefix_is_identical():
    """0.3's planners, models and suites: the first episode of every cell."""
    recorded = snap.load("0.3")
    assert recorded["blocks"] == [{"policies": list(p), "suites": list(s)} for p, s in snap.PARTS["0.3"][1]]
    actual = [row for block in recorded["blocks"]
              for row in snap.benchmark_rows(block["policies"], episodes=1, workers=1, suites=block["suites"])]
    expected = [row for row in recorded["benchmark"] if row["episode"] < 1]
    assert len(actual) == sum(len(b["policies"]) * len(b["suites"]) for b in recorded["blocks"])
    assert snap.differences(expected, snap.json.loads(snap._json(actual))) == []


def test_paper_figure_numbers_are_identical(recorded):
    actual = snap.json.loads(snap._json(snap.paper_numbers()))
    assert snap.differences(recorded["paper"], actual) == []


def test_differences_finds_a_changed_float():
    assert snap.differences({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 + 2**-40]}) == ["/a[1]: 2.0 != 2.0000000000009095"]
    assert snap.differences({"a": float("nan")}, {"a": float("nan")}) == []
    assert snap.differences({"a": 1}, {"a": 1.0}) == ["/a: 1 != 1.0"]
