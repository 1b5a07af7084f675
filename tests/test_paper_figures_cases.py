"""baselines/bench/paper_figures/cases.py: the cases' numbers say what the paper's figures say they should."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.bench.paper_figures import cases
from baselines.planners import paper


@pytest.fixture(scope="module")
def results():
    res = cases.compute_results()
    yield res
    for r in res.values():
        r.env.close()


def test_fig10a_example_has_its_minimum_at_the_second_candidate():
    d = cases.fig10a_example_data()
    np.testing.assert_array_equal(d["R"], [0, 0, 0, 1, 1, 1, 1, 1, 1])
    assert d["argmin"] == 1
    assert d["f_safe"][1] < d["f_safe"][0] and d["f_safe"][1] < d["f_safe"][2]
    assert d["argmin_zero_pad"] == 0  # the edge rule is what moves it
    np.testing.assert_allclose(d["f_safe"], paper.static_safety_cost(d["R"], 0.5))


def test_numbering_runs_from_the_uavs_left(results):
    """r_1 is the largest ω: its extreme point lies left of the O -> threat line; a left threat costs r_1.."""
    for case in cases.DYNAMIC_CASES:
        ev = results[case.key].with_["current"]
        o = ev.candidates[0, 0]
        u = np.array([math.cos(ev.alpha), math.sin(ev.alpha)])
        mid = round((ev.candidates.shape[1] - 1) / paper.END_FACTOR)
        first = cases.paper_order(ev.candidates)[0, mid] - o  # r_1's extreme point
        assert u[0] * first[1] - u[1] * first[0] > 0
        f = cases.paper_order(ev.f_dynamic)
        half = case.n // 2
        near, far = (f[:half], f[half + 1:]) if case.side > 0 else (f[half + 1:], f[:half])
        assert near.max() > 0 and far.max() == 0


def test_without_is_the_static_case_at_the_same_instant(results):
    """Removing the moving threat from the view leaves the static preset's evaluation."""
    for case in cases.DYNAMIC_CASES:
        static = results[case.static_key].without
        assert results[case.key].without.index == static.index
        np.testing.assert_allclose(results[case.key].without.total, static.total)


def test_flights_make_the_evaluated_choice_and_measure_the_real_gap(results):
    for case in cases.DYNAMIC_CASES:
        res = results[case.key]
        for variant in cases.VARIANTS:
            flight = res.flights[variant]
            assert flight.chosen == res.with_[variant].index
            gap = np.hypot(*(flight.trail - flight.moving).T) - flight.moving_radius - res.view.uav_radius
            assert np.nanmin(gap) == pytest.approx(flight.min_gap_moving)


def test_dynamic_threat_changes_some_choices(results):
    """The paper's claim (section 5.1) on our presets, in both R variants."""
    rows = cases.table1_rows(results)
    assert [r["case"] for r in rows] == list("abcdefgh")
    for variant in cases.VARIANTS:
        assert 0 < sum(r[variant + "_changed"] for r in rows) < len(rows)


@pytest.mark.parametrize("n", [9, 17])
def test_cluster_plots_rotated_are_symmetric_about_the_threat(n):
    rot = cases.cluster_plot_data(n, cases.ROTATED_ALPHA, rotated=True, closed=True)
    unrot = cases.cluster_plot_data(n, cases.ROTATED_ALPHA, rotated=False, closed=True)
    assert rot.symmetry_error < 1e-9 and unrot.symmetry_error > 0.5
    for d in (rot, unrot):
        np.testing.assert_allclose(d.candidates[:, 0], np.broadcast_to(d.origin, (n, 2)), atol=1e-12)
        np.testing.assert_allclose(d.candidates[:, -1], np.broadcast_to(d.end, (n, 2)), atol=1e-9)
    # after the rotation the extreme points sit at ω on the normal through the threat centre
    normal = np.array([-math.sin(cases.ROTATED_ALPHA), math.cos(cases.ROTATED_ALPHA)])
    np.testing.assert_allclose(rot.extremes, rot.threat + np.outer(rot.omegas, normal), atol=1e-9)
    # |ω| >= r clears the threat, |ω| < r meets it
    np.testing.assert_array_equal(rot.collides, np.abs(rot.omegas) < rot.radius)
    semi = cases.cluster_plot_data(n, cases.ROTATED_ALPHA, rotated=True, closed=False)
    np.testing.assert_allclose(semi.candidates[:, -1], semi.extremes, atol=1e-12)
    assert semi.end is None


def test_unrotated_small_cluster_misses_the_threat():
    """Figs. 3a/4a: built on the horizontal, the 9-candidate cluster does not reach a threat at α = atan(2/3)."""
    assert not cases.cluster_plot_data(9, cases.ROTATED_ALPHA, rotated=False, closed=True).collides.any()
    assert cases.cluster_plot_data(17, cases.ROTATED_ALPHA, rotated=False, closed=True).collides.any()


def test_cluster_figures_are_the_two_cluster_sizes():
    for name in cases.CLUSTER_FIGURES:
        assert [len(d.omegas) for d in cases.cluster_figure_data(name)] == [9, 17]
