"""EnvConfig.crossing_angle_range: validated, bit-identical at its default, angles where asked."""

import math

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID, EnvConfig

WIDE = (math.radians(30), math.radians(150))


@pytest.mark.parametrize("value, fragment", [
    ((0.0, 1.0), "0 < lo"), ((2.0, 1.0), "lo <= hi"), ((1.0, math.pi), "hi < π"), ((1.0, float("nan")), "0 < lo"),
])
def test_bad_crossing_angles_name_the_field_and_range(value, fragment):
    with pytest.raises(ValueError, match=rf"EnvConfig\.crossing_angle_range=.*allowed: .*{fragment}"):
        EnvConfig(crossing_angle_range=value)


def test_crossing_angles_that_would_spawn_on_the_uav_are_refused():
    """At 30° a threat at 0.87 × cruise speed starts half the lead distance from the UAV: 12 m of lead keeps it
    clear of a 3.5 m threat, 6 m does not."""
    moving = dict(num_dynamic_threats=1, dynamic_mode="crossing", crossing_angle_range=WIDE,
                  dynamic_speed_range=(3.0, 8.0))
    EnvConfig(**moving, dynamic_lead_range=(12.0, 19.0))
    with pytest.raises(ValueError, match=r"crossing_angle_range=.*spawns clear of the UAV.*3\.00 m"):
        EnvConfig(**moving, dynamic_lead_range=(6.0, 19.0))
    EnvConfig(**{**moving, "dynamic_mode": "along"}, dynamic_lead_range=(6.0, 19.0))  # no crossing threats


def test_crossing_angle_range_takes_pairs_only():
    with pytest.raises(TypeError, match="crossing_angle_range.*pair"):
        EnvConfig(crossing_angle_range=1.0)
    assert EnvConfig.from_kwargs(crossing_angle_range=[1.0, 2.0]).crossing_angle_range == (1.0, 2.0)


def _episode(**overrides):
    """The schedule, the generator's state after reset and a route-follower's trail, for one seed."""
    env = gym.make(ENV_ID, num_static_threats=1, num_dynamic_threats=2, dynamic_mode="mixed", **overrides)
    env.reset(seed=3)
    u = env.unwrapped
    state = u.np_random.bit_generator.state
    policy = RouteFollowPolicy(env)
    for _ in range(400):
        if env.step(policy.predict(None)[0])[2]:
            break
    return u.schedule, state, np.array(u.trail)


def test_the_default_crossing_angle_changes_nothing():
    """Naming the default draws nothing extra and places every threat bit for bit as before."""
    plain, named = _episode(), _episode(crossing_angle_range=(math.pi / 2, math.pi / 2))
    assert plain[1] == named[1]
    assert np.array_equal(plain[0].spawn, named[0].spawn) and np.array_equal(plain[0].velocity, named[0].velocity)
    assert np.array_equal(plain[2], named[2])
    assert "crossing" in plain[0].kind


def _crossing_threats(seeds, **overrides):
    env = gym.make(ENV_ID, num_static_threats=0, num_dynamic_threats=3, dynamic_mode="crossing", **overrides).unwrapped
    for seed in seeds:
        env.reset(seed=seed)
        route = env.world.route
        for i, spec in enumerate(env.schedule.specs):
            yield env, route, spec, env.schedule.spawn[i], env.schedule.velocity[i]


def test_crossing_threats_meet_the_route_at_the_asked_angles():
    """The angle between a threat's velocity and the route tangent at the meeting point lies in the range and
    spans both sides of 90°; the threat reaches the meeting point when a cruising UAV does, from its side."""
    angles = []
    kw = dict(crossing_angle_range=WIDE, dynamic_speed_range=(4.0, 8.0), dynamic_lead_range=(12.0, 19.0))
    for env, route, spec, spawn, velocity in _crossing_threats(range(15), **kw):
        s_hit = spec.s_trigger + spec.distance
        tangent = route.tangent_at(s_hit)
        angle = math.acos(np.clip(velocity @ tangent / np.linalg.norm(velocity), -1.0, 1.0))
        assert WIDE[0] - 1e-9 <= angle <= WIDE[1] + 1e-9
        meet = spawn + velocity * spec.distance / env.config.cruise_speed
        assert np.allclose(meet, route.point_at(s_hit), atol=1e-9)
        normal = np.array([-tangent[1], tangent[0]])
        assert np.sign((spawn - route.point_at(s_hit)) @ normal) == spec.side  # it comes from its side
        angles.append(angle)
    assert min(angles) < math.radians(50) and max(angles) > math.radians(130)


def test_default_crossing_is_perpendicular():
    for _, route, spec, _, velocity in _crossing_threats(range(5)):
        assert velocity @ route.tangent_at(spec.s_trigger + spec.distance) == pytest.approx(0.0, abs=1e-9)
