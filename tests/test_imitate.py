"""python -m train.imitate: DAgger from a built-in planner into an ordinary SB3 raw-control model."""

import json
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import yaml

import uav_threat_env  # noqa: F401
from baselines.agents.sb3_policy import SB3Policy
from baselines.bench.benchmark import run_episode
from baselines.bench.suites import get_suite
from train import imitate
from uav_threat_env import ENV_ID

TINY = ["policy_kwargs.net_arch=[16]", "eval.episodes=2", "env_suite=static"]


def test_the_expert_flies_iteration_zero_and_the_learner_the_rest():
    env = gym.make(ENV_ID, **get_suite("static").overrides)
    stream = imitate.ExpertStream(env, "paper")
    rng = np.random.default_rng(0)

    def never(obs):
        raise AssertionError("beta = 1 flies the expert only")

    obs, labels = stream.collect(never, 40, 1.0, rng)
    assert obs.shape == (40, *env.observation_space.shape) and labels.shape == (40, 2)
    asked = []
    obs, labels = stream.collect(lambda o: asked.append(o) or np.zeros(2, dtype=np.float32), 30, 0.0, rng)
    assert len(asked) == 30 and np.array_equal(np.asarray(asked), obs)  # every state labelled, learner flew
    assert stream.obs is not None or stream.episodes > 0


def test_a_short_run_writes_a_model_the_benchmark_flies_and_learns_the_labels(tmp_path):
    args = imitate.parse_args(["--expert", "paper", "--iterations", "2", "--steps", "200", "--epochs", "3",
                               "--out", str(tmp_path / "run"), *[f"--set={s}" for s in TINY]])
    summary = imitate.imitate(args.config, args.out, args.expert, args.iterations, args.steps, args.epochs)
    assert [it["samples"] for it in summary["iterations"]] == [200, 400]
    assert yaml.safe_load((args.out / "summary.yaml").read_text()) == summary
    with np.load(args.out / "eval" / "evaluations.npz") as log:
        assert log["timesteps"].tolist() == [200, 400] and log["successes"].shape == (2, 2)
    assert yaml.safe_load((args.out / "config.yaml").read_text())["imitation"]["expert"] == "paper"
    suite = get_suite("static")
    env = gym.make(ENV_ID, **suite.env_kwargs(0))
    policy = SB3Policy(args.out / "model.zip", env)
    assert policy.action_type == "continuous" and policy.obs_stats is not None
    with zipfile.ZipFile(args.out / "model.zip") as archive:  # the zip holds no optimiser
        assert not any(name.startswith("_imitation") for name in json.loads(archive.read("data")))
    assert not (args.out / imitate.INCOMPLETE).exists() and summary["complete"] is True
    row = run_episode(f"sb3:{args.out / 'model.zip'}", "static", 0, suite.seeds(1)[0], policy=policy, env=env)
    assert row["steps"] > 0


def test_a_run_killed_mid_way_says_it_stopped_early(tmp_path, monkeypatch):
    args = imitate.parse_args(["--expert", "paper", "--iterations", "3", "--steps", "50", "--epochs", "1",
                               "--out", str(tmp_path / "run"), *[f"--set={s}" for s in TINY]])
    fitted = []
    real_fit = imitate.fit

    def killed_in_the_second_iteration(*fit_args, **kwargs):
        if fitted:
            raise KeyboardInterrupt("killed")
        fitted.append(1)
        return real_fit(*fit_args, **kwargs)

    monkeypatch.setattr(imitate, "fit", killed_in_the_second_iteration)
    with pytest.raises(KeyboardInterrupt):
        imitate.imitate(args.config, args.out, args.expert, args.iterations, args.steps, args.epochs)
    assert "has not finished its 3 iterations" in (args.out / imitate.INCOMPLETE).read_text()
    summary = yaml.safe_load((args.out / "summary.yaml").read_text())
    assert (summary["complete"], summary["iterations_done"], summary["iterations_planned"]) == (False, 1, 3)
    assert (args.out / "model.zip").is_file()  # the last finished iteration's model


