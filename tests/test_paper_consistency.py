"""Tests of baselines/planners/paper/consistency.py against the paper: section 3.3, eq. (12): consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from paper_scenes import min_dist_to_polyline, straight_route
from scipy.integrate import quad

from baselines.planners import paper as P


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
        route = straight_route()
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
        route = straight_route()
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
        ref = [sum(w[k] * min_dist_to_polyline(route, pts[i, k]) for k in range(p)) for i in range(pts.shape[0])]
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
            P.consistency_cost(pts, straight_route(), l1, l2)
