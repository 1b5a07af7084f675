"""Rules of the reactive anchors pinned on hand-made views, each expected value derived by hand from the rule:
``baselines.planners.reactive`` (discs, rollout, clearance timing, look-ahead point), ``baselines.planners.dwa``
(braking rollout held to the horizon, the heading term, the fallback), ``baselines.planners.vo`` (candidates,
preferred velocity, the choice when every velocity is inside some VO, the command)."""

import math

import numpy as np
import pytest
from reactive_views import straight_view

from baselines.planners.dwa import DWAParameters, DynamicWindowPolicy
from baselines.planners.reactive import RouteTracker, clearance, discs, rollout
from baselines.planners.vo import VelocityObstaclePolicy, VOParameters

DT, A_MAX, W_MAX = 0.1, 4.0, 1.5


# --- baselines.planners.reactive ---------------------------------------------------------------------------------
def test_discs_inflate_by_uav_radius_and_margin_and_keep_obstacles_within_reach():
    # UAV at (10, 50), radius 0.5. Obstacle A: boundary 9 m from the centre; B: 20 m; threats always kept.
    view = straight_view(obstacles=[[20.0, 50.0, 1.0], [31.0, 50.0, 1.0]], threats=[[90.0, 90.0, 1.0, 2.0, 3.0]])
    rows = discs(view, margin=0.25, reach=8.3)  # kept when 9 <= 8.3 + 0.5 + 0.25 = 9.05
    assert rows.tolist() == [[20.0, 50.0, 0.0, 0.0, 1.75], [90.0, 90.0, 1.0, 2.0, 3.75]]
    assert len(discs(view, margin=0.25, reach=8.2)) == 1  # 9 > 8.95: A left out, the threat kept
    assert len(discs(view, margin=0.0, reach=19.5)) == 3  # B: 20 <= 19.5 + 0.5


def test_rollout_turns_first_then_moves_along_the_new_heading():
    view = straight_view(speed=8.0)
    speeds = np.array([[2.0, 4.0]])
    yaw = np.array([[1.0, -0.5]])
    positions, headings = rollout(view, speeds, yaw)
    h1, h2 = 0.1, 0.05  # heading after step 1 and 2
    p1 = np.array([10.0, 50.0]) + 0.1 * 2.0 * np.array([math.cos(h1), math.sin(h1)])
    p2 = p1 + 0.1 * 4.0 * np.array([math.cos(h2), math.sin(h2)])
    assert headings[0] == pytest.approx([h1, h2], abs=1e-12)
    assert positions[0] == pytest.approx(np.array([p1, p2]), abs=1e-12)


def test_clearance_tests_step_k_against_threats_predicted_k_steps_ahead_and_insets_the_edge():
    # a threat moving +x at 10 m/s from (60, 50), r 1; the UAV held at (50, 50) for 3 steps: after step k the
    # threat's centre is at 60 + k (k dt = 0.1 k s): clearance 10 + k - 1 - 0.5 (threat radius + UAV's inflation)
    view = straight_view(threats=[[60.0, 50.0, 10.0, 0.0, 1.0]], position=(50.0, 50.0))
    rows = discs(view, 0.0, 100.0)
    positions = np.full((1, 3, 2), [50.0, 50.0])
    assert clearance(view, positions, rows, 0.0)[0] == pytest.approx([9.5, 10.5, 11.5])
    # near the edge: x = 1.2 is 1.2 m from it, less the UAV's radius and the edge margin
    edge = clearance(view, np.array([[[1.2, 50.0]]]), rows[:0], 0.3)
    assert edge[0, 0] == pytest.approx(1.2 - 0.5 - 0.3)


def test_lookahead_point_is_arc_length_past_the_projection_capped_at_the_goal():
    view = straight_view(position=(10.0, 47.0), goal_x=60.0)  # projects to s = 10 on y = 50
    tracker = RouteTracker()
    point, left = tracker.lookahead_point(view, 12.5)
    assert point == pytest.approx([22.5, 50.0]) and left == pytest.approx(50.0)
    point, left = tracker.lookahead_point(view, 80.0)
    assert point == pytest.approx([60.0, 50.0])


# --- baselines.planners.dwa --------------------------------------------------------------------------------------
def _dwa(view, **parameters):
    return DynamicWindowPolicy(None, DWAParameters(**parameters)).decide(view)


def test_braking_on_the_arc_admits_a_straight_sample_whose_held_arc_is_blocked():
    # obstacle boundary 12 m ahead (centre 24, r 1.5, UAV r 0.5): held for 2.5 s any straight sample (>= 7.6
    # m/s) travels >= 19 m into it; braking at 4 m/s² from v' <= 8.4 travels <= 0.1 * (8.4 + 8.0 + ... + 0.4)
    # = 9.24 m, leaving >= 2.76 m > margin 0.5: admissible through braking only
    d = _dwa(straight_view(obstacles=[[24.0, 50.0, 1.5]]))
    straight = np.isclose(d.yaw_rates, 0.0)
    held_end = d.paths[straight][:, -1, 0]
    assert (held_end > 22.0).all()  # the held arcs reach the obstacle
    assert d.admissible[straight].all()


