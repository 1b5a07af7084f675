"""Refactors change nothing: a prefix of the recorded behaviour snapshot, rerun, is the same: outcomes, collisions,
step counts and choices exactly, floats within the tolerance of their source (``behaviour_snapshot.float_tolerance``),
so the snapshot passes on any CPU and still fails on a behaviour change.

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
    assert snap.differences({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 + 2e-8]}) == ["/a[1]: 2.0 != 2.00000002"]
    assert snap.differences({"a": float("nan")}, {"a": float("nan")}) == []
    assert snap.differences({"a": 1}, {"a": 1.0}) == ["/a: 1 != 1.0"]
    assert snap.differences({"a": 1.0}, {"a": float("nan")}) == ["/a: 1.0 != nan"]


def test_differences_tolerates_cross_cpu_float_noise_only():
    """The two differences seen on another CPU pass; ten times the tolerance does not."""
    assert snap.differences({"r": -37.93673005285523}, {"r": -37.93673005285517}) == []
    model = {"policy": "sb3:models/ppo_continuous.zip", "episode": 0, "min_clearance": 0.16630318, "steps": 40}
    assert snap.differences(model, dict(model, min_clearance=0.16630261)) == []
    assert snap.differences(model, dict(model, min_clearance=0.16630318 * (1 + 10 * snap.TORCH_RTOL))) != []
    planner = dict(model, policy="paper")
    assert snap.differences(planner, dict(planner, min_clearance=0.16630261)) != []
    assert snap.differences(planner, dict(planner, min_clearance=0.16630318 * (1 + 10 * snap.NUMPY_RTOL))) != []


def test_exact_fields_stay_exact():
    """Outcomes, step counts and collision kinds: no tolerance at all."""
    row = {"policy": "sb3:models/x.zip", "episode": 0, "steps": 40, "outcome": "success", "collision": None}
    assert snap.differences(row, dict(row, steps=41)) == ["/steps: 40 != 41"]
    assert snap.differences(row, dict(row, outcome="collision")) == ["/outcome: 'success' != 'collision'"]
    assert snap.differences(row, dict(row, collision="threat")) == ["/collision: None != 'threat'"]


def test_a_tiny_behaviour_change_is_caught(recorded, monkeypatch):
    """The controller's look-ahead changed by one part in a million: the route-follower's rows differ."""
    from baselines.planners import control

    expected = [row for row in recorded["benchmark"] if row["episode"] < 1 and row["policy"] == "route-follow"]
    assert snap.differences(expected, snap.benchmark_rows(["route-follow"], episodes=1, workers=1)) == []
    original = control.PurePursuit.__init__

    def nudged(self, *args, **kwargs):
        original(self, *args, **kwargs)
        self.lookahead_time *= 1 + 1e-6

    monkeypatch.setattr(control.PurePursuit, "__init__", nudged)
    assert snap.differences(expected, snap.benchmark_rows(["route-follow"], episodes=1, workers=1)) != []
