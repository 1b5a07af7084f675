"""train.fast's checkpoints, ``--resume`` and ``init_from``: a run interrupted after a checkpoint and resumed
ends in the uninterrupted run's state bit for bit (one CPU device, one process: the same XLA programs on the
same inputs), on CartPole-functional and on the UAV core; a changed config or a folder with nothing to resume
is refused; ``init_from`` takes a train.fast export's or a train.imitate zip's weights (not ``log_std``) and
observation statistics, and refuses another network or observation size by name."""

from __future__ import annotations

import csv
import io
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml
from fast_uav import RUN

from train import fast
from train import fast_ppo as fp
from train.config import ConfigError, resolve
from train.trainer import NothingToTrain

TIMING = {"time_s", "steps_per_s"}


def state_file(out, steps):
    return out / "checkpoints" / f"model_{steps}_steps{fast.STATE_SUFFIX}"


def saved_arrays(path) -> dict:
    with np.load(path, allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


def assert_same_state(path_a, path_b):
    a, b = saved_arrays(path_a), saved_arrays(path_b)
    assert sorted(a) == sorted(b)
    for key in a:
        if key != "meta":
            assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]), key


def progress_rows(out) -> list[dict]:
    with open(out / "progress.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]


def assert_same_run(a, b):
    """Final states, evaluation logs and progress rows (but their timings) equal."""
    steps = a[1]["timesteps"]
    assert b[1]["timesteps"] == steps
    assert_same_state(state_file(a[0], steps), state_file(b[0], steps))
    for name in ("params", "obs_rms", "ret_rms"):
        jax.tree_util.tree_map(lambda x, y: np.testing.assert_array_equal(x, y), a[1][name], b[1][name])
    log_a, log_b = saved_arrays(a[0] / "eval" / "evaluations.npz"), saved_arrays(b[0] / "eval" / "evaluations.npz")
    assert sorted(log_a) == sorted(log_b) and all(np.array_equal(log_a[k], log_b[k]) for k in log_a)
    assert progress_rows(a[0]) == progress_rows(b[0])


# ---------------------------------------------------------------- CartPole-functional (fast to compile)

def cartpole_config(**sets) -> dict:
    items = ["n_envs=8", "normalize={norm_obs: true, norm_reward: true}", "hyperparams.n_steps=16",
             "hyperparams.batch_size=64", "hyperparams.n_epochs=2", "hyperparams.learning_rate=lin_1e-3",
             "policy_kwargs={net_arch: [16]}", "eval.freq=192", "eval.episodes=4", "checkpoint.freq=256",
             *[f"{k}={v}" for k, v in sets.items()]]
    return resolve("ppo", "continuous", timesteps=768, seed=0, sets=items)


class Interrupted(Exception):
    pass


def interrupt_after(steps):
    def on_update(timesteps, row):
        if timesteps >= steps:
            raise Interrupted(timesteps)
    return on_update


@pytest.fixture(scope="module")
def cartpole(tmp_path_factory):
    """The env, its jitted programs (compiled once for every run here) and the uninterrupted run."""
    from gymnasium.envs.phys2d.cartpole import CartPoleFunctional

    from train.fast_env import from_funcenv

    env = from_funcenv(CartPoleFunctional(), 60)
    config = cartpole_config()
    programs = fast.jitted(fast.fast_settings(config), env, config["eval"]["episodes"])
    out = tmp_path_factory.mktemp("cartpole") / "whole"
    result = fast.train_fast(config, out, env, export=False, log=io.StringIO(), programs=programs)
    return env, programs, (out, result)


def cartpole_run(cartpole, out, **kwargs):
    env, programs, _ = cartpole
    return out, fast.train_fast(kwargs.pop("config", cartpole_config()), out, env, export=False, log=io.StringIO(),
                                programs=programs, **kwargs)


def test_a_run_interrupted_after_a_checkpoint_and_resumed_equals_the_uninterrupted_one(cartpole, tmp_path):
    whole = cartpole[2]
    out = tmp_path / "run"
    with pytest.raises(Interrupted):  # killed after the update ending at 640: its checkpoint is at 512
        cartpole_run(cartpole, out, on_update=interrupt_after(640))
    assert [p.name for _, p in fast.states(out / "checkpoints")] == [state_file(out, 256).name,
                                                                      state_file(out, 512).name]
    with np.load(out / "eval" / "evaluations.npz") as log:
        assert log["timesteps"].tolist() == [192, 384, 576]  # 576 is after the checkpoint: evaluated again
    assert progress_rows(out)[-1]["timesteps"] == "640"
    resumed = cartpole_run(cartpole, out, resume=True)
    assert_same_run(whole, resumed)
    sessions = yaml.safe_load((out / "summary.yaml").read_text())["sessions"]
    assert [(s["start_timesteps"], s["end_timesteps"]) for s in sessions] == [(512, 768)]  # the kill wrote none
    assert sessions[0]["resumed_from"] == str(state_file(out, 512))
    assert not list(out.rglob("*.partial"))


def test_only_the_newest_states_are_kept_and_they_need_no_pickle(cartpole):
    out, _ = cartpole[2]
    kept = fast.states(out / "checkpoints")
    assert [steps for steps, _ in kept] == [512, 768] and len(kept) == fast.KEEP_STATES
    arrays = saved_arrays(kept[-1][1])  # allow_pickle=False: no object arrays
    meta = yaml.safe_load(str(arrays["meta"]))
    assert (meta["timesteps"], meta["update"], meta["last_eval"]) == (768, 6, 768)
    assert meta["config"]["hyperparams"]["n_epochs"] == 2
    names = {"state.params['action_net.weight']", "state.key", "state.timesteps", "state.obs_rms.mean",
             "eval.successes"}
    assert names <= set(arrays)
    assert any(name.startswith("state.opt_state") for name in arrays)
    assert any(name.startswith("state.env_state") for name in arrays)


def test_a_state_of_other_shapes_is_not_restored(cartpole):
    env, _, (out, _) = cartpole
    settings = fast.fast_settings(cartpole_config())
    arrays = {k[len("state"):]: v for k, v in saved_arrays(state_file(out, 768)).items() if k.startswith("state")}
    state = fp.restore_state(arrays, fp.state_template(settings, env))
    assert int(state.timesteps) == 768 and state.obs.shape == (8, env.observation_size)
    with pytest.raises(ValueError, match=r"the saved \.env_state\[0\] is \(8, 4\) float32, "
                       r"this run's is \(4, 4\) float32"):
        fp.restore_state(arrays, fp.state_template(fast.fast_settings(cartpole_config(n_envs=4)), env))
    with pytest.raises(ValueError, match=r"missing \['\.key'\]"):
        fp.restore_state({k: v for k, v in arrays.items() if k != ".key"}, fp.state_template(settings, env))


def test_a_damaged_newest_state_is_skipped(cartpole, tmp_path, capsys):
    whole = cartpole[2]
    out = tmp_path / "run"
    shutil.copytree(whole[0], out)  # a complete run whose final state was damaged: it redoes the last update
    data = state_file(out, 768).read_bytes()
    state_file(out, 768).write_bytes(data[: len(data) // 2])
    resumed = cartpole_run(cartpole, out, resume=True)
    assert "skipping checkpoint" in capsys.readouterr().err
    assert_same_run(whole, resumed)


def test_a_complete_run_has_nothing_left(cartpole, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(cartpole[2][0], out)
    (out / "model.zip").write_bytes(b"")  # export=False wrote none; the CLI's runs always have it
    with pytest.raises(NothingToTrain, match="nothing is left to train"):
        cartpole_run(cartpole, out, resume=True)


def test_resume_refuses_another_config_naming_it(cartpole, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(cartpole[2][0], out)
    before = sorted(p.name for p in out.rglob("*"))
    with pytest.raises(ConfigError, match=r"hyperparams\.n_epochs: given 3, saved 2"):
        cartpole_run(cartpole, out, resume=True, config=cartpole_config(**{"hyperparams.n_epochs": 3}))
    with pytest.raises(ConfigError, match=r"seed: given 1, saved 0"):
        cartpole_run(cartpole, out, resume=True, config={**cartpole_config(), "seed": 1})
    assert sorted(p.name for p in out.rglob("*")) == before


def test_resume_refuses_a_folder_with_nothing_to_resume(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        fast.parse_args(["--out", str(tmp_path / "empty"), "--resume"])
    assert exit_info.value.code == 2 and "nothing to resume" in capsys.readouterr().err
    out = tmp_path / "started"
    out.mkdir()
    record = fast.run_record(resolve("ppo", "continuous", seed=0), 32, "UAVSuddenThreat-core")
    (out / "config.yaml").write_text(yaml.safe_dump(record))  # killed before its first checkpoint
    with pytest.raises(SystemExit) as exit_info:
        fast.parse_args(["--out", str(out), "--resume"])
    error = capsys.readouterr().err
    assert exit_info.value.code == 2 and "nothing to resume" in error and "no checkpoint state" in error
    (out / "config.yaml").write_text(yaml.safe_dump({**record, "trainer": "train"}))
    with pytest.raises(SystemExit):
        fast.parse_args(["--out", str(out), "--resume"])
    assert "not a train.fast run" in capsys.readouterr().err


# ---------------------------------------------------------------- the UAV core, the CLI, init_from

@pytest.fixture(scope="module")
def uav(fast_uav_run):
    """The tiny UAV run of tests/fast_uav.py, uninterrupted, with its env and programs."""
    return fast_uav_run


def test_a_uav_run_resumed_from_its_checkpoint_equals_the_uninterrupted_one(uav, tmp_path):
    env, programs, cache, whole = uav
    out = tmp_path / "run"
    shutil.copytree(whole[0], out)  # as a kill after the checkpoint at 512 leaves it, later rows and all
    state_file(out, 768).unlink()
    args = fast.parse_args(["--out", str(out), "--resume", "--bank-cache", str(cache)])  # the run's own config
    assert args.config_dict["n_envs"] == 16 and args.bank_size == 32
    assert args.config_dict == fast.parse_args(["--out", str(out), "--resume", *RUN]).config_dict
    result = fast.train_fast(args.config_dict, out, env, resume=True, bank_size=args.bank_size, log=io.StringIO(),
                             programs=programs)
    assert_same_run(whole, (out, result))
    names = {key for key in saved_arrays(state_file(out, 768)) if key.startswith("state.env_state")}
    assert {"state.env_state.pos", "state.env_state.threat_body", "state.env_state.row"} <= names
    from baselines.agents.sb3_policy import check_model

    assert check_model(out / "model.zip")["algo"] == "ppo"  # rewritten by the resumed session


def test_cli_resume_of_a_complete_run_leaves_it_and_exits_0(uav, monkeypatch, capsys):
    out, cache = uav[3][0], uav[2]
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    monkeypatch.setattr(fast, "enable_compilation_cache", lambda: None)  # keep this process's JAX settings
    assert fast.main(["--out", str(out), "--resume", "--bank-cache", str(cache)]) is None  # status 0
    assert "nothing is left to train" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_cli_resume_refuses_other_options_naming_them(uav, capsys):
    out = uav[3][0]
    with pytest.raises(SystemExit) as exit_info:
        fast.parse_args(["--out", str(out), "--resume", *RUN[:-2], "--bank-size", "16"])
    assert exit_info.value.code == 2 and "bank_size: given 16, saved 32" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        fast.parse_args(["--out", str(out), "--resume", *RUN, "--set", "hyperparams.gamma=0.9"])
    assert exit_info.value.code == 2 and "hyperparams.gamma: given 0.9, saved 0.99" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:  # without --resume a run folder is refused, as before
        fast.parse_args(["--out", str(out), *RUN])
    assert exit_info.value.code == 2 and "pass --resume" in capsys.readouterr().err


def uav_config(*sets) -> dict:
    return fast.parse_args(["--out", "/nonexistent/never-written", *RUN, *[f"--set={s}" for s in sets]]).config_dict


def check_started_from(config, env, source_params, source_stats):
    """``init_from``'s weights but ``log_std`` (the run's ``log_std_init``), and its statistics updated with the
    reset observations, as ``python -m train`` starts from them."""
    from train.fast_export import import_model

    settings = fast.fast_settings(config)
    template = fp.state_template(settings, env).params
    params, obs_rms = import_model(config, settings, template, env.observation_size)
    assert sorted(params) == sorted(set(template) - {"log_std"})
    for name, value in params.items():
        np.testing.assert_array_equal(value, source_params[name], err_msg=name)
    np.testing.assert_allclose(obs_rms.mean, source_stats["obs_mean"], rtol=1e-6)
    np.testing.assert_allclose(obs_rms.var, source_stats["obs_var"], rtol=1e-6)
    key = jax.random.PRNGKey(config["seed"])
    state = fp.init_state(key, settings, env, params, obs_rms)
    for name, value in params.items():
        np.testing.assert_array_equal(state.params[name], value)
    np.testing.assert_array_equal(state.params["log_std"], np.full(2, settings.log_std_init, np.float32))
    _, raw = env.reset(env.params, jax.random.split(key, 3)[1], settings.n_envs)
    expected = fp.RunningMeanStd(*(jnp.asarray(x) for x in obs_rms)).update(raw)
    np.testing.assert_allclose(state.obs_rms.mean, expected.mean, rtol=1e-6)
    assert float(state.obs_rms.count) == pytest.approx(float(obs_rms.count) + settings.n_envs)


def test_init_from_a_train_fast_export(uav):
    from train.fast_export import load_stats

    env, _, _, (out, result) = uav
    config = uav_config(f"init_from={out / 'model.zip'}", "policy_kwargs.log_std_init=-2")
    check_started_from(config, env, result["params"], load_stats(out / "model.vecnormalize.npz"))


@pytest.fixture(scope="module")
def dagger_zip(tmp_path_factory):
    from train import imitate

    out = tmp_path_factory.mktemp("dagger") / "run"
    sets = ["policy_kwargs.net_arch=[16]", "eval.episodes=2", "env_suite=static"]
    args = imitate.parse_args(["--expert", "paper", "--iterations", "1", "--steps", "100", "--epochs", "1",
                               "--out", str(out), *[f"--set={s}" for s in sets]])
    imitate.imitate(args.config, args.out, args.expert, args.iterations, args.steps, args.epochs)
    return out / "model.zip"


def test_init_from_a_dagger_zip(uav, dagger_zip):
    import zipfile

    import torch

    from train.fast_export import load_stats

    env = uav[0]
    config = uav_config(f"init_from={dagger_zip}", "policy_kwargs.net_arch=[16]")
    with zipfile.ZipFile(dagger_zip) as archive:
        weights = torch.load(io.BytesIO(archive.read("policy.pth")), weights_only=True)
    source = {k: (v.numpy().T if k.endswith(".weight") else v.numpy()) for k, v in weights.items()}
    check_started_from(config, env, source, load_stats(dagger_zip.parent / "model.vecnormalize.npz"))


def test_init_from_another_network_is_refused_naming_it(uav, dagger_zip, capsys):
    from train.fast_export import import_model

    with pytest.raises(SystemExit) as exit_info:  # before anything starts
        fast.parse_args(["--out", "/nonexistent/never-written", *RUN, f"--set=init_from={dagger_zip}",
                         "--set=policy_kwargs.net_arch=[32]"])
    error = capsys.readouterr().err
    # python -m train's message (train.model.start_from): torch's last size mismatch, both shapes
    assert exit_info.value.code == 2 and "another network" in error and "size mismatch for value_net.weight" in error
    assert "torch.Size([1, 16]) from checkpoint" in error and "current model is torch.Size([1, 32])" in error
    config = {**uav_config("policy_kwargs.net_arch=[32]"), "init_from": str(dagger_zip)}
    settings = fast.fast_settings(config)
    with pytest.raises(ConfigError, match="another network"):
        import_model(config, settings, fp.state_template(settings, uav[0]).params, uav[0].observation_size)


def test_init_from_another_observation_size_is_refused_naming_it(uav, tmp_path, capsys):
    from train.fast_export import export_model, import_model

    # a train.fast export of a network for the lidar observation (the core refuses lidar: exported untrained)
    source = resolve("ppo", "continuous", seed=0, sets=["env.lidar_rays=8", "policy_kwargs.net_arch=[16]",
                                                        "normalize=false"])
    settings = fast.fast_settings(source)
    size = uav[0].observation_size + 8
    params = fp.init_params(jax.random.PRNGKey(0), settings, size, uav[0].action_space)
    stem = export_model(source, params, None, None, settings, tmp_path / "lidar", 0).with_suffix("")
    with pytest.raises(SystemExit) as exit_info:
        fast.parse_args(["--out", str(tmp_path / "run"), *RUN, f"--set=init_from={stem}.zip",
                         "--set=policy_kwargs.net_arch=[16]"])
    error = capsys.readouterr().err
    assert exit_info.value.code == 2 and f"observes ({size},) values, this run's env observes ({size - 8},)" in error
    config = {**uav_config("policy_kwargs.net_arch=[16]"), "init_from": f"{stem}.zip"}
    settings = fast.fast_settings(config)
    with pytest.raises(ConfigError, match=rf"observes \({size},\) values"):
        import_model(config, settings, fp.state_template(settings, uav[0]).params, uav[0].observation_size)
    assert not (tmp_path / "run").exists()
