"""``EnvConfig.observation_range``: the observation's position scale apart from the sensing range.

Off (None) it is ``sensor_range`` and every episode is v0's bit for bit; on, positions, clearances and the range
scan are divided by it while which threats are sensed stays ``sensor_range``'s (slot by slot against the
documented table: ``tests/test_observation.py``). The JAX core computes it (here); the batched env too
(``tests/test_vector.py``'s "observation-range" config, whole episodes against the sync env). Trained models fly
an env of another ``sensor_range`` (late-v1's 30 m) on their training scale
(``baselines.agents.policies.env_kwargs_for``), and a model on an env of another observation layout or scale is
refused with the fields named.

``EnvConfig.observation_speed_range`` does the same for the relative threat velocities: off (None) their scale is
``max_speed + dynamic_speed_range[1]`` and every episode is v0's bit for bit; on, a model trained at 18 m/s flies
paper-v2 (17), crossing-v1 (20) and fast-v1 (28) on its own scale while the threats fly at the suite's speeds.
"""

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401  (registers the env)
from baselines.agents.policies import env_kwargs_for, make_policy
from baselines.agents.sb3_policy import SCALE_FIELDS, SB3Policy, model_env_kwargs
from baselines.bench import benchmark
from baselines.bench.suites import SUITES
from uav_threat_env import ENV_ID, EnvConfig
from uav_threat_env.observation import ObservationLayout

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
#: Two static and two moving threats, the moving ones meeting the route close enough to appear inside 30 m.
THREATS = dict(num_static_threats=2, num_dynamic_threats=2, dynamic_mode="mixed", dynamic_lead_range=(12.0, 16.5))
LIDAR = dict(lidar_rays=16, approach_threats=2)


def _fly(env, seed, actions=None, steps=400):
    """Observations, rewards, terminations, truncations and infos of one episode: seeded random actions with
    ``actions`` None; ``actions`` (a list) is filled with DWA's actions when empty (it flies past the threats, so
    they recede beyond the sensor range) and replayed otherwise."""
    obs, info = env.reset(seed=seed)
    record = [(obs, 0.0, False, False, info)]
    follower = make_policy("dwa", env) if actions is not None and not actions else None
    replay = list(actions) if actions else None
    rng = np.random.default_rng(seed)
    for k in range(steps):
        if replay is not None:
            if k == len(replay):
                break
            action = replay[k]
        elif follower is not None:
            action, _ = follower.predict(obs)
            actions.append(action)
        else:
            action = np.clip(rng.normal(0.0, 0.5, 2), -1.0, 1.0).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        record.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return record


def _same_info(a, b):
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], dict):
            _same_info(a[key], b[key])
        else:
            assert np.array_equal(a[key], b[key]), key


# --- the field -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("overrides", [{}, THREATS, {**THREATS, **LIDAR}, SUITES["fast"].overrides])
@pytest.mark.parametrize("scale, field", sorted(SCALE_FIELDS.items()))
def test_off_or_at_its_default_is_the_v0_episode_bit_for_bit(overrides, scale, field):
    """observation_range at sensor_range, observation_speed_range at max_speed + dynamic_speed_range[1]."""
    value = getattr(EnvConfig(**overrides), scale)
    for seed in (0, 1, 2):
        v0 = _fly(gym.make(ENV_ID, **overrides), seed)
        same = _fly(gym.make(ENV_ID, **overrides, **{field: value}), seed)
        assert len(v0) == len(same) > 5
        for (o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2) in zip(v0, same):
            assert o1.dtype == o2.dtype and o1.tobytes() == o2.tobytes()
            assert (r1, t1, u1) == (r2, t2, u2)
            _same_info(i1, i2)
    assert EnvConfig(**{field: None}) == EnvConfig()
    assert (EnvConfig().observation_scale, EnvConfig().observation_speed_scale) == (40.0, 18.0)


