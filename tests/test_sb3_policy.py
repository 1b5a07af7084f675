"""SB3Policy and check_model: trained models on the raw env, exactly as in training; clear errors."""

import json
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.agents.sb3_policy import METADATA_KEY, SB3Policy, check_model, load_vecnormalize
from baselines.agents.wrappers import CandidateActionWrapper, settings_parameters
from baselines.bench import benchmark
from baselines.bench.suites import SUITES
from train.config import resolve
from train.trainer import train
from uav_threat_env import ENV_ID

MODELS = sorted((Path(__file__).resolve().parent.parent / "models").glob("*.zip"))
TINY = ["policy_kwargs.net_arch=[16]", "eval.freq=0", "eval.episodes=1", "checkpoint.freq=0",
        "hyperparams.n_steps=32", "hyperparams.batch_size=32", "hyperparams.n_epochs=1"]


@pytest.fixture(scope="module")
def candidate_model(tmp_path_factory):
    """A tiny PPO on the candidate wrapper, with VecNormalize and the cost features."""
    out = tmp_path_factory.mktemp("candidate")
    train(resolve("ppo", "candidate", timesteps=64, n_envs=2, sets=TINY), out)
    return out / "model.zip"


@pytest.fixture(scope="module")
def continuous_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("continuous")
    train(resolve("ppo", "continuous", timesteps=128, n_envs=2, sets=TINY), out)
    return out / "model.zip"


def _wrapper_episode(path: Path, seed: int):
    """Decisions and outcome of the model inside its training wrapper."""
    metadata = check_model(path)
    policy = SB3Policy(path, gym.make(ENV_ID, **metadata["env"]))  # for its model and statistics only
    settings = metadata["wrapper"]
    env = CandidateActionWrapper(gym.make(ENV_ID, **metadata["env"]), n_candidates=settings["n_candidates"],
                                 margin=settings["margin"], observe_costs=settings["observe_costs"],
                                 **settings_parameters(settings).to_dict())
    obs, info = env.reset(seed=seed)
    chosen = []
    while True:
        if env.decision is not None:
            action, _ = policy.model.predict(policy.obs_stats.normalize_obs(obs), deterministic=True)
            chosen.append(int(action))
        else:
            action = 0  # the episode ended before any decision; the wrapper reports it
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    view = env.unwrapped.planner_view()
    return chosen, info["is_success"], info["collision"], env.unwrapped.steps, tuple(view.uav_position)


def _raw_episode(path: Path, seed: int):
    """Decisions and outcome of SB3Policy flying the raw env."""
    metadata = check_model(path)
    env = gym.make(ENV_ID, **metadata["env"])
    policy = SB3Policy(path, env)
    obs, info = env.reset(seed=seed)
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    view = env.unwrapped.planner_view()
    chosen = [d["chosen"] for d in policy.decisions]
    return chosen, info["is_success"], info["collision"], env.unwrapped.steps, tuple(view.uav_position)


def test_sb3_policy_reproduces_the_wrapper_decisions(candidate_model):
    decided = 0
    for seed in (11, 12, 13):
        through_wrapper = _wrapper_episode(candidate_model, seed)
        on_raw_env = _raw_episode(candidate_model, seed)
        assert through_wrapper == on_raw_env
        decided += len(on_raw_env[0])
    assert decided > 0


def test_save_load_gives_identical_deterministic_actions(continuous_model):
    metadata = check_model(continuous_model)
    assert metadata["algo"] == "ppo" and metadata["action"] == "continuous"
    assert metadata["vecnormalize"] == "model.vecnormalize.npz"
    env = gym.make(ENV_ID, **metadata["env"])
    first, second = SB3Policy(continuous_model, env), SB3Policy(continuous_model, env)
    stats = load_vecnormalize(continuous_model.parent / metadata["vecnormalize"])
    obs, _ = env.reset(seed=5)
    for _ in range(30):
        a1, _ = first.predict(obs)
        a2, _ = second.predict(obs)
        direct, _ = first.model.predict(stats.normalize_obs(obs), deterministic=True)
        np.testing.assert_array_equal(a1, a2)
        np.testing.assert_array_equal(a1, direct)
        obs, _, terminated, truncated, _ = env.step(a1)
        if terminated or truncated:
            obs, _ = env.reset(seed=6)


def test_benchmark_runs_sb3_models(candidate_model, continuous_model):
    for model in (candidate_model, continuous_model):
        row = benchmark.run_episode(f"sb3:{model}", "mixed", 0, SUITES["mixed"].seeds(1)[0])
        assert row["outcome"] in ("success", "collision", "timeout") and row["steps"] > 0


