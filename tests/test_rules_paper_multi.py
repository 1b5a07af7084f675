"""Rules of ``baselines.planners.paper_multi`` pinned on hand-made views: which conflicts trigger a re-plan (near misses
inside the buffer only with a new threat), where conflicts are predicted, the end-point family and its
pruning, the screen's tiers and flyability (a too-curved candidate is refused), when the paper's own cluster is
kept, the fallback when nothing passes, the candidate choice, and the step guard's braking arc."""

import math
from dataclasses import replace

import numpy as np
import pytest

from baselines.planners.paper import paper_omegas
from baselines.planners.paper_multi import MultiThreatPilot
from uav_threat_env.view import PlannerView

UAV, SPEED = 0.5, 8.0
#: One route array for every view: the pilot starts a new episode when it sees another one.
ROUTE = np.column_stack([np.linspace(0.0, 100.0, 201), np.full(201, 50.0)])
ROUTE.flags.writeable = False


def _view(threats=(), obstacles=(), position=(10.0, 50.0), heading=0.0, ids=None, speed=SPEED):
    """Straight route along y = 50 (x from 0 to 100, arc = x), the UAV at ``position``; rows x, y, vx, vy, r."""
    route = ROUTE
    threats = np.array(threats, dtype=float).reshape(-1, 5)
    return PlannerView(
        time=0.0, uav_position=np.array(position, dtype=float),
        uav_velocity=speed * np.array([math.cos(heading), math.sin(heading)]), uav_heading=heading,
        uav_speed=speed, uav_radius=UAV, route=route, route_s=float(position[0]),
        obstacles=np.array(obstacles, dtype=float).reshape(-1, 3), threats=threats,
        threat_ids=np.arange(len(threats)) if ids is None else np.array(ids), goal=route[-1], dt=0.1,
        cruise_speed=SPEED, max_speed=12.0, max_acceleration=4.0, max_yaw_rate=1.5, world_size=100.0,
        sensor_range=40.0)


def _seen(pilot, threat_id, velocity=(0.0, 0.0)):
    """The pilot has seen ``threat_id`` with ``velocity`` (far away, off the plan: no decision)."""
    assert pilot.pending(_view([[90.0, 90.0, *velocity, 1.0]], ids=[threat_id])) is None


# --- when to re-plan -------------------------------------------------------------------------------------
# a static threat (r 2) beside the route at x = 30: its boundary 0.75 m from the plan (the route), inside the
# buffer (UAV 0.5 + margin 0.5 = 1.0) but clear of bare contact (0.5)
NEAR_MISS = [30.0, 50.0 + 2.0 + 0.75, 0.0, 0.0, 2.0]
GRAZE = [30.0, 50.0 + 2.0 + 0.3, 0.0, 0.0, 2.0]  # 0.3 m: inside bare contact


def test_a_near_miss_inside_the_buffer_replans_only_when_the_threat_is_new():
    new = MultiThreatPilot().pending(_view([NEAR_MISS], ids=[4]))
    assert new is not None and new.threat_id == 4
    pilot = MultiThreatPilot()
    _seen(pilot, 4)
    assert pilot.pending(_view([NEAR_MISS], ids=[4])) is None  # seen before: bare contact only
    pilot = MultiThreatPilot()
    _seen(pilot, 4)
    graze = pilot.pending(_view([GRAZE], ids=[4]))
    assert graze is not None and graze.threat_id == 4  # a conflict with bare contact re-plans at any step


def test_a_velocity_change_above_a_tenth_of_a_metre_per_second_makes_a_threat_new():
    for change, replans in ((0.05, False), (0.2, True)):
        pilot = MultiThreatPilot()
        _seen(pilot, 4, velocity=(0.0, 0.0))
        moving = [NEAR_MISS[0], NEAR_MISS[1], change, 0.0, 2.0]  # the prediction moves it < 0.3 m over 60 m
        assert (pilot.pending(_view([moving], ids=[4])) is not None) is replans


def test_conflicts_are_predicted_where_the_threat_is_when_the_uav_gets_there_at_cruise_speed():
    # flying at 4 m/s (half cruise): the plan is still timed at cruise speed. A threat crossing the route at
    # x = 40 from above at 4 m/s, timed to be there when a cruising UAV is (30 m / 8 m/s = 3.75 s): its
    # centre is at y = 50 + 15 now. The first sample s (every 0.5 m from x = 10) within r + 1.0 of it then:
    pilot = MultiThreatPilot()
    pilot.sync(_view())
    threat = np.array([40.0, 65.0, 0.0, -4.0, 2.0])
    target = pilot._first_conflict(_view([threat], speed=4.0), UAV + 0.5)
    s = np.arange(10.0, 70.0, 0.5)
    t = (s - 10.0) / SPEED
    centres = threat[:2] + t[:, None] * threat[2:4]
    k = int(np.argmax(np.hypot(s - centres[:, 0], 50.0 - centres[:, 1]) < 3.0))
    assert target[0] == 0 and target[2] == 2.0
    assert target[1] == pytest.approx(centres[k])