@pytest.mark.parametrize("lidar", [{}, LIDAR])
def test_on_it_scales_the_observation_and_sensing_stays_the_sensor_range(lidar):
    """sensor_range 30 with observation_range 40 observes as sensor_range 40 does, except where the two senses
    differ (threats 30-40 m away); sensor_range 30 alone observes on another scale."""
    layout = ObservationLayout.from_config(EnvConfig(**THREATS, **lidar))
    known = layout.threat_slice.start  # ego, route and known obstacles: independent of sensing
    compared = differing_sight = 0
    for seed in (0, 1, 2, 3):
        actions = []
        wide = _fly(gym.make(ENV_ID, **THREATS, **lidar), seed, actions)
        scaled = _fly(gym.make(ENV_ID, **THREATS, **lidar, sensor_range=30.0, observation_range=40.0), seed, actions)
        short = _fly(gym.make(ENV_ID, **THREATS, **lidar, sensor_range=30.0), seed, actions)
        assert len(wide) == len(scaled) == len(short)
        for (o40, r40, *_, i40), (o, r, *_, i), (o30, *_) in zip(wide, scaled, short):
            assert o[:known].tobytes() == o40[:known].tobytes() and r == r40
            if i["visible_threats"] == i40["visible_threats"]:
                assert o.tobytes() == o40.tobytes()  # threat rows and the scan too
                compared += 1
            else:
                assert i["visible_threats"] < i40["visible_threats"]  # sensed within 30 m, not 40 m
                differing_sight += 1
            route40, route30 = o40[layout.route_slice], o30[layout.route_slice]
            inside = np.abs(route40) < 1.0  # not saturated at 40 m: at 30 m the same point is 4/3 as far out
            np.testing.assert_allclose(route30[inside], np.clip(route40[inside] * 4 / 3, -1, 1), atol=1e-6)
    assert compared > 100 and differing_sight > 5  # both cases were exercised


def test_a_scale_below_the_sensor_range_saturates_sensed_threats():
    env = gym.make(ENV_ID, **THREATS, observation_range=10.0)
    layout = ObservationLayout.from_config(env.unwrapped.config)
    assert layout.position_scale == 10.0
    rows = []
    for seed in (0, 1):
        for obs, *_ in _fly(env, seed):
            threats = obs[layout.threat_slice].reshape(-1, 8)
            rows += [row for row in threats if row[7] == 1.0]
    # present threats beyond 10 m (but within the 40 m sensor) sit at the edge of the scale
    assert any(abs(row[0]) == 1.0 or abs(row[1]) == 1.0 for row in rows)
    assert all(np.abs(row).max() <= 1.0 for row in rows)


#: What each field allows, as its error message says.
ALLOWED = {"observation_range": "None (the sensor_range) or a finite number > 0 (m)",
           "observation_speed_range": "None (max_speed + dynamic_speed_range[1]) or a finite number > 0 (m/s)"}
BAD = [(0.0, ValueError, "{name}=0.0 is out of range; allowed: {allowed}"),
       (-5.0, ValueError, "{name}=-5.0 is out of range"), (math.inf, ValueError, "{name}=inf is out of range"),
       (math.nan, ValueError, "{name}=nan is out of range"),
       ("40", TypeError, "{name}='40' has the wrong type str; expected a real number or None"),
       (True, TypeError, "{name}=True has the wrong type bool")]


@pytest.mark.parametrize("name", sorted(ALLOWED))
@pytest.mark.parametrize("value, error, text", BAD)
def test_bad_values_are_refused_naming_the_value_and_the_range(name, value, error, text):
    with pytest.raises(error) as raised:
        gym.make(ENV_ID, **{name: value})
    assert text.format(name=name, allowed=ALLOWED[name]) in str(raised.value)


