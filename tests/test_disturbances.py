"""Wind and imperfect sensing (``uav_threat_env.wind``, ``uav_threat_env.sensing``): off they leave the v0 episode
as it is bit for bit; on they change what is flown or sensed as documented, deterministically per seed."""

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uav_threat_env  # noqa: F401
from uav_threat_env import ENV_ID, EnvConfig
from uav_threat_env.observation import THREAT_FEATURES, ObservationLayout
from uav_threat_env.sensing import disturbances_on, in_field_of_view
from uav_threat_env.wind import Wind

#: Threats that appear early and often: a moving and a static one.
THREATS = dict(num_static_threats=1, num_dynamic_threats=2, dynamic_mode="mixed")
#: Every option on, at a moderate value.
ALL_ON = dict(wind_speed=4.0, wind_direction=0.7, gust_intensity=1.5, gust_time_constant=1.0,
              threat_position_noise=1.0, threat_velocity_noise=0.5, missed_detection_probability=0.2,
              detection_latency=0.5, sensor_fov=1.2, position_noise=0.5, heading_noise=0.05)
#: Per option, a config in which it is off, with the fields that only matter when it is on set away from their
#: defaults: each must give the v0 episode bit for bit.
OFF = {
    "wind": dict(wind_speed=0.0, wind_direction=2.0, gust_intensity=0.0, gust_time_constant=9.0),
    "threat_noise": dict(threat_position_noise=0.0, threat_velocity_noise=0.0),
    "missed_detection": dict(missed_detection_probability=0.0),
    "latency": dict(detection_latency=0.0),
    "fov": dict(sensor_fov=math.pi),
    "own_state_noise": dict(position_noise=0.0, heading_noise=0.0),
}


def _make(**overrides):
    return gym.make(ENV_ID, **overrides).unwrapped


def follow(env) -> np.ndarray:
    """A route-following action computed from the truth: the tests' driver (not a planner), so that episodes
    last and threats appear."""
    view = env.true_view()
    index = min(int(np.searchsorted(view.route_arc, view.route_s + 6.0)), len(view.route) - 1)
    dx, dy = view.route[index] - view.uav_position
    error = math.atan2(dy, dx) - view.uav_heading
    error = math.atan2(math.sin(error), math.cos(error))
    yaw = np.clip(2.0 * error / view.max_yaw_rate, -1.0, 1.0)
    accel = np.clip((view.cruise_speed - view.uav_speed) / view.max_acceleration, -1.0, 1.0)
    return np.array((accel, yaw))


def rollout(env, seed: int, steps: int = 400, actions=None):
    """(observations, rewards, infos, planner views, true views) of up to ``steps`` steps from ``reset(seed)``,
    flying ``actions`` (an (n, 2) array) or ``follow``."""
    obs, info = env.reset(seed=seed)
    record = ([obs], [], [info], [env.planner_view()], [env.true_view()])
    for t in range(steps):
        action = follow(env) if actions is None else actions[t]
        obs, reward, terminated, truncated, info = env.step(action)
        for part, value in zip(record, (obs, reward, info, env.planner_view(), env.true_view())):
            part.append(value)
        if terminated:
            break
    return record


