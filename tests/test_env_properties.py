"""Property tests over drawn configs, seeds and action sequences: observations finite and inside the space;
the reward is the sum of ``info["rewards"]``; a seed fixes the trajectory; no obstacle, threat or map edge is
passed through undetected (checked against a fine geometric sweep of each step); the batched env equals the
sync one; a pickled env continues identically; bad actions and configs raise only the documented errors.

Example budgets are small (the file runs in seconds); ``tests/conftest.py`` derandomises hypothesis, and
``PROPERTY_EXAMPLES_SCALE=10 HYPOTHESIS_PROFILE=explore`` searches wider."""

import math
import os
import pickle

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from uav_threat_env import ENV_ID, EnvConfig, ScenarioError

SCALE = int(os.environ.get("PROPERTY_EXAMPLES_SCALE", "1"))


def budget(n):
    return settings(max_examples=n * SCALE, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@st.composite
def configs(draw):
    world = draw(st.floats(40.0, 150.0))
    sensor = draw(st.floats(30.0, 60.0))
    uav_r = draw(st.floats(0.2, 1.0))
    r_lo = draw(st.floats(1.0, 3.0))
    r_hi = draw(st.floats(r_lo, 4.0))
    cruise = draw(st.floats(4.0, 10.0))
    v_hi = draw(st.floats(1.0, 8.0))
    lead_hi = (sensor - uav_r) / (1.0 + v_hi / cruise)
    lead_lo = draw(st.floats(uav_r + r_hi, lead_hi))
    grid = draw(st.floats(1.0, 3.0))
    ahead_hi = draw(st.floats(ahead_lo := draw(st.floats(uav_r + r_hi, sensor * 0.8)), sensor))
    # leave room on the shortest possible route (start_goal_min_distance) for a threat and the goal area
    room = 0.6 * world - max(ahead_hi, lead_hi) - r_hi - uav_r - 10.0
    assume(room > 0.1 * 0.6 * world)
    trigger_hi = draw(st.floats(0.05, min(0.7, room / (0.6 * world))))
    trigger_lo = draw(st.floats(0.05, trigger_hi))
    return dict(
        world_size=world, start_goal_min_distance=0.6 * world, sensor_range=sensor, uav_radius=uav_r,
        num_obstacles=draw(st.integers(0, 14)), obstacle_radius_range=(2.0, draw(st.floats(2.0, 6.0))),
        num_static_threats=draw(st.integers(0, 2)), num_dynamic_threats=draw(st.integers(0, 2)),
        threat_radius_range=(r_lo, r_hi), cruise_speed=cruise, max_speed=cruise + draw(st.floats(0.0, 6.0)),
        max_acceleration=draw(st.floats(0.5, 10.0)), max_yaw_rate=draw(st.floats(0.2, 3.0)),
        dynamic_speed_range=(draw(st.floats(0.5, v_hi)), v_hi), dynamic_lead_range=(lead_lo, lead_hi),
        static_ahead_range=(ahead_lo, ahead_hi),
        dt=draw(st.floats(0.02, 1.0)), trigger_mode=draw(st.sampled_from(["progress", "time"])),
        dynamic_mode=draw(st.sampled_from(["along", "crossing", "mixed"])),
        trigger_progress_range=(trigger_lo, trigger_hi),
        grid_resolution=grid, route_margin=draw(st.floats(0.0, 2.5)),
        route_spacing=draw(st.floats(0.25, min(1.0, grid))), goal_radius=draw(st.floats(0.5, 5.0)),
        route_lookahead_points=draw(st.integers(1, 8)), route_lookahead_spacing=draw(st.floats(1.0, 8.0)),
        observed_obstacles=draw(st.integers(1, 6)), observed_threats=draw(st.integers(1, 4)),
        num_obstacles_type=draw(st.sampled_from([int, np.int64])))


def make_config(overrides):
    overrides = dict(overrides)
    as_type = overrides.pop("num_obstacles_type")
    overrides["num_obstacles"] = as_type(overrides["num_obstacles"])  # numpy integers are accepted too
    return EnvConfig(**overrides)


def make(cfg):
    # the registered limit counts steps: keep 40 s whatever dt is
    return gym.make(ENV_ID, config=cfg, max_episode_steps=math.ceil(40.0 / cfg.dt))


#: A component is often at a bound or zero: straight flight at full throttle is what tunnels.
component = st.one_of(st.floats(-1, 1), st.sampled_from([-1.0, 0.0, 1.0]))
actions_lists = st.lists(st.tuples(component, component), min_size=1, max_size=60)
seeds = st.integers(0, 2**31 - 1)


def _same(a, b):
    """Equal as the env returns them: arrays bit for bit, floats exactly (NaN equal to NaN), dicts per key."""
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return type(a) is type(b) and a == b


def _steps(env, actions):
    """Step through ``actions`` (resetting without a seed when an episode ends); every result."""
    out = []
    for a in actions:
        result = env.step(np.array(a, dtype=np.float32))
        out.append(result)
        if result[2] or result[3]:
            out.append(env.reset())
    return out


# --- observations -------------------------------------------------------------------------------------
@settings(max_examples=60 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides=configs(), seed=seeds, actions=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
                                                         min_size=1, max_size=150))
