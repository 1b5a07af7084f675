"""Tests of baselines/planners/paper/cluster.py against the paper: section 2, eqs. (1)-(7): the candidate cluster."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from paper_scenes import hermite, min_dist_to_polyline, mirror
from scipy.optimize import minimize_scalar

from baselines.planners import paper as P


class TestCluster:
    def test_paper_omegas(self):
        np.testing.assert_allclose(P.paper_omegas(9, 1.0), [-2, -1.5, -1, -0.5, 0, 0.5, 1, 1.5, 2])
        w17 = P.paper_omegas(17, 2.0)
        np.testing.assert_allclose(w17, np.arange(-4, 4.01, 0.5) * 2.0)
        assert w17.size == 17

    @pytest.mark.parametrize("n", [0, 8, 10, 16, 18, True])
    def test_paper_omegas_rejects_other_counts(self, n):
        with pytest.raises(ValueError, match="9 or 17"):
            P.paper_omegas(n, 1.0)

    @pytest.mark.parametrize("scale", [0.0, -1.0, math.inf, math.nan])
    def test_paper_omegas_rejects_bad_scale(self, scale):
        with pytest.raises(ValueError, match="scale"):
            P.paper_omegas(9, scale)

    def test_coefficients_eq1_eq2(self):
        w = np.array([-3.0, 0.0, 0.7, 2.0])
        a, b = P.cubic_coefficients(w, 4.0)
        # eq. (1) with c = 0, y_start = 0, y_mid = omega (eq. (2))
        np.testing.assert_allclose(a, 2 * (0 - w) / 4.0**3)
        np.testing.assert_allclose(b, 3 * (w - 0) / 4.0**2)

    @given(st.floats(-50, 50), st.floats(0.01, 100))
    def test_end_point_derivation(self, w, dx):
        """Section 2: y(x_start) = y(1.5 Δx + x_start) = y_start, and y(x_mid) = y_start + ω with y' = 0."""
        y, dy, d2y = P.cubic_local([w], dx, [0.0, dx, 1.5 * dx])
        scale = max(abs(w), 1e-12)
        assert abs(y[0, 0]) <= 1e-12 * scale
        assert abs(y[0, 2]) <= 1e-9 * scale  # the common end point A
        assert y[0, 1] == pytest.approx(w, rel=1e-12, abs=1e-12)  # the purple extreme point of Fig. 1
        assert abs(dy[0, 1]) <= 1e-9 * scale / dx
        assert abs(dy[0, 0]) == 0.0  # tangent to the centre line at O (c = 0)
        assert d2y[0, 1] == pytest.approx(-6 * w / dx**2, rel=1e-9, abs=1e-12)

    def test_candidates_start_at_O_end_at_A_and_omega_zero_is_centre_line(self):
        o = np.array([3.0, -2.0])
        c = np.array([7.0, 1.0])  # alpha = atan2(3, 4), dx = 5
        w = P.paper_omegas(17, 0.8)
        pts = P.candidate_paths(o, c, w, num_points=61)
        assert pts.shape == (17, 61, 2)
        alpha, dx = P.cluster_frame(o, c)
        assert dx == pytest.approx(5.0) and alpha == pytest.approx(math.atan2(3, 4))
        u = np.array([math.cos(alpha), math.sin(alpha)])
        np.testing.assert_allclose(pts[:, 0], np.broadcast_to(o, (17, 2)), atol=1e-12)
        np.testing.assert_allclose(pts[:, -1], np.broadcast_to(o + 1.5 * dx * u, (17, 2)), atol=1e-9)
        centre = pts[8]  # omega = 0
        d = centre - o
        np.testing.assert_allclose(d[:, 0] * u[1] - d[:, 1] * u[0], 0.0, atol=1e-12)  # on the line OA
        np.testing.assert_allclose(d @ u, np.linspace(0, 1.5 * dx, 61), atol=1e-12)  # uniform in local x

    def test_extreme_points_at_x_mid(self):
        """Fig. 1 purple points: the farthest point from the centre line is at x_mid, at offset ω."""
        o = np.array([0.0, 0.0])
        c = np.array([4.0, 4.0])
        w = P.paper_omegas(9, 1.0)
        pts = P.candidate_paths(o, c, w, num_points=61)  # x_mid is sample 40
        alpha, dx = P.cluster_frame(o, c)
        n = np.array([-math.sin(alpha), math.cos(alpha)])
        lateral = (pts - o) @ n
        for i, wi in enumerate(w):
            assert lateral[i, 40] == pytest.approx(wi, abs=1e-12)
            if wi != 0:
                assert np.argmax(np.abs(lateral[i])) == 40
        np.testing.assert_allclose(pts[:, 40], o + dx * np.array([math.cos(alpha), math.sin(alpha)]) + w[:, None] * n,
                                   atol=1e-12)

    @given(st.floats(-math.pi, math.pi), st.floats(-100, 100), st.floats(-100, 100), st.floats(0.05, 60),
           st.lists(st.floats(0.0, 30.0), min_size=1, max_size=6))
    def test_symmetry_eq3_eq4_after_rotation(self, alpha, ox, oy, dx, ws):
        """Eqs. (3)-(4): y(ω) - y_start = -(y(-ω) - y_start); rotation (7) keeps the mirror symmetry."""
        o = np.array([ox, oy])
        c = o + dx * np.array([math.cos(alpha), math.sin(alpha)])
        assume(np.hypot(*(c - o)) >= 0.05)
        w = np.array(ws)
        alpha_c, _ = P.cluster_frame(o, c)
        pos = P.candidate_paths(o, c, w, num_points=31)
        neg = P.candidate_paths(o, c, -w, num_points=31)
        scale = 1.0 + abs(ox) + abs(oy) + dx + w.max()
        np.testing.assert_allclose(mirror(pos, o, alpha_c), neg, atol=1e-9 * scale)

    def test_rotation_eq7(self):
        o = np.array([1.0, 2.0])
        alpha = math.atan(2 / 3)  # the paper's Figs. 3-6
        x = np.array([0.0, 1.0, 2.0])
        y = np.array([0.0, 0.5, -1.0])
        got = P.rotate_to_world(o, alpha, x, y)
        ca, sa = math.cos(alpha), math.sin(alpha)
        np.testing.assert_allclose(got[:, 0], x * ca - y * sa + o[0])
        np.testing.assert_allclose(got[:, 1], x * sa + y * ca + o[1])
        np.testing.assert_allclose(np.hypot(*(got - o).T), np.hypot(x, y))  # a rotation about O

    def test_cluster_matches_local_cubic(self):
        o, c = np.array([-1.0, 5.0]), np.array([2.0, 9.0])
        w = np.array([-1.3, 0.4, 2.2])
        alpha, dx = P.cluster_frame(o, c)
        x = np.linspace(0, 1.5 * dx, 25)
        y, _, _ = P.cubic_local(w, dx, x)
        np.testing.assert_allclose(P.candidate_paths(o, c, w, 25), P.rotate_to_world(o, alpha, x, y), atol=1e-12)

    def test_surround_ratio_constant(self):
        res = minimize_scalar(lambda u: -(1 + 2 * u) * (1 + hermite(u)), bounds=(0, 1.5), method="bounded",
                              options={"xatol": 1e-13})
        assert P.SURROUND_RATIO == pytest.approx(math.sqrt(-res.fun), rel=1e-12)

    @pytest.mark.parametrize("w", [0.3, 1.0, 2.5, 4.0])
    def test_surround_holds_when_dx_ge_kappa_omega(self, w):
        """|ω| ≥ r surrounds the threat: the closest approach to the threat centre is exactly |ω|
        (at x_mid) as long as Δx ≥ κ|ω| (κ = SURROUND_RATIO)."""
        for dx in (P.SURROUND_RATIO * w * (1 + 1e-9), 3.0 * w, 10.0 * w):
            pts = P.candidate_paths([0, 0], [dx, 0], [w, -w], num_points=20001)
            for k in range(2):
                assert min_dist_to_polyline(pts[k], np.array([dx, 0.0])) == pytest.approx(w, rel=1e-7)

    def test_surround_fails_when_dx_lt_kappa_omega(self):
        """The precise limit of the paper's claim: closer than |ω| just beyond x_mid when Δx < κ|ω|."""
        w = 2.0
        for dx in (1.0 * w, 2.0 * w, 0.98 * P.SURROUND_RATIO * w):
            pts = P.candidate_paths([0, 0], [dx, 0], [w], num_points=20001)
            assert min_dist_to_polyline(pts[0], np.array([dx, 0.0])) < w * (1 - 1e-5)

    def test_collision_indicator_matches_surround_statement(self):
        r, uav = 0.9, 0.5  # r + uav = 1.4 is not one of the omegas (at equality the chords decide)
        dx = 12.0
        w = P.paper_omegas(17, 0.5)  # |w| up to 4 < dx / kappa
        assert dx >= P.SURROUND_RATIO * np.abs(w).max()
        pts = P.candidate_paths([0, 0], [dx, 0], w, num_points=401)
        R = P.collision_indicator(pts, [[dx, 0, 0, 0, r]], np.zeros((0, 3)), uav)
        expected = (np.abs(w) < r + uav).astype(int)  # |ω| ≥ r + uav_radius avoids, |ω| < r + uav collides
        np.testing.assert_array_equal(R, expected)

    @pytest.mark.parametrize(
        "args, match",
        [
            (([1.0, 2.0], [1.0, 2.0], [0.0]), "coincides"),
            (([1.0, 2.0], [1.0 + 1e-9, 2.0], [0.0]), "coincides"),
            (([math.nan, 0.0], [1.0, 2.0], [0.0]), "start"),
            (([0.0, 0.0], [math.inf, 2.0], [0.0]), "threat_center"),
            (([0.0, 0.0, 0.0], [1.0, 2.0], [0.0]), "start"),
            (([0.0, 0.0], [1.0, 2.0], []), "omegas"),
            (([0.0, 0.0], [1.0, 2.0], [[0.0]]), "omegas"),
            (([0.0, 0.0], [1.0, 2.0], [math.nan]), "omegas"),
        ],
    )
    def test_candidate_paths_validation(self, args, match):
        with pytest.raises(ValueError, match=match):
            P.candidate_paths(*args)

    @pytest.mark.parametrize("n", [0, 1, 2.5, True])
    def test_num_points_validation(self, n):
        with pytest.raises(ValueError, match="num_points"):
            P.candidate_paths([0, 0], [1, 0], [0.0], num_points=n)
