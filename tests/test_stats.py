"""The benchmark's statistics on cases computed by hand: exact intervals, McNemar, Holm, the bootstraps, compare."""

import math

import numpy as np
import pytest

from baselines.bench import stats


def test_clopper_pearson_at_none_and_all_successes_is_the_binomial_tail():
    # 0 of n: the high end p solves (1 - p)^n = alpha / 2; n of n: the low end p solves p^n = alpha / 2
    for n in (6, 20, 100):
        low, high = stats.success_interval(0, n)
        assert low == 0.0 and high == pytest.approx(1 - 0.025 ** (1 / n), rel=1e-9)
        low, high = stats.success_interval(n, n)
        assert high == 1.0 and low == pytest.approx(0.025 ** (1 / n), rel=1e-9)
    assert stats.success_interval(6, 6)[0] == pytest.approx(0.5407, abs=1e-4)  # paper-v1's six presets, all won
    # a middle count: the exact interval holds Wilson's
    exact, wilson = stats.success_interval(50, 100), stats.success_interval(50, 100, "wilson")
    assert exact[0] < wilson[0] < 0.5 < wilson[1] < exact[1]
    assert wilson[0] == pytest.approx(0.4038, abs=1e-3)


def test_success_interval_rejects_bad_counts_and_methods():
    with pytest.raises(ValueError, match="got 7 of 6"):
        stats.success_interval(7, 6)
    with pytest.raises(ValueError, match="unknown interval method 'normal'; valid: exact, wilson"):
        stats.success_interval(1, 6, "normal")


def test_mcnemar_is_the_binomial_tail_of_the_discordant_pairs():
    # 8 episodes only A wins, 1 only B, 11 both, 5 neither: p = 2 P(X <= 1), X ~ Bin(9, 1/2) = 2 (1 + 9) / 2^9
    a = [1] * 8 + [0] * 1 + [1] * 11 + [0] * 5
    b = [0] * 8 + [1] * 1 + [1] * 11 + [0] * 5
    test = stats.mcnemar(a, b)
    assert (test.a_only, test.b_only) == (8, 1) and test.p == pytest.approx(20 / 512, rel=1e-12)
    assert stats.mcnemar(b, a).p == test.p
    # the concordant pairs do not matter; no discordant pair: p = 1
    assert stats.mcnemar(a + [1] * 50, b + [1] * 50).p == test.p
    assert stats.mcnemar([1, 0, 1], [1, 0, 1]).p == 1.0
    # 88 vs 81 of 100 with 7 discordant one way only is significant; with 13 and 6 it is not (p = 2 P(X <= 6 | 19))
    assert stats.mcnemar([1] * 7 + [0] * 93, [0] * 100).p == pytest.approx(2 / 2**7)
    split = stats.mcnemar([1] * 13 + [0] * 6, [0] * 13 + [1] * 6)
    assert split.p == pytest.approx(2 * sum(math.comb(19, k) for k in range(7)) / 2**19) and split.p > 0.05
    with pytest.raises(ValueError, match="equal-length"):
        stats.mcnemar([1, 0], [1])


def test_holm_adjusts_step_down_and_keeps_the_order():
    assert stats.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert stats.holm([0.5, 0.001]) == pytest.approx([0.5, 0.002])
    assert stats.holm([0.6, 0.7]) == pytest.approx([1.0, 1.0])


