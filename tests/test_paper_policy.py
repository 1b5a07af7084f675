"""PaperSplinePolicy and CandidateActionWrapper on the env: they avoid, agree, and never raise."""

import gymnasium as gym
import numpy as np
import pytest
from episodes import fly_episode

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy, make_policy
from baselines.agents.wrappers import CandidateActionWrapper
from baselines.planners.paper.pilot import LONGER_CLUSTERS, ClusterPilot, cost_selector
from baselines.planners.paper_policy import PaperSplinePolicy
from uav_threat_env import ENV_ID
from uav_threat_env.env import PlannerView

SEEDS = range(2_000_000, 2_000_030)


def _episode(env, policy, seed):
    return fly_episode(env, policy, seed)[0]


@pytest.mark.parametrize("overrides", [
    dict(num_static_threats=1),
    dict(num_static_threats=0, num_dynamic_threats=1, dynamic_mode="along"),
    dict(num_static_threats=0, num_dynamic_threats=1, dynamic_mode="crossing"),
])
def test_paper_policy_avoids_where_route_follow_collides(overrides):
    env = gym.make(ENV_ID, **overrides)
    paper = [_episode(env, PaperSplinePolicy(env), s)["is_success"] for s in SEEDS]
    route = [_episode(env, RouteFollowPolicy(env), s)["is_success"] for s in SEEDS]
    assert np.mean(paper) >= 0.85 and np.mean(route) <= 0.1


def test_policy_never_raises_and_reports_decisions_with_many_threats():
    env = gym.make(ENV_ID, num_static_threats=2, num_dynamic_threats=2, trigger_progress_range=(0.15, 0.4))
    for seed in SEEDS:
        policy = PaperSplinePolicy(env)
        info = _episode(env, policy, seed)
        assert info["collision"] in ("", "obstacle", "threat", "boundary")
        assert policy.diagnostics, "a threat that blocks the route must cause a decision"
        for d in policy.diagnostics:
            assert 0 <= d["chosen"] < 17 and np.all(np.isfinite(d["total"]))


def test_no_feasible_candidate_takes_least_cost_and_slows_down():
    env = gym.make(ENV_ID, num_static_threats=1)
    policy = PaperSplinePolicy(env, theta_max=0.0)  # nothing can satisfy eq. (11)
    obs, _ = env.reset(seed=2_000_001)
    speeds = []
    while True:
        obs, _, terminated, truncated, _ = env.step(policy.predict(obs)[0])
        speeds.append(env.unwrapped.planner_view().uav_speed)
        if terminated or truncated or policy.diagnostics:
            break
    assert policy.diagnostics and policy.diagnostics[0]["fallback"]
    assert policy.diagnostics[0]["chosen"] == int(np.argmin(policy.diagnostics[0]["total"]))
    for _ in range(15):
        obs, _, terminated, truncated, _ = env.step(policy.predict(obs)[0])
        if terminated or truncated:
            break
    assert env.unwrapped.planner_view().uav_speed < 0.8 * env.unwrapped.config.cruise_speed
    assert "slowing down" in env.unwrapped.overlay.note


def test_policy_hands_its_cluster_to_the_overlay():
    env = gym.make(ENV_ID, num_static_threats=1)
    policy = PaperSplinePolicy(env, n_candidates=9)
    obs, _ = env.reset(seed=2_000_002)
    while not policy.diagnostics:
        obs, *_ = env.step(policy.predict(obs)[0])
    overlay = env.unwrapped.overlay
    assert len(overlay.paths) == 9 and overlay.chosen == policy.diagnostics[0]["chosen"]