def test_valid_configs_and_actions_keep_observations_in_space(overrides, seed, actions):
    cfg = make_config(overrides)
    env = make(cfg)
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(np.array(a, dtype=np.float32))
        assert env.observation_space.contains(obs), obs
        assert np.isfinite(reward)
        nothing_near = cfg.num_obstacles == 0 and info["visible_threats"] == 0
        assert np.isfinite(info["min_clearance"]) or (nothing_near and info["min_clearance"] == np.inf)
        if terminated or truncated:
            obs, info = env.reset()
    env.close()


# --- rewards ------------------------------------------------------------------------------------------
shaping = st.fixed_dictionaries({}, optional={
    "shaping_clearance": st.floats(-5, 5), "shaping_clearance_distance": st.floats(0.1, 10),
    "shaping_progress": st.floats(-2, 2), "shaping_deviation": st.floats(-2, 2), "shaping_gamma": st.floats(0.5, 1),
    "reward_progress": st.floats(-10, 10), "reward_goal": st.floats(-100, 100),
    "reward_collision": st.floats(-100, 100), "reward_control": st.floats(-1, 1),
    "reward_deviation": st.floats(-1, 1)})


@budget(25)
@given(overrides=configs(), weights=shaping, seed=seeds, actions=actions_lists)
def test_reward_is_the_sum_of_the_reward_terms_and_the_episode_return_their_total(overrides, weights, seed,
                                                                                    actions):
    cfg = make_config({**overrides, **weights})
    env = make(cfg)
    env.reset(seed=seed)
    expected_keys = {"progress", "goal", "collision", "control", "deviation"}
    expected_keys |= {"clearance"} if cfg.shaping_clearance else set()
    expected_keys |= {"shaping"} if cfg.shaping_progress or cfg.shaping_deviation else set()
    total = 0.0
    for a in actions:
        _, reward, terminated, truncated, info = env.step(np.array(a, dtype=np.float32))
        assert set(info["rewards"]) == expected_keys
        assert reward == pytest.approx(sum(info["rewards"].values()), rel=1e-12, abs=1e-12)
        total += reward
        assert env.unwrapped.episode_log().episode_return == pytest.approx(total, rel=1e-9, abs=1e-9)
        if terminated or truncated:
            break
    env.close()


# --- determinism and copies ---------------------------------------------------------------------------
@budget(20)
@given(overrides=configs(), seed=seeds, actions=actions_lists)
def test_a_seed_and_actions_fix_the_trajectory_across_episodes(overrides, seed, actions):
    cfg = make_config(overrides)
    a, b = make(cfg), make(cfg)
    assert _same(a.reset(seed=seed), b.reset(seed=seed))
    for x, y in zip(_steps(a, actions), _steps(b, actions)):
        assert _same(x, y)
    assert _same(a.unwrapped.episode_log().trail, b.unwrapped.episode_log().trail)


@budget(20)
@given(overrides=configs(), seed=seeds, actions=actions_lists, cut=st.floats(0, 1))
def test_an_env_pickled_mid_episode_continues_identically(overrides, seed, actions, cut):
    cfg = make_config(overrides)
    env = make(cfg)
    env.reset(seed=seed)
    k = int(cut * len(actions))
    _steps(env, actions[:k])
    twin = pickle.loads(pickle.dumps(env))
    rest = actions[k:] + [(0.0, 0.0)] * 3
    for x, y in zip(_steps(env, rest), _steps(twin, rest)):  # through episode ends and unseeded resets
        assert _same(x, y)