def test_the_first_conflict_along_the_plan_wins_whatever_its_kind():
    pilot = MultiThreatPilot()
    pilot.sync(_view())
    # an obstacle on the route at x = 25 before a threat at x = 40: the obstacle (id -1, its centre)
    target = pilot._first_conflict(_view([[40.0, 50.0, 0.0, 0.0, 2.0]], obstacles=[[25.0, 50.0, 1.5]]), 1.0)
    assert target[0] == -1 and target[1] == pytest.approx([25.0, 50.0]) and target[2] == 1.5
    # the threat first
    target = pilot._first_conflict(_view([[20.0, 50.0, 0.0, 0.0, 2.0]], obstacles=[[25.0, 50.0, 1.5]]), 1.0)
    assert target[0] == 0 and target[1] == pytest.approx([20.0, 50.0])
    # already on top of it (centre within r + UAV radius of the UAV): no conflict to plan around
    assert pilot._first_conflict(_view([[11.5, 50.0, 0.0, 0.0, 2.0]]), 1.0) is None


# --- the end-point family ----------------------------------------------------------------------------------
def test_end_points_are_the_papers_a_and_its_stretches_then_route_points_past_the_conflict_shifted_sideways():
    pilot = MultiThreatPilot()
    ends, keys = pilot._end_points(_view(), np.array([10.0, 50.0]), np.array([30.0, 50.0]))
    # stretches: O + 1.5 s (c - O), s = 1, 1.4, 1.8, 2.2; route ends 6, 12, 20, 30 m past x = 30, each at
    # lateral 0, -6 (right: -y) and +6
    expected = [(40.0, 50.0), (52.0, 50.0), (64.0, 50.0), (76.0, 50.0)]
    expected += [(30.0 + d, 50.0 + lateral) for d in (6.0, 12.0, 20.0, 30.0) for lateral in (0.0, -6.0, 6.0)]
    assert np.array(ends) == pytest.approx(np.array(expected))
    assert keys[:4] == [("stretch", s) for s in (1.0, 1.4, 1.8, 2.2)]
    assert keys[4:7] == [("route", 6.0, 0.0), ("route", 6.0, -6.0), ("route", 6.0, 6.0)]


class _Recording(MultiThreatPilot):
    """Records the end points each screen is asked for."""

    def _screen(self, view, origin, ends, omegas):
        self.screens = getattr(self, "screens", []) + [[tuple(np.round(a, 9)) for a in ends]]
        return super()._screen(view, origin, ends, omegas)


def test_the_papers_cluster_is_screened_alone_and_kept_when_it_passes():
    # one static threat on an open route: the paper's cluster has flyable candidates clear by 2 m
    pilot = _Recording()
    view = _view([[30.0, 50.0, 0.0, 0.0, 2.0]])
    pilot.sync(view)
    decision = pilot._plan(view, 0, np.array([30.0, 50.0]), 2.0)
    assert pilot.screens == [[(40.0, 50.0)]]
    assert decision.stretch == ("stretch", 1.0)


def test_end_points_whose_virtual_centre_lies_within_the_conflicts_reach_are_pruned():
    # a conflict centre behind the UAV (x = 4): the paper's cluster turns about (π > turn_limit) and fails the
    # first test; the route end 6 m past x = 4 is O itself (virtual centre distance 0 <= unit 3): pruned.
    # Every other end point's |A - O| / 1.5 exceeds 3 m and is screened.
    pilot = _Recording()
    view = _view([[4.0, 50.0, 0.0, 0.0, 2.0]])
    pilot.sync(view)
    pilot._plan(view, 0, np.array([4.0, 50.0]), 2.0)
    ends, _ = pilot._end_points(view, np.array([10.0, 50.0]), np.array([4.0, 50.0]))
    kept = [tuple(np.round(a, 9)) for a in ends[1:] if np.hypot(*(a - (10.0, 50.0))) / 1.5 > 3.0]
    assert len(pilot.screens) == 2 and pilot.screens[1] == kept
    assert (10.0, 50.0) not in kept and len(kept) == len(ends) - 2


