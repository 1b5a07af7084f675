"""python -m train --resume: damaged checkpoints, finished runs, the TensorBoard log, atomic saves."""

import shutil

import numpy as np
import pytest
import torch
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from training import Crash, tiny

from baselines.agents.sb3_policy import check_model
from train import __main__ as cli
from train.trainer import NothingToTrain, save_model, train


def config(timesteps=256, extra=()):
    """PPO, 2 envs x 32-step rollouts = 64 timesteps a rollout; checkpoints every 64 (killed at 160: 64, 128)."""
    return tiny("ppo", "continuous", timesteps, n_envs=2, extra=["checkpoint.freq=64", *extra])


@pytest.fixture(scope="module")
def killed_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("killed") / "run"
    with pytest.raises(KeyboardInterrupt):
        train(config(), run, callbacks=(Crash(160, close_logger=True),))
    return run


def copy_of(run, tmp_path):
    return shutil.copytree(run, tmp_path / "run")


def flip_middle_byte(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


DAMAGE = {
    "truncated": lambda stem: stem.with_suffix(".zip").write_bytes(stem.with_suffix(".zip").read_bytes()[:500]),
    "empty": lambda stem: stem.with_suffix(".zip").write_bytes(b""),
    "flipped-byte": lambda stem: flip_middle_byte(stem.with_suffix(".zip")),
    "no-normalisation": lambda stem: [stem.with_name(f"{stem.name}.vecnormalize.{x}").unlink() for x in ("npz", "pkl")],
    "truncated-normalisation": lambda stem: stem.with_name(stem.name + ".vecnormalize.npz").write_bytes(b"PK\x03"),
    "statistics-of-another-shape": lambda stem: np.savez(stem.with_name(stem.name + ".vecnormalize.npz"), **{
        **np.load(stem.with_name(stem.name + ".vecnormalize.npz")), "obs_mean": np.zeros(3), "obs_var": np.ones(3)}),
}


@pytest.mark.parametrize("damage", DAMAGE)
def test_resume_falls_back_past_a_damaged_newest_checkpoint(damage, killed_run, tmp_path, capsys):
    run = copy_of(killed_run, tmp_path)
    DAMAGE[damage](run / "checkpoints" / "model_128_steps")
    model = train(config(), run, resume=True)
    err = capsys.readouterr().err
    assert f"skipping checkpoint {run / 'checkpoints' / 'model_128_steps.zip'}" in err
    assert f"resuming from {run / 'checkpoints' / 'model_64_steps.zip'}, the newest intact checkpoint" in err
    assert model.num_timesteps == 256
    sessions = yaml.safe_load((run / "summary.yaml").read_text())["sessions"]
    assert sessions[-1]["start_timesteps"] == 64


def test_resume_with_no_intact_checkpoint_changes_nothing(killed_run, tmp_path, capsys):
    run = copy_of(killed_run, tmp_path)
    for stem in ("model_64_steps", "model_128_steps"):
        DAMAGE["empty"](run / "checkpoints" / stem)
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--resume", "--out", str(run)])
    assert exit_info.value.code == 2
    assert "can be resumed (model_128_steps.zip: " in capsys.readouterr().err
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before


@pytest.mark.parametrize("timesteps", [None, 64])
def test_resume_with_nothing_left_to_train_leaves_the_run_as_it_is(timesteps, tmp_path, capsys):
    run = tmp_path / "run"
    train(config(128), run)
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    with pytest.raises(NothingToTrain):
        train(config(128 if timesteps is None else timesteps), run, resume=True)
    cli.main(["--resume", "--out", str(run), *([] if timesteps is None else ["--timesteps", str(timesteps)])])
    err = capsys.readouterr().err
    assert "nothing is left to train" in err and "model_128_steps.zip is at 128 timesteps" in err
    assert "mean reward" not in err
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before


def test_resume_with_nothing_left_to_train_and_no_final_model_names_the_checkpoint(tmp_path):
    run = tmp_path / "run"
    train(config(128), run)
    (run / "model.zip").unlink()
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    checkpoint = run / "checkpoints" / "model_128_steps.zip"
    with pytest.raises(NothingToTrain, match=f"the checkpoint is the model .python -m train.export {checkpoint} "):
        train(config(128), run, resume=True)
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before
    assert check_model(checkpoint)["vecnormalize"] == "model_128_steps.vecnormalize.npz"


def scalar_steps(run):
    """{tag: steps} of the run's TensorBoard scalars, as TensorBoard reads them."""
    events = EventAccumulator(str(run / "tb" / "run_1"))
    events.Reload()
    return {tag: [event.step for event in events.Scalars(tag)] for tag in events.Tags()["scalars"]}


def test_tensorboard_log_continues_at_the_checkpoint(tmp_path):
    # checkpoints every 128 (rollouts of 64): killed at 200 after logging 64, 128 and 192, resumed from 128
    run = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        train(config(extra=["checkpoint.freq=128"]), run, callbacks=(Crash(200, close_logger=True),))
    assert scalar_steps(run)["time/fps"] == [64, 128, 192]
    # TensorBoard reads a folder's event files in name order, which starts with the writer's start time in
    # seconds: date the killed session back, as a real restart is seconds later and in another process
    (killed,) = (run / "tb" / "run_1").iterdir()
    parts = killed.name.split(".")  # events.out.tfevents.<time>.<host>.<pid>.<n>
    parts[3] = f"{int(parts[3]) - 60:010d}"
    killed.rename(killed.with_name(".".join(parts)))
    train(config(extra=["checkpoint.freq=128"]), run, resume=True)
    steps = scalar_steps(run)
    assert steps["time/fps"] == [64, 128, 192, 256]  # once a rollout: the killed session's 192 dropped
    assert all(found == sorted(found) for found in steps.values())


def test_a_failing_save_keeps_the_previous_model_and_statistics(tmp_path, monkeypatch):
    from stable_baselines3.common.vec_env import VecNormalize

    run = tmp_path / "run"
    model = train(config(64, extra=["checkpoint.freq=0"]), run)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.name.startswith("model.")}

    def killed_while_writing(self, path):
        with open(path, "wb") as f:
            f.write(b"\x80\x04 half a pickle")
        raise KeyboardInterrupt("killed")

    monkeypatch.setattr(VecNormalize, "save", killed_while_writing)
    with pytest.raises(KeyboardInterrupt):
        save_model(model, run / "model")
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.name.startswith("model.")} == before


class Threads(BaseCallback):
    def __init__(self):
        super().__init__()
        self.seen = []

    def _on_training_start(self):
        self.seen.append(torch.get_num_threads())

    def _on_step(self):
        return True


def test_training_runs_with_the_configured_torch_threads(tmp_path):
    threads = Threads()
    torch.set_num_threads(2)
    try:
        train(config(64, extra=["torch_threads=1"]), tmp_path / "run", callbacks=(threads,))
    finally:
        torch.set_num_threads(1)
    assert threads.seen == [1]
