"""Episode rollouts to GIF: record_episode, policy resolution and the command line (baselines.bench.record)."""

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image, ImageSequence

import uav_threat_env  # noqa: F401
from baselines.agents.policies import POLICIES, RandomPolicy, RouteFollowPolicy, make_policy
from baselines.bench.record import main
from uav_threat_env import ENV_ID
from uav_threat_env.record import record_episode


def _gif_frames(path):
    with Image.open(path) as im:
        return [(np.asarray(f.convert("RGB")), f.info.get("duration")) for f in ImageSequence.Iterator(im)], \
            im.info.get("loop")


def test_gif_has_one_frame_per_step_plus_reset_at_render_fps(tmp_path):
    env = gym.make(ENV_ID, dt=0.05)
    path = tmp_path / "random.gif"
    summary = record_episode(env, RandomPolicy(env, seed=0), path, seed=1, max_steps=12, size=(120, 100),
                             progress=False)
    frames, loop = _gif_frames(path)
    assert summary.steps == 12 and summary.frames == 13 == len(frames)
    assert frames[0][0].shape == (100, 120, 3) and summary.size == (120, 100)
    assert loop == 0 and {d for _, d in frames} == {1000 / env.unwrapped.metadata["render_fps"]}
    assert summary.bytes == path.stat().st_size and not summary.terminated
    env.close()


def test_full_episode_runs_to_its_end_and_matches_the_env(tmp_path):
    env = gym.make(ENV_ID, render_mode="rgb_array")
    summary = record_episode(env, RouteFollowPolicy(env), tmp_path / "sub" / "rf.gif", seed=11, progress=True)
    frames, _ = _gif_frames(tmp_path / "sub" / "rf.gif")
    assert summary.terminated and summary.collision == "threat" and len(frames) == summary.steps + 1
    assert summary.steps == env.unwrapped.steps and summary.sim_time == pytest.approx(env.unwrapped.time)
    # the GIF's last frame is the env's final picture (up to GIF palette quantisation)
    last = env.render().astype(int)
    assert np.abs(frames[-1][0].astype(int) - last).mean() < 3
    env.close()


def test_policy_gets_state_and_episode_start_like_sb3(tmp_path):
    calls = []

    class Recurrent:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            calls.append((state, bool(episode_start[0]), deterministic))
            return np.zeros(2, dtype=np.float32), (0 if state is None else state + 1)

    env = gym.make(ENV_ID)
    record_episode(env, Recurrent(), tmp_path / "r.gif", seed=0, max_steps=4, progress=False)
    assert calls == [(None, True, True), (0, False, True), (1, False, True), (2, False, True)]
    with pytest.raises(TypeError, match="predict"):
        record_episode(env, object(), tmp_path / "x.gif", max_steps=1)
    with pytest.raises(ValueError, match=r"\.gif"):
        record_episode(env, Recurrent(), tmp_path / "x.mp4", max_steps=1)
    env.close()


