"""Callbacks of a training run: evaluation on the fixed suite (success rate included), checkpoints
that a resumed run can continue from exactly, and a progress bar that ends where training ends."""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback, ProgressBarCallback

from train.config import numbered_files

CHECKPOINT_NAME = re.compile(r"^model_(\d+)_steps\.zip$")


def checkpoint_stem(directory: Path, steps: int) -> Path:
    """``directory/model_<steps>_steps``: the zip, ``.vecnormalize.npz`` / ``.pkl`` and ``.replay_buffer.npz``
    share it."""
    return Path(directory) / f"model_{steps}_steps"


def checkpoints(directory: Path) -> list[tuple[int, Path]]:
    """(timesteps, zip path) of the complete checkpoints in ``directory``, oldest first."""
    return numbered_files(directory, CHECKPOINT_NAME)


class SuiteEvalCallback(EvalCallback):
    """``EvalCallback`` every ``every`` timesteps (counted in timesteps, so a resumed run keeps the
    schedule) on the eval env's fixed seed list, rewound before each evaluation, and once more at the end
    of training. ``evaluations.npz`` gets ``successes`` from the env's ``info["is_success"]``; on resume
    the earlier evaluations (up to the checkpoint) are kept."""

    def __init__(self, eval_env, every: int, n_eval_episodes: int, log_path: str | Path,
                 resume_from: int | None = None) -> None:
        super().__init__(eval_env, n_eval_episodes=n_eval_episodes, eval_freq=1, log_path=str(log_path),
                         deterministic=True, verbose=0, warn=False)
        self.every = every
        self._last_eval = None
        if resume_from is not None:
            self._restore(Path(log_path) / "evaluations.npz", resume_from)

    def _restore(self, path: Path, up_to: int) -> None:
        if not path.is_file():
            return
        try:
            with np.load(path) as archive:
                saved = {key: archive[key] for key in archive.files}
        except Exception as error:  # damaged, e.g. by a kill during np.savez
            kept = path.with_name(path.stem + ".damaged.npz")
            os.replace(path, kept)
            print(f"--resume: cannot read {path} ({type(error).__name__}: {error}); moved it to {kept.name}, "
                  "the evaluation log starts afresh", file=sys.stderr)
            return
        keep = saved["timesteps"] <= up_to
        self.evaluations_timesteps = [int(t) for t in saved["timesteps"][keep]]
        self.evaluations_results = [list(r) for r in saved["results"][keep]]
        self.evaluations_length = [list(n) for n in saved["ep_lengths"][keep]]
        if "successes" in saved:
            self.evaluations_successes = [list(s) for s in saved["successes"][keep]]

    def _init_callback(self) -> None:
        super()._init_callback()
        self._last_eval = self.model.num_timesteps

    def _on_step(self) -> bool:
        if self.every > 0 and self.num_timesteps // self.every > self._last_eval // self.every:
            return self._evaluate()
        return True

    def _evaluate(self) -> bool:
        self._last_eval = self.num_timesteps
        self.eval_env.env_method("rewind")
        return super()._on_step()  # eval_freq=1: the parent evaluates on every call it gets

    def _on_training_end(self) -> None:
        self.num_timesteps = self.model.num_timesteps
        if self.num_timesteps != self._last_eval or not self.evaluations_timesteps:
            self._evaluate()

    @property
    def last_success_rate(self) -> float | None:
        return float(np.mean(self.evaluations_successes[-1])) if self.evaluations_successes else None


class RolloutCheckpointCallback(CheckpointCallback):
    """``CheckpointCallback`` that saves at the start of a rollout, after the previous update, whenever
    ``save_freq`` timesteps have passed — so a checkpoint's weights have learnt from every timestep it
    counts, and a resumed run reaches exactly the uninterrupted run's total. Saves the replay buffer
    (off-policy; only the newest ``keep_replay_buffers`` are kept) and the VecNormalize statistics next to
    the zip, which is written last (atomically): a zip on disk is a complete checkpoint. ``save`` writes
    one model zip with its metadata (``train.trainer.save_model``)."""

    def __init__(self, save_freq: int, save_path: str | Path, save: Callable, keep_replay_buffers: int = 1,
                 verbose: int = 0) -> None:
        super().__init__(save_freq=max(save_freq, 1), save_path=str(save_path), name_prefix="model",
                         save_replay_buffer=True, save_vecnormalize=True, verbose=verbose)
        self.every = save_freq
        self.keep_replay_buffers = keep_replay_buffers
        self._save = save
        self._last_save = 0

    def _init_callback(self) -> None:
        super()._init_callback()
        self._last_save = self.model.num_timesteps

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        steps = self.model.num_timesteps
        if self.every > 0 and steps // self.every > self._last_save // self.every:
            self.save_now()

    def save_now(self) -> Path:
        steps = self.model.num_timesteps
        self._last_save = steps
        path = self._save(self.model, checkpoint_stem(Path(self.save_path), steps), replay_buffer=True)
        self._prune_replay_buffers()
        if self.verbose >= 1:
            print(f"Saving model checkpoint to {path}")
        return path

    def _prune_replay_buffers(self) -> None:
        buffers = sorted((int(m.group(1)), p) for p in Path(self.save_path).glob("model_*_steps.replay_buffer.*")
                         if (m := re.match(r"model_(\d+)_steps\.replay_buffer\.(npz|pkl)$", p.name)))
        for _, path in buffers[: max(0, len(buffers) - self.keep_replay_buffers)]:
            os.remove(path)


class TrainingProgressBar(ProgressBarCallback):
    """SB3's progress bar counting from the model's timesteps to ``end``, the count training really ends at
    (``train.trainer.planned_timesteps``: whole rollouts), instead of to the requested total, which a PPO
    run overshoots (``6,144/5,000``)."""

    def __init__(self, end: int) -> None:
        super().__init__()
        self.end = end

    def _on_training_start(self) -> None:
        from stable_baselines3.common import callbacks

        self.pbar = callbacks.tqdm(total=self.end - self.model.num_timesteps)
