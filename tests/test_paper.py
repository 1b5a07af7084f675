"""Tests of the baselines/paper package against the statements of the paper (sections 2 and 3, eqs. (1)-(21))."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from baselines import paper as P

RNG_SEEDS = range(150)


def _h(u):
    return 3.0 * u**2 - 2.0 * u**3


def _mirror(points, origin, alpha):
    """Reflect world points about the line through ``origin`` with direction ``alpha``."""
    u = np.array([math.cos(alpha), math.sin(alpha)])
    d = points - origin
    return origin + 2.0 * (d @ u)[..., None] * u - d


def _min_dist_to_polyline(poly, q):
    a, b = poly[:-1], poly[1:]
    e = b - a
    t = np.clip(((q - a) * e).sum(1) / np.maximum((e * e).sum(1), 1e-300), 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * e - q).T).min()


def _straight_route(x0=-20.0, x1=80.0, y=0.0, m=400):
    xs = np.linspace(x0, x1, m)
    return np.stack([xs, np.full(m, y)], axis=1)


# ------------------------------------------------------------------------------------------ section 2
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
        np.testing.assert_allclose(_mirror(pos, o, alpha_c), neg, atol=1e-9 * scale)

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
        res = minimize_scalar(lambda u: -(1 + 2 * u) * (1 + _h(u)), bounds=(0, 1.5), method="bounded",
                              options={"xatol": 1e-13})
        assert P.SURROUND_RATIO == pytest.approx(math.sqrt(-res.fun), rel=1e-12)

    @pytest.mark.parametrize("w", [0.3, 1.0, 2.5, 4.0])
    def test_surround_holds_when_dx_ge_kappa_omega(self, w):
        """|ω| ≥ r surrounds the threat: the closest approach to the threat centre is exactly |ω|
        (at x_mid) as long as Δx ≥ κ|ω| (κ = SURROUND_RATIO)."""
        for dx in (P.SURROUND_RATIO * w * (1 + 1e-9), 3.0 * w, 10.0 * w):
            pts = P.candidate_paths([0, 0], [dx, 0], [w, -w], num_points=20001)
            for k in range(2):
                assert _min_dist_to_polyline(pts[k], np.array([dx, 0.0])) == pytest.approx(w, rel=1e-7)

    def test_surround_fails_when_dx_lt_kappa_omega(self):
        """The precise limit of the paper's claim: closer than |ω| just beyond x_mid when Δx < κ|ω|."""
        w = 2.0
        for dx in (1.0 * w, 2.0 * w, 0.98 * P.SURROUND_RATIO * w):
            pts = P.candidate_paths([0, 0], [dx, 0], [w], num_points=20001)
            assert _min_dist_to_polyline(pts[0], np.array([dx, 0.0])) < w * (1 - 1e-5)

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