def test_records_without_tqdm(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm now raises ImportError
    env = gym.make(ENV_ID)
    summary = record_episode(env, RandomPolicy(env, 0), tmp_path / "n.gif", seed=0, max_steps=3,
                             progress=True)
    assert summary.frames == 4 and (tmp_path / "n.gif").exists()
    env.close()


def test_make_policy_resolves_names_and_import_paths_lazily():
    env = gym.make(ENV_ID)
    assert isinstance(make_policy("route-follow", env), RouteFollowPolicy)
    assert isinstance(make_policy("baselines.agents.policies:RouteFollowPolicy", env), RouteFollowPolicy)
    assert isinstance(make_policy("random", env, seed=0), RandomPolicy)
    with pytest.raises(ValueError, match=r"unknown policy 'nope'.*random, route-follow, paper"):
        make_policy("nope", env)
    with pytest.raises(ImportError, match="no_such_module_xyz"):
        make_policy("no_such_module_xyz:Policy", env)
    with pytest.raises(ImportError, match="has no attribute 'Nope'"):
        make_policy("baselines.agents.policies:Nope", env)
    with pytest.raises(ValueError, match="missing_model.zip"):
        make_policy("sb3:missing_model.zip", env)
    env.close()


def test_cli_rejects_an_unknown_policy_with_exit_2_listing_the_choices(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        main(["--policy", "nope", "--out", str(tmp_path / "x.gif")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "'nope'" in err and all(name in err for name in POLICIES)
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.parametrize("argv, message", [
    (["--set", "no_such_field=1"], "unknown EnvConfig field(s) ['no_such_field']"),
    (["--set", "num_obstacles=-1"], "EnvConfig.num_obstacles=-1 is out of range"),
    (["--set", "num_obstacles"], "must look like key=value"),
    (["--size", "10"], "width=10 is out of range"),
    (["--out", "x.png"], "must end in .gif"),
    (["--policy", "no_such_module_xyz:P"], "cannot be imported"),
    (["--seed", "-1"], "--seed -1 must be >= 0"),
    (["--policy", "os:path"], "policy 'os:path': os.path is a module, not a class or function"),
    (["--policy", "os:getcwd"], "policy 'os:getcwd': os.getcwd(env) failed"),
    (["--policy", "sb3:models/ppo_continuous.zip:sac"], "trained with 'ppo' (its metadata says so), not 'sac'"),
    (["--policy", "sb3:models/ppo_continuous.zip:bogus"], "'bogus' is neither an algorithm"),
    (["--out", "/proc/no_such_dir/e.gif"], "'/proc/no_such_dir/e.gif' cannot be written"),
    (["--out", "{tmp}/file.txt/e.gif"], "file.txt/e.gif' cannot be written"),
    (["--out", "{tmp}/folder.gif"], "folder.gif' is a folder"),
    (["--episode", "2"], "--episode needs --suite"),
    (["--suite", "multi", "--threats", "static"], "--threats and --suite both choose the threats"),
    (["--suite", "multi", "--episode", "-1"], "--episode -1 must be in [0, 100000)"),
    (["--suite", "nope"], "invalid choice: 'nope'"),
])
def test_cli_reports_bad_arguments_with_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    (tmp_path / "file.txt").write_text("")
    (tmp_path / "folder.gif").mkdir()
    monkeypatch.chdir(Path(__file__).resolve().parent.parent)  # for models/
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "x.gif")]

    def no_episode(*args, **kwargs):
        raise AssertionError("the episode ran")

    monkeypatch.setattr("baselines.bench.record.record_episode", no_episode)
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x.gif").exists()


def test_gif_is_written_atomically(tmp_path, monkeypatch):
    path = tmp_path / "ep.gif"
    path.write_bytes(b"the previous recording")

    def interrupted_save(self, fp, *args, **kwargs):
        Path(fp).write_bytes(b"GIF89a half")
        raise OSError("disk full")

    env = gym.make(ENV_ID)
    monkeypatch.setattr(Image.Image, "save", interrupted_save)
    with pytest.raises(OSError, match="disk full"):
        record_episode(env, RandomPolicy(env, 0), path, seed=0, max_steps=2, progress=False)
    assert path.read_bytes() == b"the previous recording"
    assert [p.name for p in tmp_path.iterdir()] == ["ep.gif"]
    env.close()


def test_cli_records_an_sb3_model_named_with_the_benchmark_spec(tmp_path, monkeypatch):
    monkeypatch.chdir(Path(__file__).resolve().parent.parent)
    out = tmp_path / "sb3.gif"
    assert main(["--policy", "sb3:models/ppo_continuous.zip:ppo", "--threats", "mixed", "--steps", "3",
                 "--size", "80", "--no-progress", "--out", str(out)]) == 0
    frames, _ = _gif_frames(out)
    assert len(frames) == 4


def test_cli_writes_a_gif_with_threat_preset_and_overrides(tmp_path):
    out = tmp_path / "cli.gif"
    result = subprocess.run([sys.executable, "-m", "baselines.bench.record", "--policy", "route-follow",
                             "--seed", "3", "--threats", "dynamic", "--set", "dynamic_mode='crossing'",
                             "--size", "160", "--steps", "8", "--no-progress", "--out", str(out)],
                            check=False, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert f"wrote {out}: 9 frames (8 steps" in result.stdout
    frames, _ = _gif_frames(out)
    assert len(frames) == 9 and frames[0][0].shape == (160, 160, 3)


def test_env_package_never_imports_baselines():
    code = ("import sys, uav_threat_env.record, uav_threat_env.render\n"
            "assert 'baselines' not in sys.modules\n")
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr


def test_the_old_recorder_command_hands_over_to_the_new_one(tmp_path):
    out = tmp_path / "ep.gif"
    help_text = subprocess.run([sys.executable, "-m", "uav_threat_env.record", "--help"], capture_output=True,
                               text=True, timeout=60)
    assert help_text.returncode == 0 and "python -m baselines.bench.record" in help_text.stdout
    result = subprocess.run([sys.executable, "-m", "uav_threat_env.record", "--policy", "random", "--steps", "3",
                             "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert Image.open(out).n_frames == 4


def test_cli_flies_a_suite_episode_as_the_benchmark_does(tmp_path, monkeypatch):
    """--suite/--episode give the benchmark's env settings and seed: the same first observation."""
    from baselines.bench.suites import SUITES

    seen = {}

    def first_reset(env, policy, path, seed, **kwargs):
        seen["obs"], _ = env.reset(seed=seed)
        seen["config"] = env.unwrapped.config
        raise SystemExit(0)

    monkeypatch.setattr("baselines.bench.record.record_episode", first_reset)
    with pytest.raises(SystemExit):
        main(["--policy", "route-follow", "--suite", "crossing", "--episode", "4", "--out", str(tmp_path / "c.gif")])
    suite = SUITES["crossing"]
    env = gym.make(ENV_ID, **suite.env_kwargs(4))
    expected, _ = env.reset(seed=suite.seeds(5)[4])
    np.testing.assert_array_equal(seen["obs"], expected)
    assert seen["config"].num_dynamic_threats == suite.overrides["num_dynamic_threats"]
    env.close()