def test_wrapper_with_the_cost_selector_makes_the_policys_choices():
    for seed in list(SEEDS)[:10]:
        env_a = gym.make(ENV_ID, num_static_threats=1, num_dynamic_threats=1)
        policy = PaperSplinePolicy(env_a)
        info_a = _episode(env_a, policy, seed)
        env_b = CandidateActionWrapper(gym.make(ENV_ID, num_static_threats=1, num_dynamic_threats=1))
        env_b.reset(seed=seed)
        choices, terminated, truncated = [], False, False
        while not (terminated or truncated):
            choice = cost_selector(env_b.decision) if env_b.decision else 0
            choices.append(choice)
            _, _, terminated, truncated, info_b = env_b.step(choice)
        assert choices[: len(policy.diagnostics)] == [d["chosen"] for d in policy.diagnostics]
        assert info_b["is_success"] == info_a["is_success"] and info_b["collision"] == info_a["collision"]


def test_wrapper_spaces_and_bad_actions():
    env = CandidateActionWrapper(gym.make(ENV_ID, num_static_threats=1), n_candidates=9, observe_costs=True)
    obs, _ = env.reset(seed=2_000_003)
    assert env.action_space == gym.spaces.Discrete(9)
    assert env.observation_space.contains(obs) and obs.shape[0] == env.env.observation_space.shape[0] + 36
    assert obs[-36:].max() == pytest.approx(1.0)  # a decision is pending: its costs are visible
    with pytest.raises(ValueError, match=r"candidate index in \[0, 8\]"):
        env.step(9)
    obs, reward, terminated, truncated, info = env.step(4)
    assert info["env_steps"] >= 1 and np.isfinite(reward)
    with pytest.raises(ValueError, match="9 or 17"):
        CandidateActionWrapper(gym.make(ENV_ID), n_candidates=8)


def test_wrapper_episode_without_any_decision_ends_cleanly():
    env = CandidateActionWrapper(gym.make(ENV_ID, num_static_threats=0))
    obs, _ = env.reset(seed=5)
    assert env.decision is None
    _, reward, terminated, truncated, info = env.step(0)
    assert (terminated or truncated) and reward == 0.0 and info["no_decision"]


def test_pilot_rejects_bad_settings():
    with pytest.raises(ValueError, match="margin"):
        ClusterPilot(margin=float("nan"))


def _view(obstacles, threat=(30.0, 50.0, 2.0)):
    """A planner's view: straight route along y = 50, the UAV at x = 10 flying along it, a static threat."""
    route = np.column_stack([np.linspace(0.0, 100.0, 201), np.full(201, 50.0)])
    return PlannerView(
        time=0.0, uav_position=np.array([10.0, 50.0]), uav_velocity=np.array([8.0, 0.0]), uav_heading=0.0,
        uav_speed=8.0, uav_radius=0.5, route=route, route_s=10.0, obstacles=np.array(obstacles, dtype=float),
        threats=np.array([[threat[0], threat[1], 0.0, 0.0, threat[2]]]), threat_ids=np.array([0]),
        goal=route[-1], dt=0.1, cruise_speed=8.0, max_speed=12.0, max_acceleration=4.0, max_yaw_rate=1.5,
        world_size=100.0, sensor_range=40.0)


def test_blocked_end_point_tries_a_longer_cluster():
    # the paper's cluster around the threat at x = 30 ends at A = (40, 50): an obstacle there blocks all of it
    view = _view([[40.0, 50.0, 3.0]])
    decision = ClusterPilot().pending(view)
    assert decision.evaluation.dx == pytest.approx(LONGER_CLUSTERS[0] * 20.0)
    assert not decision.evaluation.collision[decision.evaluation.index]
    clear = ClusterPilot().pending(_view([[40.0, 80.0, 3.0]]))  # nothing at A: the paper's own cluster
    assert clear.evaluation.dx == pytest.approx(20.0)