# ---------------------------------------------------------------------------------------- section 3.1
class TestStaticSafety:
    def test_fig9a_fig10a(self):
        """R = [0,0,0,1,1,1,1,1,1], σ = 0.5: the second candidate has the smallest f_safe (Fig. 10a)."""
        R = np.array([0, 0, 0, 1, 1, 1, 1, 1, 1])
        for norm in ("standard", "printed", "unit_sum"):
            f = P.static_safety_cost(R, 0.5, normalisation=norm)
            assert int(np.argmin(f)) == 1
            assert np.sum(f == f.min()) == 1

    def test_padding_choice_is_what_makes_fig10a_hold(self):
        R = np.array([0, 0, 0, 1, 1, 1, 1, 1, 1])
        assert int(np.argmin(P.static_safety_cost(R, 0.5, pad_value=0.0))) == 0

    def test_against_direct_sum_eq8(self):
        rng = np.random.default_rng(1)
        for n in (1, 4, 9, 17):
            R = rng.integers(0, 2, n)
            g = P.gaussian_kernel(0.7, n // 2)
            h = n // 2
            ref = [sum(g[k + h] * (R[k + i] if 0 <= k + i < n else 1.0) for k in range(-h, h + 1)) for i in range(n)]
            np.testing.assert_allclose(P.static_safety_cost(R, 0.7), ref, rtol=1e-12)

    def test_kernel_shape_eq9(self):
        s = 0.5
        g = P.gaussian_kernel(s, 4)
        assert g.shape == (9,)
        np.testing.assert_allclose(g, g[::-1])
        assert np.all(np.diff(g[:5]) > 0) and int(np.argmax(g)) == 4
        assert g[4] == pytest.approx(1 / (math.sqrt(2 * math.pi) * s))
        np.testing.assert_allclose(g[5:] / g[4], np.exp(-np.arange(1, 5) ** 2 / (2 * s * s)))
        assert P.gaussian_kernel(s, 4, "printed")[4] == pytest.approx(1 / math.sqrt(2 * math.pi * s))
        assert P.gaussian_kernel(s, 4, "unit_sum").sum() == pytest.approx(1.0)
        assert P.gaussian_kernel(3.0, 40).sum() == pytest.approx(1.0, rel=1e-9)  # density normalisation

    @pytest.mark.parametrize("bad", [{"sigma": 0.0, "half_width": 2}, {"sigma": 1.0, "half_width": -1},
                                     {"sigma": 1.0, "half_width": 2, "normalisation": "nope"}])
    def test_kernel_validation(self, bad):
        with pytest.raises(ValueError):
            P.gaussian_kernel(**bad)

    def test_R_validation(self):
        with pytest.raises(ValueError, match="R"):
            P.static_safety_cost([0, 2, 0])

    def test_collision_indicator_obstacles_and_threats(self):
        pts = P.candidate_paths([0, 0], [10, 0], [-3.0, 0.0, 3.0], num_points=121)
        none = np.zeros((0, 3))
        # an obstacle sitting on the top candidate only (t(n) < r0 of Fig. 7)
        np.testing.assert_array_equal(P.collision_indicator(pts, np.zeros((0, 5)), [[10, 3, 0.3]], 0.0), [0, 0, 1])
        # padded by the UAV radius, 0.3 + 1.3 reaches the middle and top candidates (1.5 m away)
        np.testing.assert_array_equal(P.collision_indicator(pts, np.zeros((0, 5)), [[10, 1.5, 0.3]], 1.3), [0, 1, 1])
        # a threat on the centre line, moving: tested at its current position
        np.testing.assert_array_equal(P.collision_indicator(pts, [[10, 0, 5, 5, 1.0]], none, 0.0), [0, 1, 0])
        np.testing.assert_array_equal(P.collision_indicator(pts, np.zeros((0, 5)), none, 0.5), [0, 0, 0])

    def test_collision_indicator_uses_segments_not_just_samples(self):
        pts = np.array([[[0.0, 0.0], [10.0, 0.0]]])
        np.testing.assert_array_equal(P.collision_indicator(pts, np.zeros((0, 5)), [[5, 0.5, 1.0]], 0.0), [1])

    def test_collision_indicator_validation(self):
        pts = P.candidate_paths([0, 0], [10, 0], [0.0])
        with pytest.raises(ValueError, match="obstacles"):
            P.collision_indicator(pts, np.zeros((0, 5)), [[1, 2]], 0.0)
        with pytest.raises(ValueError, match="radii"):
            P.collision_indicator(pts, [[1, 2, 0, 0, -1]], np.zeros((0, 3)), 0.0)
        with pytest.raises(ValueError, match="uav_radius"):
            P.collision_indicator(pts, np.zeros((0, 5)), np.zeros((0, 3)), -0.1)


# ---------------------------------------------------------------------------------------- section 3.2
class TestSmoothness:
    @pytest.mark.parametrize("w, dx", [(0.01, 3.0), (0.5, 4.0), (2.0, 5.0), (-3.0, 2.0), (6.0, 2.0), (40.0, 1.0)])
    def test_against_quad(self, w, dx):
        a, b = P.cubic_coefficients([w], dx)

        def k2(x):
            dy = 3 * a[0] * x * x + 2 * b[0] * x
            d2 = 6 * a[0] * x + 2 * b[0]
            return (d2 / (1 + dy * dy) ** 1.5) ** 2

        ref = quad(k2, 0, 1.5 * dx, points=[dx], limit=2000, epsabs=0, epsrel=1e-12)[0]
        tol = 1e-10 if abs(w) <= dx else 1e-7 if abs(w) <= 3 * dx else 1e-5
        assert P.smoothness_cost([w], dx)[0] == pytest.approx(ref, rel=tol)

    def test_small_omega_closed_form(self):
        """For |ω| ≪ Δx, K ≈ y'' and ∫ y''^2 dx over [0, 1.5 Δx] = 54 ω^2 / Δx^3."""
        dx = 5.0
        for w in (1e-3, 1e-2):
            assert P.smoothness_cost([w], dx)[0] == pytest.approx(54 * w * w / dx**3, rel=1e-4)

    def test_centre_line_is_straight_and_cost_symmetric(self):
        w = P.paper_omegas(17, 1.0)
        f = P.smoothness_cost(w, 6.0)
        assert f[8] == 0.0
        np.testing.assert_allclose(f, f[::-1], rtol=1e-12)
        assert np.all(np.diff(f[8:]) > 0)  # Fig. 11: the centre candidate is the smoothest
        np.testing.assert_array_equal(P.curvature([0.0], 6.0, np.linspace(0, 9, 50)), 0.0)

    def test_curvature_analytic_matches_geometry(self):
        o, c = np.array([1.0, 1.0]), np.array([4.0, 5.0])
        _, dx = P.cluster_frame(o, c)
        w = np.array([1.7])
        n = 4001
        pts = P.candidate_paths(o, c, w, num_points=n)[0]
        # curvature of the world polyline from the turning angle per arc length, interior points
        d1 = np.gradient(pts, axis=0)
        d2 = np.gradient(d1, axis=0)
        k_geo = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.hypot(*d1.T) ** 3
        k = P.curvature(w, dx, np.linspace(0, 1.5 * dx, n))[0]
        np.testing.assert_allclose(k_geo[5:-5], k[5:-5], rtol=1e-4, atol=1e-6)
        assert P.curvature(w, dx, [dx])[0, 0] == pytest.approx(-6 * 1.7 / dx**2, rel=1e-12)  # y' = 0 at x_mid

    def test_deflection_angles_eq11(self):
        # a right angle: step along +x, end point straight up from the corner
        pts = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]])
        np.testing.assert_allclose(P.deflection_angles(pts), [[math.pi / 2]])
        straight = P.candidate_paths([0, 0], [3, 4], [0.0], num_points=30)
        np.testing.assert_allclose(P.deflection_angles(straight), 0.0, atol=1e-7)
        # at x_mid the cubic runs parallel to the centre line; the end point A lies at atan(ω / 0.5Δx) below
        w, dx = 2.0, 8.0
        cand = P.candidate_paths([0, 0], [dx, 0], [w], num_points=2001)
        th = P.deflection_angles(cand)[0]
        assert th[1333 - 1] == pytest.approx(math.atan(w / (0.5 * dx)), abs=2e-3)

    def test_deflection_feasible(self):
        w = P.paper_omegas(17, 1.0)
        pts = P.candidate_paths([0, 0], [4, 0], w)
        th_max = P.deflection_angles(pts).max(axis=1)
        np.testing.assert_allclose(th_max, th_max[::-1], atol=1e-9)
        feas = P.deflection_feasible(pts, math.radians(60))
        np.testing.assert_array_equal(feas, th_max <= math.radians(60))
        assert feas[8] and not feas[0] and not feas[-1]
        assert P.deflection_feasible(pts, math.pi).all()
        with pytest.raises(ValueError, match="theta_max"):
            P.deflection_feasible(pts, 4.0)