def test_tiers_strictest_first():
    tiers = MultiThreatPilot()._tiers(_view())
    assert tiers == [(2.0, 2.0, True), (1.5, 1.5, True), (1.0, 1.0, True), (1.0, 1.0, False), (1.0, -np.inf, False)]
    assert MultiThreatPilot(margin=0.25, clearance=2.0)._tiers(_view())[:2] == [(2.75, 2.75, True),
                                                                              (1.75, 1.75, True)]


def test_a_too_curved_or_too_sharply_turning_candidate_fails_the_flyable_tiers_only():
    # tightest turn at cruise: 1.5 / 8 rad/m; the limit 0.8 of it = 0.15 1/m; turn limit 1.2 rad
    pilot = MultiThreatPilot()
    view = _view()
    kappa = np.array([[0.149, 0.151, 0.10, 0.10]])
    turn = np.array([[1.0, 1.0, 1.2, 1.21]])
    gap = np.full((1, 4), 5.0)
    screen = (gap, gap, kappa, turn, np.zeros((1, 4)))
    assert pilot._passes(view, screen, (2.0, 2.0, True)).tolist() == [[True, False, True, False]]
    assert pilot._passes(view, screen, (2.0, 2.0, False)).all()
    # clearances must exceed the tier's (strictly), the candidate's and the continuation's apart
    screen = (np.array([[2.0, 2.01, 2.01]]), np.array([[3.0, 3.0, 1.99]]), np.zeros((1, 3)), np.zeros((1, 3)),
              np.zeros((1, 3)))
    assert pilot._passes(view, screen, (2.0, 2.0, True)).tolist() == [[False, True, False]]
    assert pilot._passes(view, screen, (2.0, -np.inf, False)).tolist() == [[False, True, True]]


def _plan_by_rule(pilot, view, centre, radius):
    """The cluster ``_plan`` must choose, by the module docstring's rule, from the screen of every end point
    kept: the paper's if it passes the first test any cluster passes, else the one whose passing candidate has
    the shortest path; with none passing any test, the cluster of the candidate farthest from everything.
    Returns (key, index of the first tier passed or None)."""
    origin = np.asarray(view.uav_position, dtype=float)
    ends, keys = pilot._end_points(view, origin, centre)
    unit = radius + view.uav_radius + pilot.margin
    omegas = paper_omegas(pilot.n_candidates, unit)
    keep = [0] + [k for k in range(1, len(ends)) if np.hypot(*(ends[k] - origin)) / 1.5 > unit]
    screen = pilot._screen(view, origin, [ends[k] for k in keep], omegas)
    for t, tier in enumerate(pilot._tiers(view)):
        ok = pilot._passes(view, screen, tier)
        if ok.any():
            if ok[0].any():
                return keys[0], t
            return keys[keep[int(np.argmin(np.where(ok, screen[4], np.inf).min(axis=1)))]], t
    return keys[keep[int(np.argmax(screen[0].max(axis=1)))]], None


@pytest.mark.parametrize("threats", [
    [[30.0, 50.0, 0.0, 0.0, 2.0], [40.0, 52.5, 0.0, 0.0, 2.5], [40.0, 47.5, 0.0, 0.0, 2.5]],  # two at A
    [[30.0, 50.0, 0.0, 0.0, 2.0], [45.0, 56.0, 0.0, -2.0, 2.0], [45.0, 44.0, 0.0, 2.0, 2.0]],  # closing in
    [[30.0, 50.0, 0.0, 0.0, 2.0], [36.0, 56.5, 0.0, 0.0, 3.0], [36.0, 43.5, 0.0, 0.0, 3.0]],  # a gate
])
def test_the_chosen_cluster_follows_the_screen_rule(threats):
    pilot = MultiThreatPilot()
    view = _view(threats)
    decision = pilot.pending(view)
    assert decision.stretch == _plan_by_rule(MultiThreatPilot(), view, np.array([30.0, 50.0]), 2.0)[0]
    assert decision.stretch != ("stretch", 1.0)  # scenes where the paper's cluster fails


