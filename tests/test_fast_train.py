"""train.fast: PPO jitted with the functional core. Its pieces equal SB3's (VecNormalize statistics, GAE,
Gaussian log-probabilities, the evaluation schedule), it learns CartPole-functional in a small budget, a short run
on the UAV core writes ``python -m train``'s run folder, the exported zip acts as the JAX policy on the
reference env and flies in the benchmark, and bad input is refused before anything is written."""

from __future__ import annotations

import csv
import io
import zipfile

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import torch
import yaml

from train import fast
from train import fast_ppo as fp
from train.config import resolve
from train.fast_env import from_funcenv

# ---------------------------------------------------------------- SB3 semantics, piece by piece

def test_running_statistics_equal_sb3():
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    rng = np.random.default_rng(0)
    ours, theirs = fp.RunningMeanStd.create((3,)), RunningMeanStd(shape=(3,))
    for _ in range(20):
        batch = rng.normal(2.0, 3.0, (8, 3)).astype(np.float32)
        ours, _ = ours.update(jnp.asarray(batch)), theirs.update(batch)
    np.testing.assert_allclose(ours.mean, theirs.mean, rtol=1e-5)
    np.testing.assert_allclose(ours.var, theirs.var, rtol=1e-5)
    assert float(ours.count) == pytest.approx(theirs.count)