def test_iqm_is_the_mean_of_the_middle_half():
    assert stats.iqm([0, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(np.mean([2, 3, 4, 5]))


def test_the_two_level_bootstrap_widens_when_seeds_disagree():
    rng = np.random.default_rng(1)
    agree = [rng.random(100) < 0.7 for _ in range(3)]
    disagree = [rng.random(100) < p for p in (0.4, 0.7, 1.0)]
    point_a, low_a, high_a = stats.two_level_bootstrap(agree, shared_episodes=True)
    point_d, low_d, high_d = stats.two_level_bootstrap(disagree, shared_episodes=True)
    assert low_a < point_a < high_a and low_d < point_d < high_d
    assert high_d - low_d > 2 * (high_a - low_a)
    # three seeds: the interval cannot reach past the best and worst seed's means (plus episode noise)
    assert high_d <= 1.0 and low_d >= 0.25
    # the iid pooled bootstrap the two-level one replaces: much narrower on the same disagreeing seeds
    pooled = np.concatenate(disagree).astype(float)
    draws = pooled[np.random.default_rng(0).integers(len(pooled), size=(4000, len(pooled)))].mean(axis=1)
    assert np.subtract(*np.quantile(draws, [0.975, 0.025])) < 0.5 * (high_d - low_d)


def test_the_two_level_bootstrap_is_seeded_and_checks_its_input():
    data = [[1, 0, 1, 1], [0, 0, 1, 0]]
    assert stats.two_level_bootstrap(data, resamples=500) == stats.two_level_bootstrap(data, resamples=500)
    assert stats.two_level_bootstrap([[1, 1], [1, 1]]) == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="same episodes"):
        stats.two_level_bootstrap([[1, 0], [1]], shared_episodes=True)
    with pytest.raises(ValueError, match="at least one seed"):
        stats.two_level_bootstrap([])


def test_seed_intervals_are_exact_at_all_successes():
    point, low, high = stats.seeds_success_interval([[True] * 100] * 3)
    assert point == high == 1.0 and low == pytest.approx(0.025 ** (1 / 100))
    # paper-v1: six distinct episodes, however many were flown
    assert stats.seeds_success_interval([[True] * 100] * 3, distinct_episodes=6)[1] == pytest.approx(0.025 ** (1 / 6))


def test_paired_bootstrap_finds_a_consistent_difference_and_not_noise():
    rng = np.random.default_rng(2)
    base = rng.gamma(2.0, 1.0, 60)
    shifted = stats.paired_bootstrap(base + 0.5 + rng.normal(0, 0.05, 60), base)
    assert shifted.low > 0.4 and shifted.high < 0.6 and shifted.p < 0.001
    noise = stats.paired_bootstrap(base + rng.normal(0, 1.0, 60), base + rng.normal(0, 1.0, 60))
    assert noise.low < 0 < noise.high and noise.p > 0.05
    assert stats.paired_bootstrap([1.0, 2.0], [1.0, 2.0]).p == 1.0


def _episodes(policy, outcomes, suite="s-v1", curvature=None):
    return [{"policy": policy, "suite": suite, "seed": 100 + i, "episode": i,
             "outcome": "success" if ok else "collision",
             "curvature_sq": (curvature[i] if curvature is not None else 0.0)} for i, ok in enumerate(outcomes)]


def test_compare_says_who_beats_whom_after_holm():
    strong = _episodes("A", [1] * 90 + [0] * 10) + _episodes("A", [1] * 50 + [0] * 50, "t-v1")
    weak = _episodes("B", [1] * 70 + [0] * 30) + _episodes("B", [1] * 50 + [0] * 50, "t-v1")
    result = stats.compare("A", "B", strong + weak)
    s, t = result.suites
    assert (s.suite, s.pairs, s.a_only, s.b_only) == ("s-v1", 100, 20, 0)
    assert s.p == pytest.approx(2 / 2**20) and s.p_holm == pytest.approx(2 * s.p) and s.verdict == "A beats B"
    assert t.verdict == "tie" and t.p == 1.0 and result.verdict == "A beats B"
    assert stats.compare("B", "A", strong + weak).verdict == "A beats B"  # the same claim, in the names given
    # 4 discordant pairs, all one way: p = 1/8 alone, a tie
    close = _episodes("A", [1] * 4 + [1] * 6) + _episodes("B", [0] * 4 + [1] * 6)
    assert stats.compare("A", "B", close).verdict == "tie"


def test_holm_can_turn_a_nominal_win_into_a_tie():
    # 6 discordant pairs all for A: p = 2/64 = 0.031 alone, but 0.0625 after Holm across two suites
    a = _episodes("A", [1] * 6 + [0] * 4) + _episodes("A", [1] * 10, "t-v1")
    b = _episodes("B", [0] * 6 + [0] * 4) + _episodes("B", [1] * 10, "t-v1")
    (s, t) = stats.compare("A", "B", a + b).suites
    assert s.p == pytest.approx(1 / 32) and s.p_holm == pytest.approx(1 / 16) and s.verdict == "tie"


def test_compare_a_metric_on_the_episodes_both_succeed_in():
    rng = np.random.default_rng(3)
    smooth = rng.gamma(2.0, 0.1, 40)
    a = _episodes("A", [1] * 40, curvature=smooth)
    b = _episodes("B", [1] * 30 + [0] * 10, curvature=list(smooth[:30] * 2 + 0.05) + [0.0] * 10)
    result = stats.compare("A", "B", a + b, metric="curvature_sq")
    (suite,) = result.suites
    assert suite.pairs == 30 and suite.a_value == pytest.approx(np.median(smooth[:30]))
    assert suite.verdict == "A beats B" and suite.a_only == 30
    with pytest.raises(ValueError, match="unknown metric 'speed'"):
        stats.compare("A", "B", a + b, metric="speed")
    with pytest.raises(ValueError, match="share no episodes"):
        stats.compare("A", "C", a + b)


def test_seed_stats_uses_the_two_level_interval_and_episode_noise_in_aggregates():
    from train import seed_stats

    # two seeds at 0.5 and one at 1.0 on 100 episodes each: the interval spans more than the pooled iid one
    mean, low, high = seed_stats.suite_interval([50, 50, 100], [100, 100, 100])
    pooled = 1.96 * math.sqrt(mean * (1 - mean) / 300)
    assert mean == pytest.approx(2 / 3) and high - low > 4 * pooled and high == 1.0
    matrix = np.array([[0.9, 0.5], [0.8, 0.6], [1.0, 0.1]])
    seeds_only, with_episodes = seed_stats.aggregate(matrix), seed_stats.aggregate(matrix, episodes=10)
    for name in ("iqm", "mean"):
        assert with_episodes[name][0] == seeds_only[name][0]
        assert with_episodes[name][2] - with_episodes[name][1] > seeds_only[name][2] - seeds_only[name][1]
    # one seed: no seed spread, but its episodes still vary
    one = seed_stats.aggregate(matrix[:1], episodes=10)["mean"]
    assert one[1] < one[0] < one[2]


def test_seed_stats_counts_paper_v1_as_six_episodes():
    from train import seed_stats

    rows = [{"configuration": "A", "training_seed": str(seed), "model": "m.zip", "suite": suite, "episodes": "100",
             "successes": "100", "success_rate": "1.0", "collision_rate": "0.0", "mean_min_clearance": "1.0",
             "mean_curvature_sq": "0.1"} for seed in (0, 1) for suite in ("paper-v1", "static-v1")]
    text = seed_stats.table(rows)
    assert f"| A | paper-v1 | 2 | 200 | 1.000 [{0.025 ** (1 / 6):.3f}, 1.000] |" in text
    assert f"| A | static-v1 | 2 | 200 | 1.000 [{0.025 ** (1 / 100):.3f}, 1.000] |" in text