@pytest.mark.parametrize("name", ["observation_range", "observation_speed_range"])
def test_numpy_and_integer_values_become_floats(name):
    assert getattr(EnvConfig(**{name: np.float32(35.0)}), name) == 35.0
    assert type(getattr(EnvConfig(**{name: 35}), name)) is float


# --- the batched env and the JAX core ---------------------------------------------------------------------
def test_the_jax_core_computes_both_scales_over_whole_episodes(tmp_path):
    """The core's float64 replay (``tests/functional_replay.py``, as ``tests/test_functional_core.py`` runs it)
    of DWA's episodes on sensor_range 30 with observation_range 40 and observation_speed_range 24 (the default
    would be 18) matches the reference env: one bank, one compiled core for both options."""
    from functional_replay import replay_in_subprocess

    from uav_threat_env.functional import build_bank, save_bank

    config = EnvConfig(**{**SUITES["multi"].overrides, "sensor_range": 30.0, "observation_range": 40.0,
                          "observation_speed_range": 24.0, "dynamic_lead_range": (12.0, 16.5)})
    seeds = (0, 1)
    references, actions = [], np.zeros((len(seeds), 200, 2), np.float32)
    for i, seed in enumerate(seeds):
        taken = []
        references.append(_fly(gym.make(ENV_ID, config=config), seed, taken, steps=len(actions[i])))
        actions[i, : len(taken)] = taken
    bank = build_bank([(config, seed) for seed in seeds])
    save_bank(bank, tmp_path / "bank.npz")
    np.save(tmp_path / "actions.npy", actions)
    out = replay_in_subprocess(tmp_path)
    for i, record in enumerate(references):
        np.testing.assert_allclose(out["obs0"][i], record[0][0], rtol=0, atol=1e-6)
        steps = record[1:]
        np.testing.assert_allclose(out["obs"][i, : len(steps)], np.array([s[0] for s in steps]), rtol=0, atol=1e-6)
        np.testing.assert_array_equal(out["info/visible_threats"][i, : len(steps)],
                                      [s[4]["visible_threats"] for s in steps])
    assert (config.observation_scale, config.observation_speed_scale) == (40.0, 24.0) and len(references[0]) > 20
    assert list(bank.speed_scale) == [24.0, 24.0]


def test_a_bank_refuses_rows_of_different_observation_ranges():
    from uav_threat_env.functional import build_bank

    with pytest.raises(ValueError, match=r"EnvConfig.observation_range differs: None and 30.0"):
        build_bank([(EnvConfig(), 0), (EnvConfig(observation_range=30.0), 1)])
    with pytest.raises(ValueError, match=r"EnvConfig.observation_speed_range differs: None and 18.0"):
        build_bank([(EnvConfig(), 0), (EnvConfig(observation_speed_range=18.0), 1)])


# --- models on late-v1 -------------------------------------------------------------------------------------
CANDIDATE = f"sb3:{MODELS / 'ppo_candidate_multi.zip'}"
LIDAR_MODEL = f"sb3:{MODELS / 'ppo_dagger_finetune.zip'}"


def test_env_kwargs_for_gives_a_model_its_training_scale_and_nothing_else():
    late = SUITES["late"].env_kwargs(0)
    for spec in (CANDIDATE, LIDAR_MODEL):
        assert env_kwargs_for(spec, late) == {**late, "observation_range": 40.0}
        assert env_kwargs_for(spec, SUITES["multi"].env_kwargs(0)) == SUITES["multi"].env_kwargs(0)
        assert env_kwargs_for(spec, {**late, "observation_range": 30.0}) == {**late, "observation_range": 30.0}
        assert model_env_kwargs(spec, {"config": EnvConfig(sensor_range=30.0)})["observation_range"] == 40.0
    for spec in ("paper-multi", "dwa", "route-follow"):  # planners read the env as it is
        assert env_kwargs_for(spec, late) == late
    with pytest.raises(ValueError, match="does not exist"):
        env_kwargs_for("sb3:no/such/model.zip", late)


