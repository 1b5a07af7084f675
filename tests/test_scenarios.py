"""Paper presets: fixed maps with a route, the static threat centred on it, the moving one to one side."""

import gymnasium as gym
import numpy as np
import pytest
from episodes import fly_episode

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID
from uav_threat_env.scenarios import MOVING_LATERAL, SCENARIOS


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_is_fixed_and_blocks_the_route(name):
    env = gym.make(ENV_ID, scenario=name)
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    first = (u.world.obstacles.copy(), u.schedule.spawn.copy())
    env.reset(seed=1)
    assert np.array_equal(first[0], u.world.obstacles) and np.array_equal(first[1], u.schedule.spawn)
    kinds = u.schedule.kind
    assert kinds[0] == "static" and len(kinds) == (1 if name.count("-") == 1 else 2)
    _, lateral, _ = u.world.route.project(u.schedule.spawn[0])
    assert abs(lateral) < 1e-6  # centred on the route: the cluster is symmetric about it
    if len(kinds) == 2:
        side = 1 if name.endswith("left") else -1
        assert u.schedule.side[1] == side
    info, _, _ = fly_episode(env, RouteFollowPolicy(env), seed=1)
    assert info["collision"] == "threat"


def test_moving_threat_keeps_off_the_route_but_crosses_its_side():
    env = gym.make(ENV_ID, scenario="paper-1-left").unwrapped
    env.reset(seed=0)
    spawn, velocity = env.schedule.spawn[1], env.schedule.velocity[1]
    track = spawn + np.outer(np.linspace(0, 10, 50), velocity)
    laterals = [env.world.route.project(p)[1] for p in track]
    assert max(laterals) > 0  # on the left
    assert min(abs(x) for x in laterals) > env.schedule.radius[1] + env.config.uav_radius
    assert min(abs(x) for x in laterals) < MOVING_LATERAL + 1.0


def test_scenario_rejects_map_fields():
    with pytest.raises(ValueError, match="scenario fixes .*num_obstacles"):
        gym.make(ENV_ID, scenario="paper-1", num_obstacles=3)
    with pytest.raises(ValueError, match="paper-1-left"):
        gym.make(ENV_ID, scenario="paper-9")
