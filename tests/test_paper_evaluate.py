"""Tests of baselines/planners/paper/evaluate.py against the paper: one planning step (evaluate_cluster)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from paper_scenes import scene

from baselines.planners import paper as P

RNG_SEEDS = range(150)


class TestPipeline:
    @pytest.mark.parametrize("n", [9, 17])
    def test_selector_avoids_static_threat(self, n):
        uav = 0.3
        collisions_possible = 0
        for seed in RNG_SEEDS:
            start, tc, r, route, obs, thr = scene(seed)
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
        start, tc, r, route, obs, thr = scene(7)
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
        start, tc, _r, route, obs, thr = scene(3)
        res = P.evaluate_cluster(start, tc, P.paper_omegas(9, 1.0), route, obs, thr, uav_radius=0.3)
        with pytest.raises(dataclasses.FrozenInstanceError):
            res.index = 0
        for arr in (res.candidates, res.total, res.f_safe, res.dynamic.f_dynamic, res.omegas):
            with pytest.raises(ValueError):
                arr[0] = 0

    def test_coherence_sampling_is_converged(self):
        start, tc, _r, route, obs, thr = scene(11)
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
        start, tc, _r, route, obs, thr = scene(1)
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
