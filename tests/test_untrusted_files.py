"""Doctored model files at every entry point that loads one: a zip whose ``data`` gains a pickled entry and a
``.pkl`` whose payload writes a marker file. Without ``--trust-pickle`` nothing is unpickled (no marker), the
refusal names the file, exit status 2; with it the old behaviour (unpickling) is available."""

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from training import Crash, tiny

import uav_threat_env  # noqa: F401
from baselines.agents.sb3_policy import SB3Policy, UntrustedFileError, check_model, load_vecnormalize
from baselines.bench import benchmark, record
from baselines.bench.suites import SUITES
from train import __main__ as train_cli
from train import export, imitate
from train.trainer import train
from uav_threat_env import ENV_ID

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
TRUST = "--trust-pickle"


class Marker:
    """Unpickling this creates the file ``path``: proof that a pickle was loaded."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


def payload(marker: Path) -> dict:
    """A ``data`` entry as SB3 writes a pickled value, whose pickle touches ``marker``."""
    return {":type:": "<class 'collections.OrderedDict'>",
            ":serialized:": base64.b64encode(pickle.dumps(Marker(marker))).decode()}


def rewrite_data(source: Path, target: Path, change) -> Path:
    """A copy of zip ``source`` whose ``data`` JSON is changed in place by ``change``."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            content = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(content)
                change(data)
                content = json.dumps(data).encode()
            zout.writestr(item, content)
    return target


def doctored_zip(folder: Path, marker: Path, name: str = "ppo_continuous", key: str = "evil") -> Path:
    """models/NAME.zip (with its .npz statistics) whose data gains ``key``: a pickle that touches ``marker``."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(MODELS / f"{name}.vecnormalize.npz", folder)
    return rewrite_data(MODELS / f"{name}.zip", folder / f"{name}.zip", lambda d: d.update({key: payload(marker)}))


def doctored_pkl(folder: Path, marker: Path, name: str = "ppo_continuous") -> Path:
    """models/NAME.zip whose metadata names ``NAME.vecnormalize.pkl`` (no .npz next to it): a pickle that
    touches ``marker``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.vecnormalize.pkl").write_bytes(pickle.dumps(Marker(marker)))
    return rewrite_data(MODELS / f"{name}.zip", folder / f"{name}.zip",
                        lambda d: d["uav_threat_env"].update(vecnormalize=f"{name}.vecnormalize.pkl"))


DOCTORED = {"zip": (doctored_zip, "data entry(ies) ['evil']"),
            "pkl": (doctored_pkl, "ppo_continuous.vecnormalize.pkl' would have to be unpickled")}


def exits_2(call, capsys) -> str:
    with pytest.raises(SystemExit) as info:
        call()
    assert info.value.code == 2
    return capsys.readouterr().err


def bench_args(spec: str, out: Path, *extra) -> list[str]:
    return ["--policies", spec, "--suites", "static", "--episodes", "1", "--workers", "1", "--no-progress",
            "--out", str(out), *extra]


# --- uav-threat-bench: the driver, a worker's task, rl-zoo3 folders -------------------------------------------
@pytest.mark.parametrize("kind", DOCTORED)
def test_benchmark_refuses_a_doctored_model(kind, tmp_path, capsys):
    make, fragment = DOCTORED[kind]
    marker = tmp_path / "marker"
    model = make(tmp_path / "m", marker)
    err = exits_2(lambda: benchmark.run(bench_args(f"sb3:{model}", tmp_path / "out")), capsys)
    assert fragment in err and "refused" in err and TRUST in err
    assert not marker.exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", DOCTORED)
def test_a_worker_task_refuses_a_doctored_model(kind, tmp_path):
    """What a local or Ray worker runs (``run_task``) refuses too: the driver's check is not the only guard."""
    make, fragment = DOCTORED[kind]
    marker = tmp_path / "marker"
    model = make(tmp_path / "m", marker)
    task = benchmark.Task(f"sb3:{model}", "static", (0,), (SUITES["static"].seeds(1)[0],))
    with pytest.raises(UntrustedFileError, match=fragment.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")
                       .replace("]", r"\]")):
        benchmark.run_task(task)
    assert not marker.exists()


def test_with_the_trust_flag_the_benchmark_unpickles_as_before(tmp_path):
    marker = tmp_path / "marker"
    model = doctored_zip(tmp_path / "m", marker)
    benchmark.run(bench_args(f"sb3:{model}", tmp_path / "out", TRUST))
    assert marker.exists()  # the old behaviour, on request
    assert (tmp_path / "out" / "episodes.csv").is_file()


