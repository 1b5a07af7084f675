"""What both reactive anchors (dwa, vo) share: they read only the view, respect the limits, validate their
parameters, and avoid a sudden threat that route-follow flies into."""

import gymnasium as gym
import numpy as np
import pytest
from episodes import fly_episode
from reactive_views import straight_view, view_only_env

import uav_threat_env  # noqa: F401
from baselines.agents.policies import POLICIES, RouteFollowPolicy, make_policy
from baselines.planners.dwa import DWAParameters, DynamicWindowPolicy
from baselines.planners.vo import VelocityObstaclePolicy, VOParameters
from uav_threat_env import ENV_ID

PLANNERS = [DynamicWindowPolicy, VelocityObstaclePolicy]


@pytest.mark.parametrize("planner", PLANNERS)
def test_reads_only_the_view_and_returns_an_action_inside_the_limits(planner):
    rng = np.random.default_rng(0)
    for _ in range(30):
        speed = float(rng.choice([0.0, 12.0, rng.uniform(0.0, 12.0)]))
        threats = [[rng.uniform(15, 40), rng.uniform(40, 60), rng.uniform(-6, 6), rng.uniform(-6, 6), 2.5]]
        view = straight_view(threats=threats, obstacles=[[rng.uniform(20, 60), rng.uniform(35, 65), 4.0]],
                             heading=float(rng.uniform(-np.pi, np.pi)), speed=speed)
        policy = planner(view_only_env(view))
        action, state = policy.predict(None)
        assert state is None and action.dtype == np.float32 and action.shape == (2,)
        assert np.all(np.abs(action) <= 1.0)
        decision = policy.decide(view)
        assert abs(decision.acceleration) <= view.max_acceleration and abs(decision.yaw_rate) <= view.max_yaw_rate
        assert np.array_equal(action, policy.command(view))


@pytest.mark.parametrize("planner", PLANNERS)
def test_never_commands_a_negative_speed_when_stopped(planner):
    view = straight_view(threats=[[14.0, 50.0, 0.0, 0.0, 2.5]], speed=0.0)
    assert planner().decide(view).acceleration >= 0.0


@pytest.mark.parametrize("parameters, field", [
    (lambda: DWAParameters(horizon=0.0), "horizon"), (lambda: DWAParameters(yaw_samples=1), "yaw_samples"),
    (lambda: DWAParameters(speed_weight=-1.0), "speed_weight"), (lambda: DWAParameters(margin=float("nan")), "margin"),
    (lambda: VOParameters(horizon=-1.0), "horizon"), (lambda: VOParameters(heading_samples=3.5), "heading_samples"),
    (lambda: VOParameters(margin="wide"), "margin"),
])
def test_bad_parameters_name_the_field_the_value_and_the_range(parameters, field):
    with pytest.raises(ValueError, match=field) as error:
        parameters()
    assert "got" in str(error.value)


def test_wrong_parameter_class_is_refused():
    with pytest.raises(TypeError, match="DWAParameters"):
        DynamicWindowPolicy(None, VOParameters())


def test_registered_for_the_benchmark_demo_and_recorder():
    env = gym.make(ENV_ID)
    assert isinstance(make_policy("dwa", env), DynamicWindowPolicy)
    assert isinstance(make_policy("vo", env), VelocityObstaclePolicy)
    assert {"dwa", "vo"} <= set(POLICIES)


@pytest.mark.parametrize("name", ["dwa", "vo"])
def test_avoids_a_static_threat_route_follow_flies_into(name):
    env = gym.make(ENV_ID, num_static_threats=1, num_dynamic_threats=0)
    policy = make_policy(name, env)
    for seed in (11, 12):  # training seeds
        follow, _, _ = fly_episode(env, RouteFollowPolicy(env), seed)
        assert follow["collision"] == "threat"
        policy.reset(seed)
        info, _, _ = fly_episode(env, policy, seed)
        assert info["is_success"], (name, seed, info["collision"])