@pytest.mark.parametrize("spec", [CANDIDATE, LIDAR_MODEL])
def test_models_fly_late_v1_on_their_own_observation_scale(spec):
    """Through the benchmark (validation seeds), then step by step: what the model sees on late-v1 is, apart from
    what only the 40 m sensor would sense, what it sees on late-v1's twin with the model's 40 m sensor range and
    its own optional slots built into the env."""
    late = SUITES["late"]
    seeds = late.seeds(2, split="validation")
    rows = benchmark.run_task(benchmark.Task(spec, "late", (0, 1), tuple(seeds)))
    assert [row["seed"] for row in rows] == list(seeds) and all(row["steps"] > 0 for row in rows)
    assert all(row["split"] == "validation" for row in rows)

    env = gym.make(ENV_ID, **env_kwargs_for(spec, late.env_kwargs(0)))
    assert (env.unwrapped.config.sensor_range, env.unwrapped.config.observation_scale) == (30.0, 40.0)
    policy = make_policy(spec, env, seeds[0])
    trained = policy.adapter.model_config
    twin = gym.make(ENV_ID, **{**late.env_kwargs(0), "sensor_range": 40.0, "lidar_rays": trained.lidar_rays,
                               "approach_threats": trained.approach_threats})
    known = ObservationLayout.from_config(twin.unwrapped.config).threat_slice.start
    equal = steps = 0
    obs, info = env.reset(seed=seeds[0])
    mirror, mirror_info = twin.reset(seed=seeds[0])
    while True:
        seen = policy.adapter(np.asarray(obs, dtype=np.float32))
        assert seen.shape == mirror.shape  # (a candidate model's cost features come after these)
        assert seen[:known].tobytes() == mirror[:known].tobytes()
        if info["visible_threats"] == mirror_info["visible_threats"]:
            np.testing.assert_allclose(seen, mirror, rtol=0, atol=1e-6)  # float64 scan vs the env's float32 copy
            equal += 1
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        mirror, _, _, _, mirror_info = twin.step(action)
        steps += 1
        if terminated or truncated:
            break
    assert steps > 20 and equal > steps // 2


def test_a_model_on_another_layout_or_scale_is_refused_naming_the_field():
    model = MODELS / "ppo_continuous.zip"
    with pytest.raises(ValueError) as raised:
        SB3Policy(model, gym.make(ENV_ID, **SUITES["late"].env_kwargs(0)))
    assert "observation_scale=40.0 (env: 30.0)" in str(raised.value)
    assert "build the env with observation_range=40.0" in str(raised.value)
    with pytest.raises(ValueError, match=r"observation_scale=40.0 \(env: 30.0\)"):
        SB3Policy(model, gym.make(ENV_ID, observation_range=30.0))
    # the same observation shape on another look-ahead spacing or speed scale: refused, no slots involved
    with pytest.raises(ValueError, match=r"route_lookahead_spacing=5.0 \(env: 4.0\); use an env with the model's"):
        SB3Policy(model, gym.make(ENV_ID, route_lookahead_spacing=4.0))
    with pytest.raises(ValueError, match=r"max_speed=12.0 \(env: 10.0\)"):
        SB3Policy(MODELS / "ppo_dagger_finetune.zip", gym.make(ENV_ID, max_speed=10.0))
    SB3Policy(model, gym.make(ENV_ID, observation_range=40.0, sensor_range=30.0, dynamic_lead_range=(12.0, 16.5)))


def test_the_recorder_flies_a_model_on_late_v1(tmp_path):
    from baselines.bench import record

    out = tmp_path / "late.gif"
    assert record.main(["--policy", LIDAR_MODEL, "--suite", "late", "--steps", "3", "--size", "64", "--out",
                        str(out), "--no-progress"]) == 0
    assert out.stat().st_size > 0


# --- observation_speed_range -------------------------------------------------------------------------------
FAST = SUITES["fast"]


