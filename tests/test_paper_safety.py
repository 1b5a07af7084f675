"""Tests of baselines/planners/paper/safety.py against the paper: section 3.1, eqs. (8)-(9): R and static safety."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.planners import paper as P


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
