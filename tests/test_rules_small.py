"""Small rules of the benchmark (``baselines.bench.benchmark``: Wilson interval, tasks, path metrics, aggregation),
its Ray backend (``baselines.bench.ray_backend``: model packages, address check), ``train.seed_stats`` and
``train.model``, each with hand-derived values."""

import math
import socket

import numpy as np
import pytest

from baselines.bench import benchmark
from baselines.bench.ray_backend import ModelPackage, check_address, unpack_model
from train import model as train_model
from train import seed_stats


# --- baselines.bench.benchmark ---------------------------------------------------------------------------------
def test_wilson_interval_matches_the_closed_form_and_is_exact_at_the_ends():
    z = 1.959963984540054
    # 5 of 10: centre (0.5 + z²/20) / (1 + z²/10) = 0.5; half z sqrt(0.025 + z²/400) / (1 + z²/10)
    half = z * math.sqrt(0.025 + z * z / 400) / (1 + z * z / 10)
    assert benchmark.wilson_interval(5, 10) == pytest.approx((0.5 - half, 0.5 + half))
    assert benchmark.wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    low, high = benchmark.wilson_interval(0, 10)
    assert low == 0.0 and high == pytest.approx(z * z / 10 / (1 + z * z / 10))  # (z²/n) / (1 + z²/n)
    assert benchmark.wilson_interval(10, 10)[1] == 1.0 and benchmark.wilson_interval(0, 0) == (0.0, 1.0)
    lows, highs = benchmark.wilson_interval(np.array([0, 5, 10]), 10)
    assert lows.tolist() == [0.0, pytest.approx(0.5 - half), pytest.approx(1 - high)]


def test_tasks_chunk_every_cell_chunk_by_chunk_with_the_suites_seeds():
    from baselines.bench.suites import get_suite

    tasks = benchmark.make_tasks(["paper", "dwa"], ["static", "fast"], 5, 2, 2)
    seeds = get_suite("fast").seeds(5, 2, "test")  # the benchmark's default split
    # chunk-major: a run stopped after k tasks has every cell within one chunk of every other
    assert [(t.policy, t.suite, t.episodes) for t in tasks] == [
        (p, s, ids) for ids in [(0, 1), (2, 3), (4,)] for p in ("paper", "dwa") for s in ("static", "fast")]
    assert tasks[5].seeds == (seeds[2], seeds[3])


def test_path_metrics_of_a_quarter_circle():
    # radius 10 m, sampled every 1°: ∫κ² ds = (1/R²)(πR/2) = π/20; max κ = 1/R; length (chord sum) over a
    # 100 m route; 1 m/s along it: no jerk
    theta = np.radians(np.arange(0, 91))
    positions = 10.0 * np.column_stack([np.sin(theta), 1 - np.cos(theta)])
    headings = theta
    velocities = np.column_stack([np.cos(theta), np.sin(theta)])
    route = np.array([[0.0, 0.0], [100.0, 0.0]])
    metrics = benchmark._path_metrics(positions, headings, velocities, 0.1, route)
    chord = 2 * 10.0 * math.sin(math.radians(0.5))
    assert metrics["curvature_sq"] == pytest.approx(90 * (math.radians(1) / chord) ** 2 * chord)
    assert metrics["curvature_sq"] == pytest.approx(math.pi / 20, rel=1e-3)
    assert metrics["max_curvature"] == pytest.approx(math.radians(1) / chord)
    assert metrics["path_length_ratio"] == pytest.approx(90 * chord / 100.0)


def _row(policy, suite, outcome, collision=None, clearance=1.0):
    return {"policy": policy, "suite": suite, "outcome": outcome, "collision": collision, "min_clearance": clearance,
            "path_length_ratio": 1.0, "curvature_sq": 0.0, "max_curvature": 0.0, "route_deviation": 0.0,
            "rms_jerk": 0.0, "episode_cost": 0.0, "decision_ms_p50": 1.0, "decision_ms_p99": 2.0}