def test_the_papers_cluster_is_kept_at_a_later_tier_even_when_another_passing_one_is_shorter():
    # two movers beside the dodge: no cluster passes the strictest tier; at the third (buffer only, flyable)
    # the paper's cluster passes and so does a shorter one: the paper's is kept
    threats = [[30.0, 50.0, 0.0, 0.0, 2.0], [35.3, 57.84, 1.79, 0.0, 1.48], [49.45, 43.09, 1.71, 0.55, 1.76]]
    view = _view(threats)
    decision = MultiThreatPilot().pending(view)
    assert decision.stretch == ("stretch", 1.0)
    pilot = MultiThreatPilot()
    assert _plan_by_rule(pilot, view, np.array([30.0, 50.0]), 2.0) == (("stretch", 1.0), 2)
    origin = np.array([10.0, 50.0])
    ends, _ = pilot._end_points(view, origin, np.array([30.0, 50.0]))
    keep = [0] + [k for k in range(1, len(ends)) if np.hypot(*(ends[k] - origin)) / 1.5 > 3.0]
    screen = pilot._screen(view, origin, [ends[k] for k in keep], paper_omegas(17, 3.0))
    ok = pilot._passes(view, screen, pilot._tiers(view)[2])
    shortest = np.where(ok, screen[4], np.inf).min(axis=1)
    assert ok[0].any() and int(np.argmin(shortest)) != 0


def test_with_nothing_passing_any_test_the_candidate_keeping_farthest_from_everything_is_flown():
    # boxed in: a ring of threats around the UAV leaves no candidate clear by the buffer
    ring = [[10.0 + 3.2 * math.cos(a), 50.0 + 3.2 * math.sin(a), 0.0, 0.0, 1.4]
            for a in np.linspace(0.0, 2 * math.pi, 10, endpoint=False)]
    pilot = MultiThreatPilot()
    view = _view(ring)
    pilot.sync(view)
    target = pilot._first_conflict(view, 1.0)
    decision = pilot._plan(view, *target)
    assert _plan_by_rule(MultiThreatPilot(), view, target[1], target[2]) == (decision.stretch, None)
    origin = np.array([10.0, 50.0])
    ends, keys = pilot._end_points(view, origin, target[1])
    k = keys.index(decision.stretch)
    screen = pilot._screen(view, origin, [ends[k]], paper_omegas(17, target[2] + 1.0))
    passing = screen[0][0] == screen[0][0].max()
    ev = decision.evaluation
    ok = ev.feasible & (ev.collision == 0) & passing
    assert passing[ev.index] and (not ok.any() or ok[ev.index])


# --- which candidate -------------------------------------------------------------------------------------
def _evaluation():
    pilot = MultiThreatPilot()
    view = _view([[30.0, 50.0, 0.0, 0.0, 2.0]])
    return pilot.pending(view).evaluation


def test_the_least_total_among_feasible_collision_free_passing_candidates_is_flown():
    ev = _evaluation()
    n = len(ev.total)
    total = np.arange(n, dtype=float)[::-1].copy()  # least total: the last candidate
    ev = replace(ev, total=total, feasible=np.ones(n, bool), collision=np.zeros(n, int), index=0)
    passing = np.zeros(n, bool)
    passing[[2, 5, 9]] = True
    assert MultiThreatPilot._choose(ev, passing).index == 9
    collision = np.zeros(n, int)
    collision[9] = 1
    assert MultiThreatPilot._choose(replace(ev, collision=collision), passing).index == 5
    infeasible = np.ones(n, bool)
    infeasible[[5, 9]] = False
    assert MultiThreatPilot._choose(replace(ev, collision=collision, feasible=infeasible), passing).index == 2
    # none of the passing ones is safe: the least total among the passing (a fallback)
    none_safe = replace(ev, collision=np.ones(n, int))
    assert MultiThreatPilot._choose(none_safe, passing).index == 9
    # none passed: the evaluation as it is
    assert MultiThreatPilot._choose(ev, np.zeros(n, bool)) is ev


# --- the step guard --------------------------------------------------------------------------------------
def test_the_guard_keeps_the_plans_command_when_braking_on_its_arc_keeps_the_buffer():
    # a static threat (r 1) on the route 12 m ahead: held at cruise for 1.5 s the UAV would fly 12 m into it;
    # braking at 4 m/s² from 8 m/s stops within 0.1 * (8 + 7.6 + ... + 0.4) = 8.4 m, leaving 12 - 1.5 - 8.4 =
    # 2.1 m >= margin 0.5: the plan's command is flown. At 9.5 m braking leaves -0.4 m: the Dynamic Window flies.
    for distance, guarded in ((12.0, False), (9.5, True)):
        view = _view([[10.0 + distance, 50.0, 0.0, 0.0, 1.0]])
        pilot, unguarded = MultiThreatPilot(), MultiThreatPilot(guard=0.0)
        pilot.sync(view), unguarded.sync(view)
        command = pilot.action(view)
        assert pilot.guard_steps == int(guarded)
        assert np.array_equal(command, unguarded.action(view)) is (not guarded)
