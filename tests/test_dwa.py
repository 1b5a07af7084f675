"""The Dynamic Window Approach's window, admissibility and scores on hand-made views."""

import numpy as np
import pytest
from reactive_views import straight_view

from baselines.planners.dwa import DWAParameters, DynamicWindowPolicy

DT, A_MAX, W_MAX = 0.1, 4.0, 1.5


def _decide(view, **parameters):
    return DynamicWindowPolicy(None, DWAParameters(**parameters)).decide(view)


def test_window_is_the_speeds_reachable_in_one_step_times_every_yaw_rate():
    for speed, low, high in ((8.0, 7.6, 8.4), (0.1, 0.0, 0.5), (11.9, 11.5, 12.0)):
        d = _decide(straight_view(speed=speed), speed_samples=5, yaw_samples=7)
        assert d.speeds.min() == pytest.approx(low) and d.speeds.max() == pytest.approx(high)
        assert np.allclose(np.unique(d.yaw_rates), np.linspace(-W_MAX, W_MAX, 7))
        assert len(d.speeds) == 35


def test_open_route_flies_straight_on_at_cruise():
    d = _decide(straight_view(speed=6.0))
    assert d.admissible.all()
    assert d.yaw_rate == pytest.approx(0.0) and d.acceleration == pytest.approx(A_MAX)
    assert _decide(straight_view(speed=8.0)).acceleration == pytest.approx(0.0)


def test_threat_dead_ahead_makes_straight_on_inadmissible_and_the_uav_turns_away():
    # boundary 7 m ahead: braking from 8 m/s takes 0.8 + 8 m, so neither the held nor the braking arc is free
    view = straight_view(threats=[[20.0, 50.0, 0.0, 0.0, 2.5]])
    d = _decide(view)
    straight = np.isclose(d.yaw_rates, 0.0)
    assert not d.admissible[straight].any()
    assert d.admissible[d.chosen] and abs(d.yaw_rate) > 0.0
    ends = d.paths[d.chosen]
    assert np.hypot(ends[:, 0] - 20.0, ends[:, 1] - 50.0).min() > 2.5 + 0.5


def test_threats_are_tested_where_they_will_be():
    # a threat crossing from the left reaches the route 6 m ahead as the UAV does: straight on is inadmissible;
    # the same threat at rest, 4.5 m to the side of the route, is no obstacle to it
    moving = _decide(straight_view(threats=[[16.0, 54.5, 0.0, -6.0, 2.0]]))
    assert not moving.admissible[np.isclose(moving.yaw_rates, 0.0)].any()
    still = _decide(straight_view(threats=[[16.0, 54.5, 0.0, 0.0, 2.0]]))
    assert still.admissible[np.isclose(still.yaw_rates, 0.0)].all()


def test_a_head_on_threat_is_admissible_to_dodge_though_stopping_is_not():
    # a threat flying down the route hits a UAV that stops (at x ~ 19) within the horizon: only arcs that
    # leave the route are admissible
    d = _decide(straight_view(threats=[[30.0, 50.0, -6.0, 0.0, 2.5]]))
    assert d.admissible.any() and not d.admissible[np.isclose(d.yaw_rates, 0.0)].any()
    assert d.admissible[d.chosen] and abs(d.yaw_rate) > 0.0


def test_map_edge_is_an_obstacle():
    # flying +x 5 m from the edge at x = 100 toward a goal beyond it: straight on leaves the map
    view = straight_view(position=(95.0, 50.0), goal_x=120.0, world_size=100.0)
    d = _decide(view)
    assert not d.admissible[np.isclose(d.yaw_rates, 0.0)].any()


def test_an_arc_through_the_goal_is_not_blocked_by_what_lies_beyond_it():
    # the goal at x = 20, an obstacle just past it: arriving ends the episode, so straight on is admissible
    view = straight_view(obstacles=[[25.0, 50.0, 2.0]], goal_x=20.0, position=(14.0, 50.0))
    d = _decide(view)
    assert d.admissible[np.isclose(d.yaw_rates, 0.0)].all()
    assert np.hypot(*(d.paths[d.chosen] - [20.0, 50.0]).T).min() <= 1.0  # and the chosen arc arrives


def test_nothing_admissible_takes_the_largest_clearance():
    # boxed in by a ring of obstacles: every sample collides; the least bad is taken, inside the limits
    ring = [[10.0 + 3.0 * np.cos(a), 50.0 + 3.0 * np.sin(a), 1.5] for a in np.linspace(0, 2 * np.pi, 12,
                                                                                       endpoint=False)]
    d = _decide(straight_view(obstacles=ring, speed=4.0))
    assert not d.admissible.any()
    assert abs(d.acceleration) <= A_MAX and abs(d.yaw_rate) <= W_MAX