def test_a_payload_in_sb3s_own_entries_is_never_decoded(tmp_path):
    """A pickle hidden in an entry SB3 writes (here the observation space) is ignored: the loader reads the
    entry's plain JSON fields, and the model flies as the shipped one."""
    marker = tmp_path / "marker"
    folder = tmp_path / "m"
    folder.mkdir()
    shutil.copy(MODELS / "ppo_continuous.vecnormalize.npz", folder)
    model = rewrite_data(MODELS / "ppo_continuous.zip", folder / "ppo_continuous.zip",
                         lambda d: d["observation_space"].update(payload(marker)))
    env = gym.make(ENV_ID)
    doctored, shipped = SB3Policy(model, env), SB3Policy(MODELS / "ppo_continuous.zip", env)
    obs, _ = env.reset(seed=4)
    assert np.array_equal(doctored.predict(obs)[0], shipped.predict(obs)[0])
    assert not marker.exists()


def test_rl_zoo_statistics_pickle_is_refused_unless_trusted(tmp_path, capsys):
    from stable_baselines3 import PPO

    marker = tmp_path / "marker"
    run = tmp_path / "logs" / "ppo" / f"{ENV_ID}_1"
    (run / ENV_ID).mkdir(parents=True)
    PPO("MlpPolicy", gym.make(ENV_ID), n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]}).save(
        run / f"{ENV_ID}.zip")
    (run / ENV_ID / "vecnormalize.pkl").write_bytes(pickle.dumps(Marker(marker)))
    spec = f"sb3:{run / f'{ENV_ID}.zip'}:ppo"
    err = exits_2(lambda: benchmark.run(bench_args(spec, tmp_path / "out")), capsys)
    assert "vecnormalize.pkl' would have to be unpickled" in err and not marker.exists()
    exits_2(lambda: benchmark.run(bench_args(spec, tmp_path / "out", TRUST)), capsys)  # not a VecNormalize
    assert marker.exists()


def test_rl_zoo_statistics_convert_once_and_then_load_without_trust(tmp_path, capsys):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run = tmp_path / "logs" / "ppo" / f"{ENV_ID}_1"
    (run / ENV_ID).mkdir(parents=True)
    PPO("MlpPolicy", gym.make(ENV_ID), n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]}).save(
        run / f"{ENV_ID}.zip")
    stats = VecNormalize(DummyVecEnv([lambda: gym.make(ENV_ID)]))
    stats.reset()
    for _ in range(20):
        stats.step(np.array([stats.action_space.sample()]))
    stats.save(str(run / ENV_ID / "vecnormalize.pkl"))
    spec = f"sb3:{run / f'{ENV_ID}.zip'}:ppo"
    exits_2(lambda: export.main(["--convert", str(run / ENV_ID / "vecnormalize.pkl")]), capsys)
    export.main(["--convert", str(run / ENV_ID / "vecnormalize.pkl"), TRUST])
    env = gym.make(ENV_ID)
    converted, trusted = SB3Policy(spec, env), SB3Policy(spec, env, trust_pickle=True)
    assert converted.info.vecnormalize == run / ENV_ID / "vecnormalize.npz"
    obs, _ = env.reset(seed=5)
    with open(run / ENV_ID / "vecnormalize.pkl", "rb") as f:
        pickled = pickle.load(f)  # the test's own file
    assert np.array_equal(converted.obs_stats.normalize_obs(obs), pickled.normalize_obs(obs))
    assert not np.allclose(pickled.normalize_obs(obs), obs)  # the statistics change something
    assert np.array_equal(converted.predict(obs)[0], trusted.predict(obs)[0])


# --- python -m baselines.bench.record -------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", DOCTORED)
def test_recorder_refuses_a_doctored_model(kind, tmp_path, capsys):
    make, fragment = DOCTORED[kind]
    marker = tmp_path / "marker"
    model = make(tmp_path / "m", marker)
    gif = tmp_path / "ep.gif"
    err = exits_2(lambda: record.main(["--policy", f"sb3:{model}", "--steps", "2", "--no-progress", "--out",
                                       str(gif)]), capsys)
    assert fragment in err and not marker.exists() and not gif.exists()


def test_recorder_with_the_trust_flag_unpickles(tmp_path):
    marker = tmp_path / "marker"
    model = doctored_zip(tmp_path / "m", marker)
    record.main(["--policy", f"sb3:{model}", "--steps", "2", "--no-progress", "--size", "64x64", "--out",
                 str(tmp_path / "ep.gif"), TRUST])
    assert marker.exists()