def test_aggregate_rates_per_policy_and_suite():
    rows = [_row("a", "s", "success"), _row("a", "s", "collision", "threat", -0.5),
            _row("a", "s", "collision", "boundary", 0.5), _row("a", "s", "timeout", clearance=3.0),
            _row("b", "s", "success")]
    a, b = benchmark.aggregate(rows, requested=4)
    assert (a["episodes"], a["complete"], b["complete"]) == (4, True, False)
    assert (a["success_rate"], a["collision_rate"], a["timeout_rate"]) == (0.25, 0.5, 0.25)
    assert (a["threat_collision_rate"], a["obstacle_boundary_collision_rate"]) == (0.25, 0.25)
    assert a["mean_min_clearance"] == pytest.approx(1.0)
    assert (a["success_ci_low"], a["success_ci_high"]) == benchmark.wilson_interval(1, 4)


# --- baselines.bench.ray_backend -------------------------------------------------------------------------------
def test_a_model_package_unpacks_into_its_digest_folder_and_names_the_spec(tmp_path):
    package = ModelPackage("d1g", {"m.zip": b"zip!", "spec-stats/v.pkl": b"stats"}, "m.zip", "ppo",
                           "spec-stats/v.pkl")
    spec = unpack_model(package, tmp_path)
    folder = tmp_path / "d1g"
    assert spec == f"sb3:{folder / 'm.zip'}:ppo:{folder / 'spec-stats/v.pkl'}"
    assert (folder / "m.zip").read_bytes() == b"zip!" and (folder / "spec-stats" / "v.pkl").read_bytes() == b"stats"
    assert ModelPackage("d", {}, "m.zip", None, None).spec(tmp_path) == f"sb3:{tmp_path / 'm.zip'}"
    # a file already there with the right size is left alone (another worker of the node wrote it); a
    # truncated one is rewritten
    (folder / "m.zip").write_bytes(b"ZIP?")
    (folder / "spec-stats" / "v.pkl").write_bytes(b"st")
    unpack_model(package, tmp_path)
    assert (folder / "m.zip").read_bytes() == b"ZIP?" and (folder / "spec-stats" / "v.pkl").read_bytes() == b"stats"


def test_check_address_leaves_ray_forms_to_ray_and_refuses_what_is_not_ray():
    for address in (None, "auto", "ray://127.0.0.1:1", "localhost"):
        check_address(address)  # left to ray.init
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = server.getsockname()[1]
    try:  # something answers the TCP probe, but not as Ray's GCS would
        with pytest.raises(ConnectionError, match=f"something answers at 127.0.0.1:{port}, but not a Ray cluster"):
            check_address(f"127.0.0.1:{port}", timeout=2.0)
    finally:
        server.close()
    with pytest.raises(ConnectionError, match=f"nothing answers at 127.0.0.1:{port}"):
        check_address(f"127.0.0.1:{port}", timeout=2.0)


# --- train.seed_stats ------------------------------------------------------------------------------------
def test_iqm_is_the_mean_of_the_middle_half():
    assert seed_stats.iqm([1, 2, 3, 4, 100, 5, 6, 7]) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert seed_stats.iqm([[0.0, 1.0], [1.0, 1.0]]) == pytest.approx(1.0)


def _episode(policy, suite, outcome, clearance, curvature):
    return {"policy": policy, "suite": suite, "outcome": outcome, "min_clearance": str(clearance),
            "curvature_sq": str(curvature)}