# ---------------------------------------------------------------------------------------- section 3.3
class TestConsistency:
    def test_straight_route_closed_forms(self):
        """Route = centre line: mean distance over [x_start, x_mid] is |ω| ∫_0^1 h = |ω|/2; Δθ the mean |atan y'|."""
        dx = 6.0
        w = np.array([-2.0, 0.0, 1.0, 3.0])
        n = 2001
        x = np.linspace(0, dx, n)
        y, dy, _ = P.cubic_local(w, dx, x)
        pts = P.rotate_to_world([0, 0], 0.0, x, y)
        heads = np.arctan(dy)
        route = _straight_route()
        dist = P.consistency_cost(pts, route, 1.0, 0.0, candidate_headings=heads)
        np.testing.assert_allclose(dist, np.abs(w) / 2, rtol=1e-6, atol=1e-12)
        ang = P.consistency_cost(pts, route, 0.0, 1.0, candidate_headings=heads)
        a, b = P.cubic_coefficients(w, dx)
        ref = [quad(lambda t, i=i: abs(math.atan(3 * a[i] * t * t + 2 * b[i] * t)), 0, dx)[0] / dx for i in range(4)]
        np.testing.assert_allclose(ang, ref, rtol=1e-5, atol=1e-12)
        mixed = P.consistency_cost(pts, route, 0.3, 0.7, candidate_headings=heads)
        np.testing.assert_allclose(mixed, 0.3 * dist + 0.7 * ang, rtol=1e-12)
        assert mixed[1] <= 1e-12

    def test_default_headings_from_samples(self):
        dx = 6.0
        x = np.linspace(0, dx, 801)
        y, dy, _ = P.cubic_local([1.5], dx, x)
        pts = P.rotate_to_world([0, 0], 0.0, x, y)
        route = _straight_route()
        assert P.consistency_cost(pts, route, 0.0, 1.0)[0] == pytest.approx(
            P.consistency_cost(pts, route, 0.0, 1.0, candidate_headings=np.arctan(dy))[0], rel=1e-4)

    def test_rotation_and_translation_invariant(self):
        dx, alpha, o = 6.0, 0.9, np.array([5.0, -3.0])
        x = np.linspace(0, dx, 41)
        y, dy, _ = P.cubic_local([-1.0, 2.0], dx, x)
        rx = np.linspace(-10, 30, 300)
        ry = 0.8 * np.sin(rx / 4)
        base = P.consistency_cost(P.rotate_to_world([0, 0], 0.0, x, y), np.stack([rx, ry], 1), 0.5, 0.5,
                                  candidate_headings=np.arctan(dy))
        moved = P.consistency_cost(P.rotate_to_world(o, alpha, x, y), P.rotate_to_world(o, alpha, rx, ry), 0.5, 0.5,
                                   candidate_headings=alpha + np.arctan(dy))
        np.testing.assert_allclose(moved, base, rtol=1e-9, atol=1e-12)

    @pytest.mark.parametrize("seed", range(20))
    def test_nearest_route_distance_is_exact(self, seed):
        """The windowed, expanded distance kernel against a brute-force point-to-polyline reference."""
        rng = np.random.default_rng(seed)
        m = int(rng.integers(2, 300))
        route = np.cumsum(rng.normal(size=(m, 2)) * rng.uniform(0.05, 3.0), axis=0) + rng.uniform(-50, 50, 2)
        pts = rng.uniform(-60, 60, size=(int(rng.integers(1, 6)), int(rng.integers(2, 12)), 2))
        got = P.consistency_cost(pts, route, 1.0, 0.0)
        p = pts.shape[1]
        w = np.full(p, 1 / (p - 1))
        w[[0, -1]] *= 0.5
        ref = [sum(w[k] * _min_dist_to_polyline(route, pts[i, k]) for k in range(p)) for i in range(pts.shape[0])]
        np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-6)

    def test_route_with_duplicates(self):
        route = np.array([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
        pts = np.array([[[1.0, 1.0], [2.0, 1.0]]])
        assert P.consistency_cost(pts, route, 0.0, 1.0, candidate_headings=np.zeros((1, 2)))[0] == 0.0
        with pytest.raises(ValueError, match="distinct"):
            P.consistency_cost(pts, [[1.0, 1.0], [1.0, 1.0]])

    @pytest.mark.parametrize("l1, l2", [(0.5, 0.6), (1.2, -0.2), (0.0, 0.0)])
    def test_lambda_validation(self, l1, l2):
        pts = np.zeros((1, 3, 2))
        with pytest.raises(ValueError, match="lambda"):
            P.consistency_cost(pts, _straight_route(), l1, l2)


# ---------------------------------------------------------------------------------------- section 3.4
def _fig17_threat(side=+1, x=30.0, edge=2.2, r=0.5, uav=0.5, speed=5.0):
    """A moving threat ahead of a UAV flying +x, travelling towards it along the route (Fig. 17)."""
    return np.array([[x, side * (edge + r + uav), -speed, 0.0, r]])


class TestDynamicSafety:
    def test_threat_side_cross_product(self):
        thr = np.array([[5, 3, 0, 0, 1], [5, -3, 0, 0, 1], [5, 0, 0, 0, 1]], dtype=float)
        np.testing.assert_array_equal(P.threat_side([0, 0], 0.0, thr), [1, -1, 0])
        np.testing.assert_array_equal(P.threat_side([0, 0], math.pi, thr), [-1, 1, 0])

    def test_near_edge_is_bottom_on_left_top_on_right(self):
        """Fig. 17: threat on the UAV's left -> bottom edge of its swept band; on its right -> top edge."""
        for side in (+1, -1):
            thr = _fig17_threat(side)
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
        e = P.swept_near_edges([0, 0], _fig17_threat(), 0.5)
        assert e.active[0]
        e = P.swept_near_edges([0, 0], np.array([[30, 3, 5, 0, 0.5], [30, 3, 0, 0, 0.5]]), 0.5)
        np.testing.assert_array_equal(e.active, [False, False])  # receding; static

    def test_collision_point_arc_length(self):
        dx, w = 10.0, 4.0
        pts = P.candidate_paths([0, 0], [dx, 0], [w], num_points=4001)
        cp = P.collision_points(pts, _fig17_threat(edge=2.0), 0.5)
        assert cp.hit[0, 0]
        # first crossing of y = 2: 4 h(u) = 2 at u = 0.5, x* = 5
        a, b = P.cubic_coefficients([w], dx)
        arc = quad(lambda x: math.sqrt(1 + (3 * a[0] * x * x + 2 * b[0] * x) ** 2), 0, 5.0)[0]
        assert cp.arc_length[0, 0] == pytest.approx(arc, rel=1e-6)
        np.testing.assert_allclose(cp.point[0, 0], [5.0, 2.0], atol=1e-6)

    def test_no_collision_point_below_the_edge_or_behind_the_threat(self):
        pts = P.candidate_paths([0, 0], [10, 0], [1.0, 4.0], num_points=61)
        cp = P.collision_points(pts, _fig17_threat(edge=2.0), 0.5)
        np.testing.assert_array_equal(cp.hit[0], [False, True])
        assert cp.arc_length[0, 0] == math.inf
        cp = P.collision_points(pts, _fig17_threat(edge=2.0, x=8.0), 0.5)  # edge ray ends at x = 8 < 15
        assert cp.hit[0, 1]
        cp = P.collision_points(pts, _fig17_threat(edge=2.0, x=3.0), 0.5)  # crossing points behind the threat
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
            d = P.dynamic_safety(pts, _fig17_threat(side), f_safe, k, 0.5, heading=0.0)
            on_side = side * w > 2.2
            assert np.all(d.f_dynamic[on_side] > 0)
            assert np.all(d.f_dynamic[~on_side] == 0)
            order = np.argsort(side * w[on_side])
            assert np.all(np.diff(d.f_dynamic[on_side][order]) > 0)  # the farther out, the earlier: costlier
            np.testing.assert_array_equal(d.threat_index[on_side], 0)
            assert np.all(np.isinf(d.delta_s[~on_side]))
        right = P.dynamic_safety(pts, _fig17_threat(-1), f_safe, k, 0.5, heading=0.0).f_dynamic
        left = P.dynamic_safety(pts, _fig17_threat(+1), f_safe, k, 0.5, heading=0.0).f_dynamic
        np.testing.assert_allclose(right, left[::-1], rtol=1e-9)

    def test_zero_when_threat_moves_away_or_is_static(self):
        w, pts, k = self._cluster()
        for v in ([5.0, 0.0], [0.0, 0.0], [3.0, 4.0]):
            t = _fig17_threat(+1, x=12.0)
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
        both = np.vstack([_fig17_threat(+1), _fig17_threat(-1), [[10.0, 0.0, 0.0, 0.0, 1.0]]])
        d = P.dynamic_safety(pts, both, np.zeros(w.size), k, 0.5)
        one = P.dynamic_safety(pts, _fig17_threat(+1), np.zeros(w.size), k, 0.5).f_dynamic
        two = P.dynamic_safety(pts, _fig17_threat(-1), np.zeros(w.size), k, 0.5).f_dynamic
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
        t = _fig17_threat(+1)
        raw = P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5)
        hist = np.zeros((2, w.size))
        smooth = P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5, acceleration_history=hist)
        np.testing.assert_allclose(smooth.acceleration, raw.acceleration)
        wts = np.exp(-np.array([4.0, 1.0, 0.0]) / 2)
        np.testing.assert_allclose(smooth.acceleration_filtered, raw.acceleration * wts[2] / wts.sum())
        np.testing.assert_allclose(smooth.f_dynamic, raw.f_dynamic * wts[2] / wts.sum())
        with pytest.raises(ValueError, match="acceleration_history"):
            P.dynamic_safety(pts, t, np.zeros(w.size), k, 0.5, acceleration_history=np.zeros((2, 3)))