def _same_view(a, b) -> None:
    for name in ("time", "uav_heading", "uav_speed", "route_s", "threat_kinds"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("uav_position", "uav_velocity", "threats", "threat_ids"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


# --- off: the v0 episode, bit for bit ----------------------------------------------------------------------
@pytest.mark.parametrize("option", sorted(OFF))
@settings(max_examples=6)
@given(seed=st.integers(0, 2**31 - 1), action_seed=st.integers(0, 2**31 - 1))
def test_an_option_off_gives_the_v0_episode_bit_for_bit(option, seed, action_seed):
    actions = np.random.default_rng(action_seed).uniform(-0.3, 0.3, size=(80, 2))
    plain = rollout(_make(**THREATS), seed, 80, actions)
    off = rollout(_make(**THREATS, **OFF[option]), seed, 80, actions)
    assert len(plain[0]) == len(off[0])
    for a, b in zip(plain[0], off[0]):
        assert a.tobytes() == b.tobytes()
    assert plain[1] == off[1] and plain[2] == off[2]
    for a, b in zip(plain[3], off[3]):
        _same_view(a, b)
    assert not disturbances_on(_make(**OFF[option]).config)


@settings(max_examples=8)
@given(seed=st.integers(0, 2**31 - 1))
def test_options_on_leave_the_map_and_the_threats_of_a_seed_as_they_are(seed):
    plain, disturbed = _make(**THREATS), _make(**THREATS, **ALL_ON)
    plain.reset(seed=seed)
    disturbed.reset(seed=seed)
    assert np.array_equal(plain.world.obstacles, disturbed.world.obstacles)
    assert np.array_equal(plain.world.route.points, disturbed.world.route.points)
    assert np.array_equal(plain.schedule.spawn, disturbed.schedule.spawn)
    assert np.array_equal(plain.schedule.trigger, disturbed.schedule.trigger)
    assert plain.np_random.bit_generator.state == disturbed.np_random.bit_generator.state


@settings(max_examples=5)
@given(seed=st.integers(0, 2**31 - 1))
def test_every_option_on_is_deterministic_per_seed(seed):
    a = rollout(_make(**THREATS, **ALL_ON), seed, 120)
    b = rollout(_make(**THREATS, **ALL_ON), seed, 120)
    assert [o.tobytes() for o in a[0]] == [o.tobytes() for o in b[0]] and a[1] == b[1]
    for x, y in zip(a[3], b[3]):
        _same_view(x, y)


# --- wind --------------------------------------------------------------------------------------------------
@settings(max_examples=8)
@given(seed=st.integers(0, 2**31 - 1), speed=st.floats(0.5, 6.0), direction=st.floats(-math.pi, math.pi))
def test_a_steady_wind_adds_its_velocity_to_the_uavs_over_the_ground(seed, speed, direction):
    env = _make(num_static_threats=0, wind_speed=speed, wind_direction=direction)
    env.reset(seed=seed)
    wind = speed * np.array((math.cos(direction), math.sin(direction)))
    for _ in range(5):  # zero action: speed and heading hold, the wind drifts the UAV
        before = np.array(env.physics.position)
        air = env.physics.speed * np.array((math.cos(env.physics.heading), math.sin(env.physics.heading)))
        _, _, terminated, _, _ = env.step(np.zeros(2))
        if terminated:
            break
        np.testing.assert_allclose(np.array(env.physics.position) - before, (air + wind) * env.config.dt,
                                   rtol=0, atol=1e-9)


@settings(max_examples=6)
@given(seed=st.integers(0, 2**31 - 1))
def test_gusts_change_the_flight_deterministically_per_seed(seed):
    actions = np.zeros((30, 2))
    calm = rollout(_make(**THREATS), seed, 30, actions)
    gusty = [rollout(_make(**THREATS, gust_intensity=2.0), seed, 30, actions) for _ in range(2)]
    trails = [np.array([v.uav_position for v in run[4]]) for run in (calm, *gusty)]
    assert len(trails[1]) == len(trails[2]) and np.array_equal(trails[1], trails[2])
    n = min(len(trails[0]), len(trails[1]))
    assert not np.array_equal(trails[0][1:n], trails[1][1:n])


@pytest.mark.parametrize("sigma, tau", [(1.0, 2.0), (3.0, 0.5)])
def test_the_gust_process_has_the_configured_spread_and_correlation_time(sigma, tau):
    cfg = EnvConfig(gust_intensity=sigma, gust_time_constant=tau)
    wind = Wind(cfg, np.random.default_rng(0))
    gusts = []
    for _ in range(20_000):
        gusts.append(wind.gust)
        wind.advance(cfg.dt)
    gusts = np.array(gusts)
    np.testing.assert_allclose(gusts.std(axis=0), sigma, rtol=0.1)
    lag = [np.corrcoef(gusts[:-1, i], gusts[1:, i])[0, 1] for i in range(2)]
    np.testing.assert_allclose(lag, math.exp(-cfg.dt / tau), atol=0.02)


# --- threat sensing noise ----------------------------------------------------------------------------------
def _sensed_errors(env, seeds):
    """Per sensed threat and step: planner_view's x, y, vx, vy minus the truth's."""
    errors = []
    for seed in seeds:
        run = rollout(env, seed)
        for view, true in zip(run[3], run[4]):
            states = {int(i): row for i, row in zip(true.threat_ids, true.threats)}
            for i, row in zip(view.threat_ids.tolist(), view.threats):
                errors.append(row[:4] - states[i][:4])
    return np.array(errors)


@settings(max_examples=3)
@given(sigma_p=st.floats(0.5, 3.0), sigma_v=st.floats(0.2, 2.0), seed=st.integers(0, 10_000))
def test_sensed_threats_differ_from_the_truth_with_the_configured_spread(sigma_p, sigma_v, seed):
    env = _make(**THREATS, threat_position_noise=sigma_p, threat_velocity_noise=sigma_v)
    errors = _sensed_errors(env, range(seed, seed + 8))
    assert len(errors) > 150
    np.testing.assert_allclose(errors.mean(axis=0), 0.0, atol=0.25 * max(sigma_p, sigma_v))
    np.testing.assert_allclose(errors[:, :2].std(axis=0), sigma_p, rtol=0.2)
    np.testing.assert_allclose(errors[:, 2:].std(axis=0), sigma_v, rtol=0.2)


@settings(max_examples=4)
@given(seed=st.integers(0, 2**31 - 1))
def test_sensing_noise_leaves_the_truth_as_it_is(seed):
    actions = np.random.default_rng(seed).uniform(-0.2, 0.2, size=(120, 2))
    plain = _make(**THREATS)
    noisy = _make(**THREATS, threat_position_noise=2.0, threat_velocity_noise=1.0, position_noise=1.0,
                  heading_noise=0.1, missed_detection_probability=0.3, detection_latency=0.4, sensor_fov=1.0)
    a, b = rollout(plain, seed, 120, actions), rollout(noisy, seed, 120, actions)
    assert a[1] == b[1] and a[2] == b[2]  # rewards and info: the truth's
    for x, y in zip(a[3], b[4]):
        _same_view(x, y)  # the true view of the noisy env is the plain env's planner view
    log_a, log_b = plain.episode_log(), noisy.episode_log()
    assert np.array_equal(log_a.trail, log_b.trail) and np.array_equal(log_a.threats, log_b.threats)


def _threat_rows(observation, cfg):
    layout = ObservationLayout.from_config(cfg)
    return observation[layout.threat_slice].reshape(cfg.observed_threats, len(THREAT_FEATURES))


@settings(max_examples=4)
@given(seed=st.integers(0, 2**31 - 1))
def test_the_observation_shows_the_threats_and_own_state_that_planner_view_reports(seed):
    env = _make(**THREATS, threat_position_noise=1.5, threat_velocity_noise=1.0, position_noise=1.0,
                heading_noise=0.1, missed_detection_probability=0.2)
    cfg = env.config
    observations, _, _, views, _ = rollout(env, seed)
    seen = 0
    for observation, view in zip(observations, views):
        rows = _threat_rows(observation, cfg)
        assert int(rows[:, 7].sum()) == min(len(view.threat_ids), cfg.observed_threats)
        if not len(view.threat_ids):
            continue
        seen += 1
        c, s = math.cos(view.uav_heading), math.sin(view.uav_heading)
        offset = view.threats[:, :2] - view.uav_position
        clearance = np.hypot(offset[:, 0], offset[:, 1]) - view.threats[:, 4] - cfg.uav_radius
        nearest = clearance.argsort(kind="stable")[: cfg.observed_threats]
        body = offset[nearest] @ np.array(((c, -s), (s, c)))
        expected = np.clip(np.column_stack([body / cfg.sensor_range, clearance[nearest] / cfg.sensor_range]), -1, 1)
        np.testing.assert_allclose(rows[: len(nearest), [0, 1, 4]], expected, atol=1e-5)
        # the ego slots: heading error against the route tangent at the estimate's projection
        goal = view.goal - view.uav_position
        distance = math.hypot(*goal)
        np.testing.assert_allclose(observation[5:8], ((c * goal[0] + s * goal[1]) / distance,
                                                      (c * goal[1] - s * goal[0]) / distance,
                                                      distance / (cfg.world_size * math.sqrt(2))), atol=1e-5)
    assert seen >= 5


# --- missed detections -------------------------------------------------------------------------------------
@pytest.mark.parametrize("probability", [0.1, 0.5])
def test_threats_are_missed_in_the_configured_share_of_steps(probability):
    env = _make(**THREATS, missed_detection_probability=probability)
    could, sensed = 0, 0
    for seed in range(16):
        _, _, _, views, truths = rollout(env, seed)
        for view, truth in zip(views, truths):
            assert set(view.threat_ids.tolist()) <= set(truth.threat_ids.tolist())
            could += len(truth.threat_ids)
            sensed += len(view.threat_ids)
    assert could > 400
    assert abs((1 - sensed / could) - probability) < 4 * math.sqrt(probability * (1 - probability) / could) + 0.01


# --- detection latency -------------------------------------------------------------------------------------
@settings(max_examples=8)
@given(seed=st.integers(0, 2**31 - 1), latency=st.sampled_from([0.1, 0.3, 0.5, 1.0, 1.55, 2.0]))
def test_a_threat_is_sensed_exactly_the_latency_after_it_appears(seed, latency):
    env = _make(**THREATS, detection_latency=latency)
    _, _, _, views, truths = rollout(env, seed)
    appear = env.episode_log().appear_times
    checked = 0
    for view, truth in zip(views, truths):
        for i in truth.threat_ids.tolist():
            late = view.time - appear[i] >= latency - 1e-9
            assert (i in view.threat_ids.tolist()) == late, (i, view.time, appear[i])
            checked += not late
    assert all(i in truth.threat_ids.tolist() for view, truth in zip(views, truths) for i in view.threat_ids)
    if len(appear):
        assert checked >= 1  # some step saw a threat in the world and not yet in the view


# --- field of view -----------------------------------------------------------------------------------------
def test_the_field_of_view_holds_circles_with_a_part_inside_the_wedge():
    offsets = np.array(((10.0, 0.0), (-10.0, 0.0), (0.0, 10.0), (7.0, 7.2), (0.5, 0.0), (-3.0, 0.1)))
    radius = np.array((1.0, 1.0, 1.0, 1.0, 2.0, 1.0))
    # ahead; behind; 90° left; 45.8° off axis, 5.7° wide; the UAV inside; behind, close
    assert in_field_of_view(offsets, radius, 0.0, math.pi / 4).tolist() == [True, False, False, True, True, False]
    assert in_field_of_view(offsets, radius, math.pi, math.pi / 4).tolist() == [False, True, False, False, True, True]
    assert in_field_of_view(offsets, radius, 0.0, math.pi / 2).tolist() == [True, False, True, True, True, False]


@settings(max_examples=6)
@given(seed=st.integers(0, 2**31 - 1), half_angle=st.floats(0.3, 2.5))
def test_threats_outside_the_field_of_view_are_not_sensed(seed, half_angle):
    env = _make(**THREATS, sensor_fov=half_angle)
    _, _, _, views, truths = rollout(env, seed)
    for view, truth in zip(views, truths):
        offset = truth.threats[:, :2] - truth.uav_position
        inside = in_field_of_view(offset, truth.threats[:, 4], truth.uav_heading, half_angle)
        assert view.threat_ids.tolist() == truth.threat_ids[inside].tolist()


def test_a_threat_behind_the_uav_is_not_sensed():
    env = _make(**THREATS, sensor_fov=math.pi / 3)
    behind = 0
    for seed in range(6):
        env.reset(seed=seed)
        for _ in range(200):  # follow the route until a threat is in range, then turn on the spot to face away
            truth = env.true_view()
            action = follow(env) if not len(truth.threat_ids) else np.array((-1.0, 1.0))
            if env.step(action)[2]:
                break
            view, truth = env.planner_view(), env.true_view()
            for i, row in zip(truth.threat_ids.tolist(), truth.threats):
                dx, dy = row[:2] - truth.uav_position
                off = abs(math.remainder(math.atan2(dy, dx) - truth.uav_heading, 2 * math.pi))
                if off - math.asin(min(1.0, row[4] / math.hypot(dx, dy))) > math.pi / 2:
                    behind += 1
                    assert i not in view.threat_ids.tolist()
    assert behind > 10


# --- own-state noise ---------------------------------------------------------------------------------------
@settings(max_examples=4)
@given(seed=st.integers(0, 2**31 - 1), sigma=st.floats(0.3, 3.0), heading_sigma=st.floats(0.02, 0.3))
def test_own_state_noise_is_on_the_estimate_only_with_the_configured_spread(seed, sigma, heading_sigma):
    actions = np.random.default_rng(seed).uniform(-0.2, 0.2, size=(200, 2))
    plain = rollout(_make(**THREATS), seed, 200, actions)
    noisy_env = _make(**THREATS, position_noise=sigma, heading_noise=heading_sigma)
    noisy = rollout(noisy_env, seed, 200, actions)
    assert plain[1] == noisy[1]  # the same flight, the same rewards
    errors = np.array([v.uav_position - t.uav_position for v, t in zip(noisy[3], noisy[4])])
    heading = np.array([math.remainder(v.uav_heading - t.uav_heading, 2 * math.pi) for v, t in zip(noisy[3], noisy[4])])
    for truth, plain_view in zip(noisy[4], plain[3]):
        _same_view(truth, plain_view)
    assert len(errors) > 20
    bound = 4 / math.sqrt(2 * len(errors)) + 0.05
    np.testing.assert_allclose(errors.std(axis=0) / sigma, 1.0, atol=bound + 0.1)
    assert abs(heading.std() / heading_sigma - 1.0) < bound + 0.1
    assert all(-math.pi < v.uav_heading <= math.pi for v in noisy[3])


# --- validation and refusals -------------------------------------------------------------------------------
@pytest.mark.parametrize("field, value, fragment", [
    ("wind_speed", -1.0, r"\[0, 20\] m/s"), ("wind_speed", 25.0, r"\[0, 20\] m/s"),
    ("wind_speed", math.nan, r"\[0, 20\]"), ("wind_direction", 4.0, r"\[-π, π\]"),
    ("gust_intensity", 11.0, r"\[0, 10\] m/s"), ("gust_time_constant", 0.0, r"\[0.01, 100\] s"),
    ("threat_position_noise", -0.1, r"\[0, 10\] m"), ("threat_velocity_noise", math.inf, r"\[0, 10\] m/s"),
    ("missed_detection_probability", 1.0, r"\[0, 0.95\]"), ("detection_latency", 11.0, r"\[0, 10\] s"),
    ("sensor_fov", 0.0, r"\(0, π\]"), ("sensor_fov", 3.5, r"\(0, π\]"),
    ("lidar_fov", -1.0, r"\(0, π\]"),
    ("position_noise", 10.5, r"\[0, 10\] m"), ("heading_noise", 1.0, r"\[0, 0.785398\] rad"),
])
def test_bad_disturbance_values_name_the_field_and_range(field, value, fragment):
    with pytest.raises(ValueError, match=rf"EnvConfig\.{field}={value!r} is out of range; allowed: .*{fragment}"):
        EnvConfig(**{field: value})


def test_the_batched_env_and_the_functional_bank_refuse_the_options_by_name():
    from uav_threat_env.functional.bank import check_compatible
    from uav_threat_env.vector import UAVSuddenThreatVectorEnv

    for name, value in (("wind_speed", 2.0), ("sensor_fov", 1.0), ("detection_latency", 0.5)):
        with pytest.raises(ValueError, match=rf"batched env does not compute .*{name}={value!r}"):
            UAVSuddenThreatVectorEnv(num_envs=2, **{name: value})
        with pytest.raises(ValueError, match=rf"functional core does not compute .*{name}={value!r}"):
            check_compatible([EnvConfig(), EnvConfig(**{name: value})])
    UAVSuddenThreatVectorEnv(num_envs=2, **OFF["wind"], **OFF["fov"]).close()  # off is accepted
    check_compatible([EnvConfig(**OFF["wind"])])


# --- rendering ---------------------------------------------------------------------------------------------
def test_frames_show_the_truth_and_on_request_what_the_uav_senses():
    from uav_threat_env.render import COLORS

    sensing = dict(threat_position_noise=3.0, position_noise=2.0, heading_noise=0.2, sensor_fov=1.0)
    plain = gym.make(ENV_ID, render_mode="rgb_array", **THREATS).unwrapped
    noisy = gym.make(ENV_ID, render_mode="rgb_array", **THREATS, **sensing).unwrapped
    shown = gym.make(ENV_ID, render_mode="rgb_array", render_sensed=True, **THREATS, **sensing).unwrapped
    teal = np.array(COLORS["sensed"])
    sensed_frames = 0
    for env in (plain, noisy, shown):
        env.reset(seed=3)
    for _ in range(60):
        action = follow(plain)
        frames = []
        for env in (plain, noisy, shown):
            terminated = env.step(action)[2]
            frames.append(env.render())
        assert np.array_equal(frames[0], frames[1])  # without render_sensed: the truth, as without sensing
        assert not (frames[0] == teal).all(axis=2).any()
        assert (frames[2] == teal).all(axis=2).any()  # the estimate's ring and the field of view at least
        view = shown.planner_view()
        for x, y in shown._renderer.world_to_pixel(view.threats[:, :2] + np.array((view.threats[0, 4], 0.0))
                                                   if len(view.threats) else np.empty((0, 2))).tolist():
            window = frames[2][int(y) - 2 : int(y) + 3, int(x) - 2 : int(x) + 3]
            sensed_frames += bool((window == teal).all(axis=2).any())  # the hollow circle's right edge
        if terminated:
            break
    assert sensed_frames >= 3
    with pytest.raises(TypeError, match="render_sensed must be True or False"):
        gym.make(ENV_ID, render_sensed=1)


@settings(max_examples=4)
@given(seed=st.integers(0, 2**31 - 1), split=st.integers(1, 30))
def test_a_copy_mid_episode_flies_and_senses_on_as_the_original(seed, split):
    """The oracles search on ``copy.deepcopy`` of the env: a copy must meet the same gusts and sensing errors."""
    import copy
    import pickle

    env = _make(**THREATS, **ALL_ON)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-0.3, 0.3, size=(split + 30, 2))
    for action in actions[:split]:
        if env.step(action)[2]:
            return
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    for action in actions[split:]:
        steps = [e.step(action) for e in (env, *copies)]
        for other in steps[1:]:
            assert other[0].tobytes() == steps[0][0].tobytes() and other[1:4] == steps[0][1:4]
        for e in copies:
            _same_view(e.planner_view(), env.planner_view())
        if steps[0][2]:
            break


# --- the range scan's field of view ------------------------------------------------------------------------
@settings(max_examples=6)
@given(rays=st.integers(1, 40), half_angle=st.floats(0.1, 3.0))
def test_the_scan_rays_span_the_lidar_field_of_view(rays, half_angle):
    from uav_threat_env.lidar import ray_directions

    directions = ray_directions(rays, half_angle)
    angles = np.arctan2(directions[:, 1], directions[:, 0])
    assert len(angles) == rays and np.all(np.abs(angles) <= half_angle + 1e-12)
    if rays > 1:
        np.testing.assert_allclose((angles[0], angles[-1]), (-half_angle, half_angle), atol=1e-12)
        np.testing.assert_allclose(np.diff(angles), 2 * half_angle / (rays - 1), atol=1e-12)
    assert np.array_equal(ray_directions(rays, math.pi), ray_directions(rays))  # π: all around, as before


def test_a_narrow_scan_does_not_see_behind_and_all_around_is_the_v0_scan():
    from uav_threat_env.lidar import ray_ranges

    wide, narrow = _make(lidar_rays=16), _make(lidar_rays=16, lidar_fov=math.pi / 2)
    plain = rollout(_make(lidar_rays=16, lidar_fov=math.pi), 5, 30, np.zeros((30, 2)))
    same = rollout(wide, 5, 30, np.zeros((30, 2)))
    assert [o.tobytes() for o in plain[0]] == [o.tobytes() for o in same[0]]
    observations = rollout(narrow, 5, 30, np.zeros((30, 2)))[0]
    cfg = narrow.config
    size = ObservationLayout.from_config(cfg).size
    view = narrow.planner_view()
    directions = np.column_stack([np.cos(np.linspace(-math.pi / 2, math.pi / 2, 16)),
                                  np.sin(np.linspace(-math.pi / 2, math.pi / 2, 16))])
    expected = ray_ranges(view.uav_position, view.uav_heading, view.obstacles, cfg.world_size, cfg.uav_radius,
                          cfg.sensor_range, directions) / cfg.sensor_range
    np.testing.assert_allclose(observations[-1][size:], expected, atol=1e-6)
    # an obstacle right behind the UAV: seen by the all-round scan's backward ray, by none of the narrow one's
    behind = np.array([[*(view.uav_position - 5.0 * np.array((math.cos(view.uav_heading),
                                                             math.sin(view.uav_heading)))), 1.0]])
    back = ray_ranges(view.uav_position, view.uav_heading, behind, cfg.world_size, cfg.uav_radius, 40.0, directions)
    around = ray_ranges(view.uav_position, view.uav_heading, behind, cfg.world_size, cfg.uav_radius, 40.0,
                        np.array(((-1.0, 0.0),)))
    assert around[0] < 5.0 and np.all(back > around[0])
