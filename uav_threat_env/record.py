"""Episode rollouts to GIF: ``record_episode(env, policy, path)``.

One frame is captured after reset and one after every env step, drawn by this module's own rgb_array
`Renderer` from the env's public snapshots (so any env works, whatever its ``render_mode``), and written
with Pillow: one GIF frame per step, ``1000 / render_fps`` ms each, looping forever. A policy is anything
with Stable-Baselines3's ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action,
state)``. The GIF is written atomically (a temporary file renamed onto the path). The command line that
resolves policies by name is ``python -m baselines.bench.record``.
"""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from uav_threat_env.env import MAX_EPISODE_STEPS
from uav_threat_env.progress import progress_bar
from uav_threat_env.render import Renderer


@dataclass(frozen=True)
class EpisodeSummary:
    """What `record_episode` wrote and how the episode went."""

    path: str
    seed: int | None
    steps: int
    frames: int
    episode_return: float
    terminated: bool
    truncated: bool
    is_success: bool
    collision: str | None
    sim_time: float
    """Simulated seconds flown."""
    size: tuple[int, int]
    """Frame (width, height) in pixels."""
    bytes: int
    """Size of the written file."""


def record_episode(env: gym.Env, policy: Any, path: str | os.PathLike, *, seed: int | None = None,
                   max_steps: int | None = None, size: tuple[int, int] | None = None,
                   progress: bool = True) -> EpisodeSummary:
    """Run one episode of ``policy`` in ``env`` from ``reset(seed=seed)`` and write it to the GIF ``path``.

    ``max_steps`` stops the recording early (None: until the episode terminates or is truncated, at most
    ``env.spec.max_episode_steps`` or, without a spec, ``MAX_EPISODE_STEPS`` steps). ``size`` is the frame
    (width, height) in pixels (None: the renderer's default). ``progress`` shows a tqdm bar when tqdm is
    installed. The GIF has ``steps + 1`` frames.
    """
    if not hasattr(policy, "predict"):
        raise TypeError(f"policy must have predict(obs, state=None, episode_start=None, deterministic=True), "
                        f"got {type(policy).__name__}")
    limit = max_steps if max_steps is not None else (
        getattr(env.spec, "max_episode_steps", None) or MAX_EPISODE_STEPS)
    if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < 0:
        raise ValueError(f"max_steps={max_steps!r} must be None or an integer >= 0")
    path = os.fspath(path)
    if not path.lower().endswith(".gif"):
        raise ValueError(f"path={path!r} must end in .gif (for MP4 use gymnasium's RecordVideo wrapper)")
    check_writable(path)  # before the episode, not after it
    base = env.unwrapped
    width, height = (None, None) if size is None else size
    renderer = Renderer(base.config, "rgb_array", width, height)
    from PIL import Image

    def capture() -> Any:
        # Quantised at capture: one byte per pixel held in memory, as the GIF stores it.
        return Image.fromarray(renderer.draw(base)).convert("P", palette=Image.Palette.ADAPTIVE)

    bar = (progress_bar(limit, desc=f"recording {os.path.basename(path)}", unit="step", leave=False)
           if progress else None)
    obs, info = env.reset(seed=seed)
    frames = [capture()]
    state, episode_start = None, np.ones((1,), dtype=bool)
    steps, episode_return, terminated, truncated = 0, 0.0, False, False
    try:
        while steps < limit and not (terminated or truncated):
            action, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
            episode_start = np.zeros((1,), dtype=bool)
            obs, reward, terminated, truncated, info = env.step(action)
            steps += 1
            episode_return += float(reward)
            frames.append(capture())
            if bar is not None:
                bar.update(1)
                if terminated or truncated:
                    bar.set_postfix_str(base.episode_log().event or ("truncated" if truncated else ""))
    finally:
        if bar is not None:
            bar.close()
    duration_ms = 1000.0 / (base.metadata.get("render_fps") or 1.0 / base.config.dt)
    tmp = _temporary(path)
    try:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=duration_ms, loop=0)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return EpisodeSummary(path=path, seed=seed, steps=steps, frames=len(frames),
                          episode_return=episode_return, terminated=bool(terminated),
                          truncated=bool(truncated),
                          is_success=bool(info.get("is_success", False)), collision=info.get("collision") or None,
                          sim_time=float(base.episode_log().time), size=(renderer.width, renderer.height),
                          bytes=os.path.getsize(path))


def _temporary(path: str) -> str:
    """A file name next to ``path`` for writing it before an atomic ``os.replace``."""
    directory, name = os.path.split(path)
    return os.path.join(directory, f".{name}.{os.getpid()}.tmp")


def check_writable(path: str | os.PathLike) -> None:
    """Create the folder of ``path`` and prove a file can be written there; OSError naming ``path`` if not."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise IsADirectoryError(errno.EISDIR, f"{path!r} is a folder, not a file name")
    probe = _temporary(os.path.join(os.path.dirname(path), "write-test"))
    try:
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        with open(probe, "wb"):
            pass
    except OSError as e:
        raise OSError(e.errno, f"{path!r} cannot be written: {e.strerror or e}") from e
    finally:
        try:
            os.remove(probe)
        except OSError:
            pass


if __name__ == "__main__":
    # The command line lives a layer up, beside the policy resolver it needs; the old command hands over to it
    # as a new program (this package imports nothing from baselines).
    import sys

    os.execv(sys.executable, [sys.executable, "-m", "baselines.bench.record", *sys.argv[1:]])
