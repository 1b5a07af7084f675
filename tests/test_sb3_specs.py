"""SB3 model specs: zips from plain SB3 or rl-zoo3 (no uav_threat_env metadata), named statistics, and
doctored zips, all settled before any episode."""

import json
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import uav_threat_env  # noqa: F401
from baselines.agents.sb3_policy import (
    METADATA_KEY,
    SB3Policy,
    UntrustedFileError,
    describe_model,
    load_vecnormalize,
    parse_spec,
    save_statistics,
)
from baselines.bench import benchmark
from baselines.bench.suites import SUITES
from uav_threat_env import ENV_ID

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"


def _save_stats(path: Path, npz: bool = True, **env_kwargs) -> Path:
    """VecNormalize statistics of a few random steps, saved as rl-zoo3 does (``.pkl``) and, with ``npz``, as
    python -m train does (and the ``.npz`` twin)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make(ENV_ID, **env_kwargs)]))
    venv.seed(0)
    venv.reset()
    for _ in range(30):
        venv.step(np.array([venv.action_space.sample()]))
    path.parent.mkdir(parents=True, exist_ok=True)
    venv.save(str(path))
    if npz:
        save_statistics(venv, path.with_suffix(".npz"))
    return path


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """Untrained zips saved by plain SB3 (PPO and SAC), a zoo-style folder and statistics files."""
    from stable_baselines3 import PPO, SAC

    root = tmp_path_factory.mktemp("plain")
    env = gym.make(ENV_ID)
    PPO("MlpPolicy", env, n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]}, seed=0).save(root / "ppo")
    SAC("MlpPolicy", env, buffer_size=10, policy_kwargs={"net_arch": [8]}, seed=0).save(root / "sac")
    from sb3_contrib import TQC

    TQC("MlpPolicy", env, buffer_size=10, policy_kwargs={"net_arch": [8]}, seed=0).save(root / "tqc")
    from baselines.agents.wrappers import CandidateActionWrapper

    PPO("MlpPolicy", CandidateActionWrapper(gym.make(ENV_ID), n_candidates=17), n_steps=16, batch_size=16,
        policy_kwargs={"net_arch": [8]}, seed=0).save(root / "candidate17")
    wide = gym.wrappers.RescaleAction(gym.make(ENV_ID), np.full(2, -2.0, np.float32), np.full(2, 2.0, np.float32))
    PPO("MlpPolicy", wide, n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]}, seed=0).save(root / "wide")
    zoo = root / "logs" / "ppo" / "UAVSuddenThreat-v0_1"
    zoo.mkdir(parents=True)
    shutil.copy(root / "ppo.zip", zoo / "UAVSuddenThreat-v0.zip")
    _save_stats(zoo / "UAVSuddenThreat-v0" / "vecnormalize.pkl", npz=False)
    _save_stats(root / "stats.pkl")
    _save_stats(root / "narrow.pkl", observed_threats=1)
    return root


def _bench_args(policy: str, out: Path) -> list[str]:
    return ["--policies", policy, "--suites", "static", "--episodes", "1", "--workers", "1", "--no-progress",
            "--out", str(out)]


def _refused(policy: str, tmp_path: Path, monkeypatch, capsys) -> str:
    """The benchmark's message for ``policy``, asserting exit 2 before any episode and any output."""
    def no_episode(*args, **kwargs):
        raise AssertionError("an episode ran")

    monkeypatch.setattr(benchmark, "run_episode", no_episode)
    with pytest.raises(SystemExit) as exit_info:
        benchmark.run(_bench_args(policy, tmp_path / "out"))
    assert exit_info.value.code == 2
    assert not (tmp_path / "out").exists()
    return capsys.readouterr().err


def _first_actions(policy: SB3Policy, env: gym.Env, normalize):
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        action, _ = policy.predict(obs)
        direct, _ = policy.model.predict(normalize(obs.astype(np.float32)), deterministic=True)
        np.testing.assert_array_equal(action, direct)
        obs, *_ = env.step(action)


def test_spec_syntax():
    assert parse_spec("sb3:m.zip") == parse_spec("sb3:m.zip")
    spec = parse_spec("sb3:dir/m.zip:a2c:dir/m.pkl")
    assert (spec.path, spec.algo, spec.vecnormalize) == (Path("dir/m.zip"), "a2c", Path("dir/m.pkl"))
    assert parse_spec("sb3:m.zip:s.pkl:tqc").algo == "tqc"
    for bad, fragment in (("sb3:model", "the model path ends in .zip"), ("sb3:m.zip:bogus", "'bogus' is neither"),
                          ("sb3:m.zip:ppo:sac", "'sac' is neither"), ("m.zip", "must look like")):
        with pytest.raises(ValueError, match=fragment) as info:
            parse_spec(bad)
        assert "sb3:PATH.zip[:ALGO][:STATS.npz]" in str(info.value)