def test_a_braked_sample_must_stay_clear_while_stopped_until_the_horizon():
    # a threat (r 1) flies down the route at 6 m/s from x = 34.8. Braking from 8.4 m/s stops at x = 19.24 after
    # 2.1 s; the threat comes within the margin of it (centre < 19.24 + 2) only after 2.26 s, before the 2.5 s
    # horizon: inadmissible. From 7.6 m/s the UAV stops at 17.6; the threat is within the margin only once its
    # centre < 19.6, after 2.53 s, beyond the horizon: admissible. Every held straight arc meets it earlier.
    d = _dwa(straight_view(threats=[[34.8, 50.0, -6.0, 0.0, 1.0]]))
    straight = np.isclose(d.yaw_rates, 0.0)
    speeds = d.speeds[straight]
    assert speeds == pytest.approx([7.6, 7.8, 8.0, 8.2, 8.4])
    assert d.admissible[straight].tolist() == [True, False, False, False, False]


def _held(view, v, w, steps):
    """The held arc's end and heading, integrated as the rollout docstring says (turn, then move)."""
    x, y, h = *view.uav_position, view.uav_heading
    for _ in range(steps):
        h += w * view.dt
        x, y = x + view.dt * v * math.cos(h), y + view.dt * v * math.sin(h)
    return x, y, h


def test_the_heading_term_is_the_bearing_error_at_the_held_arcs_end_toward_the_route_point_past_the_arcs():
    # UAV off the route (y = 44), heading 0.4 rad, at 8 m/s: one speed (8), three yaw rates. The carrot is the
    # route point 8.4 * 2.5 + 5 = 26 m past the projection (x = 10): (36, 50). heading = 1 - |error| / π,
    # normalised over the three; only the heading weight on.
    view = straight_view(position=(10.0, 44.0), heading=0.4)
    d = _dwa(view, speed_samples=1, yaw_samples=3, clearance_weight=0.0, speed_weight=0.0)
    terms = []
    for w in (-W_MAX, 0.0, W_MAX):
        x, y, h = _held(view, 8.0, w, 25)
        error = math.atan2(50.0 - y, 36.0 - x) - h
        terms.append(1.0 - abs(math.atan2(math.sin(error), math.cos(error))) / math.pi)
    terms = np.array(terms)
    expected = (terms - terms.min()) / (terms.max() - terms.min())
    assert d.yaw_rates == pytest.approx([-W_MAX, 0.0, W_MAX])
    assert d.score == pytest.approx(expected, abs=1e-9)
    assert d.chosen == int(np.argmax(expected))


def test_with_nothing_admissible_the_sample_keeping_the_most_clearance_held_or_braking_is_flown():
    # a margin of 60 m makes everything inadmissible (the edge is 50 m away). The obstacle 10 m to the right
    # is then the nearest thing; turning left at the highest speed moves the first step's position farthest
    # from it: (v_hi, +ω_max), acceleration +4, yaw +1.5
    d = _dwa(straight_view(position=(50.0, 50.0), obstacles=[[50.0, 40.0, 1.0]]), margin=60.0)
    assert not d.admissible.any()
    assert d.speeds[d.chosen] == pytest.approx(8.4) and d.yaw_rate == pytest.approx(W_MAX)
    assert d.acceleration == pytest.approx(A_MAX)


def test_dwa_speed_term_prefers_cruise_speed_over_the_maximum():
    # from 10 m/s on an open route the window is [9.6, 10.4]: the sample nearest cruise (8) is 9.6
    d = _dwa(straight_view(speed=10.0), heading_weight=0.0, clearance_weight=0.0)
    assert d.speeds[d.chosen] == pytest.approx(9.6) and d.acceleration == pytest.approx(-A_MAX)


# --- baselines.planners.vo ---------------------------------------------------------------------------------------
def _vo(view, **parameters):
    return VelocityObstaclePolicy(None, VOParameters(**parameters)).decide(view)


def test_vo_candidates_are_the_reachable_grid_the_preferred_velocity_and_a_stop():
    # at 8 m/s, reach_time 0.5: speeds [8 - 2, 8 + 2], headings ±1.5 * 0.5 rad
    view = straight_view(position=(10.0, 46.0))
    d = _vo(view, speed_samples=3, heading_samples=5)
    grid = [(s, h) for s in (6.0, 8.0, 10.0) for h in np.linspace(-0.75, 0.75, 5)]
    assert np.column_stack([d.speeds[:15], d.headings[:15]]) == pytest.approx(np.array(grid))
    # the preferred velocity: cruise speed toward the route point max(3, 0.8 * 8) = 6.4 m past x = 10
    bearing = math.atan2(4.0, 6.4)
    assert d.preferred == pytest.approx(8.0 * np.array([math.cos(bearing), math.sin(bearing)]))
    assert d.speeds[15] == pytest.approx(8.0) and d.headings[15] == pytest.approx(bearing)
    assert d.speeds[16] == 0.0 and d.headings[16] == 0.0 and len(d.speeds) == 17