def test_seed_rows_per_model_and_suite_in_configuration_seed_and_suite_order():
    a, b = "sb3:a.zip", "sb3:b.zip"
    episodes = [_episode(b, "static", "success", 1.0, 0.5), _episode(a, "multi", "collision", 0.0, 1.0),
                _episode(a, "static", "success", 2.0, 0.0), _episode(a, "static", "timeout", 4.0, 1.0),
                _episode(a, "static", "collision", 0.0, 2.0), _episode("other", "static", "success", 9.0, 9.0)]
    rows = seed_stats.seed_rows(episodes, {a: ("cfg", 1), b: ("cfg", 0)})
    assert [(r["model"], r["suite"]) for r in rows] == [("b.zip", "static"), ("a.zip", "static"), ("a.zip", "multi")]
    row = rows[1]
    assert (row["episodes"], row["successes"], row["success_rate"], row["collision_rate"]) == (3, 1, 0.3333, 0.3333)
    assert (row["mean_min_clearance"], row["mean_curvature_sq"]) == (2.0, 1.0)
    with pytest.raises(ValueError, match="no benchmark episodes of \\['sb3:c.zip'\\]"):
        seed_stats.seed_rows(episodes, {"sb3:c.zip": ("cfg", 2)})


def test_intervals_pool_seed_outcomes_and_stay_exact_without_spread():
    mean, low, high = seed_stats.suite_interval([3, 1], [4, 4])
    assert mean == 0.5 and low < 0.5 < high
    # every episode a success: no bootstrap spread, so the exact (Clopper-Pearson) interval of a 4-episode seed
    assert seed_stats.suite_interval([4, 2], [4, 2]) == (1.0, pytest.approx(0.025 ** (1 / 4)), 1.0)
    one_seed = seed_stats.aggregate(np.array([[0.2, 0.4, 0.9]]))
    assert one_seed["mean"] == (pytest.approx(0.5),) * 3
    two = seed_stats.aggregate(np.array([[0.0, 1.0], [1.0, 1.0]]))
    assert two["mean"][0] == 0.75 and two["iqm"][0] == 1.0  # the middle half of 0, 1, 1, 1


def test_model_specs_split_at_the_last_equals_and_colon():
    assert seed_stats.parse_model("sb3:models/x.zip=ppo-lidar:3") == ("sb3:models/x.zip", ("ppo-lidar", 3))
    assert seed_stats.parse_model("sb3:runs/lr=3e-4/model.zip=ppo:0") == ("sb3:runs/lr=3e-4/model.zip", ("ppo", 0))
    with pytest.raises(ValueError, match="SPEC=CONFIG:SEED"):
        seed_stats.parse_model("sb3:models/x.zip=ppo-lidar")


# --- train.model -----------------------------------------------------------------------------------------
def test_lin_schedules_run_from_their_value_to_zero_and_other_values_pass_through():
    schedule = train_model._schedule("lin_0.5")
    assert schedule(1.0) == pytest.approx(0.5) and schedule(0.5) == pytest.approx(0.25) and schedule(0.0) == 0.0
    assert train_model._schedule(3e-4) == 3e-4 and train_model._schedule("auto") == "auto"


def test_hyperparams_build_action_noise_and_train_freq_tuples():
    hyper = train_model._hyperparams({"hyperparams": {"action_noise": "normal_0.2", "train_freq": [4, "step"],
                                                      "learning_rate": "lin_1e-3", "gamma": 0.9}}, (2,))
    noise = hyper["action_noise"]
    assert np.array_equal(noise._sigma, [0.2, 0.2]) and np.array_equal(noise._mu, [0.0, 0.0])
    assert hyper["train_freq"] == (4, "step") and hyper["gamma"] == 0.9
    assert hyper["learning_rate"](1.0) == pytest.approx(1e-3)


def test_policy_kwargs_name_their_activation():
    import torch.nn as nn

    for name, cls in (("tanh", nn.Tanh), ("relu", nn.ReLU), ("elu", nn.ELU), ("silu", nn.SiLU)):
        assert train_model._policy_kwargs({"policy_kwargs": {"activation_fn": name, "net_arch": [8]}}) == {
            "activation_fn": cls, "net_arch": [8]}
    assert train_model.NOT_COPIED == ("log_std",)