def test_gae_equals_sb3_rollout_buffer():
    from stable_baselines3.common.buffers import RolloutBuffer

    rng = np.random.default_rng(1)
    n_steps, n_envs = 7, 3
    rewards, values = rng.normal(size=(n_steps, n_envs)), rng.normal(size=(n_steps, n_envs))
    dones = rng.random((n_steps, n_envs)) < 0.3
    last_values = rng.normal(size=n_envs)
    buffer = RolloutBuffer(n_steps, gym.spaces.Box(-1, 1, (1,)), gym.spaces.Box(-1, 1, (1,)), n_envs=n_envs,
                           gamma=0.97, gae_lambda=0.9)
    starts = np.vstack([np.ones((1, n_envs)), dones[:-1]])  # SB3 stores episode starts: the previous step's done
    for t in range(n_steps):
        buffer.add(np.zeros((n_envs, 1)), np.zeros((n_envs, 1)), rewards[t], starts[t],
                   torch.as_tensor(values[t]), torch.zeros(n_envs))
    buffer.compute_returns_and_advantage(torch.as_tensor(last_values), dones[-1])
    batch = fp.Rollout(None, None, jnp.asarray(rewards, jnp.float32), jnp.asarray(dones), jnp.asarray(values,
                       jnp.float32), None)
    advantages, returns = fp.gae(batch, jnp.asarray(last_values, jnp.float32),
                                 fp.PPOSettings(gamma=0.97, gae_lambda=0.9))
    np.testing.assert_allclose(advantages, buffer.advantages, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(returns, buffer.returns, rtol=1e-4, atol=1e-5)


def test_gaussian_log_prob_and_entropy_equal_sb3():
    from stable_baselines3.common.distributions import DiagGaussianDistribution

    rng = np.random.default_rng(2)
    mean, actions = rng.normal(size=(5, 2)).astype(np.float32), rng.normal(size=(5, 2)).astype(np.float32)
    log_std = np.array([-1.0, 0.3], np.float32)
    dist = DiagGaussianDistribution(2).proba_distribution(torch.as_tensor(mean), torch.as_tensor(log_std))
    logp, entropy = fp.log_prob_entropy({"log_std": jnp.asarray(log_std)}, jnp.asarray(mean), jnp.asarray(actions),
                                        discrete=False)
    np.testing.assert_allclose(logp, dist.log_prob(torch.as_tensor(actions)).numpy(), rtol=1e-5)
    np.testing.assert_allclose(entropy, dist.entropy().numpy(), rtol=1e-5)


def counting_env(terminate_at_limit: bool):
    """Episodes of 3 steps, observation t / 3, reward 1; truncated at the limit, or also terminated there."""
    from train.fast_env import BatchedEnv

    def reset(params, key, n):
        return jnp.zeros(n, jnp.int32), jnp.zeros((n, 1), jnp.float32)

    def step(params, key, t, action):
        t = t + 1
        final = (t / 3.0).astype(jnp.float32)[:, None]
        end = t >= 3
        terminated = end & terminate_at_limit
        return (jnp.where(end, 0, t), jnp.where(end[:, None], 0.0, final), jnp.ones(t.shape), terminated, end, final,
                jnp.zeros(t.shape, bool))

    return BatchedEnv(1, gym.spaces.Box(-1.0, 1.0, (1,), np.float32), 3, None, None, reset, step, None, None)


@pytest.mark.parametrize("terminate_at_limit", [False, True])
def test_only_timeouts_bootstrap_from_the_final_observation(terminate_at_limit):
    env = counting_env(terminate_at_limit)
    settings = fp.PPOSettings(n_envs=2, n_steps=4, gamma=0.9)
    # jitted as train.fast runs them (one compile each, not one per operation)
    state = jax.jit(lambda key: fp.init_state(key, settings, env))(jax.random.PRNGKey(0))
    _, batch, _, episodes = jax.jit(fp.make_rollout(settings, env))(state, None)
    _, final_value = jax.jit(fp.forward, static_argnums=2)(state.params, jnp.ones((1,)), settings)
    expected = np.ones((4, 2))
    if not terminate_at_limit:  # SB3 adds gamma * V(terminal observation) to a TimeLimit.truncated step only
        expected[2] += 0.9 * float(final_value)
    np.testing.assert_allclose(batch.reward, expected, rtol=1e-6)
    np.testing.assert_array_equal(batch.done[:, 0], [False, False, True, False])
    assert int(episodes["episodes"]) == 2 and float(episodes["return_sum"]) == 6.0


def test_evaluation_schedule_is_the_callbacks():
    # SuiteEvalCallback runs after each step of n_envs copies and evaluates when num_timesteps // freq grows
    assert fast._crossings(0, 0, 10, 3, 10) == [12, 21, 30]
    assert fast._crossings(30, 30, 10, 3, 10) == [42, 51, 60]
    assert fast._crossings(0, 0, 4, 16, 256) == []
    assert fast._crossings(0, 0, 4, 16, 0) == []


def test_minibatches_of_batch_size_with_a_short_last_one():
    settings = fp.PPOSettings(n_envs=3, n_steps=10, batch_size=8)
    assert settings.n_minibatches == 4  # 30 samples: 8, 8, 8 and 6, as SB3's RolloutBuffer.get yields them


# ---------------------------------------------------------------- learning (generic FuncEnv)

def cartpole_config(timesteps: int, **sets) -> dict:
    items = ["n_envs=8", "normalize={norm_obs: true, norm_reward: true}", "hyperparams.n_steps=64",
             "hyperparams.batch_size=128", "hyperparams.n_epochs=4", "hyperparams.learning_rate=lin_1e-3",
             "hyperparams.clip_range=0.2", "policy_kwargs={net_arch: [64, 64]}", "eval.freq=2048",
             "eval.episodes=8", "checkpoint.freq=0", *[f"{k}={v}" for k, v in sets.items()]]
    return resolve("ppo", "continuous", timesteps=timesteps, seed=0, sets=items)


def test_ppo_learns_cartpole_functional(tmp_path):
    from gymnasium.envs.phys2d.cartpole import CartPoleFunctional

    env = from_funcenv(CartPoleFunctional(), 500)
    result = fast.train_fast(cartpole_config(24_576), tmp_path, env, export=False)
    evaluations = result["evaluations"]
    first, last = np.mean(evaluations.results[0]), np.mean(evaluations.results[-1])
    assert evaluations.timesteps[0] == 2048 and evaluations.timesteps[-1] == 24_576
    assert last >= 400 and last > first + 200, (first, last)  # a random policy lasts ~20 steps
    with open(tmp_path / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 24_576 // 512
    value_losses = [float(r["value_loss"]) for r in rows]
    assert np.mean(value_losses[-5:]) < np.mean(value_losses[:5])


# ---------------------------------------------------------------- the UAV core, the export, the CLI

@pytest.fixture(scope="module")
def uav_run(fast_uav_run):
    return fast_uav_run[3]


def test_short_uav_run_writes_the_run_folder(uav_run):
    out, result = uav_run
    assert result["timesteps"] == 768
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["trainer"] == "train.fast" and config["n_envs"] == 16 and config["bank_size"] == 32
    assert {"jax", "stable_baselines3", "torch"} <= set(config["versions"])
    with np.load(out / "eval" / "evaluations.npz") as evaluations:
        assert evaluations["timesteps"].tolist() == [256, 512, 768]
        assert evaluations["results"].shape == evaluations["ep_lengths"].shape == (3, 3)
        assert evaluations["successes"].shape == (3, 3) and evaluations["successes"].dtype == bool
        assert (evaluations["ep_lengths"] >= 1).all() and (evaluations["ep_lengths"] <= 400).all()
    names = sorted(p.name for p in (out / "checkpoints").glob("*.zip"))
    assert names == ["model_512_steps.zip", "model_768_steps.zip"]
    assert {"model.zip", "model.vecnormalize.pkl", "model.vecnormalize.npz", "progress.csv",
            "summary.yaml"} <= {p.name for p in out.iterdir()}
    session = yaml.safe_load((out / "summary.yaml").read_text())["sessions"][-1]
    assert session["end_timesteps"] == 768 and session["eval_success_rate"] is not None


def test_export_loads_without_pickle_and_acts_as_the_jax_policy(uav_run):
    from baselines.agents.sb3_policy import SB3Policy, check_model
    from train.fast_export import load_stats, normalize
    from uav_threat_env import ENV_ID

    out, result = uav_run
    metadata = check_model(out / "model.zip")
    assert (metadata["algo"], metadata["action"], metadata["vecnormalize"]) == ("ppo", "continuous",
                                                                                  "model.vecnormalize.npz")
    with zipfile.ZipFile(out / "model.zip") as archive:
        weights = torch.load(io.BytesIO(archive.read("policy.pth")), weights_only=True)
    np.testing.assert_allclose(weights["action_net.weight"].numpy(), result["params"]["action_net.weight"].T)
    stats = load_stats(out / "model.vecnormalize.npz")
    np.testing.assert_allclose(stats["obs_mean"], result["obs_rms"].mean, rtol=1e-6)
    assert int(stats["format"]) == 1 and bool(stats["norm_obs"]) and float(stats["clip_obs"]) == 10.0

    env = gym.make(ENV_ID)
    policy = SB3Policy(f"sb3:{out / 'model.zip'}", env)
    np.testing.assert_allclose(policy.obs_stats.obs_rms.var, stats["obs_var"])
    act = jax.jit(fp.make_policy(result["settings"], env.action_space))
    rng = np.random.default_rng(0)
    observations = []
    obs, _ = env.reset(seed=5)
    for _ in range(40):
        observations.append(obs)
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        if terminated or truncated:
            obs, _ = env.reset(seed=6)
    for obs in observations:
        ours = np.asarray(act(result["params"], result["obs_rms"], jnp.asarray(obs)))
        theirs, _ = policy.predict(obs, deterministic=True)
        np.testing.assert_allclose(theirs, ours, atol=1e-5)
        # the .npz statistics normalise as the .pkl VecNormalize does
        np.testing.assert_allclose(normalize(stats, obs), policy.obs_stats.normalize_obs(obs), atol=1e-6)


def test_exported_model_flies_in_the_benchmark(uav_run, tmp_path):
    from baselines.bench import benchmark

    out, _ = uav_run
    results = benchmark.run(["--policies", f"sb3:{out / 'model.zip'}", "--suites", "static", "--episodes", "2",
                             "--workers", "1", "--out", str(tmp_path / "bench"), "--no-progress"])
    assert [(r["suite"].split("-")[0], r["episodes"], r["complete"]) for r in results] == [("static", 2, True)]
    assert (tmp_path / "bench" / "episodes.csv").is_file()


def test_exported_model_is_recorded(uav_run, tmp_path):
    from baselines.bench import record

    out, _ = uav_run
    gif = tmp_path / "episode.gif"
    assert record.main(["--policy", f"sb3:{out / 'model.zip'}", "--seed", "3", "--steps", "5", "--size", "64",
                        "--out", str(gif), "--no-progress"]) in (0, None)
    assert gif.stat().st_size > 0


@pytest.mark.parametrize("sets, message", [
    (["hyperparams.use_sde=true"], "use_sde"),
    (["policy_kwargs.squash_output=true"], "squash_output"),
    (["hyperparams.gamma=2"], "gamma"),
    (["init_from=models/x.zip"], "init_from"),
    (["env.lidar_rays=8"], "lidar_rays"),
    (["bogus=1"], "bogus"),
])
def test_bad_config_is_refused_before_anything_is_written(tmp_path, capsys, sets, message):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exit_info:
        fast.parse_args(["--out", str(out), *[item for s in sets for item in ("--set", s)]])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_bad_bank_size_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        fast.parse_args(["--out", str(tmp_path / "run"), "--bank-size", "0"])
    assert exit_info.value.code == 2 and "--bank-size" in capsys.readouterr().err


def test_the_closing_line_reads_the_last_session_of_the_summary(tmp_path):
    """``python -m train`` and ``python -m train.fast`` print it from ``summary.yaml``'s last session; the
    steps/s only where the session measured it (train.fast's)."""
    from train.trainer import closing_line

    first = {"start_timesteps": 0, "end_timesteps": 1000, "wall_time_s": 3.0, "eval_success_rate": 0.1,
             "eval_mean_reward": 1.0}
    last = {"start_timesteps": 1000, "end_timesteps": 4096, "wall_time_s": 12.34, "eval_success_rate": None,
            "eval_mean_reward": -7.25, "train_steps_per_s": 51234}
    (tmp_path / "summary.yaml").write_text(yaml.safe_dump({"sessions": [first, last]}))
    line = closing_line(tmp_path, "ppo / continuous (train.fast)", 4096)
    assert line == (f"ppo / continuous (train.fast): 4096 timesteps (3096 this session) in 12.3 s, 51234 steps/s "
                    f"after the first update; eval success n/a, mean reward -7.2; wrote {tmp_path}/model.zip")
    (tmp_path / "summary.yaml").write_text(yaml.safe_dump({"sessions": [first]}))
    assert closing_line(tmp_path, "ppo / continuous", 1000) == (
        f"ppo / continuous: 1000 timesteps (1000 this session) in 3.0 s; eval success 0.10, mean reward 1.0; "
        f"wrote {tmp_path}/model.zip")
