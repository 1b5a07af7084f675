"""Pins of the env's behaviour, each checked against an independent computation from public state: the
value and sign of every reward term, the goal distance at success, the time limit, and fast threats that
cannot pass through the UAV."""

import math

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env
from baselines.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID

NO_THREATS = dict(num_static_threats=0, num_dynamic_threats=0)
WEIGHTS = dict(reward_progress=2.0, reward_goal=30.0, reward_collision=-20.0, reward_control=-0.2,
               reward_deviation=-0.3)


@pytest.mark.parametrize("weights", [{}, WEIGHTS])
def test_each_reward_term_off_the_route(weights):
    """A constant turn takes the UAV off its route: every term is its weight times the quantity it
    documents, measured from the UAV's position by a full projection onto the route."""
    env = gym.make(ENV_ID, num_obstacles=0, **NO_THREATS, **weights).unwrapped
    cfg = env.config
    env.reset(seed=4)
    route = env.world.route
    action = np.array([0.25, 0.4])
    previous_s = route.project(env.world.start)[0]
    far_off = 0
    for _ in range(25):
        _, reward, terminated, _, info = env.step(action)
        assert not terminated
        s, lateral, _ = route.project(env.planner_view().uav_position)
        terms = info["rewards"]
        assert terms["progress"] == pytest.approx(cfg.reward_progress * (s - previous_s), abs=1e-9)
        assert terms["deviation"] == pytest.approx(cfg.reward_deviation * abs(lateral), abs=1e-9)
        assert terms["control"] == pytest.approx(cfg.reward_control * (0.25**2 + 0.4**2), rel=1e-12)
        assert terms["goal"] == 0.0 and terms["collision"] == 0.0
        assert terms["progress"] > 0.0 and terms["control"] < 0.0 and terms["deviation"] <= 0.0
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        far_off += abs(lateral) > 1.0
        previous_s = s
    assert far_off >= 10  # the deviation term was exercised well away from the route


def test_collision_and_goal_terms_and_their_signs():
    env = gym.make(ENV_ID, num_obstacles=0, **NO_THREATS, **WEIGHTS).unwrapped
    env.reset(seed=4)
    for _ in range(400):  # a wide left turn, away from the goal, off the map
        _, reward, terminated, _, info = env.step(np.array([1.0, 0.3]))
        if terminated:
            break
    assert info["collision"] == "boundary" and not info["is_success"]
    assert info["rewards"]["collision"] == WEIGHTS["reward_collision"] and info["rewards"]["goal"] == 0.0
    assert reward == pytest.approx(sum(info["rewards"].values()), abs=1e-12) and reward < 0.0

    policy = RouteFollowPolicy(env)
    env.reset(seed=4)
    for _ in range(400):
        _, reward, terminated, _, info = env.step(policy.predict(None)[0])
        if terminated:
            break
    assert info["is_success"] and info["collision"] is None
    assert info["rewards"]["goal"] == WEIGHTS["reward_goal"] and info["rewards"]["collision"] == 0.0
    assert reward == pytest.approx(sum(info["rewards"].values()), abs=1e-12) and reward > 0.0


@pytest.mark.parametrize("goal_radius", [2.0, 0.9])
def test_goal_is_reached_at_the_first_step_within_goal_radius(goal_radius):
    env = gym.make(ENV_ID, goal_radius=goal_radius, **NO_THREATS).unwrapped
    policy = RouteFollowPolicy(env)
    for seed in range(5):
        env.reset(seed=seed)
        distances = []
        for _ in range(400):
            _, _, terminated, truncated, info = env.step(policy.predict(None)[0])
            distances.append(float(np.linalg.norm(env.planner_view().uav_position - env.world.goal)))
            if terminated:
                break
        assert info["is_success"]
        assert distances[-1] <= goal_radius < distances[-2]
        assert min(distances[:-1]) > goal_radius  # never within reach before the success step


def test_time_limit_truncates_at_step_400_and_40_seconds():
    """Braking to a stop in an empty map: nothing ends the episode but the registered limit."""
    assert uav_threat_env.MAX_EPISODE_STEPS == 400
    env = gym.make(ENV_ID, num_obstacles=0, **NO_THREATS)
    env.reset(seed=0)
    brake = np.array([-1.0, 0.0])
    for step in range(1, 400):
        _, _, terminated, truncated, info = env.step(brake)
        assert not (terminated or truncated), step
    _, _, terminated, truncated, info = env.step(brake)
    assert truncated and not terminated and not info["is_success"]
    assert info["time"] == pytest.approx(40.0)
    assert env.unwrapped.planner_view().uav_speed == 0.0
    env.close()


def test_fast_head_on_threats_cannot_pass_through_the_uav():
    """Threats at 40 m/s toward a 4 m/s UAV of radius 0.1 m, dt = 0.5 s: one sub-step per UAV radius of
    relative motion, so the route-follower is hit every time, never tunnelled through."""
    env = gym.make(ENV_ID, dt=0.5, uav_radius=0.1, cruise_speed=4.0, max_speed=4.0, num_static_threats=0,
                   num_dynamic_threats=1, dynamic_mode="along", threat_radius_range=(0.3, 0.3),
                   dynamic_speed_range=(40.0, 40.0), dynamic_lead_range=(2.0, 3.5), max_episode_steps=200)
    outcomes = []
    for seed in range(30):
        env.reset(seed=seed)
        policy = RouteFollowPolicy(env)
        for _ in range(200):
            _, _, terminated, truncated, info = env.step(policy.predict(None)[0])
            if terminated or truncated:
                break
        outcomes.append(info["collision"])
    assert outcomes == ["threat"] * 30


def test_substeps_bound_relative_motion_per_check_by_the_uav_radius():
    from uav_threat_env.physics import substeps_for

    for speed, dt, radius in [(44.0, 0.5, 0.1), (12.0, 0.1, 0.5), (150.0, 1.0, 0.05), (0.0, 0.1, 0.5)]:
        n = substeps_for(speed, dt, radius)
        assert speed * dt / n <= radius and (n == 1 or speed * dt / (n - 1) > radius)
    assert math.isfinite(substeps_for(150.0, 1.0, 0.05))