def _velocity_slots(layout: ObservationLayout) -> np.ndarray:
    """Indices of the threat rows' relative vx, vy slots."""
    return np.arange(layout.threat_slice.start, layout.threat_slice.stop).reshape(-1, 8)[:, 2:4].ravel()


def test_the_suites_leave_it_off_and_three_of_them_have_another_speed_scale_than_the_models():
    scales = {}
    for name, suite in SUITES.items():
        config = EnvConfig.from_kwargs(**{k: v for k, v in suite.env_kwargs(0).items() if k != "scenario"})
        assert config.observation_speed_range is None
        scales[name] = config.observation_speed_scale
    assert {name: scale for name, scale in scales.items() if scale != 18.0} == {"paper": 17.0, "crossing": 20.0,
                                                                               "fast": 28.0}


def test_on_it_scales_the_velocities_as_a_twin_whose_threat_speeds_give_that_scale():
    """A paper preset fixes its threats' speeds, so dynamic_speed_range changes only the velocity scale there:
    observation_speed_range=28 observes bit for bit as dynamic_speed_range=(12, 16) does, and differs from the
    default 18 m/s scale only in the velocity slots."""
    lead = dict(dynamic_lead_range=(8.0, 13.0))  # fits both speed ranges' spawn bound
    layout = ObservationLayout.from_config(EnvConfig(scenario="paper-1-left", **lead))
    velocity = np.zeros(layout.size, bool)
    velocity[_velocity_slots(layout)] = True
    moved = 0
    for seed in (0, 1):
        actions = []  # DWA's, so that the UAV meets the threats
        default = _fly(gym.make(ENV_ID, scenario="paper-1-left", **lead), seed, actions)
        scaled = _fly(gym.make(ENV_ID, scenario="paper-1-left", **lead, observation_speed_range=28.0), seed, actions)
        twin = _fly(gym.make(ENV_ID, scenario="paper-1-left", **lead, dynamic_speed_range=(12.0, 16.0)), seed, actions)
        assert len(scaled) == len(twin) == len(default) > 20
        for (o, r, *_), (o_twin, r_twin, *_), (o18, r18, *_) in zip(scaled, twin, default):
            assert o.tobytes() == o_twin.tobytes() and r == r_twin == r18
            assert o[~velocity].tobytes() == o18[~velocity].tobytes()  # positions, clearances, route: unchanged
            inside = np.abs(o18[velocity]) < 1.0
            np.testing.assert_allclose(o[velocity][inside], o18[velocity][inside] * 18 / 28, rtol=0, atol=1e-6)
            moved += int(np.count_nonzero(o[velocity] != o18[velocity]))
    assert moved > 50


def test_on_fast_v1_the_models_scale_saturates_where_the_suites_did_not():
    """fast-v1 on an 18 m/s scale: only the velocity slots change, by 28 / 18, saturating at 1."""
    layout = ObservationLayout.from_config(EnvConfig(**FAST.overrides))
    velocity = np.zeros(layout.size, bool)
    velocity[_velocity_slots(layout)] = True
    saturated = compared = 0
    for seed in (0, 1):
        scaled = _fly(gym.make(ENV_ID, **FAST.overrides, observation_speed_range=18.0), seed)
        suite = _fly(gym.make(ENV_ID, **FAST.overrides), seed)
        assert len(scaled) == len(suite) > 5
        for (o, r, *_, i), (o28, r28, *_, i28) in zip(scaled, suite):
            assert o[~velocity].tobytes() == o28[~velocity].tobytes() and r == r28
            _same_info(i, i28)
            np.testing.assert_allclose(o[velocity], np.clip(o28[velocity] * 28 / 18, -1, 1), rtol=0, atol=1e-6)
            saturated += int(np.count_nonzero((np.abs(o[velocity]) == 1.0) & (np.abs(o28[velocity]) < 1.0)))
            compared += int(np.count_nonzero(o28[velocity]))
    assert saturated > 0 and compared > 50


