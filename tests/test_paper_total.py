"""Tests of baselines/planners/paper/total.py against the paper: section 3.5, eqs. (20)-(21): total and selection."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from baselines.planners import paper as P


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
