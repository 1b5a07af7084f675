"""The RL levers: the optional observation slots (range scan, closest approach), the optional reward terms,
``UAVSuddenThreatLidar-v0`` (and its deprecated id ``UAVSuddenThreat-v1``), residual control, and flying a
model trained with them on an env built without."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uav_threat_env
from baselines.agents.policies import RouteFollowPolicy
from baselines.agents.sb3_policy import SB3Policy
from baselines.bench.benchmark import run_episode
from baselines.bench.suites import get_suite
from tests.training import tiny
from uav_threat_env import DEPRECATED_ENV_ID, ENV_ID, ENV_ID_LIDAR, LIDAR_DEFAULTS, lidar
from uav_threat_env.env import REWARD_TERMS

RANGE = 40.0


def scan(position, heading, circles, n=4):
    return lidar.ray_ranges(position, heading, np.array(circles, dtype=float).reshape(-1, 3), 100.0, 0.5, RANGE,
                            lidar.ray_directions(n))


def test_ray_hits_a_circle_at_the_analytic_distance():
    # UAV (radius 0.5) at (20, 50) heading +x; circle of radius 2 at (30, 50): boundary met after 10 - 2.5
    ahead, left, back, right = scan((20.0, 50.0), 0.0, [(30.0, 50.0, 2.0)])
    assert ahead == pytest.approx(7.5)
    assert left == RANGE and right == RANGE  # the map edges 49.5 m away saturate at the range
    assert back == pytest.approx(19.5)  # the x = 0 edge, less the UAV radius
    # off-centre by 1 m: the ray meets the inflated circle at 10 - sqrt(2.5² - 1²)
    assert scan((20.0, 50.0), 0.0, [(30.0, 51.0, 2.0)])[0] == pytest.approx(10.0 - math.sqrt(2.5 ** 2 - 1.0))
    # the body frame turns with the heading: facing +y, the circle at (20, 60) is straight ahead
    assert scan((20.0, 50.0), math.pi / 2, [(20.0, 60.0, 2.0)])[0] == pytest.approx(7.5)
    # behind the UAV along the ray's line: no hit ahead; overlapping: 0 on every ray
    assert scan((20.0, 50.0), 0.0, [(10.0, 50.0, 2.0)])[0] == RANGE
    assert np.all(scan((20.0, 50.0), 0.0, [(21.0, 50.0, 2.0)]) == 0.0)


def test_closest_approach_of_a_head_on_threat():
    # threat 20 m ahead coming at 2 m/s, UAV at 8 m/s: closing at 10 m/s, passes 1 m to the side
    threats = np.array([[40.0, 51.0, -2.0, 0.0, 2.0]])
    (tcpa, dcpa), = lidar.threat_approach((20.0, 50.0), 0.0, 8.0, threats, 0.5, 1, 10.0, RANGE)
    assert tcpa == pytest.approx(2.0 / 10.0)
    assert dcpa == pytest.approx((1.0 - 2.5) / RANGE)
    assert np.all(lidar.threat_approach((20.0, 50.0), 0.0, 8.0, threats[:0], 0.5, 2, 10.0, RANGE) == 0.0)


@pytest.mark.parametrize("field, value", [("lidar_rays", -1), ("lidar_rays", 361), ("approach_threats", -1),
                                          ("shaping_gamma", 0.0), ("shaping_gamma", 1.5),
                                          ("shaping_clearance_distance", 0.0), ("shaping_clearance", math.inf)])
def test_bad_options_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        uav_threat_env.EnvConfig(**{field: value})


def _rollout(env, seed, steps=60):
    obs, info = env.reset(seed=seed)
    follower = RouteFollowPolicy(env)
    out = [(obs, 0.0, info)]
    for _ in range(steps):
        action, _ = follower.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, info))
        if terminated or truncated:
            break
    return out


def test_options_change_neither_the_scenario_nor_the_default_slots():
    kwargs = get_suite("mixed").overrides
    plain = gym.make(ENV_ID, **kwargs)
    extended = gym.make(ENV_ID, **kwargs, lidar_rays=8, approach_threats=2)
    assert plain.observation_space.shape == (62,) and extended.observation_space.shape == (62 + 8 + 4,)
    a, b = _rollout(plain, 11), _rollout(extended, 11)
    assert len(a) == len(b)
    assert np.array_equal(plain.unwrapped.world.obstacles, extended.unwrapped.world.obstacles)
    for (obs_a, reward_a, info_a), (obs_b, reward_b, info_b) in zip(a, b):
        assert np.array_equal(obs_a, obs_b[:62]) and reward_a == reward_b
        assert set(info_a["rewards"]) == set(REWARD_TERMS) == set(info_b["rewards"])
        assert extended.observation_space.contains(obs_b)


def test_threats_enter_the_scan_only_once_visible():
    env = gym.make(ENV_ID, num_obstacles=0, num_static_threats=1, num_dynamic_threats=0, lidar_rays=16)
    obs, info = env.reset(seed=3)
    follower = RouteFollowPolicy(env)
    for _ in range(300):
        view = env.unwrapped.planner_view()
        walls_only = lidar.ray_ranges(view.uav_position, view.uav_heading, np.empty((0, 3)), 100.0, 0.5, RANGE,
                                      lidar.ray_directions(16)) / RANGE
        if info["visible_threats"]:
            assert np.any(obs[62:] < walls_only - 1e-3)  # the threat shortens some ray
            break
        assert np.allclose(obs[62:], walls_only, atol=1e-6)  # float32 slots
        obs, _, terminated, truncated, info = env.step(follower.predict(obs)[0])
        assert not (terminated or truncated)
    else:
        raise AssertionError("the threat never appeared")


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_shaping_is_potential_based(gamma):
    # sum_t gamma^t F_t telescopes to gamma^T Phi(s_T) - Phi(s_0), with Phi = 0 after termination
    weights = dict(shaping_progress=0.05, shaping_deviation=0.3, shaping_gamma=gamma)
    env = gym.make(ENV_ID, **weights, max_episode_steps=80)
    obs, _ = env.reset(seed=5)
    u = env.unwrapped

    def potential():
        return weights["shaping_progress"] * u.route_s - weights["shaping_deviation"] * abs(u.cross_track)

    start, total, t = potential(), 0.0, 0
    rng = np.random.default_rng(0)
    while True:
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        assert reward == pytest.approx(sum(info["rewards"].values()))
        total += gamma ** t * info["rewards"]["shaping"]
        t += 1
        if terminated or truncated:
            break
    end = 0.0 if terminated else potential()
    assert total == pytest.approx(gamma ** t * end - start, abs=1e-9)


def test_clearance_term_is_zero_far_from_everything_and_negative_near():
    env = gym.make(ENV_ID, shaping_clearance=-1.0, shaping_clearance_distance=4.0)
    for _, _, info in _rollout(env, 2, steps=200)[1:]:
        closeness = max(0.0, 1.0 - info["min_clearance"] / 4.0)
        assert info["rewards"]["clearance"] == pytest.approx(-closeness)


def test_the_lidar_variant_is_registered_checked_and_flies_v0_scenarios():
    env = gym.make(ENV_ID_LIDAR)
    check_env(env.unwrapped, skip_render_check=True)
    for name, value in LIDAR_DEFAULTS.items():
        assert getattr(env.unwrapped.config, name) == value
    v0 = gym.make(ENV_ID, **LIDAR_DEFAULTS)
    a, b = env.reset(seed=9)[0], v0.reset(seed=9)[0]
    assert np.array_equal(a, b) and np.array_equal(env.unwrapped.world.obstacles, v0.unwrapped.world.obstacles)
    assert gym.make(ENV_ID_LIDAR, lidar_rays=0, approach_threats=0).observation_space.shape == (62,)


def test_the_old_v1_id_makes_the_lidar_variant_and_warns_that_it_is_deprecated():
    with pytest.warns(FutureWarning, match=f"{DEPRECATED_ENV_ID} is deprecated: it was renamed {ENV_ID_LIDAR}"):
        old = gym.make(DEPRECATED_ENV_ID, num_dynamic_threats=1)
    new = gym.make(ENV_ID_LIDAR, num_dynamic_threats=1)
    assert old.spec.id == DEPRECATED_ENV_ID and old.unwrapped.config == new.unwrapped.config
    assert np.array_equal(old.reset(seed=3)[0], new.reset(seed=3)[0])
    with pytest.warns(FutureWarning, match="V1_DEFAULTS is deprecated: use LIDAR_DEFAULTS"):
        assert uav_threat_env.V1_DEFAULTS == LIDAR_DEFAULTS
    with pytest.warns(FutureWarning, match="ENV_ID_V1 is deprecated: use ENV_ID_LIDAR"):
        assert uav_threat_env.ENV_ID_V1 == ENV_ID_LIDAR
    with pytest.raises(AttributeError, match="no attribute 'ENV_ID_V2'"):
        uav_threat_env.ENV_ID_V2  # noqa: B018


@pytest.fixture(scope="module")
def lidar_model(tmp_path_factory):
    from train.trainer import train

    out = tmp_path_factory.mktemp("lidar_model")
    config = tiny("ppo", "continuous", 64, extra=["env.lidar_rays=8", "env.approach_threats=2"])
    train(config, out)
    return out / "model.zip"


def test_a_model_with_extra_slots_sees_its_training_observation_on_a_plain_env(lidar_model):
    suite = get_suite("mixed")
    plain = gym.make(ENV_ID, **suite.env_kwargs(0))
    own = gym.make(ENV_ID, **suite.env_kwargs(0), lidar_rays=8, approach_threats=2)
    policy = SB3Policy(lidar_model, plain)
    obs_plain, _ = plain.reset(seed=21)
    obs_own, _ = own.reset(seed=21)
    for _ in range(40):
        assert np.array_equal(policy.adapter(obs_plain), obs_own)
        action, _ = policy.predict(obs_plain)
        obs_plain, _, done, _, _ = plain.step(action)
        obs_own, _, done_own, _, _ = own.step(action)
        assert done == done_own
        if done:
            break
    row = run_episode(f"sb3:{lidar_model}", "multi", 0, get_suite("multi").seeds(1)[0])
    assert row["steps"] > 0
    with pytest.raises(ValueError, match="observation slots"):
        SB3Policy(lidar_model, gym.make(ENV_ID, lidar_rays=4))


def test_residual_model_adds_its_correction_to_the_route_follower(tmp_path):
    from baselines.agents.wrappers import ResidualActionWrapper
    from train.trainer import train

    with pytest.raises(ValueError, match="scale"):
        ResidualActionWrapper(gym.make(ENV_ID), scale=0.0)
    train(tiny("ppo", "residual", 64, extra=["wrapper.scale=0.5"]), tmp_path)
    env = gym.make(ENV_ID)
    policy = SB3Policy(tmp_path / "model.zip", env)
    follower = RouteFollowPolicy(env)
    obs, _ = env.reset(seed=4)
    for _ in range(5):
        raw = policy._model_action(obs, True)
        base, _ = follower.predict(obs)
        action, _ = policy.predict(obs)
        assert np.allclose(action, np.clip(base + 0.5 * raw, -1, 1), atol=1e-6)
        obs, *_ = env.step(action)


def _seed_rows():
    # configuration A: three seeds, two suites; rates chosen so the IQM differs from the mean
    rates = {0: (0.9, 0.5), 1: (0.8, 0.6), 2: (1.0, 0.1)}
    return [{"configuration": "A", "training_seed": str(seed), "model": f"m{seed}.zip", "suite": suite,
             "episodes": "10", "successes": str(round(rate * 10)), "success_rate": str(rate),
             "collision_rate": str(1 - rate), "mean_min_clearance": "1.0", "mean_curvature_sq": "0.1"}
            for seed, pair in rates.items() for suite, rate in zip(("s-v1", "t-v1"), pair)]


def test_seed_stats_iqm_and_intervals():
    from train import seed_stats

    rows = _seed_rows()
    matrix = np.array([[0.9, 0.5], [0.8, 0.6], [1.0, 0.1]])
    result = seed_stats.aggregate(matrix)
    # IQM of 6 values as scipy's trim_mean cuts: int(0.25 × 6) = 1 value off each end
    assert result["iqm"][0] == pytest.approx(np.mean(np.sort(matrix.ravel())[1:5]))
    assert result["mean"][0] == pytest.approx(matrix.mean())
    # resampling whole seeds: the interval spans the means of the most extreme resamples, which an
    # independent enumeration of all 27 resamples gives exactly
    rows_means = [matrix[list(idx)].mean() for idx in np.ndindex(3, 3, 3)]
    low, high = result["mean"][1:]
    assert min(rows_means) <= low < result["mean"][0] < high <= max(rows_means)
    assert np.mean(np.array(rows_means) < low) == pytest.approx(0.025, abs=0.03)
    # suite s, 27 of 30 over three seeds of the same 10 episodes: the two-level interval is never narrower than
    # the exact one of 9 of 10 (the pooled iid one, 0.9 -+ 1.96 sqrt(0.09 / 30), was)
    from baselines.bench.stats import success_interval

    mean, lo, hi = seed_stats.suite_interval([9, 8, 10], [10, 10, 10])
    exact = success_interval(9, 10)
    assert mean == pytest.approx(0.9) and lo <= exact[0] < 0.9 - 1.96 * math.sqrt(0.09 / 30) and hi >= exact[1]
    text = seed_stats.table(rows)
    assert "| A | s-v1 | 3 | 30 | 0.900 [" in text and "0.90 / 0.80 / 1.00" in text


def test_seed_rows_from_benchmark_episodes():
    from train import seed_stats

    episodes = [{"policy": "sb3:m.zip", "suite": "s-v1", "outcome": outcome, "min_clearance": "2.0",
                 "curvature_sq": "0.5"} for outcome in ("success", "success", "collision", "timeout")]
    (row,) = seed_stats.seed_rows(episodes, {"sb3:m.zip": ("A", 1)})
    assert (row["successes"], row["episodes"], row["success_rate"], row["collision_rate"]) == (2, 4, 0.5, 0.25)
    with pytest.raises(ValueError, match="no benchmark episodes"):
        seed_stats.seed_rows(episodes, {"sb3:other.zip": ("B", 0)})
    with pytest.raises(ValueError, match="SPEC=CONFIG:SEED"):
        seed_stats.parse_model("sb3:m.zip")


def test_model_env_config_reads_the_env_id_and_overrides():
    from baselines.agents.sb3_policy import model_env_config

    config = model_env_config({"env_id": ENV_ID_LIDAR, "env": {"num_dynamic_threats": 2}})
    assert config.lidar_rays == LIDAR_DEFAULTS["lidar_rays"] and config.num_dynamic_threats == 2
    assert model_env_config({"env_id": DEPRECATED_ENV_ID, "env": {}}).lidar_rays == LIDAR_DEFAULTS["lidar_rays"]
    assert model_env_config({"env": {}}).lidar_rays == 0  # zips from before env_id: v0
    assert model_env_config(None) is None
    with pytest.raises(ValueError, match="not registered"):
        model_env_config({"env_id": "UAVSuddenThreat-v9", "env": {}})


def test_observe_choice_appends_the_selectors_one_hot_and_the_policy_rebuilds_it(tmp_path):
    from baselines.agents.wrappers import CandidateActionWrapper
    from baselines.planners.paper.pilot import cost_selector
    from train.trainer import train

    env = CandidateActionWrapper(gym.make(ENV_ID, **get_suite("static").overrides), observe_costs=True,
                                 observe_choice=True)
    obs, _ = env.reset(seed=8)
    assert env.observation_space.shape == (62 + 4 * 17 + 17,) and env.observation_space.contains(obs)
    one_hot = obs[-17:]
    assert one_hot.sum() == 1.0 and int(one_hot.argmax()) == cost_selector(env.decision)
    assert env.settings["observe_choice"] is True
    assert "observe_choice" not in CandidateActionWrapper(gym.make(ENV_ID)).settings
    train(tiny("ppo", "candidate", 8, extra=["wrapper.observe_choice=true", "hyperparams.n_steps=8",
                                             "hyperparams.batch_size=8"]), tmp_path)
    row = run_episode(f"sb3:{tmp_path / 'model.zip'}", "static", 0, get_suite("static").seeds(1)[0])
    assert row["steps"] > 0
    from train.evaluate import evaluate, selector_agreement

    decisions = []
    evaluate(str(tmp_path / "model.zip"), ["static"], 2, decisions)
    assert decisions and selector_agreement(decisions) == np.mean([d["chosen"] == d["selector"] for d in decisions])
    assert selector_agreement([{"chosen": 3, "selector": 3}, {"chosen": 1, "selector": 4}]) == 0.5
    assert selector_agreement([]) is None


def test_seed_spread_learning_curve(tmp_path):
    from train.learning_curve import main as plot
    from train.learning_curve import seed_curves

    paths = []
    for seed, (steps, rates) in enumerate([((10, 20, 30), (0.0, 0.5, 1.0)), ((10, 20), (0.5, 0.5))]):
        path = tmp_path / f"s{seed}.npz"
        successes = np.array([[1.0] * int(4 * r) + [0.0] * (4 - int(4 * r)) for r in rates])
        np.savez(path, timesteps=np.array(steps), results=np.zeros((len(steps), 4)),
                 ep_lengths=np.ones((len(steps), 4)), successes=successes)
        paths.append(str(path))
    curves = seed_curves(paths)
    assert curves["timesteps"].tolist() == [10, 20]  # the evaluations both seeds have
    assert curves["success"].tolist() == [[0.0, 0.5], [0.5, 0.5]]
    plot(["--group", "A=" + ",".join(paths), "--out", str(tmp_path / "c.png")])
    assert (tmp_path / "c.png").stat().st_size > 1000


def test_making_v0_does_not_say_it_is_out_of_date():
    """gymnasium warns on make of a version when a newer one exists; -v0 is the benchmark's env, not outdated."""
    import subprocess
    import sys

    code = ("import gymnasium as gym, uav_threat_env; gym.make('UAVSuddenThreat-v0'); "
            "import warnings; warnings.warn('the check can see warnings', DeprecationWarning)")
    result = subprocess.run([sys.executable, "-W", "default", "-c", code], capture_output=True, text=True,
                            timeout=120, check=True)
    assert "the check can see warnings" in result.stderr
    assert "out of date" not in result.stderr