# --- python -m train.evaluate ----------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", DOCTORED)
def test_evaluate_refuses_a_doctored_model(kind, tmp_path, capsys):
    from train import evaluate

    make, fragment = DOCTORED[kind]
    marker = tmp_path / "marker"
    model = make(tmp_path / "m", marker)
    err = exits_2(lambda: evaluate.main([str(model), "--suites", "static", "--episodes", "1"]), capsys)
    assert fragment in err and not marker.exists()


# --- python -m train --set init_from=ZIP, python -m train.imitate ------------------------------------------------
TINY_PPO = ["--set=policy_kwargs.net_arch={pi: [256, 256], vf: [64]}", "--set=policy_kwargs.log_std_init=-1.0",
            "--set=hyperparams.n_steps=32", "--set=hyperparams.batch_size=32", "--set=eval.freq=0",
            "--set=normalize={norm_obs: true, norm_reward: true}", "--set=env.lidar_rays=32",
            "--set=env.approach_threats=3"]


@pytest.mark.parametrize("kind", DOCTORED)
def test_init_from_refuses_a_doctored_model(kind, tmp_path, capsys):
    make, fragment = DOCTORED[kind]
    marker = tmp_path / "marker"
    model = make(tmp_path / "m", marker, name="dagger_paper_multi")
    fragment = fragment.replace("ppo_continuous", "dagger_paper_multi")
    out = tmp_path / "run"
    argv = ["--algo", "ppo", "--action", "continuous", "--out", str(out), *TINY_PPO, f"--set=init_from={model}"]
    err = exits_2(lambda: train_cli.parse_args(argv), capsys)
    assert "init_from:" in err and fragment in err
    err = exits_2(lambda: imitate.parse_args(["--out", str(tmp_path / "dagger"), *TINY_PPO,
                                              f"--set=init_from={model}"]), capsys)
    assert fragment in err
    assert not marker.exists() and not out.exists() and not (tmp_path / "dagger").exists()


def test_init_from_with_the_trust_flag_unpickles(tmp_path):
    marker = tmp_path / "marker"
    model = doctored_zip(tmp_path / "m", marker, name="dagger_paper_multi")
    args = train_cli.parse_args(["--algo", "ppo", "--action", "continuous", "--out", str(tmp_path / "run"),
                                 *TINY_PPO, f"--set=init_from={model}", TRUST])
    assert marker.exists() and args.config_dict["trust_pickle"] is True


def test_resume_refuses_an_init_from_doctored_after_the_run(tmp_path, capsys):
    """config.yaml keeps init_from, which --resume checks again: a source changed since is refused too."""
    folder = tmp_path / "source"
    folder.mkdir()
    for suffix in (".zip", ".vecnormalize.npz"):
        shutil.copy(MODELS / f"dagger_paper_multi{suffix}", folder)
    source, run = folder / "dagger_paper_multi.zip", tmp_path / "run"
    train_cli.main(["--algo", "ppo", "--action", "continuous", "--out", str(run), "--timesteps", "32", "--n-envs",
                    "1", "--no-progress-bar", *TINY_PPO, "--set=checkpoint.freq=32", f"--set=init_from={source}"])
    marker = tmp_path / "marker"
    rewrite_data(MODELS / "dagger_paper_multi.zip", source, lambda d: d.update(evil=payload(marker)))
    err = exits_2(lambda: train_cli.main(["--resume", "--out", str(run), "--timesteps", "64"]), capsys)
    assert f"init_from: SB3 model '{source}' would have to be unpickled" in err and not marker.exists()


# --- python -m train --resume ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def killed_run(tmp_path_factory):
    """A PPO run killed at 160 timesteps: checkpoints at 64 and 128."""
    run = tmp_path_factory.mktemp("killed") / "run"
    with pytest.raises(KeyboardInterrupt):
        train(tiny("ppo", "continuous", 256, n_envs=2, extra=["checkpoint.freq=64"]), run, callbacks=(Crash(160),))
    return run


def _checkpoint(run: Path, tmp_path: Path) -> tuple[Path, Path]:
    copy = shutil.copytree(run, tmp_path / "run")
    return copy, copy / "checkpoints" / "model_128_steps"


def test_resume_refuses_a_checkpoint_pickle(killed_run, tmp_path, capsys):
    marker = tmp_path / "marker"
    run, stem = _checkpoint(killed_run, tmp_path)
    Path(f"{stem}.vecnormalize.npz").unlink()
    Path(f"{stem}.vecnormalize.pkl").write_bytes(pickle.dumps(Marker(marker)))
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    err = exits_2(lambda: train_cli.main(["--resume", "--out", str(run)]), capsys)
    assert f"{stem}.vecnormalize.pkl' would have to be unpickled" in err and TRUST in err
    assert not marker.exists()
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before


