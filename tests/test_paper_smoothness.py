"""Tests of baselines/planners/paper/smoothness.py against the paper: section 3.2, eqs. (10)-(11): smoothness and
deflection."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from baselines.planners import paper as P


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
