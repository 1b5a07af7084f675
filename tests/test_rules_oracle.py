"""Rules of the feasibility oracle's search (``baselines.bench.oracle``) on a toy corridor whose outcomes follow by
hand: when a repair may branch (not before the threat it dodges appeared; only the route-follower before
any threat), where it branches (steps back from the failure), which failures are repaired (progress, top),
the rollout budget, the two stages, and the summary."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import baselines.bench.oracle as oracle
from baselines.bench.oracle import Maneuver, SearchLimits, search, stages, summary

DT = 0.1


class Corridor:
    """A toy env with the surface the search reads: the UAV moves 1 m along x per step and ``yaw`` m sideways
    (action[1]); a threat appears at step ``appear`` as a wall at x = ``wall`` across |y| < ``half``; the goal
    is at x = ``goal``. The route is y = 0 and route progress is x."""

    def __init__(self, appear, wall, half=3.5, goal=40, kind="threat"):
        self.config = SimpleNamespace(cruise_speed=8.0, max_acceleration=4.0, max_yaw_rate=1.5, dt=DT)
        route = np.column_stack([np.arange(0.0, 101.0), np.zeros(101)])
        self.world = SimpleNamespace(route=SimpleNamespace(points=route))
        self.appear, self.wall, self.half, self.goal, self.kind = appear, wall, half, goal, kind
        self.steps, self.x, self.y = 0, 0.0, 0.0
        self.physics = SimpleNamespace(position=(0.0, 0.0), heading=0.0, speed=8.0, contact=None)
        self.appear_time = np.array([appear * DT])
        self._next_threat = 0
        self.unwrapped = self
        self.spec = SimpleNamespace(max_episode_steps=100)

    @property
    def route_s(self):
        return self.x

    def threat_states(self):
        return np.array([[self.wall, 0.0, 0.0, 0.0, self.half]])[: self._next_threat]

    def step(self, action):
        self.steps += 1
        self.x += 1.0
        self.y += float(action[1])
        self.physics.position = (self.x, self.y)
        if self.steps >= self.appear:
            self._next_threat = 1
        hit = self.x == self.wall and abs(self.y) < self.half
        self.physics.contact = self.kind if hit else None
        success = self.x >= self.goal and not hit
        return None, 0.0, hit or success, False, {"is_success": success}


class StraightOn:
    """Stands in for pure pursuit: holds the heading (the corridor's route-follower flies straight on)."""

    def set_path(self, *args):
        pass

    def action(self, *args):
        return np.zeros(2)


@pytest.fixture(autouse=True)
def straight_pursuit(monkeypatch):
    monkeypatch.setattr(oracle, "PurePursuit", StraightOn)


#: the route-follower, then sideways maneuvers of 5 m (0.5 x 10), of 10 m (1 x 10) and 15 m (1.5 x 10)
MANEUVERS = (Maneuver(0.0, 0.0, 0), Maneuver(0.0, 0.5, 10), Maneuver(0.0, -0.5, 10), Maneuver(0.0, 1.0, 10))


def _limits(**kw):
    return SearchLimits(**{"maneuvers": MANEUVERS, "backtrack": (5, 10, 15, 20, 30), **kw})


def test_a_repair_branches_from_steps_back_after_the_threat_appeared():
    # the route-follower hits the wall (x = 30) at step 30; the threat appeared at step 22: branch points 25
    # (5 back; 20, 15, 10 and 0 are before the appearance) then 22 (the appearance). From 25, 5 steps before
    # the wall: 0.5 per step gives 2.5 < 3.5 (hit, twice), 1.0 gives 5 (clear): found at depth 1 after 1 + 3
    # rollouts, the route-follower skipped at the branch point (it would repeat the failed rollout)
    result = search(Corridor(appear=22, wall=30), _limits())
    assert result.status == "feasible" and result.depth == 1 and result.rollouts == 4
    yaw = [a[1] for a in result.actions]
    assert yaw[:25] == [0.0] * 25 and yaw[25:35] == [1.0] * 10 and set(yaw[35:]) == {0.0}


def test_no_repair_branches_before_the_threat_it_dodges_appeared():
    # the threat appears at step 27, 3 steps before the wall: at most 3 m sideways from there, never 3.5.
    # Branching only from 27 (25 is earlier), every maneuver hits the wall at x = 30, no further along than the
    # failure repaired (30 + progress 1): infeasible, after the route-follower and 3 maneuvers
    result = search(Corridor(appear=27, wall=30), _limits())
    assert result.status == "infeasible" and result.rollouts == 4 and result.depth == -1
    # simulated: the root's 30 steps, the replay to step 27 and 3 x 3 steps from there; no other branch point
    # was replayed
    assert result.steps == 30 + 27 + 9
    # free to move before the threat appears, the oracle swerves from the start and gets through
    free = search(Corridor(appear=27, wall=30), _limits(react_after_appearance=False))
    assert free.status == "feasible" and free.depth == 0


def test_before_any_threat_appears_only_the_route_follower_is_flown():
    # at the start nothing has appeared: the root tries the route-follower only (a swerve from step 0 would
    # clear the wall at once, at depth 0)
    result = search(Corridor(appear=22, wall=30), _limits())
    assert result.depth == 1
    free = search(Corridor(appear=22, wall=30), _limits(react_after_appearance=False))
    assert free.depth == 0 and free.rollouts == 2  # route-follower, then the first swerve clears


def test_a_failure_before_any_threat_appeared_is_not_repaired():
    # an obstacle-like failure at step 30 with the threat still to appear (step 60): nothing to react to
    result = search(Corridor(appear=60, wall=30, kind="obstacle"), _limits())
    assert result.status == "infeasible" and result.rollouts == 1 and result.steps == 30  # nothing replayed


def test_an_obstacle_failure_branches_after_the_first_threats_appearance():
    # a failure of another kind waits for the first threat's appearance: as for a threat contact
    result = search(Corridor(appear=22, wall=30, kind="obstacle"), _limits())
    assert result.status == "feasible" and result.depth == 1 and result.rollouts == 4


def test_the_rollout_budget_makes_the_episode_unknown():
    assert search(Corridor(appear=22, wall=30), _limits(max_rollouts=3)) == oracle.Result("unknown", 3,
                                                                                         search_steps(3), -1)
    assert search(Corridor(appear=22, wall=30), _limits(max_rollouts=4)).status == "feasible"


def search_steps(rollouts):
    """Steps the corridor's first ``rollouts`` rollouts simulate (route-follower: 30; from step 25 each
    replay 25 and each rollout 5 to the wall)."""
    return 30 + 25 + 5 * (rollouts - 1)


def test_failures_that_get_no_further_are_not_repaired_and_depth_is_bounded():
    # appear 22, wall 30, half 9: at most 8 m sideways from step 22, so nothing clears. From 25 the three
    # maneuvers hit the wall at x = 30 again, not 30 + progress further: not repaired; from 22 likewise.
    # 1 + 3 (from 25) + 3 (from 22) rollouts
    result = search(Corridor(appear=22, wall=30, half=9.0), _limits())
    assert result.status == "infeasible" and result.rollouts == 7
    # with max_depth 0 the root's failure is not repaired at all
    assert search(Corridor(appear=22, wall=30), _limits(max_depth=0)).rollouts == 1


def test_the_default_stages_are_the_narrow_tree_then_a_wider_one_with_twice_the_rollouts():
    narrow, wide = stages(7)
    assert narrow == SearchLimits(max_rollouts=7)
    assert wide == SearchLimits(max_rollouts=14, top=6, backtrack=(2, 4, 6, 8, 10, 15, 20, 30))
    assert stages() == stages(1000)
    assert SearchLimits().top == 3 and SearchLimits().backtrack == (5, 10, 15, 20, 30)
    assert SearchLimits().progress == 1.0 and SearchLimits().max_depth == 12


def test_a_later_stage_runs_only_where_the_earlier_one_found_nothing_and_rollouts_add_up():
    first = _limits(max_rollouts=2)  # unknown after 2
    second = _limits(max_rollouts=10)
    result = search(Corridor(appear=22, wall=30), (first, second))
    assert result.status == "feasible" and result.rollouts == 2 + 4
    assert search(Corridor(appear=22, wall=30), (second, first)).rollouts == 4


def test_maneuvers_start_with_the_route_follower_and_swerve_gentlest_first():
    m = oracle.MANEUVERS
    assert m[0] == Maneuver(0.0, 0.0, 0)
    assert m[1:5] == (Maneuver(0.0, 0.5, 10), Maneuver(0.0, -0.5, 10), Maneuver(0.0, 1.0, 10),
                      Maneuver(0.0, -1.0, 10))
    assert len(m) == 1 + 10 + 4 + 12


def test_summary_shares_per_suite_in_first_appearance_order():
    rows = [{"suite": "b", "status": "feasible", "seconds": 1.0}, {"suite": "a", "status": "unknown", "seconds": 3.0},
            {"suite": "b", "status": "infeasible", "seconds": 2.0}, {"suite": "b", "status": "feasible",
                                                                     "seconds": 6.0}]
    b, a = summary(rows)
    assert (b["suite"], b["episodes"], b["feasible"], b["infeasible"], b["unknown"]) == ("b", 3, 2 / 3, 1 / 3, 0.0)
    assert b["seconds_mean"] == 3.0 and b["seconds_max"] == 6.0
    assert (a["suite"], a["unknown"]) == ("a", 1.0) and math.isclose(a["seconds_mean"], 3.0)


def test_only_the_top_failures_of_a_node_are_repaired():
    # free to move from the start, half 11: no 10-step maneuver clears (10 m at most). The root's four rollouts
    # all fail at the wall; with top 1 only the first (the route-follower) is repaired, from 25, 20, 15 and 10
    # steps: 3 maneuvers each (the route-follower skipped), 4 + 12 rollouts, none getting further: infeasible.
    # With top 2 the 0.5 swerve's rollout (5 m aside after 10 steps) is repaired too: from its step 25, 5 m + at
    # most 5 m is short of 11; from step 20, 5 m + 10 m (the third maneuver) clears: 16 + 3 + 3 rollouts
    free = dict(react_after_appearance=False)
    one = search(Corridor(appear=22, wall=30, half=11.0), _limits(top=1, **free))
    assert (one.status, one.rollouts) == ("infeasible", 16)
    two = search(Corridor(appear=22, wall=30, half=11.0), _limits(top=2, **free))
    assert (two.status, two.rollouts, two.depth) == ("feasible", 22, 1)