HEAD_ON = dict(num_static_threats=0, num_dynamic_threats=2, dynamic_mode="mixed", trigger_progress_range=(0.1, 0.3))


@budget(6)
@given(seed=st.integers(0, 10**6), after=st.integers(1, 15))
def test_a_pickled_env_meets_moving_threats_where_the_original_does(seed, after):
    """Pickled ``after`` steps past a moving threat's appearance, the copy's physics must hold the threat where
    it has moved to: a route follower (who flies into most moving threats) ends both episodes alike."""
    from baselines.agents.policies import RouteFollowPolicy

    env = gym.make(ENV_ID, **HEAD_ON)
    env.reset(seed=seed)
    policy = RouteFollowPolicy(env)
    while not len(env.unwrapped.threat_states()):  # until the first threat appears
        result = env.step(policy.predict(None)[0])
        assume(not (result[2] or result[3]))
    for _ in range(after):
        result = env.step(policy.predict(None)[0])
        assume(not (result[2] or result[3]))
    twin = pickle.loads(pickle.dumps(env))
    for _ in range(400):
        action = policy.predict(None)[0]
        a, b = env.step(action), twin.step(action)
        assert _same(a, b)
        if a[2] or a[3]:
            break


# --- batched == sync ----------------------------------------------------------------------------------
def _same_vector(a, b, path="result"):
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), (path, sorted(a), sorted(b))
        for k in a:
            _same_vector(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert b.dtype == object and a.shape == b.shape and all(_same(x, y) for x, y in zip(a, b)), (path, a, b)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), (path, a, b)
    else:
        assert _same(a, b), (path, a, b)


@budget(15)
@given(overrides=configs(), seed=st.integers(0, 2**30), n=st.integers(1, 3),
       actions=st.lists(st.lists(st.tuples(component, component), min_size=3, max_size=3), min_size=1,
                        max_size=50))
def test_the_batched_env_equals_the_sync_env(overrides, seed, n, actions):
    _compare_batched(make_config(overrides), seed, n, actions)


def test_the_batched_env_equals_the_sync_env_into_the_map_edge():
    """No obstacles, no threats, 0.5 s steps: straight on reaches the goal (the route is straight), then
    after the autoreset the copies fly on past it, turn and leave the map: episodes end at the map edge."""
    cfg = EnvConfig(num_obstacles=0, num_static_threats=0, dt=0.5, uav_radius=0.3)
    plan = [[(0.0, 0.0)] * 3] * 40 + [[(1.0, 1.0)] * 3] * 10 + [[(1.0, 0.0)] * 3] * 30
    assert _compare_batched(cfg, 11, 3, plan) >= 6


def _compare_batched(cfg, seed, n, actions):
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", config=cfg)
    batched = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", config=cfg)
    _same_vector(sync.reset(seed=seed), batched.reset(seed=seed))
    ends = 0
    for step in actions:
        act = np.array(step[:n], dtype=np.float32)
        x, y = sync.step(act), batched.step(act)
        for k, (u, v) in enumerate(zip(x, y)):
            _same_vector(u, v, f"step result {k}")
        ends += int(x[2].sum())
    sync.close()
    batched.close()
    return ends


# --- no tunnelling ------------------------------------------------------------------------------------
FINE = 256  # sweep samples per step


def _sweep(view, threats, accel, yaw, dt, max_speed):
    """UAV positions at FINE + 1 instants of a step (unicycle: speed += a h saturated in [0, max_speed],
    heading += yaw h, position += v h, FINE steps of dt / FINE) and each appeared threat's centre then."""
    h = dt / FINE
    speed = np.empty(FINE)
    s = view.uav_speed
    for j in range(FINE):  # saturation makes the speed path-dependent: integrate as the env does
        s = min(max(s + accel * h, 0.0), max_speed)
        speed[j] = s
    heading = view.uav_heading + yaw * h * np.arange(1, FINE + 1)
    steps = np.column_stack([speed * np.cos(heading), speed * np.sin(heading)]) * h
    path = view.uav_position + np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    t = h * np.arange(FINE + 1)
    centres = threats[None, :, :2] + t[:, None, None] * threats[None, :, 2:4]  # (FINE+1, T, 2)
    return path, centres


