"""Sudden threats: absent before their trigger, placed to hit an unreacting route-follower."""

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID, EnvConfig


def _fly(env, seed):
    """Route-follow one episode; returns the final info and per-step (visible threat count, appeared mask)."""
    obs, info = env.reset(seed=seed)
    policy = RouteFollowPolicy(env)
    log = []
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        u = env.unwrapped
        log.append((u.planner_view().threats.shape[0], int(np.sum(~np.isnan(u.appear_time))), obs))
        if terminated or truncated:
            return info, log


def _rates(n, **overrides):
    env = gym.make(ENV_ID, **overrides)
    outcomes = [_fly(env, seed)[0] for seed in range(n)]
    env.close()
    return (np.mean([o["is_success"] for o in outcomes]),
            np.mean([o["collision"] == "threat" for o in outcomes]))


def test_route_follower_succeeds_without_threats():
    success, _ = _rates(100, num_static_threats=0, num_dynamic_threats=0)
    assert success >= 0.97


@pytest.mark.parametrize("overrides", [
    dict(num_static_threats=1, num_dynamic_threats=0),
    dict(num_static_threats=0, num_dynamic_threats=1, dynamic_mode="along"),
    dict(num_static_threats=0, num_dynamic_threats=1, dynamic_mode="crossing"),
])
def test_route_follower_hits_the_threat_in_most_episodes(overrides):
    success, hit = _rates(100, **overrides)
    assert hit >= 0.8
    assert success <= 0.15


@pytest.mark.parametrize("mode", ["progress", "time"])
def test_threats_are_absent_before_their_trigger(mode):
    """Checked against the schedule's own trigger (route progress or time), not the env's bookkeeping."""
    env = gym.make(ENV_ID, num_static_threats=1, num_dynamic_threats=1, trigger_mode=mode)
    layout = env.unwrapped._observations.layout
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        u = env.unwrapped
        trigger = u.schedule.trigger
        policy = RouteFollowPolicy(env)
        appeared_seen = False
        while True:
            clock = u.route_s if mode == "progress" else u.time
            due = np.flatnonzero(clock >= trigger)
            view = u.planner_view()
            assert set(view.threat_ids.tolist()) <= set(due.tolist())
            present = obs[layout.threat_slice].reshape(layout.observed_threats, -1)[:, -1]
            assert present.sum() <= len(due)
            appeared_seen |= len(view.threat_ids) > 0
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
            assert info["visible_threats"] <= len(np.flatnonzero((u.route_s if mode == "progress" else u.time)
                                                                 >= trigger))
            if terminated or truncated:
                break
        assert appeared_seen  # and each episode does show its threats once due


def test_schedule_places_threats_on_the_route():
    env = gym.make(ENV_ID, num_static_threats=2, num_dynamic_threats=2).unwrapped
    cfg = env.config
    for seed in range(20):
        env.reset(seed=seed)
        s = env.schedule
        route = env.world.route
        assert np.all(np.diff(s.trigger) >= 0)
        for i, kind in enumerate(s.kind):
            if kind == "static":
                _, lateral, _ = route.project(s.spawn[i])
                assert abs(lateral) <= cfg.static_lateral_fraction * s.radius[i] + 1e-6
                assert np.all(s.velocity[i] == 0)
            else:
                speed = np.linalg.norm(s.velocity[i])
                assert cfg.dynamic_speed_range[0] <= speed <= cfg.dynamic_speed_range[1]


def test_time_triggers_fire_on_time():
    env = gym.make(ENV_ID, trigger_mode="time", num_static_threats=1).unwrapped
    env.reset(seed=4)
    trigger = env.schedule.trigger[0]
    policy = RouteFollowPolicy(env)
    while np.isnan(env.appear_time[0]):
        env.step(policy.predict(None)[0])
    assert trigger <= env.time < trigger + env.config.dt + 1e-9


