"""Tests of baselines/planners/paper/dynamic.py against the paper: section 3.4, eqs. (13)-(19): dynamic safety."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from paper_scenes import fig17_threat
from scipy.integrate import quad

from baselines.planners import paper as P


class TestDynamicSafety:
    def test_threat_side_cross_product(self):
        thr = np.array([[5, 3, 0, 0, 1], [5, -3, 0, 0, 1], [5, 0, 0, 0, 1]], dtype=float)
        np.testing.assert_array_equal(P.threat_side([0, 0], 0.0, thr), [1, -1, 0])
        np.testing.assert_array_equal(P.threat_side([0, 0], math.pi, thr), [-1, 1, 0])

    def test_near_edge_is_bottom_on_left_top_on_right(self):
        """Fig. 17: threat on the UAV's left -> bottom edge of its swept band; on its right -> top edge."""
        for side in (+1, -1):
            thr = fig17_threat(side)
            assert P.threat_side([0, 0], 0.0, thr)[0] == side
            for v in ([-5.0, 0.0], [5.0, 0.0], [-4.0, -0.3 * side]):
                t = thr.copy()
                t[0, 2:4] = v
                e = P.swept_near_edges([0, 0], t, 0.5, heading=0.0)
                vhat = np.array(v) / np.hypot(*v)
                n = np.array([-vhat[1], vhat[0]])
                offset = e.start[0] - t[0, :2]
                assert np.hypot(*offset) == pytest.approx(1.0)  # S_c = r + uav
                assert offset @ n == pytest.approx(np.sign(n @ (-t[0, :2])) * 1.0)  # the UAV's side
                assert (offset[1] < 0) == (side > 0)  # bottom on the left, top on the right
        e = P.swept_near_edges([0, 0], fig17_threat(), 0.5)
        assert e.active[0]
        e = P.swept_near_edges([0, 0], np.array([[30, 3, 5, 0, 0.5], [30, 3, 0, 0, 0.5]]), 0.5)
        np.testing.assert_array_equal(e.active, [False, False])  # receding; static

    def test_collision_point_arc_length(self):
        dx, w = 10.0, 4.0
        pts = P.candidate_paths([0, 0], [dx, 0], [w], num_points=4001)
        cp = P.collision_points(pts, fig17_threat(edge=2.0), 0.5)
        assert cp.hit[0, 0]
        # first crossing of y = 2: 4 h(u) = 2 at u = 0.5, x* = 5
        a, b = P.cubic_coefficients([w], dx)
        arc = quad(lambda x: math.sqrt(1 + (3 * a[0] * x * x + 2 * b[0] * x) ** 2), 0, 5.0)[0]
        assert cp.arc_length[0, 0] == pytest.approx(arc, rel=1e-6)
        np.testing.assert_allclose(cp.point[0, 0], [5.0, 2.0], atol=1e-6)

    def test_no_collision_point_below_the_edge_or_behind_the_threat(self):
        pts = P.candidate_paths([0, 0], [10, 0], [1.0, 4.0], num_points=61)
        cp = P.collision_points(pts, fig17_threat(edge=2.0), 0.5)
        np.testing.assert_array_equal(cp.hit[0], [False, True])
        assert cp.arc_length[0, 0] == math.inf
        cp = P.collision_points(pts, fig17_threat(edge=2.0, x=8.0), 0.5)  # edge ray ends at x = 8 < 15
        assert cp.hit[0, 1]
        cp = P.collision_points(pts, fig17_threat(edge=2.0, x=3.0), 0.5)  # crossing points behind the threat
        assert not cp.hit[0].any()

    def test_eq14_gap(self):
        np.testing.assert_array_equal(P.gap_distance([10, 10, 10], [3, 10, 12]), [10, 10, 12])
        assert P.gap_distance(5.0, math.inf) == math.inf

    def test_eq13_acceleration(self):
        a = P.required_acceleration(6.0, 1.0, 20.0, v0=8.0)
        assert a == pytest.approx(2 * (1 - 20) * 64 / 25)
        # saturation instead of the pole at Δs = S_c, and beyond it
        for ds in (1.0 + 1e-9, 1.0, 0.5, 0.0):
            assert P.required_acceleration(ds, 1.0, 20.0) == -P.A_LAT_MAX
        assert P.required_acceleration(math.inf, 1.0, math.inf) == 0.0
        assert P.required_acceleration(5.0, 1.0, 1.0) == 0.0

    @given(st.lists(st.floats(0, 200), min_size=2, max_size=20), st.floats(0, 10), st.floats(0, 300))
    def test_eq13_monotone_in_delta_s(self, ds, sc, sg):
        ds = np.sort(ds)
        a = np.abs(P.required_acceleration(ds, sc, sg))
        assert np.all(np.isfinite(a)) and np.all(a <= P.A_LAT_MAX)
        assert np.all(np.diff(a) <= 1e-9 * (1 + a[:-1]))

    def test_eq15_to_eq17_speeds(self):
        np.testing.assert_allclose(P.curvature_speed([0.5, 0.0]), [100.0, math.inf])
        assert P.curvature_speed(2.0, a_lat_max=8.0) == pytest.approx(2.0)
        np.testing.assert_allclose(P.safety_speed([0.0, 0.5, 1.0]), [50.0, 50 - 0.9 * 0.25 * 50, 5.0])
        assert P.safety_speed(2.0) == 0.0  # floored
        np.testing.assert_allclose(P.speed_limit([100.0, math.inf, 3.0], [50.0, 20.0, 9.0], 30.0), [30.0, 20.0, 3.0])

    def test_eq18_bound(self):
        # v_lim > v0: the bound is a positive ceiling, a braking a is unchanged
        assert P.bound_acceleration(-3.0, 20.0, 8.0, 5.0, 25.0) == -3.0
        # v_lim < v0: must brake at least 0.5 (v0^2 - v_lim^2) / |Δs - S_g|
        assert P.bound_acceleration(-1.0, 4.0, 8.0, 5.0, 25.0) == pytest.approx(0.5 * (16 - 64) / 20)
        assert P.bound_acceleration(-1.0, 4.0, 8.0, 25.0, 25.0) == -1.0  # no distance: skipped
        assert P.bound_acceleration(-1.0, 4.0, 8.0, math.inf, math.inf) == -1.0

    def test_eq19_printed_is_never_positive_and_ours_is_its_magnitude(self):
        rng = np.random.default_rng(3)
        ds = rng.uniform(0, 50, 1000)
        s0 = rng.uniform(0, 50, 1000)
        sg = P.gap_distance(s0, ds)
        a = P.required_acceleration(ds, 1.0, sg)
        printed = np.abs(a) * ds - sg * np.abs(a)
        assert np.all(printed <= 1e-9)
        np.testing.assert_allclose(P.dynamic_safety_cost(a, ds, sg), -printed, atol=1e-9)
        assert np.all(P.dynamic_safety_cost(a, ds, sg)[ds >= s0] == 0.0)
        assert P.dynamic_safety_cost(-5.0, math.inf, math.inf) == 0.0

    def _cluster(self, n=17, scale=1.0, dx=10.0):
        w = P.paper_omegas(n, scale)
        pts = P.candidate_paths([0, 0], [dx, 0], w)
        x = np.linspace(0, 1.5 * dx, pts.shape[1])
        k = np.abs(P.curvature(w, dx, x)).max(axis=1)
        return w, pts, k

    def test_fig19a_threat_side_costs_more(self):
        """Fig. 19a: candidates on the moving threat's side, which meet it early, cost much more."""
        w, pts, k = self._cluster()
        f_safe = np.zeros(w.size)
        for side in (+1, -1):
            d = P.dynamic_safety(pts, fig17_threat(side), f_safe, k, 0.5, heading=0.0)
            on_side = side * w > 2.2
            assert np.all(d.f_dynamic[on_side] > 0)
            assert np.all(d.f_dynamic[~on_side] == 0)
            order = np.argsort(side * w[on_side])
            assert np.all(np.diff(d.f_dynamic[on_side][order]) > 0)  # the farther out, the earlier: costlier
            np.testing.assert_array_equal(d.threat_index[on_side], 0)
            assert np.all(np.isinf(d.delta_s[~on_side]))
        right = P.dynamic_safety(pts, fig17_threat(-1), f_safe, k, 0.5, heading=0.0).f_dynamic
        left = P.dynamic_safety(pts, fig17_threat(+1), f_safe, k, 0.5, heading=0.0).f_dynamic
        np.testing.assert_allclose(right, left[::-1], rtol=1e-9)

    def test_zero_when_threat_moves_away_or_is_static(self):
        w, pts, k = self._cluster()
        for v in ([5.0, 0.0], [0.0, 0.0], [3.0, 4.0]):
            t = fig17_threat(+1, x=12.0)
            t[0, 2:4] = v
            d = P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5)
            np.testing.assert_array_equal(d.f_dynamic, 0.0)
        # behind the UAV and moving away, though its backward line would cross the cluster
        t = np.array([[-5.0, 2.0, -5.0, 0.0, 0.5]])
        np.testing.assert_array_equal(P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5).f_dynamic, 0.0)

    def test_zero_when_collision_point_beyond_threat_distance(self):
        """Eqs. (14) + (19): no cost when Δs ≥ S0 (the threat is nearer than the collision point)."""
        w, pts, k = self._cluster()
        t = np.array([[4.0, 5.0, 0.5, -1.0, 0.5]])  # crossing the cluster from above, S0 = 6.4 m
        d = P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5)
        s0 = np.hypot(4.0, 5.0)
        beyond = d.delta_s >= s0
        near = np.isfinite(d.delta_s) & ~beyond
        assert beyond.sum() >= 2 and near.sum() >= 2
        np.testing.assert_array_equal(d.f_dynamic[beyond], 0.0)
        assert np.all(d.f_dynamic[near] > 0)

    def test_most_demanding_threat_kept(self):
        w, pts, k = self._cluster()
        both = np.vstack([fig17_threat(+1), fig17_threat(-1), [[10.0, 0.0, 0.0, 0.0, 1.0]]])
        d = P.dynamic_safety(pts, both, np.zeros(w.size), k, 0.5)
        one = P.dynamic_safety(pts, fig17_threat(+1), np.zeros(w.size), k, 0.5).f_dynamic
        two = P.dynamic_safety(pts, fig17_threat(-1), np.zeros(w.size), k, 0.5).f_dynamic
        np.testing.assert_allclose(d.f_dynamic, np.maximum(one, two))
        np.testing.assert_array_equal(d.threat_index[w > 2.2], 0)
        np.testing.assert_array_equal(d.threat_index[w < -2.2], 1)
        np.testing.assert_array_equal(d.threat_index[np.abs(w) < 2.2], -1)

    def test_gaussian_filter(self):
        h = np.array([[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]])
        np.testing.assert_allclose(P.gaussian_filter_accelerations(h), [1.0, 2.0])
        np.testing.assert_array_equal(P.gaussian_filter_accelerations([[3.0, -1.0]]), [3.0, -1.0])
        got = P.gaussian_filter_accelerations([[0.0], [0.0], [1.0]], sigma_steps=1.0)
        w = np.exp(-np.array([4.0, 1.0, 0.0]) / 2)
        assert got[0] == pytest.approx(w[2] / w.sum())
        with pytest.raises(ValueError, match="sigma_steps"):
            P.gaussian_filter_accelerations([[1.0]], sigma_steps=0.0)

    def test_gaussian_filter_class(self):
        f = P.GaussianAccelerationFilter(sigma_steps=1.0, window=3)
        assert f(np.array([1.0, 1.0])) == pytest.approx([1.0, 1.0])
        f(np.array([1.0, 1.0]))
        out = f(np.array([4.0, 1.0]))
        wts = np.exp(-np.array([4.0, 1.0, 0.0]) / 2)
        assert out[0] == pytest.approx((wts[0] + wts[1] + 4 * wts[2]) / wts.sum())
        assert f.history.shape == (2, 2)  # window - 1 previous steps kept
        with pytest.raises(ValueError, match="reset"):
            f(np.zeros(3))
        f.reset()
        assert f(np.zeros(3)).shape == (3,)

    def test_filter_history_enters_eq19(self):
        w, pts, k = self._cluster()
        t = fig17_threat(+1)
        raw = P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5)
        hist = np.zeros((2, w.size))
        smooth = P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5, acceleration_history=hist)
        np.testing.assert_allclose(smooth.acceleration, raw.acceleration)
        wts = np.exp(-np.array([4.0, 1.0, 0.0]) / 2)
        np.testing.assert_allclose(smooth.acceleration_filtered, raw.acceleration * wts[2] / wts.sum())
        np.testing.assert_allclose(smooth.f_dynamic, raw.f_dynamic * wts[2] / wts.sum())
        with pytest.raises(ValueError, match="acceleration_history"):
            P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5, acceleration_history=np.zeros((2, 3)))


@settings(max_examples=200, deadline=None)
@given(
    a=st.floats(-1e4, 1e4), ds=st.one_of(st.floats(0, 1e3), st.just(math.inf)), sc=st.floats(0, 100),
    s0=st.floats(0, 1e3), vlim=st.floats(0, 100), v0=st.floats(0, 100),
)
def test_dynamic_formulas_never_nan_or_inf(a, ds, sc, s0, vlim, v0):
    sg = P.gap_distance(s0, ds)
    acc = P.required_acceleration(ds, sc, sg, v0=v0)
    b = P.bound_acceleration(acc, vlim, v0, ds, sg)
    f = P.dynamic_safety_cost(b, ds, sg)
    assert np.isfinite(acc) and np.isfinite(b) and np.isfinite(f) and f >= 0
    assert abs(b) <= P.A_LAT_MAX
    assert np.isfinite(P.dynamic_safety_cost(a, ds, sg))