def test_plain_ppo_needs_its_algorithm_named(plain, tmp_path, monkeypatch, capsys):
    err = _refused(f"sb3:{plain / 'ppo.zip'}", tmp_path, monkeypatch, capsys)
    assert "stores a policy shared by ppo, a2c, trpo" in err and f"sb3:{plain / 'ppo.zip'}:ALGO" in err
    err = _refused(f"sb3:{plain / 'ppo.zip'}:sac", tmp_path, monkeypatch, capsys)
    assert "stores a ppo, a2c, trpo policy, which 'sac' cannot load" in err


def test_plain_ppo_with_its_algorithm_flies_as_saved(plain):
    env = gym.make(ENV_ID)
    policy = SB3Policy(f"sb3:{plain / 'ppo.zip'}:ppo", env)
    assert (policy.algo, policy.action_type, policy.metadata, policy.obs_stats) == ("ppo", "continuous", None, None)
    _first_actions(policy, env, lambda obs: obs)
    row = benchmark.run_episode(f"sb3:{plain / 'ppo.zip'}:ppo", "static", 0, SUITES["static"].seeds(1)[0])
    assert row["steps"] > 0


def test_plain_sac_is_recognised_from_its_policy(plain):
    assert describe_model(f"sb3:{plain / 'sac.zip'}").algo == "sac"
    assert describe_model(f"sb3:{plain / 'tqc.zip'}").algo == "tqc"  # sb3-contrib
    assert SB3Policy(f"sb3:{plain / 'tqc.zip'}", gym.make(ENV_ID)).model.__class__.__name__ == "TQCPolicy"
    row = benchmark.run_episode(f"sb3:{plain / 'sac.zip'}", "static", 0, SUITES["static"].seeds(1)[0])
    assert row["steps"] > 0


def test_a_model_for_other_action_bounds_is_refused(plain, tmp_path, monkeypatch, capsys):
    err = _refused(f"sb3:{plain / 'wide.zip'}:ppo", tmp_path, monkeypatch, capsys)
    assert "outputs actions in Box(low [-2. -2.], high [2. 2.], shape (2,), float32), the env takes " \
        "Box(-1.0, 1.0, (2,), float32)" in err
    assert "must be a continuous one" in err


def test_a_candidate_model_labelled_with_another_candidate_count_is_refused(plain, tmp_path, monkeypatch, capsys):
    source, target = plain / "candidate17.zip", tmp_path / "candidate9.zip"
    wrapper = {"n_candidates": 9, "margin": 0.5, "observe_costs": False,
               "cost_options": {"moving_threats": "predicted"}}
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(payload)
                data[METADATA_KEY] = {"format": 1, "algo": "ppo", "action": "candidate", "wrapper": wrapper,
                                      "env": {}, "vecnormalize": None}
                payload = json.dumps(data).encode()
            zout.writestr(item, payload)
    err = _refused(f"sb3:{target}", tmp_path, monkeypatch, capsys)
    assert "labelled a candidate-action model with 9 candidates, but its action space is Discrete(17)" in err


def test_named_statistics_normalise_the_observations(plain):
    env = gym.make(ENV_ID)
    policy = SB3Policy(f"sb3:{plain / 'ppo.zip'}:ppo:{plain / 'stats.pkl'}", env)
    assert policy.info.vecnormalize_source == "spec"
    stats = load_vecnormalize(plain / "stats.pkl")
    assert not np.allclose(stats.normalize_obs(np.zeros(62, np.float32)), 0)  # the statistics change something
    _first_actions(policy, env, stats.normalize_obs)


def test_rl_zoo_statistics_are_found_next_to_the_model(plain):
    folder = plain / "logs" / "ppo" / "UAVSuddenThreat-v0_1"
    env = gym.make(ENV_ID)
    with pytest.raises(UntrustedFileError, match="vecnormalize.pkl' would have to be unpickled"):
        SB3Policy(f"sb3:{folder / 'UAVSuddenThreat-v0.zip'}:ppo", env)  # rl-zoo3 writes a pickle only
    policy = SB3Policy(f"sb3:{folder / 'UAVSuddenThreat-v0.zip'}:ppo", env, trust_pickle=True)
    assert policy.info.vecnormalize == folder / "UAVSuddenThreat-v0" / "vecnormalize.pkl"
    assert policy.info.vecnormalize_source == "rl-zoo3"
    _first_actions(policy, env, load_vecnormalize(policy.info.vecnormalize, trust_pickle=True).normalize_obs)


def test_statistics_of_another_observation_shape_are_refused(plain, tmp_path, monkeypatch, capsys):
    err = _refused(f"sb3:{plain / 'ppo.zip'}:ppo:{plain / 'narrow.pkl'}", tmp_path, monkeypatch, capsys)
    assert "are for observations of shape (46,), the model takes (62,)" in err
    err = _refused(f"sb3:{plain / 'ppo.zip'}:ppo:{plain / 'missing.pkl'}", tmp_path, monkeypatch, capsys)
    assert "missing.pkl" in err and "do not exist" in err