def test_mismatched_env_names_both_shapes(continuous_model, candidate_model):
    env = gym.make(ENV_ID, observed_threats=2)
    with pytest.raises(ValueError, match=r"\(62,\).*\(54,\)"):
        SB3Policy(continuous_model, env)
    with pytest.raises(ValueError, match=r"\(130,\).*\(54,\)"):
        SB3Policy(candidate_model, env)


def test_benchmark_rejects_a_model_that_does_not_fit_the_suites_env(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "narrow"
    train(resolve("ppo", "continuous", timesteps=64, n_envs=1, sets=[*TINY, "env.observed_threats=1"]), out)
    done = subprocess.run([sys.executable, "-m", "baselines.bench.benchmark", "--policies", f"sb3:{out / 'model.zip'}",
                           "--suites", "static", "--episodes", "1", "--out", str(tmp_path / "bench")],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "takes observations of shape (46,)" in done.stderr and "(62,)" in done.stderr
    assert not (tmp_path / "bench").exists()


# --- check_model -------------------------------------------------------------------------------------
def _rewrite_metadata(source: Path, target: Path, change) -> Path:
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(payload)
                change(data)
                payload = json.dumps(data).encode()
            zout.writestr(item, payload)
    return target


def test_check_model_errors(tmp_path, continuous_model):
    with pytest.raises(FileNotFoundError, match="/nonexistent/model.zip"):
        check_model("/nonexistent/model.zip")
    text = tmp_path / "notes.zip"
    text.write_text("not a zip")
    with pytest.raises(ValueError, match="notes.zip.*not a Stable-Baselines3 model zip"):
        check_model(text)
    other = tmp_path / "other.zip"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("readme.txt", "hello")
    with pytest.raises(ValueError, match="other.zip.*not a Stable-Baselines3 model zip"):
        check_model(other)
    plain = _rewrite_metadata(continuous_model, tmp_path / "plain.zip", lambda d: d.pop(METADATA_KEY))
    with pytest.raises(ValueError, match="plain.zip.*has no 'uav_threat_env' metadata"):
        check_model(plain)
    ddpg = _rewrite_metadata(continuous_model, tmp_path / "ddpg.zip", lambda d: d[METADATA_KEY].update(algo="ddpg"))
    with pytest.raises(ValueError, match="ddpg.zip.*unknown algo 'ddpg'; valid: ppo, a2c, dqn, sac, td3"):
        check_model(ddpg)
    # metadata names model.vecnormalize.npz, which is not next to the copy
    copy = _rewrite_metadata(continuous_model, tmp_path / "copy.zip", lambda d: None)
    with pytest.raises(FileNotFoundError, match="model.vecnormalize.npz"):
        check_model(copy)


def test_check_model_wants_the_metadata_of_python_m_train(tmp_path):
    """check_model (train.export's check) needs the metadata; SB3Policy takes the zip with its algorithm."""
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", gym.make(ENV_ID), n_steps=8, batch_size=8, policy_kwargs={"net_arch": [8]})
    model.save(tmp_path / "plain")
    with pytest.raises(ValueError, match="has no 'uav_threat_env' metadata"):
        check_model(tmp_path / "plain.zip")
    assert SB3Policy(f"sb3:{tmp_path / 'plain.zip'}:ppo", gym.make(ENV_ID)).metadata is None


# --- shipped models ----------------------------------------------------------------------------------
def test_models_are_shipped():
    names = {p.name for p in MODELS}
    assert {"ppo_continuous.zip", "ppo_candidate.zip"} <= names
    for path in MODELS:
        assert path.stat().st_size <= 5 * 1024 * 1024


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_shipped_model_loads_and_completes_an_episode(path):
    metadata = check_model(path)
    env = gym.make(ENV_ID, **SUITES["mixed"].overrides)
    policy = SB3Policy(path, env)
    assert policy.metadata == metadata
    obs, _ = env.reset(seed=SUITES["mixed"].seeds(1)[0])
    for _ in range(uav_threat_env.MAX_EPISODE_STEPS):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert terminated or truncated


@pytest.mark.parametrize("threads", [0, 257, 100_000])
def test_torch_threads_out_of_range_are_refused_before_any_output(threads, tmp_path, capsys):
    """torch.set_num_threads(100000) segfaults: the benchmark refuses it (exit 2) before --out is made."""
    from baselines.agents.sb3_policy import set_torch_threads

    with pytest.raises(ValueError, match=f"torch threads must be an integer in \\[1, 256\\], got {threads}"):
        set_torch_threads(threads)
    with pytest.raises(SystemExit) as exit_info:
        benchmark.parse_args(["--policies", "sb3:models/ppo_continuous.zip", "--torch-threads", str(threads),
                              "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2
    assert f"--torch-threads must be in [1, 256], got {threads}" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