# ---------------------------------------------------------------------------------------- section 3.5
class TestTotalAndSelection:
    def test_weights_validation_eq20(self):
        f = np.ones(3)
        for bad in [(0.5, 0.5, 0.5, 0.5), (0.65, 0.15, 0.1), (1.2, -0.2, 0.0, 0.0), (math.nan, 0.5, 0.25, 0.25)]:
            with pytest.raises(ValueError, match="weights"):
                P.total_cost(f, f, f, f, bad)
        with pytest.raises(ValueError, match="f_dynamic"):
            P.total_cost(f, f, f, -f)
        with pytest.raises(ValueError, match="lengths"):
            P.total_cost(f, f, f, np.ones(2))

    def test_safety_focus_eq21(self):
        assert P.is_safety_focused(P.PAPER_WEIGHTS)
        assert not P.is_safety_focused((0.25, 0.25, 0.25, 0.25))
        assert not P.is_safety_focused((0.3, 0.4, 0.2, 0.1))
        with pytest.raises(ValueError):
            P.is_safety_focused((0.9, 0.9, 0.0, 0.0))

    def test_normalisation(self):
        np.testing.assert_allclose(P.normalise_cost([0.0, 2.0, 4.0]), [0.0, 0.5, 1.0])
        np.testing.assert_array_equal(P.normalise_cost([0.0, 0.0]), [0.0, 0.0])
        t = P.total_cost([0, 1, 2.0], [10, 0, 5.0], [0, 0, 0.0], [3, 0, 0.0])
        np.testing.assert_allclose(t, [0.15 * 1 + 0.10 * 1, 0.65 * 0.5, 0.65 * 1 + 0.15 * 0.5])

    def test_paper_weights_make_collision_free_candidates_win(self):
        """With σ = 0.5 and β = (0.65, 0.15, 0.1, 0.1), every collision-free candidate has a lower total
        than every colliding one, whatever the other three costs: checked for all 2^9 R patterns."""
        worst_other = sum(P.PAPER_WEIGHTS[1:])
        for bits in itertools.product((0, 1), repeat=9):
            R = np.array(bits)
            if R.all() or not R.any():
                continue
            fs = P.normalise_cost(P.static_safety_cost(R, 0.5))
            assert P.PAPER_WEIGHTS[0] * fs[R == 0].max() + worst_other < P.PAPER_WEIGHTS[0] * fs[R == 1].min()

    def test_select_candidate(self):
        t = np.array([0.3, 0.1, 0.2, 0.1])
        assert P.select_candidate(t) == (1, False)
        assert P.select_candidate(t, np.array([True, False, True, False])) == (2, False)
        sel = P.select_candidate(t, np.zeros(4, dtype=bool))
        assert sel.index == 1 and sel.fallback
        with pytest.raises(ValueError, match="feasible"):
            P.select_candidate(t, [1, 0, 1, 0])


