"""Pins of the env's behaviour, each checked against an independent computation from public state: the
value and sign of every reward term, the goal distance at success, the time limit, and fast threats that
cannot pass through the UAV."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env
from baselines.agents.policies import RouteFollowPolicy
from uav_threat_env import ENV_ID
from uav_threat_env.route import arc_lengths as route_arc_lengths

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
    assert info["is_success"] and info["collision"] == ""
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


def _crash_straight_into_the_edge(env, seed):
    """Brake, turn about in place, accelerate and coast straight until the map edge stops the UAV; returns
    the UAV positions and times after each step."""
    env.reset(seed=seed)
    view = env.planner_view()
    positions, times = [view.uav_position.copy()], [view.time]
    plan = [(-1.0, 0.0)] * 20 + [(-1.0, 1.0)] * 21 + [(1.0, 0.0)] * 20 + [(0.0, 0.0)] * 300
    for action in plan:
        _, _, terminated, _, info = env.step(np.array(action))
        positions.append(env.planner_view().uav_position.copy())
        times.append(info["time"])
        if terminated:
            break
    assert info["collision"] == "boundary"
    return np.array(positions), np.array(times), info


def test_a_step_cut_short_by_a_contact_counts_only_the_time_simulated():
    """Coasting at cruise speed, each step covers speed × the time it adds, the contact step included."""
    cut_short = 0
    for seed in range(4):
        env = gym.make(ENV_ID, num_obstacles=0, **NO_THREATS).unwrapped
        positions, times, _ = _crash_straight_into_the_edge(env, seed)
        step = np.linalg.norm(positions[-1] - positions[-2])
        elapsed = times[-1] - times[-2]
        speed = env.planner_view().uav_speed
        assert speed == pytest.approx(env.config.cruise_speed)
        assert step == pytest.approx(speed * elapsed, rel=1e-9)
        assert 0.0 < elapsed <= env.config.dt + 1e-12
        cut_short += elapsed < env.config.dt - 1e-9
    assert cut_short >= 1  # the check above was exercised on a partial step


def test_reaching_the_goal_on_a_collision_step_is_no_success():
    """The goal is moved to where the UAV hits the edge, the goal radius shorter than its last step:
    the UAV is within reach of the goal only on the step it collides."""
    probe = gym.make(ENV_ID, num_obstacles=0, **NO_THREATS).unwrapped
    positions, _, _ = _crash_straight_into_the_edge(probe, seed=1)
    radius = 0.5 * float(np.linalg.norm(positions[-1] - positions[-2]))
    env = gym.make(ENV_ID, num_obstacles=0, goal_radius=radius, **NO_THREATS).unwrapped
    env.reset(seed=1)
    env.world = dataclasses.replace(env.world, goal=positions[-1])  # same map: the goal radius draws nothing
    plan = [(-1.0, 0.0)] * 20 + [(-1.0, 1.0)] * 21 + [(1.0, 0.0)] * 20 + [(0.0, 0.0)] * 300
    for action in plan:
        _, reward, terminated, _, info = env.step(np.array(action))
        if terminated:
            break
    assert np.array_equal(env.planner_view().uav_position, positions[-1])
    assert info["collision"] == "boundary" and not info["is_success"]
    assert info["rewards"]["goal"] == 0.0 and info["rewards"]["collision"] == env.config.reward_collision


def test_starting_state():
    env = gym.make(ENV_ID).unwrapped
    obs, info = env.reset(seed=3)
    view = env.planner_view()
    assert np.array_equal(view.uav_position, env.world.start) and view.time == 0.0 and info["time"] == 0.0
    assert view.uav_heading == env.world.route.headings[0]
    assert view.uav_speed == env.config.cruise_speed and obs[0] == np.float32(8.0 / 12.0)
    assert info["rewards"] == dict.fromkeys(uav_threat_env.env.REWARD_TERMS, 0.0)
    assert info["route_progress"] == 0.0 and not info["threat_appeared"] and info["visible_threats"] == 0


def test_the_start_is_projected_as_the_full_route_search_would():
    """reset searches the route from segment 0 only (the route begins at the start): the same (s, lateral,
    segment) as searching every segment, on drawn and preset maps."""
    for overrides in ({}, {"num_obstacles": 30}, {"scenario": "paper-2"}):
        env = gym.make(ENV_ID, **overrides).unwrapped
        for seed in range(8):
            env.reset(seed=seed)
            full = env.world.route.project(env.world.start)
            assert (env.route_s, env.cross_track, env._route_index) == full
            assert [type(v) for v in full] == [float, float, int]


def test_planner_view_arrays_keep_their_identity_within_an_episode_only():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=1)
    first = env.planner_view()
    env.step(np.zeros(2))
    again = env.planner_view()
    assert again.route is first.route and again.route_arc is first.route_arc and again.goal is first.goal
    assert np.array_equal(first.route_arc, route_arc_lengths(env.world.route.points))
    env.reset(seed=2)
    assert env.planner_view().route is not first.route
    assert np.array_equal(env.planner_view().route, env.world.route.points)


def test_threat_appeared_flags_exactly_the_step_its_trigger_is_reached():
    env = gym.make(ENV_ID, num_static_threats=1).unwrapped
    for seed in range(3):
        env.reset(seed=seed)
        route, trigger = env.world.route, float(env.schedule.trigger[0])
        policy = RouteFollowPolicy(env)
        flagged, reached = [], []
        for _ in range(400):
            _, _, terminated, _, info = env.step(policy.predict(None)[0])
            flagged.append(info["threat_appeared"])
            reached.append(route.project(env.planner_view().uav_position)[0] >= trigger)
            if terminated:
                break
        first = reached.index(True)
        assert flagged == [i == first for i in range(len(flagged))]


def test_a_threat_triggered_at_the_start_appears_at_reset():
    env = gym.make(ENV_ID, num_static_threats=1, trigger_progress_range=(0.0, 0.0)).unwrapped
    _, info = env.reset(seed=0)
    assert info["threat_appeared"] and info["visible_threats"] == 1 and env.appear_time[0] == 0.0
    _, _, _, _, info = env.step(np.zeros(2))
    assert not info["threat_appeared"] and info["visible_threats"] == 1


def test_action_units_are_max_acceleration_and_max_yaw_rate():
    env = gym.make(ENV_ID, max_acceleration=3.0, max_yaw_rate=0.8, num_obstacles=0, **NO_THREATS).unwrapped
    env.reset(seed=0)
    before = env.planner_view()
    env.step(np.array([0.5, -0.25]))
    after = env.planner_view()
    assert after.uav_speed == pytest.approx(before.uav_speed + 0.5 * 3.0 * 0.1)
    assert after.uav_heading == pytest.approx(before.uav_heading - 0.25 * 0.8 * 0.1)
    assert after.time == pytest.approx(0.1)


def test_time_triggered_threats_are_placed_from_where_the_uav_really_is():
    """A UAV that dawdles is behind a cruiser when a time trigger fires: the static threat still sits its
    drawn distance ahead of the UAV's actual route progress, not of the cruiser's."""
    env = gym.make(ENV_ID, num_static_threats=1, trigger_mode="time").unwrapped
    checked = 0
    for seed in range(3):
        env.reset(seed=seed)
        policy = RouteFollowPolicy(env)
        for step in range(400):
            action = np.array([-1.0, 0.0]) if step < 15 else policy.predict(None)[0]
            _, _, terminated, _, info = env.step(action)
            if info["threat_appeared"]:
                break
        assert info["threat_appeared"] and not terminated
        route, spec = env.world.route, env.schedule.specs[0]
        s_uav = route.project(env.planner_view().uav_position)[0]
        s_threat = route.project(env.planner_view().threats[0, :2])[0]
        assert spec.s_trigger - s_uav > 3.0  # well behind a cruiser
        assert s_threat - s_uav == pytest.approx(spec.distance, abs=0.5)
        checked += 1
    assert checked == 3


def test_clearance_and_cost_count_only_visible_threats():
    """The UAV turns aside and stops; a head-on threat passes it and flies on out of sensor range. At every
    step the visible threats, ``min_clearance`` and ``cost`` agree with the threat's geometry."""
    env = gym.make(ENV_ID, num_obstacles=0, num_static_threats=0, num_dynamic_threats=1, dynamic_mode="along",
                   trigger_progress_range=(0.0, 0.0), safety_margin=3.0).unwrapped
    cfg = env.config
    gone = costly = 0
    for seed in range(6):
        env.reset(seed=seed)
        for step in range(150):
            _, _, terminated, _, info = env.step(np.array([-1.0, 1.0]) if step < 20 else np.array([-1.0, 0.0]))
            if terminated:
                break
            view = env.planner_view()
            x, y, _, _, r = env.threat_states()[0]
            clearance = math.hypot(x - view.uav_position[0], y - view.uav_position[1]) - r - cfg.uav_radius
            visible = clearance <= cfg.sensor_range - cfg.uav_radius
            assert info["visible_threats"] == int(visible)
            assert info["min_clearance"] == (pytest.approx(clearance) if visible else math.inf)
            assert info["cost"] == float(visible and clearance < cfg.safety_margin)
            costly += info["cost"] == 1.0
        gone += not terminated and not visible
    assert gone >= 2 and costly >= 1  # the hidden case and the costly one were exercised


def test_reward_terms_are_the_config_weights():
    assert uav_threat_env.env.REWARD_TERMS == ("progress", "goal", "collision", "control", "deviation")
