"""pymunk physics: contacts are reported, nothing is tunnelled through, contacts agree with geometry."""

import math

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID
from uav_threat_env.physics import Physics, substeps_for

UAV_R = 0.5


def _fly(physics, acceleration, yaw_rate, dt, steps, relative_speed):
    for _ in range(steps):
        physics.step(acceleration, yaw_rate, dt, substeps_for(relative_speed, dt, UAV_R), 40.0)
        if physics.contact:
            return physics.contact
    return None


@pytest.mark.parametrize("dt", [0.05, 0.1, 0.3, 1.0])
@pytest.mark.parametrize("offset", [0.0, 1.2, 1.45])  # head-on and grazing (radius sum 1.5 m)
def test_fast_uav_cannot_tunnel_through_a_small_obstacle(dt, offset):
    obstacle = np.array([[50.0, 50.0 + offset, 1.0]])
    speed = 30.0
    physics = Physics(obstacle, 100.0, UAV_R, np.array([20.0, 50.0]), 0.0, speed)
    assert _fly(physics, 0.0, 0.0, dt, steps=int(3.0 / dt) + 1, relative_speed=speed) == "obstacle"


def test_without_substeps_a_fast_uav_would_tunnel():
    obstacle = np.array([[50.0, 50.0, 1.0]])
    physics = Physics(obstacle, 100.0, UAV_R, np.array([22.0, 50.0]), 0.0, 30.0)
    for _ in range(2):
        physics.step(0.0, 0.0, 1.0, 1, 40.0)  # 30 m per check (x = 52, 82): jumps over the overlap
    assert physics.contact is None and physics.position[0] > 60.0


@pytest.mark.parametrize("dt", [0.1, 0.5])
def test_crossing_threat_hits_the_uav(dt):
    physics = Physics(np.empty((0, 3)), 200.0, UAV_R, np.array([20.0, 100.0]), 0.0, 10.0)
    # a 1 m threat crossing at 20 m/s, timed to meet the UAV at x = 60 at t = 4 s
    physics.add_threat(0, (60.0, 100.0 + 80.0), (0.0, -20.0), 1.0)
    assert _fly(physics, 0.0, 0.0, dt, steps=int(6.0 / dt), relative_speed=30.0) == "threat"


def test_leaving_the_map_is_a_boundary_contact():
    physics = Physics(np.empty((0, 3)), 100.0, UAV_R, np.array([95.0, 50.0]), 0.0, 8.0)
    assert _fly(physics, 0.0, 0.0, 0.1, 20, 8.0) == "boundary"


def test_unicycle_kinematics():
    physics = Physics(np.empty((0, 3)), 1000.0, UAV_R, np.array([500.0, 500.0]), 0.0, 5.0)
    physics.step(2.0, math.pi / 2, 1.0, 100, 40.0)  # accelerate and turn a quarter circle
    assert physics.speed == pytest.approx(7.0)
    assert physics.heading == pytest.approx(math.pi / 2)
    assert physics.position[1] > 500.0 + 2.0  # turned left


def test_speed_saturates_in_range():
    physics = Physics(np.empty((0, 3)), 1000.0, UAV_R, np.array([500.0, 500.0]), 0.0, 5.0)
    physics.step(-100.0, 0.0, 1.0, 10, 12.0)
    assert physics.speed == 0.0
    physics.step(100.0, 0.0, 1.0, 10, 12.0)
    assert physics.speed == 12.0


def test_reported_contacts_agree_with_clearance():
    env = gym.make(ENV_ID, num_static_threats=1, num_dynamic_threats=1).unwrapped
    checked = 0
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        policy = RouteFollowPolicy(env)
        while True:
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
            clearance = env.min_clearance()
            if info["collision"] in ("obstacle", "threat"):
                assert clearance < 0.05  # touching (pymunk's contact slop) or overlapping
                checked += 1
            else:
                assert clearance > -0.02  # no overlap the physics missed
            if terminated or truncated:
                break
    assert checked >= 30
