"""paper-multi (``MultiThreatPilot``): free end points, space-time tests, re-plans mid-dodge, the guard, episodes."""

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from episodes import fly_episode

import uav_threat_env  # noqa: F401
from baselines import MultiThreatSplinePolicy
from baselines.agents.policies import make_policy
from baselines.bench.suites import SUITES, TRAIN_SEEDS
from baselines.planners.dwa import DynamicWindowPolicy
from baselines.planners.paper import evaluate_cluster, paper_omegas
from baselines.planners.paper.pilot import ClusterPilot
from baselines.planners.paper_multi import MultiThreatPilot
from baselines.planners.paper_policy import PaperSplinePolicy
from uav_threat_env import ENV_ID
from uav_threat_env.env import PlannerView

UAV_RADIUS, SPEED = 0.5, 8.0


def _view(threats, obstacles=(), position=(10.0, 50.0), heading=0.0, ids=None):
    """A planner's view: straight route along y = 50, the UAV at ``position`` flying at 8 m/s, ``threats``
    rows (x, y, vx, vy, r)."""
    route = np.column_stack([np.linspace(0.0, 100.0, 201), np.full(201, 50.0)])
    threats = np.array(threats, dtype=float).reshape(-1, 5)
    return PlannerView(
        time=0.0, uav_position=np.array(position), uav_velocity=SPEED * np.array([np.cos(heading), np.sin(heading)]),
        uav_heading=heading, uav_speed=SPEED, uav_radius=UAV_RADIUS, route=route, route_s=position[0],
        obstacles=np.array(obstacles, dtype=float).reshape(-1, 3), threats=threats,
        threat_ids=np.arange(len(threats)) if ids is None else np.array(ids), goal=route[-1], dt=0.1,
        cruise_speed=SPEED, max_speed=12.0, max_acceleration=4.0, max_yaw_rate=1.5, world_size=100.0,
        sensor_range=40.0)


def _clearance(path, threats, speed=SPEED):
    """Smallest clearance (m) of ``path`` (P, 2), flown from its first point at ``speed``, to each threat where
    it is when the UAV gets there (the threat's surface to the UAV's)."""
    path = np.asarray(path)
    t = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))]) / speed
    return min(float(np.min(np.hypot(path[:, 0] - x - vx * t, path[:, 1] - y - vy * t)) - r - UAV_RADIUS)
               for x, y, vx, vy, r in threats)


def _flown(pilot, view, decision):
    """Commit the decision's choice and return the path the pilot will fly from here, 30 m of it."""
    pilot.commit(view, decision, decision.evaluation.index)
    s = pilot.controller.s
    return pilot.controller.points[s <= s[0] + 30.0]


def test_two_threats_at_the_papers_end_point_still_leave_a_free_path():
    # threat 0 on the route; threats 1 and 2 side by side on the paper's common end point A = (40, 50)
    threats = [[30.0, 50.0, 0.0, 0.0, 2.0], [40.0, 52.5, 0.0, 0.0, 2.5], [40.0, 47.5, 0.0, 0.0, 2.5]]
    view = _view(threats)
    paper = evaluate_cluster(view.uav_position, (30.0, 50.0), paper_omegas(17, 2.0 + UAV_RADIUS + 0.5), view.route,
                             view.obstacles, view.threats, uav_radius=UAV_RADIUS, map_size=100.0)
    assert paper.collision.all() and np.allclose(paper.candidates[:, -1], (40.0, 50.0))
    pilot = MultiThreatPilot()
    decision = pilot.pending(view)
    assert decision.stretch != ("stretch", 1.0)  # another end point than the paper's
    assert not decision.evaluation.collision[decision.evaluation.index]
    assert _clearance(_flown(pilot, view, decision), threats) > 0.0


def test_a_moving_threat_that_crosses_a_candidate_later_is_avoided():
    # static threat on the route; a moving threat now far above, coming down to where an upper dodge passes
    # when the UAV gets there (x = 30 at t = 2.5 s: the mover is then at y = 70 - 5 * 2.5 = 57.5)
    still = [30.0, 50.0, 0.0, 0.0, 2.0]
    mover = [30.0, 70.0, 0.0, -5.0, 2.0]
    pilot = MultiThreatPilot()
    alone = pilot.pending(_view([still]))
    upper = alone.evaluation.candidates[alone.evaluation.index][:, 1].max() > 52.0  # the dodge it picks alone
    mirrored = [30.0, 30.0, 0.0, 5.0, 2.0]  # the same crossing from below
    mover = mover if upper else mirrored
    candidates = alone.evaluation.candidates
    now = np.array([_clearance(c, [[*mover[:2], 0.0, 0.0, mover[4]]]) for c in candidates])
    later = np.array([_clearance(c, [mover]) for c in candidates])
    assert now[alone.evaluation.index] > 0.0 > later[alone.evaluation.index]  # clear now, hit later
    pilot = MultiThreatPilot()
    view = _view([still, mover])
    decision = pilot.pending(view)
    assert _clearance(_flown(pilot, view, decision), [still, mover]) > 0.0


def _later(view, position, heading, threats, ids):
    """``view`` (same route: the same episode) with the UAV at ``position`` and the visible ``threats``."""
    return replace(view, uav_position=np.asarray(position, dtype=float), uav_heading=heading,
                   threats=np.array(threats, dtype=float), threat_ids=np.array(ids), threat_kinds=None)