def test_fitting_lowers_the_regression_loss():
    import torch

    from train.config import resolve
    from train.envs import make_venv
    from train.model import build_model

    config = resolve("ppo", "continuous", sets=TINY)
    model = build_model(config, make_venv("continuous", {}, {}, 1, 0))
    rng = np.random.default_rng(1)
    x = rng.normal(size=(256, model.observation_space.shape[0])).astype(np.float32)
    y = np.tanh(x[:, :2]).astype(np.float32)  # a learnable map onto [-1, 1]
    with torch.no_grad():
        before = torch.nn.functional.mse_loss(model.policy.get_distribution(torch.as_tensor(x)).distribution.mean,
                                              torch.as_tensor(y)).item()
    after = imitate.fit(model, x, y, epochs=30, batch_size=64,
                        optimiser=torch.optim.Adam(model.policy.parameters(), lr=3e-3), rng=rng)
    assert after < 0.5 * before


@pytest.mark.parametrize("argv, fragment", [
    (["--expert", "random"], "--expert must be one of paper, paper-literal"),
    (["--expert", "nope"], "got 'nope'"),
    (["--iterations", "0"], "--iterations must be an integer >= 1, got 0"),
    (["--steps", "-5"], "--steps must be an integer >= 1, got -5"),
    (["--set", "env_suite=[static, nope]"], "env_suite must be null, one of"),
    (["--set", "hyperparams.gamma=2"], "hyperparams.gamma must be a number in [0, 1]"),
])
def test_bad_input_exits_2_before_anything_is_written(argv, fragment, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        imitate.parse_args([*argv, "--out", str(tmp_path / "run")])
    assert exit_info.value.code == 2 and fragment in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_an_existing_run_is_not_overwritten(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "config.yaml").write_text("{}")
    with pytest.raises(SystemExit):
        imitate.parse_args(["--out", str(tmp_path / "run")])
    assert "already holds a run" in capsys.readouterr().err


def test_a_run_can_start_from_an_imitation_model(tmp_path):
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from baselines.agents.sb3_policy import load_vecnormalize
    from train.config import resolve
    from train.envs import make_venv
    from train.model import build_model, start_from

    args = imitate.parse_args(["--expert", "paper", "--iterations", "1", "--steps", "100", "--epochs", "1",
                               "--out", str(tmp_path / "dagger"), *[f"--set={s}" for s in TINY]])
    imitate.imitate(args.config, args.out, args.expert, args.iterations, args.steps, args.epochs)
    source = tmp_path / "dagger" / "model.zip"
    config = resolve("ppo", "continuous", sets=[*TINY, "policy_kwargs.log_std_init=-2", f"init_from={source}"])
    model = build_model(config, VecNormalize(make_venv("continuous", {}, {}, 1, 0)))
    start_from(model, "ppo", config["init_from"])
    trained = SB3Policy(source, gym.make(ENV_ID)).model.state_dict()
    for name, value in model.policy.state_dict().items():
        if name == "log_std":
            assert torch.all(value == -2.0)  # the run's own exploration noise
        else:
            assert torch.equal(value, trained[name]), name
    saved = load_vecnormalize(tmp_path / "dagger" / "model.vecnormalize.npz").obs_rms
    assert np.array_equal(model.get_vec_normalize_env().obs_rms.mean, saved.mean)


@pytest.mark.parametrize("value, fragment", [
    ("nowhere.zip", "init_from:"),
    ("models/ppo_candidate.zip", "is a ppo / candidate model; this run trains ppo / continuous"),
    ("models/dagger_paper_multi.zip", "has another network than this run's policy_kwargs"),
])
def test_a_bad_init_from_exits_2_before_training(value, fragment, tmp_path, capsys):
    from train.__main__ import parse_args

    with pytest.raises(SystemExit) as exit_info:
        parse_args(["--algo", "ppo", "--action", "continuous", "--set", f"init_from={value}",
                    "--out", str(tmp_path / "run")])
    assert exit_info.value.code == 2 and fragment in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