# ---------------------------------------------------------------------------------------- pipeline
def _scene(seed):
    rng = np.random.default_rng(seed)
    route = _straight_route(-20.0, 120.0, float(rng.uniform(-0.5, 0.5)), 400)
    start = np.array([float(rng.uniform(0, 20)), 0.0])
    d = float(rng.uniform(4.0, 15.0))
    r = float(rng.uniform(0.3, 1.5))
    threat_c = start + [d, float(rng.uniform(-0.6, 0.6) * r)]  # on/near the centre line
    k = int(rng.integers(0, 9))
    obstacles = np.column_stack([rng.uniform(start[0], start[0] + 1.6 * d, k), rng.uniform(-10, 10, k),
                                 rng.uniform(0.2, 1.5, k)])
    threats = np.array([[*threat_c, 0.0, 0.0, r]])
    if rng.random() < 0.5:  # sometimes also a moving threat
        threats = np.vstack([threats, [start[0] + 2 * d, rng.uniform(-6, 6), -rng.uniform(1, 8), 0.0, 0.5]])
    return start, threat_c, r, route, obstacles, threats


class TestPipeline:
    @pytest.mark.parametrize("n", [9, 17])
    def test_selector_avoids_static_threat(self, n):
        uav = 0.3
        collisions_possible = 0
        for seed in RNG_SEEDS:
            start, tc, r, route, obs, thr = _scene(seed)
            w = P.paper_omegas(n, r + uav)
            res = P.evaluate_cluster(start, tc, w, route, obs, thr, uav_radius=uav,
                                     params=P.CostParameters(theta_max=None))
            if (res.collision == 0).any():
                assert res.collision[res.index] == 0, seed
            else:
                collisions_possible += 1
            res = P.evaluate_cluster(start, tc, w, route, obs, thr, uav_radius=uav)
            free = (res.collision == 0) & res.feasible
            if free.any():
                assert res.collision[res.index] == 0 and res.feasible[res.index], seed
        assert collisions_possible < len(RNG_SEEDS) // 4  # the scenes are mostly solvable

    def test_result_is_consistent_with_the_parts(self):
        start, tc, r, route, obs, thr = _scene(7)
        thr = np.vstack([thr, [[start[0] + 12, 3.5, -6.0, 0.0, 0.5]]])
        w = P.paper_omegas(17, r + 0.3)
        res = P.evaluate_cluster(start, tc, w, route, obs, thr, uav_radius=0.3)
        pts = P.candidate_paths(start, tc, w)
        np.testing.assert_allclose(res.candidates, pts, atol=1e-12)
        np.testing.assert_array_equal(res.collision, P.collision_indicator(pts, thr, obs, 0.3))
        np.testing.assert_allclose(res.f_safe, P.static_safety_cost(res.collision, 0.5))
        np.testing.assert_allclose(res.f_smooth, P.smoothness_cost(w, res.dx))
        x = np.linspace(0, res.dx, 11)
        y, dy, _ = P.cubic_local(w, res.dx, x)
        coh = P.consistency_cost(P.rotate_to_world(start, res.alpha, x, y), route, 0.5, 0.5,
                                 candidate_headings=res.alpha + np.arctan(dy))
        np.testing.assert_allclose(res.f_coherence, coh, rtol=1e-12)
        xs = np.linspace(0, 1.5 * res.dx, 61)
        kmax = np.abs(P.curvature(w, res.dx, xs)).max(axis=1)
        np.testing.assert_allclose(res.max_curvature, kmax, rtol=1e-12)
        dyn = P.dynamic_safety(pts, thr, res.f_safe, kmax, 0.3, heading=res.alpha)
        np.testing.assert_allclose(res.f_dynamic, dyn.f_dynamic, rtol=1e-9)
        assert res.f_dynamic.max() > 0
        np.testing.assert_allclose(res.total, P.total_cost(res.f_safe, res.f_smooth, res.f_coherence, res.f_dynamic))
        np.testing.assert_array_equal(res.feasible, P.deflection_feasible(pts, math.pi / 2))
        assert (res.index, res.fallback) == P.select_candidate(res.total, res.feasible)
        np.testing.assert_array_equal(res.chosen, res.candidates[res.index])

    def test_result_is_frozen(self):
        start, tc, _r, route, obs, thr = _scene(3)
        res = P.evaluate_cluster(start, tc, P.paper_omegas(9, 1.0), route, obs, thr, uav_radius=0.3)
        with pytest.raises(dataclasses.FrozenInstanceError):
            res.index = 0
        for arr in (res.candidates, res.total, res.f_safe, res.dynamic.f_dynamic, res.omegas):
            with pytest.raises(ValueError):
                arr[0] = 0

    def test_coherence_sampling_is_converged(self):
        start, tc, _r, route, obs, thr = _scene(11)
        w = P.paper_omegas(17, 1.0)
        coarse = P.evaluate_cluster(start, tc, w, route, obs, thr, uav_radius=0.3).f_coherence
        fine = P.evaluate_cluster(start, tc, w, route, obs, thr, uav_radius=0.3,
                                  params=P.CostParameters(coherence_points=401)).f_coherence
        np.testing.assert_allclose(coarse, fine, rtol=5e-3, atol=1e-3)

    def test_map_edge_collides_only_when_given(self):
        # route along y = 3 near the map's bottom edge: the clockwise half of the cluster leaves the map
        route = np.column_stack([np.linspace(0, 60, 121), np.full(121, 3.0)])
        start, tc, w = [5.0, 3.0], [20.0, 3.0], P.paper_omegas(9, 2.0)
        empty = np.empty((0, 3))
        free = P.evaluate_cluster(start, tc, w, route, empty, np.empty((0, 5)), uav_radius=0.5)
        edged = P.evaluate_cluster(start, tc, w, route, empty, np.empty((0, 5)), uav_radius=0.5, map_size=100.0)
        below = (np.asarray(edged.candidates)[..., 1] < 0.5).any(axis=1)  # within the UAV radius of y = 0
        assert below.any() and not below.all()
        np.testing.assert_array_equal(free.collision, 0)
        np.testing.assert_array_equal(edged.collision.astype(bool), below)
        assert not below[edged.index]
        for bad in (0.0, float("nan")):
            with pytest.raises(ValueError, match="map_size"):
                P.evaluate_cluster(start, tc, w, route, empty, np.empty((0, 5)), uav_radius=0.5, map_size=bad)

    def test_pipeline_validation(self):
        start, tc, _r, route, obs, thr = _scene(1)
        w = P.paper_omegas(9, 1.0)
        with pytest.raises(ValueError, match="weights"):
            P.evaluate_cluster(start, tc, w, route, obs, thr, uav_radius=0.3,
                               params=P.CostParameters(weights=(0.7, 0.15, 0.1, 0.1)))
        with pytest.raises(ValueError, match="coincides"):
            P.evaluate_cluster(start, start, w, route, obs, thr, uav_radius=0.3)
        with pytest.raises(ValueError, match="coherence_span"):
            P.evaluate_cluster(start, tc, w, route, obs, thr, uav_radius=0.3,
                               params=P.CostParameters(coherence_span="all"))
        with pytest.raises(ValueError, match="threats"):
            P.evaluate_cluster(start, tc, w, route, obs, thr[:, :4], uav_radius=0.3)