def test_a_suite_mix_trains_each_copy_on_every_suite_and_evaluates_on_the_first(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from train.config import env_kwargs, resolve, training_env_kwargs
    from train.envs import SuiteMix, make_venv

    config = resolve("ppo", "continuous", sets=["env_suite=[static, multi]", "env.lidar_rays=8"])
    mix = training_env_kwargs(config)
    assert [m["num_static_threats"] for m in mix] == [1, 2] and all(m["lidar_rays"] == 8 for m in mix)
    assert env_kwargs(config) == mix[0]  # the evaluation env and the model's metadata
    assert training_env_kwargs(resolve("ppo", "continuous")) == env_kwargs(resolve("ppo", "continuous"))
    venv = make_venv("continuous", mix, {}, 2, seed=3)
    assert isinstance(venv, DummyVecEnv)
    seen = set()
    for _ in range(12):  # each episode's threat count says which suite it is
        venv.reset()
        seen |= {len(env.unwrapped.schedule.radius) for env in venv.envs}
    assert seen == {1, 4}
    mixer = venv.envs[0].env.env  # Monitor(TrainSeeds(SuiteMix))
    assert isinstance(mixer, SuiteMix) and mixer.unwrapped is mixer.env.unwrapped
    first = mixer.reset(seed=11)[0]
    assert np.array_equal(first, mixer.reset(seed=11)[0])  # a seed names one (suite, episode)
    with pytest.raises(ValueError, match="must share their spaces"):
        SuiteMix([gym.make(ENV_ID), gym.make(ENV_ID, lidar_rays=4)])


def test_disturbances_randomise_each_training_suite_over_the_disturbed_suites_options():
    from baselines.bench.suites import DISTURBANCES, SUITES
    from train.config import env_kwargs, resolve, training_env_kwargs
    from train.envs import make_venv

    config = resolve("ppo", "continuous", sets=["env_suite=[static, multi]", "disturbances=[none, wind, latency]",
                                                "env.lidar_rays=8"])
    mix = training_env_kwargs(config)
    assert len(mix) == 6 and env_kwargs(config) == {**SUITES["static"].overrides, "lidar_rays": 8}  # clean first
    assert mix[1] == {**SUITES["static"].overrides, **DISTURBANCES["wind"], "lidar_rays": 8}
    assert mix[5] == {**SUITES["multi"].overrides, **DISTURBANCES["latency"], "lidar_rays": 8}
    for name in ("wind", "noise"):  # the disturbed suites' levels, their threats left out
        suite = SUITES["windy" if name == "wind" else "noisy"].overrides
        assert DISTURBANCES[name] and all(suite[key] == value for key, value in DISTURBANCES[name].items())
    late = SUITES["late"].overrides
    assert DISTURBANCES["latency"] == {key: late[key] for key in ("detection_latency", "sensor_fov")}
    venv = make_venv("continuous", training_env_kwargs(resolve("ppo", "continuous", sets=[
        "disturbances=[none, wind, noise]"])), {}, 2, seed=3)
    seen = set()
    for _ in range(12):  # each episode flies one of the three: clean, windy or noisy
        venv.reset()
        seen |= {(env.unwrapped.wind is not None, env.unwrapped.config.threat_position_noise > 0)
                 for env in venv.envs}
    assert seen == {(False, False), (True, False), (False, True)}


def test_a_candidate_model_over_paper_multi_flies_paper_multis_loop_in_the_benchmark(tmp_path):
    from baselines.planners.paper_multi import MultiThreatPilot
    from train.trainer import train

    train(tiny("ppo", "candidate", 8, extra=["wrapper.pilot=paper-multi", "wrapper.observe_choice=true",
                                             "env_suite=multi", "hyperparams.n_steps=8",
                                             "hyperparams.batch_size=8"]), tmp_path)
    suite = get_suite("multi")
    env = gym.make(ENV_ID, **suite.env_kwargs(0))
    policy = SB3Policy(tmp_path / "model.zip", env)
    assert isinstance(policy.pilot, MultiThreatPilot) and policy.metadata["wrapper"]["pilot"] == "paper-multi"
    row = run_episode(f"sb3:{tmp_path / 'model.zip'}", "multi", 0, suite.seeds(1)[0], policy=policy, env=env)
    assert row["steps"] > 0 and len(policy.decisions) > 1  # paper-multi re-plans: more than one decision