def _depths(path, centres, obstacles, threats, uav_r, world):
    """Overlap depth (m, > 0 inside) of the UAV with each obstacle, threat and the map edge along the path:
    ((S, O), (S, T), (S,)); and the combined radii of obstacles and threats."""
    r_o, r_t = obstacles[:, 2] + uav_r, threats[:, 4] + uav_r
    d_o = r_o - np.hypot(*(path[:, None, :] - obstacles[None, :, :2]).transpose(2, 0, 1))
    d_t = r_t - np.hypot(*(path[:, None, :] - centres).transpose(2, 0, 1))
    d_b = uav_r - np.minimum(np.minimum(path[:, 0], path[:, 1]), np.minimum(world - path[:, 0], world - path[:, 1]))
    return (d_o, r_o), (d_t, r_t), d_b


def _graze(radius, uav_r):
    """Deepest overlap a chord can have between two checks uav_radius apart (relative motion) and miss: the
    sagitta of a chord of length uav_radius in a circle of the combined radius."""
    return radius - np.sqrt(np.maximum(radius**2 - (uav_r / 2) ** 2, 0.0))


@budget(30)
@given(overrides=configs(), seed=seeds, actions=actions_lists)
def test_no_obstacle_threat_or_edge_is_passed_through_undetected(overrides, seed, actions):
    """Every step: a fine sweep of the UAV's path (and of each appeared threat's) finds no overlap deeper
    than a miss between sub-steps allows unless a contact was reported; the reported contact is an overlap
    of that kind where the UAV stopped; and where no contact was reported, the UAV does not overlap anything
    at the end of the step."""
    cfg = make_config(overrides)
    env = make(cfg)
    env.reset(seed=seed)
    u = env.unwrapped
    uav_r, world = cfg.uav_radius, cfg.world_size
    for a in actions:
        view = u.planner_view()
        threats = u.threat_states()
        obstacles = np.asarray(view.obstacles)
        _, _, terminated, truncated, info = env.step(np.array(a, dtype=np.float32))
        end = np.asarray(u.planner_view().uav_position)
        after = u.threat_states()[: len(threats)]
        collision = info["collision"] if info["collision"] in ("obstacle", "threat", "boundary") else None
        (d_o, r_o), (d_t, r_t), d_b = _depths(end[None], after[None, :, :2], obstacles, threats, uav_r, world)
        if collision:  # the UAV stopped in contact with something of the reported kind
            depth = {"obstacle": d_o, "threat": d_t, "boundary": d_b[:, None]}[collision]
            assert depth.size and depth.max() >= -1e-6, (collision, d_o, d_t, d_b)
            break
        assert max(d_o.max(initial=-1), d_t.max(initial=-1), d_b.max()) <= 1e-9, (end, d_o, d_t, d_b)
        path, centres = _sweep(view, threats, a[0] * cfg.max_acceleration, a[1] * cfg.max_yaw_rate, cfg.dt,
                               cfg.max_speed)
        # the env's coarser sub-steps leave its path this far from the sweep's (measured at the step's end)
        slack = 2.0 * float(np.hypot(*(path[-1] - end))) + 1e-6
        (d_o, r_o), (d_t, r_t), d_b = _depths(path, centres, obstacles, threats, uav_r, world)
        assert (d_o <= _graze(r_o, uav_r) + slack).all(), ("obstacle passed through", d_o.max(), path[-1], end)
        assert (d_t <= _graze(r_t, uav_r) + slack).all(), ("threat passed through", d_t.max(), path[-1], end)
        assert (d_b <= slack).all(), ("left the map unreported", d_b.max())
        if terminated or truncated:
            break
    env.close()


# --- errors -------------------------------------------------------------------------------------------
bad_actions = st.one_of(
    hnp.arrays(hnp.scalar_dtypes(), hnp.array_shapes(min_dims=0, max_dims=2, max_side=3)),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.tuples(st.integers(-2, 2), st.integers(-2, 2)),
    st.none(), st.text(max_size=3), st.booleans(), st.integers(-3, 3), st.floats(),
    st.lists(st.lists(st.floats(-1, 1), max_size=3), min_size=2, max_size=2))