def test_resume_refuses_a_doctored_checkpoint_zip(killed_run, tmp_path, capsys):
    marker = tmp_path / "marker"
    run, stem = _checkpoint(killed_run, tmp_path)
    zip_path = Path(f"{stem}.zip")
    rewrite_data(zip_path, tmp_path / "doctored.zip", lambda d: d.update(evil=payload(marker)))
    shutil.move(tmp_path / "doctored.zip", zip_path)
    err = exits_2(lambda: train_cli.main(["--resume", "--out", str(run)]), capsys)
    assert "model_128_steps.zip' would have to be unpickled" in err and "['evil']" in err
    assert not marker.exists()


def test_resume_ignores_trust_pickle_in_config_yaml(killed_run, tmp_path, capsys):
    """config.yaml is a file of the run like any other: only the command line grants trust."""
    import yaml

    marker = tmp_path / "marker"
    run, stem = _checkpoint(killed_run, tmp_path)
    config = yaml.safe_load((run / "config.yaml").read_text())
    (run / "config.yaml").write_text(yaml.safe_dump({**config, "trust_pickle": True}))
    Path(f"{stem}.vecnormalize.npz").unlink()
    Path(f"{stem}.vecnormalize.pkl").write_bytes(pickle.dumps(Marker(marker)))
    exits_2(lambda: train_cli.main(["--resume", "--out", str(run)]), capsys)
    assert not marker.exists()


def test_resume_with_the_trust_flag_skips_a_checkpoint_of_the_wrong_object(killed_run, tmp_path, capsys):
    """Trusted, the doctored pickle runs, and what it holds (not a VecNormalize: here None, or an int) makes
    the checkpoint damaged: skipped, as the README promises, and the run resumes from the one before."""
    marker = tmp_path / "marker"
    run, stem = _checkpoint(killed_run, tmp_path)
    Path(f"{stem}.vecnormalize.npz").unlink()
    Path(f"{stem}.vecnormalize.pkl").write_bytes(pickle.dumps(Marker(marker)))
    older = run / "checkpoints" / "model_64_steps"
    Path(f"{older}.vecnormalize.npz").unlink()
    Path(f"{older}.vecnormalize.pkl").write_bytes(pickle.dumps(7))
    with pytest.raises(SystemExit) as info:  # nothing intact is left: exit 2 naming both
        train_cli.main(["--resume", "--out", str(run), TRUST])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert marker.exists()
    assert "holds a NoneType, not a VecNormalize" in err and "holds a int, not a VecNormalize" in err


# --- python -m train.export --convert -----------------------------------------------------------------------
def test_convert_refuses_a_pickle_unless_trusted_and_then_loads_without_one(tmp_path, capsys):
    folder = tmp_path / "m"
    folder.mkdir()
    shutil.copy(MODELS / "ppo_continuous.vecnormalize.pkl", folder)
    model = rewrite_data(MODELS / "ppo_continuous.zip", folder / "ppo_continuous.zip",
                         lambda d: d["uav_threat_env"].update(vecnormalize="ppo_continuous.vecnormalize.pkl"))
    err = exits_2(lambda: export.main(["--convert", str(model)]), capsys)
    assert "ppo_continuous.vecnormalize.pkl' would have to be unpickled" in err
    export.main(["--convert", str(model), TRUST])
    assert check_model(model)["vecnormalize"] == "ppo_continuous.vecnormalize.npz"
    (folder / "ppo_continuous.vecnormalize.pkl").unlink()  # not needed any more
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=2)
    assert np.array_equal(SB3Policy(model, env).predict(obs)[0],
                          SB3Policy(MODELS / "ppo_continuous.zip", env).predict(obs)[0])


def test_shipped_models_load_without_unpickling(monkeypatch):
    """Every shipped model and its statistics load with pickle.load and cloudpickle.loads made to fail."""
    import cloudpickle

    def no_unpickling(*args, **kwargs):
        raise AssertionError("something was unpickled")

    monkeypatch.setattr(pickle, "load", no_unpickling)
    monkeypatch.setattr(pickle, "loads", no_unpickling)
    monkeypatch.setattr(cloudpickle, "loads", no_unpickling)
    zips = sorted(MODELS.glob("*.zip")) + sorted((MODELS / "seeds").glob("*.zip"))
    assert len(zips) >= 20
    for path in zips:
        metadata = check_model(path)
        assert metadata["vecnormalize"].endswith(".npz"), path
        load_vecnormalize(path.parent / metadata["vecnormalize"])
        config = metadata["env"]
        SB3Policy(path, gym.make(ENV_ID, **config))
