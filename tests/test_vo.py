"""Velocity obstacles: time to collision, VO membership and the chosen velocity on hand-made views."""

import math

import numpy as np
import pytest
from reactive_views import straight_view

from baselines.planners.vo import VelocityObstaclePolicy, VOParameters, edge_time, time_to_collision


def _decide(view, **parameters):
    return VelocityObstaclePolicy(None, VOParameters(**parameters)).decide(view)


def _heading_index(decision, speed, heading):
    return int(np.argmin(np.abs(decision.speeds - speed) + np.abs(decision.headings - heading)))


def test_time_to_collision_of_a_disc_ahead_and_of_one_coming_at_the_uav():
    offset, radius = np.array([[10.0, 0.0]]), np.array([2.0])
    velocities = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0], [0.0, 0.0], [5.0, 1.0], [5.0, 2.0]])[:, None, :]
    tc = time_to_collision(offset, radius, velocities)[:, 0]
    assert tc[0] == pytest.approx(8.0 / 5.0)
    assert np.isinf(tc[1:4]).all()  # beside it, away from it, at rest
    # |(10, 0) - (5, 1) t| = 2  ->  26 t^2 - 100 t + 96 = 0, first root; (5, 2) misses it
    assert tc[4] == pytest.approx((100 - math.sqrt(100**2 - 4 * 26 * 96)) / 52) and np.isinf(tc[5])
    coming = time_to_collision(offset, radius, np.array([[[5.0, 0.0]]]) - np.array([-3.0, 0.0]))
    assert coming[0, 0] == pytest.approx(1.0)  # the disc closes at 3 m/s: 8 m at 8 m/s


def test_edge_time_is_when_the_line_leaves_the_square():
    t = edge_time(np.array([90.0, 50.0]), np.array([[5.0, 0.0], [-5.0, 0.0], [0.0, 0.0], [5.0, 5.0]]), 1.0, 99.0)
    assert t[0] == pytest.approx(9.0 / 5.0) and t[1] == pytest.approx(89.0 / 5.0) and np.isinf(t[2])
    assert t[3] == pytest.approx(9.0 / 5.0)


def test_threat_dead_ahead_puts_the_preferred_velocity_inside_its_vo_and_the_choice_outside():
    view = straight_view(threats=[[22.0, 50.0, 0.0, 0.0, 2.5]])
    d = _decide(view)
    straight = _heading_index(d, 8.0, 0.0)
    assert not d.free[straight] and d.time_to_collision[straight] == pytest.approx((12.0 - 2.5 - 0.5 - 0.5) / 8.0)
    assert d.free[d.chosen] and abs(d.headings[d.chosen]) > 0.0
    # the chosen straight line passes the inflated threat
    direction = np.array([math.cos(d.headings[d.chosen]), math.sin(d.headings[d.chosen])])
    along = np.clip(np.dot([12.0, 0.0], direction), 0.0, None)
    assert np.hypot(*(np.array([12.0, 0.0]) - along * direction)) >= 2.5 + 0.5 + 0.5 - 1e-9
    assert d.yaw_rate != 0.0


def test_open_route_keeps_the_preferred_velocity():
    d = _decide(straight_view(speed=6.0))
    assert d.free.all() and np.allclose(d.preferred, [8.0, 0.0])
    assert d.speeds[d.chosen] == pytest.approx(8.0) and d.headings[d.chosen] == pytest.approx(0.0)
    assert d.acceleration == pytest.approx(4.0) and d.yaw_rate == pytest.approx(0.0)


def test_a_moving_threat_is_tested_with_its_velocity():
    # at rest 6 m beside the route it blocks nothing; coming at the route it blocks straight on
    still = _decide(straight_view(threats=[[20.0, 56.0, 0.0, 0.0, 2.0]]))
    assert still.free[_heading_index(still, 8.0, 0.0)]
    crossing = _decide(straight_view(threats=[[20.0, 56.0, 0.0, -4.8, 2.0]]))
    assert not crossing.free[_heading_index(crossing, 8.0, 0.0)]


def test_map_edge_and_goal():
    # heading for the edge at x = 100 from x = 95 toward a goal beyond it: straight on is in the edge's VO
    d = _decide(straight_view(position=(95.0, 50.0), goal_x=120.0))
    assert not d.free[_heading_index(d, 8.0, 0.0)]
    # an obstacle just past the goal: a velocity that arrives first stays allowed
    d = _decide(straight_view(obstacles=[[25.0, 50.0, 2.0]], goal_x=20.0, position=(10.0, 50.0)))
    assert d.free[_heading_index(d, 8.0, 0.0)] and d.headings[d.chosen] == pytest.approx(0.0)


def test_inside_the_margin_moving_away_stays_allowed():
    # 0.3 m from a threat's boundary, inside its inflated radius: away is free, toward it is not
    d = _decide(straight_view(threats=[[10.0, 53.8, 0.0, 0.0, 3.0]], heading=-math.pi / 2, speed=4.0))
    away = _heading_index(d, 4.0, -math.pi / 2)
    assert d.free[away] and d.free[d.chosen]


def test_every_velocity_blocked_takes_the_least_penalty():
    ring = [[10.0 + 3.0 * np.cos(a), 50.0 + 3.0 * np.sin(a), 1.5] for a in np.linspace(0, 2 * np.pi, 12,
                                                                                       endpoint=False)]
    d = _decide(straight_view(obstacles=ring, speed=4.0))
    assert np.array_equal(d.free, d.speeds == 0.0)  # only standing still is outside every VO
    assert d.speeds[d.chosen] == 0.0 and d.acceleration == pytest.approx(-4.0)