def _documented_error(action):
    """The error env.step documents for an action: TypeError for a non-real dtype, ValueError for anything
    else that is not a finite 2-vector in [-1, 1], None for a valid action."""
    try:
        a = np.asarray(action)
    except ValueError:  # ragged
        return ValueError
    if a.dtype.kind not in "iuf":
        return TypeError
    if a.shape != (2,):
        return ValueError
    with np.errstate(all="ignore"):
        x = a.astype(np.float64)
    return None if bool(np.all((x >= -1) & (x <= 1))) else ValueError


#: One small map, reset per example: a bad action must leave it as a fresh reset leaves it.
SMALL = dict(world_size=50.0, start_goal_min_distance=30.0, num_obstacles=3, obstacle_radius_range=(2.0, 3.0))
_small_env = []


@budget(60)
@given(seed=st.integers(0, 20), action=bad_actions)
@example(seed=0, action=np.array([-1.0000001, 0.0]))  # just outside each bound
@example(seed=0, action=np.array([0.0, 1.0000001]))
@example(seed=0, action=[1.0000001, 0.0])
@example(seed=0, action=(0.0, -1.0000001))
@example(seed=0, action=np.array([np.nan, 0.0]))
@example(seed=0, action=np.array([True, False]))
@example(seed=0, action=np.array([1, -1], dtype=np.int8))  # integers are real numbers: valid
def test_actions_raise_only_the_documented_errors_and_change_nothing(seed, action):
    if not _small_env:
        _small_env.append(gym.make(ENV_ID, **SMALL))
    env = _small_env[0]
    expected = _documented_error(action)
    good = np.array([0.3, -0.2], dtype=np.float32)
    env.reset(seed=seed)
    if expected is None:  # a valid action of another form: taken as its float64 values
        taken = env.step(action)
        env.reset(seed=seed)
        assert _same(taken, env.step(np.asarray(action, dtype=np.float64)))
        return
    untouched = env.step(good)
    env.reset(seed=seed)
    with pytest.raises(expected):
        env.step(action)
    assert _same(env.step(good), untouched)


def _field_values():
    return st.one_of(st.none(), st.booleans(), st.text(max_size=4), st.integers(-10**6, 10**6),
                     st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, 0.0, -1, 1e9, 10**9]),
                     st.tuples(st.floats(-10, 2000), st.floats(-10, 2000)), st.tuples(st.integers(-5, 9000)),
                     st.lists(st.integers(-5, 9000), min_size=2, max_size=2), st.sampled_from([np.float32(2.0),
                                                                                             np.int64(3)]))


@budget(80)
@given(name=st.sampled_from(EnvConfig.field_names() + ["not_a_field"]), value=_field_values())
def test_config_values_raise_only_type_or_value_errors_naming_a_field(name, value):
    try:
        cfg = EnvConfig.from_kwargs(**{name: value})
    except (TypeError, ValueError) as error:
        message = str(error)
        assert "EnvConfig." in message or "unknown EnvConfig field" in message, message
        with pytest.raises(type(error)):
            gym.make(ENV_ID, **{name: value})
        return
    assert name != "not_a_field"
    assert getattr(cfg, name) == (tuple(value) if isinstance(value, list) else value)


@budget(15)
@given(seed=seeds, n_obstacles=st.integers(0, 120), n_static=st.integers(0, 6), n_dynamic=st.integers(0, 6),
       radius=st.floats(2.0, 12.0), world=st.floats(40.0, 120.0))
def test_a_valid_config_resets_or_raises_scenario_error(seed, n_obstacles, n_static, n_dynamic, radius, world):
    try:
        env = gym.make(ENV_ID, world_size=world, start_goal_min_distance=0.6 * world, num_obstacles=n_obstacles,
                       obstacle_radius_range=(2.0, min(radius, world / 4)), num_static_threats=n_static,
                       num_dynamic_threats=n_dynamic, max_map_attempts=3)
    except ValueError as error:  # a valid-looking combination the validator refuses: named, before any work
        assert "EnvConfig." in str(error)
        return
    try:
        obs, _ = env.reset(seed=seed)
    except ScenarioError as error:
        assert "max_map_attempts=3" in str(error)
        return
    assert env.observation_space.contains(obs)