def test_fallback_is_replanned_every_step():
    wall = [[x, y, 2.5] for x in range(20, 90, 4) for y in range(30, 72, 4) if (x, y) != (28, 50)]
    view = _view(wall, threat=(28.0, 50.0, 2.0))
    pilot = ClusterPilot()
    decision = pilot.pending(view)
    assert decision.evaluation.collision.all()  # nothing clears, however long the cluster
    assert decision.evaluation.dx == pytest.approx(18.0)  # so the paper's own cluster is flown
    pilot.commit(view, decision, decision.evaluation.index)
    assert pilot.episode.fallback and pilot.pending(view) is not None  # same threats, yet a new look
    clear_view = _view([[40.0, 80.0, 3.0]])
    pilot = ClusterPilot()
    decision = pilot.pending(clear_view)
    pilot.commit(clear_view, decision, decision.evaluation.index)
    assert not pilot.episode.fallback and pilot.pending(clear_view) is None


def test_one_decision_loop_takes_any_chooser():
    view = _view([[40.0, 80.0, 3.0]])
    pilot, asked, shown = ClusterPilot(), [], []
    action, record = pilot.step(view, lambda decision: asked.append(decision) or 2,
                                lambda **overlay: shown.append(overlay))
    assert len(asked) == 1 and record["chosen"] == 2 == asked[0].index == shown[0]["chosen"]
    assert record["selector"] == cost_selector(asked[0]) and record["threat_id"] == 0 and not record["fallback"]
    assert record["total"].shape == (17,) and shown[0]["labels"][0] == "r17" and shown[0]["note"] is None
    assert action.shape == (2,) and pilot.episode.decisions == 1 and pilot.episode.decision is asked[0]
    assert pilot.step(view, lambda decision: 0 / 0)[1] is None  # nothing new: the chooser is not asked
    with pytest.raises(ValueError, match=r"candidate index must be an integer in \[0, 16\]"):
        ClusterPilot().step(view, lambda decision: 17)


def test_a_new_route_starts_a_new_episode():
    view = _view([[40.0, 80.0, 3.0]])
    pilot = ClusterPilot()
    pilot.step(view, cost_selector)
    first = pilot.episode
    assert pilot.sync(view) is first
    fresh = _view([[40.0, 80.0, 3.0]])  # an equal route, but a new object: a new episode
    assert pilot.sync(fresh) is not first and pilot.episode.decisions == 0 and pilot.episode.decision is None


def test_printed_sum_lets_f_dynamic_decide_the_literal_planners_choice():
    """Eq. (20) as printed (raw sub-costs, no per-candidate normalisation): in the paper's case a (map 1,
    9 candidates, moving threat on the left) f_dynamic moves the literal planner's choice from r3 to r7."""
    from baselines.bench.paper_figures.cases import decision_env, fly
    from baselines.planners import paper

    n = 9
    env, view = decision_env("paper-1-left")
    env.close()
    for total_sum, expected_r in (("normalised", 3), ("printed", 7)):
        params = paper.CostParameters(moving_threats="current", total_sum=total_sum)
        ev = paper.ClusterPilot(n_candidates=n, parameters=params).pending(view).evaluation
        without = paper.total_cost(ev.f_safe, ev.f_smooth, ev.f_coherence, np.zeros(n),
                                   normalised=total_sum == "normalised")
        assert n - paper.select_candidate(without, np.asarray(ev.feasible)).index == 3  # f_dynamic left out
        assert n - ev.index == expected_r
    flown = fly("paper-1-left", n, "current")  # the figures' flight: the normalised sum, r3
    assert n - flown.chosen == 3
    policy_env = gym.make("UAVSuddenThreat-v0", scenario="paper-1-left")
    policy = PaperSplinePolicy(policy_env, n_candidates=n, overlay=False, moving_threats="current",
                               total_sum="printed")
    fly_episode(policy_env, policy, seed=0)
    assert n - policy.diagnostics[0]["chosen"] == 7


def test_paper_literal_is_literal_in_eq_20_too():
    env = gym.make("UAVSuddenThreat-v0")
    params = make_policy("paper-literal", env).pilot.parameters
    assert (params.moving_threats, params.total_sum) == ("current", "printed")
    assert make_policy("paper", env).pilot.parameters.total_sum == "normalised"
    with pytest.raises(ValueError, match="total_sum"):
        PaperSplinePolicy(env, total_sum="raw")
