"""python -m train: every supported (algo, action) pair trains, resumes exactly, and bad input fails early."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from training import COMMON, TINY, Crash, tiny

from baselines.agents.sb3_policy import check_model, load_statistics
from baselines.planners.paper import CostParameters
from train import __main__ as cli
from train.config import SUPPORTED, ConfigError, check_combination, parse_set
from train.trainer import train

PAIRS = [(algo, action) for algo, actions in SUPPORTED.items() for action in actions]
@pytest.mark.parametrize("algo, action", PAIRS, ids=[f"{a}-{b}" for a, b in PAIRS])
def test_smoke_training(algo, action, tmp_path):
    timesteps = 40 if action == "candidate" else 96
    model = train(tiny(algo, action, timesteps, n_envs=2 if algo in ("ppo", "a2c") else 1), tmp_path)
    assert model.num_timesteps >= timesteps
    metadata = check_model(tmp_path / "model.zip")
    assert (metadata["algo"], metadata["action"]) == (algo, action)
    assert (metadata["wrapper"] is None) == (action == "continuous")
    if action == "candidate":
        assert metadata["wrapper"]["observe_costs"] is True and metadata["wrapper"]["n_candidates"] == 17
        # the cost parameters are recorded as CostParameters.to_dict() and load back into it
        assert CostParameters.from_dict(metadata["wrapper"]["parameters"]) == CostParameters(moving_threats="predicted")
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert config["algo"] == algo and config["n_timesteps"] == timesteps
    assert {"python", "stable_baselines3", "torch", "gymnasium", "numpy", "uav_threat_env"} <= set(config["versions"])
    assert config["env_kwargs"] == metadata["env"] == {"num_static_threats": 1, "num_dynamic_threats": 1,
                                                       "dynamic_mode": "mixed"}
    with np.load(tmp_path / "eval" / "evaluations.npz") as evaluations:
        assert evaluations["successes"].shape == (1, 1)  # the evaluation at the end of training
    assert any((tmp_path / "tb").iterdir())


def test_resume_on_policy_continues_counter_and_normalisation(tmp_path):
    # rollouts of 32 steps x 2 envs = 64 timesteps; checkpoints every 64; killed at 160 → resumed from 128
    config = tiny("ppo", "continuous", 256, n_envs=2, extra=["checkpoint.freq=64", "eval.freq=64"])
    with pytest.raises(KeyboardInterrupt):
        train(config, tmp_path, callbacks=(Crash(160),))
    assert not (tmp_path / "model.zip").exists()
    saved = tmp_path / "checkpoints" / "model_128_steps.vecnormalize.npz"
    count_at_checkpoint = float(load_statistics(saved)["obs_count"])
    model = train(config, tmp_path, resume=True)
    assert model.num_timesteps == 256  # what the uninterrupted run reaches
    assert model.get_vec_normalize_env().obs_rms.count >= count_at_checkpoint + 128
    sessions = yaml.safe_load((tmp_path / "summary.yaml").read_text())["sessions"]
    assert sessions[-1]["start_timesteps"] == 128 and sessions[-1]["resumed_from"].endswith("model_128_steps.zip")
    with np.load(tmp_path / "eval" / "evaluations.npz") as evaluations:
        assert list(evaluations["timesteps"]) == [64, 128, 192, 256]  # the killed session's 128 kept


def test_resume_off_policy_keeps_the_replay_buffer(tmp_path):
    config = tiny("sac", "continuous", 96, extra=["checkpoint.freq=32"])
    with pytest.raises(KeyboardInterrupt):
        train(config, tmp_path, callbacks=(Crash(80),))
    checkpoints = {p.name for p in (tmp_path / "checkpoints").iterdir()}
    assert checkpoints == {"model_32_steps.zip", "model_64_steps.zip", "model_64_steps.replay_buffer.npz"}
    model = train(config, tmp_path, resume=True)
    assert model.num_timesteps == 96
    assert model.replay_buffer.size() == 96  # 64 restored + 32 new


@pytest.mark.parametrize("algo, action", [("sac", "candidate"), ("td3", "candidate"), ("dqn", "continuous")])
def test_algorithm_that_cannot_take_the_action_space(algo, action):
    with pytest.raises(ConfigError, match=f"--algo {algo} cannot take --action {action}"):
        check_combination(algo, action)


def test_cli_bad_combination_exits_2_before_anything_starts(tmp_path):
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "train", "--algo", "sac", "--action", "candidate", "--out", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "--algo sac cannot take --action candidate (Discrete(n_candidates) actions)" in done.stderr
    assert not out.exists()


@pytest.mark.parametrize("argv, fragment", [
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.gama=0.9"],
     "PPO takes no hyperparameter(s) ['gama']"),
    (["--algo", "ppo", "--action", "continuous", "--set", "env.num_obstacles=-1"], "EnvConfig.num_obstacles=-1"),
    (["--algo", "ppo", "--action", "candidate", "--set", "wrapper.n_candidates=4"], "n_candidates"),
    (["--algo", "ppo", "--action", "continuous", "--set", "bogus=1"], "unknown key 'bogus'"),
    (["--algo", "ppo", "--action", "continuous", "--timesteps", "0"],
     "n_timesteps (--timesteps) must be an integer >= 1"),
    (["--algo", "ppo", "--action", "continuous", "--config", "/nonexistent.yaml"], "/nonexistent.yaml"),
    (["--algo", "dqn", "--action", "continuous"], "--algo dqn cannot take --action continuous"),
    (["--resume"], "is not a training run"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.gamma=abc"],
     "hyperparams.gamma must be a number in [0, 1], got 'abc'"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.gamma=1.5"],
     "hyperparams.gamma must be a number in [0, 1], got 1.5"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.n_steps=-4"],
     "hyperparams.n_steps must be an integer >= 1, got -4"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.batch_size=1"],
     "hyperparams.batch_size must be an integer >= 2, got 1"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.n_epochs=true"],
     "hyperparams.n_epochs must be an integer >= 1, got True"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.learning_rate=lin_x"],
     "hyperparams.learning_rate must be a number > 0 or lin_<number > 0>, got 'lin_x'"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.gae_lambda=lin_0.9"],
     "hyperparams.gae_lambda must be a number in [0, 1], got 'lin_0.9'"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.clip_range=0"],
     "hyperparams.clip_range must be a number > 0 or lin_<number > 0>, got 0"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.ent_coef=auto"],
     "hyperparams.ent_coef must be a number >= 0, got 'auto'"),
    (["--algo", "sac", "--action", "continuous", "--set", "hyperparams.learning_starts=-3"],
     "hyperparams.learning_starts must be an integer >= 0, got -3"),
    (["--algo", "sac", "--action", "continuous", "--set", "hyperparams.tau=0"],
     "hyperparams.tau must be a number in (0, 1], got 0"),
    (["--algo", "sac", "--action", "continuous", "--set", "hyperparams.ent_coef=auto_-1"],
     "hyperparams.ent_coef must be a number >= 0, auto or auto_<number > 0>, got 'auto_-1'"),
    (["--algo", "sac", "--action", "continuous", "--set", "hyperparams.train_freq=[4, steps]"],
     "hyperparams.train_freq must be an integer >= 1 or [integer >= 1, step|episode], got [4, 'steps']"),
    (["--algo", "td3", "--action", "continuous", "--set", "hyperparams.action_noise=normal_x"],
     "hyperparams.action_noise must be null or normal_<sigma >= 0>, got 'normal_x'"),
    (["--algo", "dqn", "--action", "candidate", "--set", "hyperparams.exploration_final_eps=2"],
     "hyperparams.exploration_final_eps must be a number in [0, 1], got 2"),
    (["--algo", "ppo", "--action", "continuous", "--set", "normalize.clip_obs=-1"],
     "normalize.clip_obs must be a number > 0, got -1"),
    (["--algo", "ppo", "--action", "continuous", "--set", "policy_kwargs.net_arch=abc"],
     "policy_kwargs.net_arch must be a list of layer widths (integers >= 1) or a mapping of pi, vf, qf"),
    (["--algo", "ppo", "--action", "continuous", "--set", "policy_kwargs.net_arch={pi: [0], vf: [64]}"],
     "policy_kwargs.net_arch must be a list of layer widths (integers >= 1)"),
    (["--algo", "sac", "--action", "continuous", "--set", "policy_kwargs.net_arch=[64, -1]"],
     "got [64, -1]"),
    (["--algo", "ppo", "--action", "continuous", "--set", "policy_kwargs.net_arch={pi: [8], q: [8]}"],
     "a mapping of pi, vf, qf to such lists, got {'pi': [8], 'q': [8]}"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.batch_size=1000000000"],
     "hyperparams.batch_size 1000000000 is larger than a rollout (n_steps * n_envs = 512 * 4 = 2048)"),
    (["--algo", "sac", "--action", "continuous", "--set", "hyperparams.batch_size=1000000000"],
     "hyperparams.batch_size 1000000000 is larger than the replay buffer (buffer_size 200000)"),
    (["--algo", "ppo", "--action", "continuous", "--set", "torch_threads=100000"],
     "torch_threads must be an integer in [1, 256], got 100000"),
    (["--algo", "ppo", "--action", "continuous", "--set", "trust_pickle=2"], "trust_pickle must be true or false"),
    (["--algo", "ppo", "--action", "continuous", "--set", "gamma=1.5"],
     "unknown key 'gamma' (did you mean hyperparams.gamma?)"),
    (["--algo", "ppo", "--action", "continuous", "--set", "hyperparams.gama=0.9"],
     "PPO takes no hyperparameter(s) ['gama'] (did you mean gamma?)"),
    (["--algo", "ppo", "--action", "continuous", "--set", "n_timestep=5"],
     "unknown key 'n_timestep' (did you mean n_timesteps?)"),
    (["--algo", "ppo", "--action", "continuous", "--set", "num_obstacles=5"],
     "(did you mean env.num_obstacles"),
    (["--algo", "ppo", "--action", "continuous", "--set", "policy=Nonsense"], "Policy Nonsense unknown"),
    (["--algo", "ppo", "--action", "continuous", "--set", "env_suite=[mixed, nope]"],
     "env_suite must be null, one of clear, static, dynamic"),
    (["--algo", "ppo", "--action", "continuous", "--set", "env_suite=[]"], "or a non-empty list of them, got []"),
    (["--algo", "ppo", "--action", "continuous", "--set", "env_suite=[multi, multi]"],
     "env_suite lists a suite twice"),
    (["--algo", "ppo", "--action", "continuous", "--vec", "batched", "--set", "env_suite=[static, multi]"],
     "vec_env (--vec) batched steps one env config, got the mix"),
    (["--algo", "ppo", "--action", "continuous", "--set", "disturbances=[none, wnd]"],
     "unknown disturbance 'wnd' (did you mean wind?); valid: none, wind, noise, latency"),
    (["--algo", "ppo", "--action", "continuous", "--set", "disturbances=wind"],
     "disturbances must be null or a non-empty list of none, wind, noise, latency, got 'wind'"),
    (["--algo", "ppo", "--action", "continuous", "--set", "disturbances=[wind, wind]"],
     "disturbances lists one twice"),
    (["--algo", "ppo", "--action", "continuous", "--vec", "batched", "--set", "disturbances=[none, wind]"],
     "vec_env (--vec) batched steps one env config, got the mix"),
    (["--algo", "ppo", "--action", "candidate", "--set", "wrapper.pilot=dwa"],
     "pilot must be one of paper, paper-multi, got 'dwa'"),
])
def test_cli_config_errors(argv, fragment, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.parse_args([*argv, "--out", str(tmp_path / "run")])
    assert exit_info.value.code == 2
    assert fragment in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_cli_config_file_that_is_not_text(tmp_path, capsys):
    binary = tmp_path / "model.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(SystemExit) as exit_info:
        cli.parse_args(["--algo", "ppo", "--action", "continuous", "--config", str(binary), "--out",
                        str(tmp_path / "run")])
    assert exit_info.value.code == 2
    assert f"config file '{binary}' is not a UTF-8 text file" in capsys.readouterr().err


@pytest.mark.parametrize("where, fragment", [("under-a-file", "is a file, not a directory"),
                                             ("a-file", "is a file, not a run folder"),
                                             ("proc", "cannot be written")])
def test_cli_out_that_cannot_be_written(where, fragment, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    out = {"under-a-file": tmp_path / "file" / "run", "a-file": tmp_path / "file", "proc": Path("/proc/run")}[where]
    with pytest.raises(SystemExit) as exit_info:
        cli.parse_args(["--algo", "ppo", "--action", "continuous", "--out", str(out)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"--out '{out}'" in err and fragment in err
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_cli_bad_hyperparameter_exits_2_and_a_rerun_works(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--algo", "ppo", "--action", "continuous", "--out", str(out), "--timesteps", "64", "--n-envs", "2",
            "--no-progress-bar", *[f"--set={s}" for s in COMMON + TINY["ppo"]]]
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*argv, "--set", "hyperparams.n_steps=-4"])
    assert exit_info.value.code == 2
    assert "hyperparams.n_steps must be an integer >= 1, got -4" in capsys.readouterr().err
    assert not out.exists()
    cli.main(argv)
    assert check_model(out / "model.zip")["algo"] == "ppo"


def test_nothing_is_written_when_the_model_cannot_be_built(tmp_path, monkeypatch):
    from train import trainer

    def broken(*args, **kwargs):
        raise RuntimeError("no model")

    config = tiny("ppo", "continuous", 64)
    monkeypatch.setattr(trainer, "build_model", broken)
    with pytest.raises(RuntimeError, match="no model"):
        train(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_cli_refuses_to_overwrite_a_run(tmp_path, capsys):
    (tmp_path / "config.yaml").write_text("algo: ppo\n")
    with pytest.raises(SystemExit):
        cli.parse_args(["--algo", "ppo", "--action", "continuous", "--out", str(tmp_path)])
    assert "already holds a run" in capsys.readouterr().err


@pytest.mark.parametrize("content, fragment", [
    (None, "nothing to resume"), (b"\xff\xfe", "is not a readable config"), (b"seed: [1", "is not a readable config"),
    (b"- 1\n", "is not a run configuration"), ("unreadable", "cannot be read: Input/output error"),
])
def test_a_runs_config_that_cannot_be_resumed_is_a_config_error_naming_it(content, fragment, tmp_path,
                                                                          monkeypatch):
    import errno

    from train.config import read_run_config

    path = tmp_path / "config.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content == "unreadable":
        path.write_text("seed: 0\n")
        real = Path.read_text

        def failing(self, *args, **kwargs):
            if self == path:
                raise OSError(errno.EIO, "Input/output error")
            return real(self, *args, **kwargs)

        monkeypatch.setattr(Path, "read_text", failing)
    with pytest.raises(ConfigError) as error:
        read_run_config(tmp_path)
    assert fragment in str(error.value) and str(path) in str(error.value)


def test_checkpoints_and_train_fast_states_are_found_in_timestep_order(tmp_path):
    from train.callbacks import checkpoints
    from train.fast import states

    for name in ("model_10_steps.zip", "model_2_steps.zip", "model_2_steps.state.npz", "model_x_steps.zip",
                 "model_30_steps.zip.tmp", "model_30_steps.state.npz"):
        (tmp_path / name).write_bytes(b"")
    assert [(n, p.name) for n, p in checkpoints(tmp_path)] == [(2, "model_2_steps.zip"), (10, "model_10_steps.zip")]
    assert [(n, p.name) for n, p in states(tmp_path)] == [(2, "model_2_steps.state.npz"),
                                                          (30, "model_30_steps.state.npz")]
    assert checkpoints(tmp_path / "missing") == [] == states(tmp_path / "missing")


def test_learning_curve_figure(tmp_path):
    from train.learning_curve import main as plot

    np.savez(tmp_path / "evaluations.npz", timesteps=[100, 200], results=[[1.0, 2.0], [3.0, 4.0]],
             ep_lengths=[[5, 5], [6, 6]], successes=[[False, True], [True, True]])
    plot([f"{tmp_path / 'evaluations.npz'}=demo", "--out", str(tmp_path / "curve.png")])
    assert (tmp_path / "curve.png").stat().st_size > 5_000


def test_export_and_learning_curve_of_a_run(tmp_path):
    import gymnasium as gym

    from baselines.agents.sb3_policy import SB3Policy
    from train.export import export_model
    from train.learning_curve import main as plot
    from uav_threat_env import ENV_ID

    run = tmp_path / "run"
    train(tiny("ppo", "continuous", 64, n_envs=2), run)
    shipped = export_model(run / "model.zip", tmp_path / "models" / "agent.zip")
    assert check_model(shipped)["vecnormalize"] == "agent.vecnormalize.npz"
    assert (tmp_path / "models" / "agent.vecnormalize.pkl").is_file()  # the twin SB3 tools read
    env = gym.make(ENV_ID, **check_model(shipped)["env"])
    obs, _ = env.reset(seed=3)
    np.testing.assert_array_equal(SB3Policy(shipped, env).predict(obs)[0],
                                  SB3Policy(run / "model.zip", env).predict(obs)[0])
    plot([f"{run / 'eval' / 'evaluations.npz'}=tiny", "--baseline", "route-follow", "--out", str(tmp_path / "c.png")])
    assert (tmp_path / "c.png").stat().st_size > 5_000


@pytest.mark.parametrize("text, value", [("3e-4", 3e-4), ("-1E3", -1000.0), (".5e1", 5.0), ("0.98", 0.98),
                                         ("lin_1e-3", "lin_1e-3"), ("e5", "e5"), ("[16, 16]", [16, 16])])
def test_set_reads_exponent_numbers_as_floats(text, value):
    """YAML 1.1 reads 3e-4 as text, which the learning-rate check then refused; --set reads it as a float."""
    assert parse_set(f"hyperparams.learning_rate={text}") == (["hyperparams", "learning_rate"], value)


def test_help_shows_the_defaults(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.parse_args(["--help"])
    assert exit_info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for fragment in ("default: the config's n_timesteps (100000", "the config's n_envs (4", "vec_env (dummy",
                     "(default 0)", "default: train/configs/<algo>.yaml", "default: refuse them", "--trust-pickle"):
        assert fragment in text, fragment


def test_progress_bar_ends_where_training_ends(tmp_path, monkeypatch, capsys):
    """PPO trains whole rollouts (32 x 2 = 64 timesteps here): 100 requested end at 128, and the bar says so."""
    from train import callbacks, trainer

    bars = []

    class Recorded(callbacks.TrainingProgressBar):
        def _on_training_end(self):
            bars.append((self.pbar.n, self.pbar.total))
            super()._on_training_end()

    monkeypatch.setattr(trainer, "TrainingProgressBar", Recorded)
    model = train(tiny("ppo", "continuous", 100, n_envs=2), tmp_path / "run", progress_bar=True)
    assert model.num_timesteps == 128 and bars == [(128, 128)]
    assert "ppo collects 64 timesteps at a time (whole rollouts of n_steps x n_envs = 32 x 2): n_timesteps 100 " \
        "is reached at 128" in capsys.readouterr().err


def test_progress_bar_says_nothing_when_the_total_is_whole_rollouts(tmp_path, capsys):
    model = train(tiny("ppo", "continuous", 64, n_envs=2), tmp_path / "run")
    assert model.num_timesteps == 64 and "is reached at" not in capsys.readouterr().err