def test_env_kwargs_for_gives_a_model_its_training_speed_scale():
    fast, multi, paper = FAST.env_kwargs(0), SUITES["multi"].env_kwargs(0), SUITES["paper"].env_kwargs(0)
    assert env_kwargs_for(CANDIDATE, fast) == {**fast, "observation_speed_range": 18.0}
    assert env_kwargs_for(CANDIDATE, multi) == multi
    assert env_kwargs_for(LIDAR_MODEL, paper) == {**paper, "observation_speed_range": 18.0}
    assert env_kwargs_for(CANDIDATE, {**fast, "observation_speed_range": 28.0})["observation_speed_range"] == 28.0
    both = {**fast, "sensor_range": 30.0, "dynamic_lead_range": (8.0, 9.5)}  # other sensor range and speeds
    assert env_kwargs_for(CANDIDATE, both) == {**both, "observation_range": 40.0, "observation_speed_range": 18.0}
    assert env_kwargs_for("dwa", fast) == fast


def test_a_model_on_another_speed_scale_is_refused_naming_the_field():
    model = MODELS / "ppo_candidate_multi.zip"
    with pytest.raises(ValueError) as raised:
        SB3Policy(model, gym.make(ENV_ID, **FAST.env_kwargs(0)))
    assert "observation_speed_scale=18.0 (env: 28.0)" in str(raised.value)
    assert "build the env with observation_speed_range=18.0" in str(raised.value)
    with pytest.raises(ValueError, match=r"build the env with observation_range=40.0, observation_speed_range=18.0"):
        SB3Policy(MODELS / "ppo_continuous.zip", gym.make(ENV_ID, **{**FAST.env_kwargs(0), "sensor_range": 30.0,
                                                                    "dynamic_lead_range": (8.0, 9.5)}))
    SB3Policy(model, gym.make(ENV_ID, **FAST.env_kwargs(0), observation_speed_range=18.0))


def test_the_benchmark_flies_a_model_on_fast_v1_on_its_own_speed_scale(monkeypatch):
    """``run_task`` on one fast-v1 validation episode: what the policy is given is, step by step, what a hand-built
    fast-v1 env with observation_speed_range=18 shows, and not what the suite's own 28 m/s scale shows."""
    seen, actions, envs = [], [], []
    real = benchmark.make_policy

    def recording(spec, env, *args, **kwargs):
        policy = real(spec, env, *args, **kwargs)
        predict = policy.predict

        def watched(obs, **options):
            seen.append(np.array(obs))
            action, state = predict(obs, **options)
            actions.append(np.array(action))
            return action, state

        policy.predict = watched
        envs.append(env)
        return policy

    monkeypatch.setattr(benchmark, "make_policy", recording)
    seed = FAST.seeds(1, split="validation")[0]
    rows = benchmark.run_task(benchmark.Task(CANDIDATE, "fast", (0,), (seed,)))
    assert [row["seed"] for row in rows] == [seed] and rows[0]["steps"] == len(actions) > 5
    assert envs[0].unwrapped.config.observation_speed_scale == 18.0

    layout = ObservationLayout.from_config(envs[0].unwrapped.config)
    velocity = _velocity_slots(layout)
    hand = gym.make(ENV_ID, **FAST.env_kwargs(0), observation_speed_range=18.0)
    suite = gym.make(ENV_ID, **FAST.env_kwargs(0))
    obs, _ = hand.reset(seed=seed)
    obs28, _ = suite.reset(seed=seed)
    differ = 0
    for k, action in enumerate(actions):
        assert seen[k].tobytes() == obs.tobytes()
        differ += int(not np.array_equal(obs[velocity], obs28[velocity]))
        obs, *_ = hand.step(action)
        obs28, *_ = suite.step(action)
    assert differ > 5