def test_a_threat_that_appears_mid_dodge_triggers_a_replan():
    pilot = MultiThreatPilot()
    first = _view([[30.0, 50.0, 0.0, 0.0, 2.0]])
    decision = pilot.pending(first)
    path = _flown(pilot, first, decision)
    position, heading = path[10], float(np.arctan2(*(path[11] - path[10])[::-1]))
    assert pilot.pending(_later(first, position, heading, first.threats, [0])) is None  # nothing new
    far = [[30.0, 50.0, 0.0, 0.0, 2.0], [90.0, 90.0, 0.0, 0.0, 2.0]]
    assert pilot.pending(_later(first, position, heading, far, [0, 1])) is None  # new, but off the plan
    ahead = path[len(path) * 3 // 4]
    blocked = [[30.0, 50.0, 0.0, 0.0, 2.0], [*ahead, 0.0, 0.0, 2.0]]  # appears on the candidate being flown
    assert _clearance(path[10:], blocked) < 0.0
    view = _later(first, position, heading, blocked, [0, 2])
    replan = pilot.pending(view)
    assert replan is not None and replan.threat_id == 2
    assert _clearance(_flown(pilot, view, replan), blocked) > 0.0 and pilot.episode.decisions == 2


def test_paper_multi_succeeds_on_a_multi_training_seed_where_paper_collides():
    seed = TRAIN_SEEDS[0]
    env = gym.make(ENV_ID, **SUITES["multi"].overrides)
    paper = fly_episode(env, PaperSplinePolicy(env), seed)[0]
    multi = fly_episode(env, MultiThreatSplinePolicy(env), seed)[0]
    assert paper["collision"] and multi["is_success"]


def test_the_step_guard_flies_the_dynamic_window_only_when_the_plans_command_meets_a_threat():
    # on the route at (10, 50), nothing planned yet: the plan's command flies straight on
    head_on = [[30.0, 50.0, -8.0, 0.0, 1.5]]  # meets the UAV within 1.5 s, flying on or braking
    far = [[80.0, 90.0, 0.0, 0.0, 1.5]]
    for threats, guarded in ((far, False), (head_on, True)):
        view = _view(threats)
        pilot, unguarded = MultiThreatPilot(), MultiThreatPilot(guard=0.0)
        pilot.sync(view), unguarded.sync(view)
        plan = unguarded.action(view)
        command = pilot.action(view)
        assert pilot.guard_steps == int(guarded)
        expected = DynamicWindowPolicy().command(view) if guarded else plan
        assert np.array_equal(command, expected) and np.array_equal(plan, ClusterPilot.action(unguarded, view))
    assert not np.array_equal(command, plan)


def test_the_guard_saves_a_multi_training_seed_lost_to_tracking_error():
    # seed 57: without the guard the UAV is about 3 m off a re-planned dodge when a crossing threat meets it
    env = gym.make(ENV_ID, **SUITES["multi"].overrides)
    unguarded = fly_episode(env, MultiThreatSplinePolicy(env, guard=0.0), 57)[0]
    policy = MultiThreatSplinePolicy(env)
    guarded = fly_episode(env, policy, 57)[0]
    assert unguarded["collision"] == "threat" and guarded["is_success"] and policy.pilot.guard_steps > 0


def test_paper_multi_is_a_built_in_policy_and_rejects_bad_settings():
    env = gym.make(ENV_ID)
    assert isinstance(make_policy("paper-multi", env), MultiThreatSplinePolicy)
    with pytest.raises(ValueError, match="stretches"):
        MultiThreatPilot(stretches=(1.4, 1.8))
    with pytest.raises(ValueError, match="route_ends"):
        MultiThreatPilot(route_ends=(0.0,))
    with pytest.raises(ValueError, match="clearance"):
        MultiThreatPilot(clearance=float("nan"))
    with pytest.raises(ValueError, match="guard"):
        MultiThreatPilot(guard=-1.0)
    with pytest.raises(ValueError, match="screen_points"):
        MultiThreatSplinePolicy(env, screen_points=1)


def test_a_candidate_agent_copying_the_selector_over_paper_multi_flies_its_episodes():
    # seed TRAIN_SEEDS[0]: paper collides, paper-multi succeeds (above); the wrapper's loop is the policy's
    from baselines.agents.wrappers import CandidateActionWrapper
    from baselines.planners.paper.pilot import cost_selector

    for seed in (TRAIN_SEEDS[0], 57):
        env = gym.make(ENV_ID, **SUITES["multi"].overrides)
        policy = MultiThreatSplinePolicy(env)
        reference = fly_episode(env, policy, seed)[0]
        wrapped = CandidateActionWrapper(gym.make(ENV_ID, **SUITES["multi"].overrides), pilot="paper-multi")
        wrapped.reset(seed=seed)
        choices, done = [], False
        while not done:
            choices.append(cost_selector(wrapped.decision) if wrapped.decision else 0)
            _, _, terminated, truncated, info = wrapped.step(choices[-1])
            done = terminated or truncated
        assert choices[: len(policy.diagnostics)] == [d["chosen"] for d in policy.diagnostics]
        assert len(policy.diagnostics) > 1 and wrapped.pilot.guard_steps == policy.pilot.guard_steps
        assert info["is_success"] == reference["is_success"] and info["collision"] == reference["collision"]
    assert wrapped.settings["pilot"] == "paper-multi"
    assert "pilot" not in CandidateActionWrapper(gym.make(ENV_ID)).settings  # the paper's: settings as before
    with pytest.raises(ValueError, match="pilot must be one of paper, paper-multi, got 'dwa'"):
        CandidateActionWrapper(gym.make(ENV_ID), pilot="dwa")