def test_vo_preferred_velocity_looks_ahead_by_the_faster_of_speed_and_cruise_and_clips_to_reach():
    # at 11 m/s the look-ahead is 0.8 * 11 = 8.8 m; the preferred speed 8 is clipped to the reachable [9, 12]
    view = straight_view(position=(10.0, 46.0), speed=11.0)
    d = _vo(view, speed_samples=3, heading_samples=5)
    bearing = math.atan2(4.0, 8.8)
    assert d.preferred == pytest.approx(8.0 * np.array([math.cos(bearing), math.sin(bearing)]))
    assert d.speeds[-2] == pytest.approx(9.0)
    # a heading beyond the reachable turn is clipped to it: the route point behind a UAV heading -x
    turned = _vo(straight_view(position=(10.0, 46.0), heading=math.pi), speed_samples=3, heading_samples=5)
    assert turned.headings[-2] == pytest.approx(math.pi - 0.75)  # the preferred lies clockwise, |turn| > 0.75


def test_vo_when_every_velocity_is_inside_some_vo_the_least_penalty_plus_error_is_flown():
    # a threat (r 3, inflated to 4) 12 m dead ahead closing at 20 m/s: every candidate, the stop included,
    # touches it within 3 s. Standing still: t = 8 / 20 = 0.4 s; straight on at v: t = 8 / (20 + v). The penalty
    # 5 / t + |v - v_pref| is 5 (20 + v) / 8 + |v - 8| for straight samples, least at v = 8 (the preferred
    # velocity); turning adds error faster than it delays contact. Minimising the penalty alone would stand still.
    d = _vo(straight_view(threats=[[22.0, 50.0, -20.0, 0.0, 3.0]]))
    assert not d.free.any()
    assert d.time_to_collision[-1] == pytest.approx(0.4)
    assert d.speeds[d.chosen] == pytest.approx(8.0) and d.headings[d.chosen] == pytest.approx(0.0)
    assert d.time_to_collision[d.chosen] == pytest.approx(8.0 / 28.0)
    assert d.acceleration == pytest.approx(0.0) and d.yaw_rate == pytest.approx(0.0)


def test_vo_command_reaches_the_chosen_speed_and_heading_within_the_limits():
    # from 6 m/s on the route the preferred velocity (8 m/s straight on) is free and reachable (grid to 8):
    # acceleration (8 - 6) / 0.1 saturates at 4
    d = _vo(straight_view(speed=6.0))
    assert d.speeds[d.chosen] == pytest.approx(8.0) and d.acceleration == pytest.approx(A_MAX)
    # a UAV heading 0.05 rad off the route flies back: yaw (0 - 0.05) / 0.1 = -0.5 rad/s, inside the limit
    d = _vo(straight_view(heading=0.05, position=(10.0, 50.0)), heading_samples=3)
    assert d.yaw_rate == pytest.approx(float(d.headings[d.chosen] - 0.05) / DT)
    assert abs(d.yaw_rate) <= W_MAX


def test_the_fallback_counts_the_braking_arc_when_it_keeps_more_clearance_than_the_held_one():
    # everything inadmissible (margin 60 m); obstacles above-left near and below-right farther. Per sample the
    # better of the held arc's and the braking arc's smallest clearance (braking at 4 m/s² from v' on the held
    # curvature ω / v', then stopped, to the horizon) decides; here that is another sample than the held arcs
    # alone would pick
    view = straight_view(position=(50.0, 50.0), obstacles=[[58.37, 44.2, 1.11], [54.7, 53.76, 1.23],
                                                           [52.41, 54.95, 1.04]])
    d = _dwa(view, margin=60.0)
    assert not d.admissible.any()
    n, steps = len(d.speeds), 25
    rows = discs(view, 0.0, 1e9)
    held, _ = rollout(view, np.repeat(d.speeds[:, None], steps, 1), np.repeat(d.yaw_rates[:, None], steps, 1))
    held_min = clearance(view, held, rows, 0.0).min(axis=1)
    stop = max(math.ceil(d.speeds.max() / (A_MAX * DT)) + 1, steps)
    vb = np.maximum(d.speeds[:, None] - A_MAX * DT * np.arange(stop), 0.0)
    braking, _ = rollout(view, vb, (d.yaw_rates / d.speeds)[:, None] * vb)
    brake_min = clearance(view, braking, rows, 0.0).min(axis=1)
    assert d.chosen == int(np.argmax(np.maximum(held_min, brake_min))) != int(np.argmax(held_min))
    assert n == 75