# --- doctored copies of a shipped model -----------------------------------------------------------------
class _Marker:
    """Unpickling this creates a file: proof that a pickle was loaded."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


def _doctor(tmp_path: Path, metadata=None, policy_bytes=None, stats=None, name="ppo_continuous") -> Path:
    """A copy of models/NAME.zip (and its statistics) with its metadata, weights or statistics changed."""
    folder = tmp_path / "model"
    folder.mkdir()
    target = folder / f"{name}.zip"
    with zipfile.ZipFile(MODELS / f"{name}.zip") as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            if item.filename == "data" and metadata is not None:
                data = json.loads(payload)
                metadata(data[METADATA_KEY])
                payload = json.dumps(data).encode()
            if item.filename == "policy.pth" and policy_bytes is not None:
                payload = policy_bytes(payload)
            zout.writestr(item, payload)
    stats_path = folder / f"{name}.vecnormalize.npz"
    if stats is None:
        shutil.copy(MODELS / f"{name}.vecnormalize.npz", stats_path)
    else:
        np.savez(stats_path, **stats)
    return target


def _candidate_label(meta):
    meta.update(action="candidate", wrapper={"n_candidates": 17, "margin": 0.5, "observe_costs": False,
                                             "cost_options": {"moving_threats": "predicted"}})


@pytest.mark.parametrize("doctoring, fragment", [
    (dict(metadata=lambda m: m.update(algo="sac")), "stores a ppo, a2c, trpo policy, which 'sac' cannot load"),
    (dict(metadata=lambda m: m.update(algo="dqn")), "stores a ppo, a2c, trpo policy, which 'dqn' cannot load"),
    (dict(policy_bytes=lambda b: b[:len(b) // 2]), "cannot be loaded as PPO"),
    (dict(metadata=_candidate_label), "labelled a candidate-action model with 17 candidates, but its action "
                                      "space is Box"),
    (dict(stats={"obs_rms": np.zeros(3)}), "lack the key(s) ['format', 'obs_mean'"),
    (dict(metadata=lambda m: m.update(vecnormalize="/etc/passwd")), "must name a file inside the model's folder"),
], ids=["algo-sac", "algo-dqn", "truncated-weights", "continuous-as-candidate", "stats-not-vecnormalize",
        "stats-absolute-path"])
def test_doctored_zips_exit_2_before_any_episode(doctoring, fragment, tmp_path, monkeypatch, capsys):
    model = _doctor(tmp_path, **doctoring)
    err = _refused(f"sb3:{model}", tmp_path, monkeypatch, capsys)
    assert fragment in err and str(model) in err


def test_statistics_of_the_wrong_shape_in_the_metadata_are_refused(tmp_path, monkeypatch, capsys):
    model = _doctor(tmp_path)
    shutil.copy(MODELS / "ppo_candidate.vecnormalize.npz", model.parent / "ppo_continuous.vecnormalize.npz")
    err = _refused(f"sb3:{model}", tmp_path, monkeypatch, capsys)
    assert "are for observations of shape (130,), the model takes (62,)" in err


def test_a_metadata_path_out_of_the_folder_is_never_unpickled(tmp_path, monkeypatch, capsys):
    marker = tmp_path / "unpickled"
    (tmp_path / "evil.pkl").write_bytes(pickle.dumps(_Marker(marker)))
    model = _doctor(tmp_path, metadata=lambda m: m.update(vecnormalize="../evil.pkl"))
    err = _refused(f"sb3:{model}", tmp_path, monkeypatch, capsys)
    assert "metadata vecnormalize '../evil.pkl' must name a file inside the model's folder" in err
    assert not marker.exists()


def test_a_truncated_model_exits_2_without_a_traceback(tmp_path):
    model = _doctor(tmp_path, policy_bytes=lambda b: b[:1000])
    done = subprocess.run([sys.executable, "-m", "baselines.bench.benchmark",
                           *_bench_args(f"sb3:{model}", tmp_path / "o")], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    assert "cannot be loaded as PPO" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "o").exists()


def test_loading_a_model_sets_one_torch_thread_in_the_worker_code():
    """run_task is what a benchmark worker runs: it leaves torch at --torch-threads (default 1)."""
    code = ("import torch\n"
            "from baselines.bench import benchmark\n"
            "from baselines.bench.suites import SUITES\n"
            "torch.set_num_threads(2)\n"
            "seed = SUITES['static'].seeds(1)[0]\n"
            "for threads in (1, 2, 1):\n"
            "    task = benchmark.Task('sb3:models/ppo_continuous.zip', 'static', (0,), (seed,), threads)\n"
            "    benchmark.run_task(task)\n"
            "    print(torch.get_num_threads())\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["1", "2", "1"]


def test_a_model_is_loaded_once_per_process_until_its_zip_changes(plain, tmp_path):
    import os

    copy = tmp_path / "m.zip"
    shutil.copy(plain / "ppo.zip", copy)
    env = gym.make(ENV_ID)
    first, second = SB3Policy(f"sb3:{copy}:ppo", env), SB3Policy(f"sb3:{copy}:ppo", env)
    assert first.model is second.model
    stat = copy.stat()
    os.utime(copy, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
    assert SB3Policy(f"sb3:{copy}:ppo", env).model is not first.model