_coord = st.floats(-300, 300)
_point_st = st.tuples(_coord, _coord)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    start=_point_st,
    angle=st.floats(-math.pi, math.pi),
    dist=st.floats(1e-3, 200),
    omegas=st.lists(st.floats(-100, 100), min_size=1, max_size=20),
    route=st.lists(_point_st, min_size=2, max_size=40),
    obstacles=st.lists(st.tuples(_coord, _coord, st.floats(0, 50)), max_size=10),
    threats=st.lists(st.tuples(_coord, _coord, st.floats(-50, 50), st.floats(-50, 50), st.floats(0, 50)),
                     max_size=5),
    uav=st.floats(0, 10),
    history=st.booleans(),
    span=st.sampled_from(["start_to_mid", "start_to_end"]),
)
def test_random_inputs_give_finite_costs(start, angle, dist, omegas, route, obstacles, threats, uav, history, span):
    route = np.array(route)
    assume(len({tuple(p) for p in route}) >= 2)
    o = np.array(start)
    tc = o + dist * np.array([math.cos(angle), math.sin(angle)])
    assume(np.hypot(*(tc - o)) >= 1e-3)
    thr = np.array(threats).reshape(-1, 5)
    if thr.size:  # always include the surrounded threat, sometimes moving straight at the UAV
        thr[0, :2] = tc
    w = np.array(omegas)
    hist = np.linspace(-100, 100, 2 * w.size).reshape(2, w.size) if history else None
    res = P.evaluate_cluster(o, tc, w, route, np.array(obstacles).reshape(-1, 3), thr, uav_radius=uav,
                             acceleration_history=hist, params=P.CostParameters(coherence_span=span))
    for arr in (res.f_safe, res.f_smooth, res.f_coherence, res.f_dynamic, res.total, res.max_curvature,
                res.max_deflection, res.dynamic.acceleration, res.dynamic.acceleration_filtered, res.dynamic.v_lim):
        assert np.all(np.isfinite(arr)), arr
    assert np.all(res.f_safe >= 0) and np.all(res.f_smooth >= 0) and np.all(res.f_coherence >= 0)
    assert np.all(res.f_dynamic >= 0)
    assert np.all((res.total >= 0) & (res.total <= 1 + 1e-12))
    assert 0 <= res.index < w.size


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
