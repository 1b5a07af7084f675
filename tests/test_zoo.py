"""train/zoo/*.yml: rl-zoo3's own train and enjoy run them, and they say what train/configs/ says."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch.nn as nn
import yaml

from baselines.agents.sb3_policy import algo_class
from baselines.bench.suites import SUITES
from train.config import CONFIG_DIR, resolve
from uav_threat_env import ENV_ID

ROOT = Path(__file__).resolve().parent.parent
ZOO_DIR = ROOT / "train" / "zoo"
# a few hundred steps: PPO with 4 envs x 32-step rollouts, SAC learning from step 64
TINY = {"ppo": ["n_steps:32", "batch_size:64", "n_epochs:1"], "sac": ["learning_starts:64", "batch_size:32"]}


def zoo(algo):
    return yaml.safe_load((ZOO_DIR / f"{algo}.yml").read_text())[ENV_ID]


def run(module, *args):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", module, *map(str, args)], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=300)


@pytest.fixture
def gymnasium_time_limit(monkeypatch):
    """gymnasium's TimeLimit restored after the test: loading a zoo-trained model unpickles rl_zoo3's schedules,
    and importing rl_zoo3 replaces TimeLimit everywhere with a subclass that adds ``TimeLimit.truncated`` to
    ``info`` (rl_zoo3/gym_patches.py), which changed every later env of the process."""
    import gymnasium.envs.registration
    import gymnasium.wrappers
    import gymnasium.wrappers.common

    for module in (gymnasium.wrappers, gymnasium.wrappers.common):  # gym.make takes gym.wrappers.TimeLimit
        monkeypatch.setattr(module, "TimeLimit", module.TimeLimit)
    monkeypatch.setattr(gymnasium.envs.registration, "TimeLimit", None, raising=False)  # rl_zoo3 adds it there


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_rl_zoo3_trains_and_enjoys_the_zoo_file(algo, tmp_path, gymnasium_time_limit):
    done = run("rl_zoo3.train", "--algo", algo, "--env", ENV_ID, "--gym-packages", "uav_threat_env",
               "--conf-file", ZOO_DIR / f"{algo}.yml", "-n", 256, "--hyperparams", *TINY[algo], "--eval-freq", -1,
               "--num-threads", 1, "--log-folder", tmp_path, "--seed", 0)
    assert done.returncode == 0, done.stderr[-2000:]
    run_dir = tmp_path / algo / f"{ENV_ID}_1"
    model = algo_class(algo).load(run_dir / f"{ENV_ID}.zip", device="cpu")
    assert model.num_timesteps >= 256
    assert model.n_envs == zoo(algo)["n_envs"]
    if algo == "ppo":
        assert model.policy.net_arch == {"pi": [128, 128], "vf": [128, 128]}
        assert model.policy.activation_fn is nn.Tanh
        assert model.clip_range(1.0) == 0.1 and model.lr_schedule(0.5) == pytest.approx(1.5e-4)  # lin_3e-4
        assert (run_dir / ENV_ID / "vecnormalize.pkl").is_file()
    else:
        assert model.policy.net_arch == [256, 256]
        assert model.tau == 0.005 and model.ent_coef == "auto"
    played = run("rl_zoo3.enjoy", "--algo", algo, "--env", ENV_ID, "--gym-packages", "uav_threat_env",
                 "-f", tmp_path, "-n", 60, "--no-render", "--num-threads", 1)
    assert played.returncode == 0, played.stderr[-2000:]
    assert f"Loading {run_dir / ENV_ID}.zip" in played.stdout


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_zoo_file_holds_the_train_config(algo):
    """Each number of the zoo file is the one python -m train uses for ``--algo algo --action continuous``."""
    config = resolve(algo, "continuous")
    hyper = dict(zoo(algo))
    assert hyper.pop("env_kwargs") == SUITES[config["env_suite"]].overrides
    assert float(hyper.pop("n_timesteps")) == config["n_timesteps"]
    assert hyper.pop("n_envs") == config["n_envs"]
    assert hyper.pop("policy") == config["policy"]
    normalize = hyper.pop("normalize", False)
    assert (eval(normalize) if isinstance(normalize, str) else normalize) == config["normalize"]
    policy_kwargs = eval(hyper.pop("policy_kwargs"), {"nn": nn})
    expected = dict(config["policy_kwargs"])
    if "activation_fn" in expected:
        expected["activation_fn"] = {"tanh": nn.Tanh}[expected["activation_fn"]]
    assert policy_kwargs == expected
    assert hyper == config["hyperparams"], f"{ZOO_DIR / algo}.yml and {CONFIG_DIR / algo}.yaml differ"