def test_moving_threat_position_matches_pymunk():
    env = gym.make(ENV_ID, num_static_threats=0, num_dynamic_threats=1).unwrapped
    env.reset(seed=9)
    policy = RouteFollowPolicy(env)
    for _ in range(300):
        _, _, terminated, _, _ = env.step(policy.predict(None)[0])
        if not np.isnan(env.appear_time[0]):
            assert np.allclose(env.threat_states()[0, :2], env.physics.threat_position(0), atol=1e-9)
        if terminated:
            break


def test_threat_geometry_relative_to_the_route():
    """Static threats are offset sideways by up to ``static_lateral_fraction`` of their radius, to both
    sides; 'along' threats fly head-on against the route tangent at the meeting point, 'crossing' ones
    perpendicular to it; triggers lie in ``trigger_progress_range`` of the route (time: at cruise speed)."""
    env = gym.make(ENV_ID, num_static_threats=2, num_dynamic_threats=2, trigger_mode="time").unwrapped
    cfg = env.config
    offsets, kinds = [], set()
    for seed in range(20):
        env.reset(seed=seed)
        s, route = env.schedule, env.world.route
        fraction = s.trigger * cfg.cruise_speed / route.length
        assert np.all((cfg.trigger_progress_range[0] - 1e-9 <= fraction)
                      & (fraction <= cfg.trigger_progress_range[1] + 1e-9))
        for i, (kind, spec) in enumerate(zip(s.kind, s.specs)):
            tangent = route.tangent_at(spec.s_trigger + spec.distance)
            kinds.add(kind)
            if kind == "static":
                offsets.append(route.project(s.spawn[i])[1] / (cfg.static_lateral_fraction * s.radius[i]))
            elif kind == "along":
                assert s.velocity[i] @ tangent == pytest.approx(-np.linalg.norm(s.velocity[i]))
            else:
                assert s.velocity[i] @ tangent == pytest.approx(0.0, abs=1e-9)
    assert kinds == {"static", "along", "crossing"}
    assert min(offsets) < -0.5 and max(offsets) > 0.5 and max(map(abs, offsets)) <= 1.0 + 1e-6


def test_threats_keep_clear_of_the_goal():
    """A threat's meeting point keeps its radius + goal_radius + uav_radius + GOAL_KEEP_FREE from the goal,
    also when the triggers are late enough for the threats to crowd the route's end."""
    from uav_threat_env.threats import GOAL_KEEP_FREE, draw_schedule

    env = gym.make(ENV_ID, num_static_threats=1, trigger_progress_range=(0.7, 0.7)).unwrapped
    cfg = env.config
    rng = np.random.default_rng(0)
    near = 0
    for seed in range(15):
        env.reset(seed=seed)
        world = env.world
        for _ in range(20):
            schedule = draw_schedule(cfg, rng, world.route, world.obstacles, world.goal)
            if schedule is None:
                continue
            spec = schedule.specs[0]
            gap = np.linalg.norm(world.route.point_at(spec.s_trigger + spec.distance) - world.goal)
            keep = spec.radius + cfg.goal_radius + cfg.uav_radius
            assert gap >= keep + GOAL_KEEP_FREE
            near += gap < keep + 2 * GOAL_KEEP_FREE
    assert near >= 5  # draws close to the limit were made


def test_side_gap_needs_one_free_side_only():
    from uav_threat_env.threats import _has_side_gap

    cfg = EnvConfig()
    centre, normal, radius = np.array([50.0, 50.0]), np.array([0.0, 1.0]), 3.0
    left = np.array([[50.0, 56.0, 2.0]])  # covers the probe on the left of the threat
    right = np.array([[50.0, 44.0, 2.0]])
    assert _has_side_gap(cfg, centre, radius, normal, np.empty((0, 3)))
    assert _has_side_gap(cfg, centre, radius, normal, left) and _has_side_gap(cfg, centre, radius, normal, right)
    assert not _has_side_gap(cfg, centre, radius, normal, np.vstack([left, right]))
    above = np.array([[50.0, 9.0, 2.0]])
    assert not _has_side_gap(cfg, np.array([50.0, 3.0]), radius, normal, above)  # map edge below, obstacle above
