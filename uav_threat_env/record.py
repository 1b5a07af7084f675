"""Episode rollouts to GIF: `record_episode` and its command line.

    python -m uav_threat_env.record --policy random --seed 3 --out docs/episode.gif
    python -m uav_threat_env.record --policy route-follow --seed 3 --threats dynamic --size 300 --out ep.gif
    python -m uav_threat_env.record --policy mypkg.planners:MyPolicy --set num_obstacles=20 --out ep.gif

One frame is captured after reset and one after every env step, drawn by this module's own rgb_array
`Renderer` (so any env works, whatever its ``render_mode``), and written with Pillow: one GIF frame per
step, ``1000 / render_fps`` ms each, looping forever. A policy is anything with Stable-Baselines3's
``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``.

Policies on the command line (``--policy``): the benchmark's names, resolved by ``baselines.benchmark``
(imported lazily, only for these names): ``random`` (seeded by ``--seed``), ``route-follow``, ``paper``,
``paper-literal`` and trained models ``sb3:PATH.zip[:ALGO][:STATS.pkl]`` (see ``baselines.sb3_policy``;
torch is set to one thread); or any ``module:Class`` import path, constructed with the env. Importing this
module imports nothing from ``baselines``. The GIF is written atomically (a temporary file renamed onto
``--out``). Bad arguments (a negative seed, an unwritable ``--out``, a policy that does not load) exit with
status 2 before the episode runs.
"""

from __future__ import annotations

import argparse
import ast
import errno
import importlib
import os
import sys
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from uav_threat_env import ENV_ID
from uav_threat_env.env import MAX_EPISODE_STEPS
from uav_threat_env.progress import progress_bar
from uav_threat_env.render import Renderer, _frame_size

#: ``--threats`` presets: (num_static_threats, num_dynamic_threats).
THREAT_PRESETS = {"static": (1, 0), "dynamic": (0, 1), "mixed": (1, 1)}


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
                    bar.set_postfix_str(base.event or ("truncated" if truncated else ""))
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
                          is_success=bool(info.get("is_success", False)), collision=info.get("collision"),
                          sim_time=float(base.time), size=(renderer.width, renderer.height),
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


def load_policy(name: str, env: gym.Env, seed: int | None = None) -> Any:
    """A policy for ``env``: a name of the benchmark (``baselines.policies.POLICIES`` or ``sb3:PATH.zip``,
    resolved by ``baselines.benchmark``, imported lazily) or an import path ``module:Class`` constructed with
    the env. Raises ``ValueError`` for an unknown name (listing the valid ones) or a model that does not
    load or fit ``env``, ``ImportError`` when a module or class cannot be imported, and ``TypeError`` when
    the import path names something that does not build a policy from the env."""
    if ":" in name and not name.startswith("sb3:"):
        module_name, _, attr = name.partition(":")
        if not module_name or not attr:
            raise ValueError(f"policy import path {name!r} must look like 'module:Class'")
        try:
            module = importlib.import_module(module_name)
        except ImportError as e:
            raise ImportError(f"policy {name!r} needs module {module_name!r}, which cannot be imported: "
                              f"{e}") from e
        try:
            factory = getattr(module, attr)
        except AttributeError:
            raise ImportError(f"policy {name!r}: module {module_name!r} has no attribute {attr!r}") from None
        if not callable(factory):
            raise TypeError(f"policy {name!r}: {module_name}.{attr} is a {type(factory).__name__}, not a class "
                            "or function that builds a policy from the env")
        try:
            policy = factory(env)
        except TypeError as e:
            raise TypeError(f"policy {name!r}: {module_name}.{attr}(env) failed: {e}") from e
        if not hasattr(policy, "predict"):
            raise TypeError(f"policy {name!r} built an object without predict(): {type(policy).__name__}")
        return policy
    benchmark = importlib.import_module("baselines.benchmark")
    benchmark.check_policy(name)
    try:
        return benchmark.build_policy(name, env, seed)
    except FileNotFoundError as e:
        raise ValueError(str(e)) from e


def _parse_set(items: list[str], parser: argparse.ArgumentParser) -> dict[str, Any]:
    overrides = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            parser.error(f"--set {item!r} must look like key=value (an EnvConfig field name)")
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text  # a bare word, e.g. dynamic_mode=along
        overrides[key.strip()] = value
    return overrides


def _parse_size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    try:
        return (int(w), int(h if sep else w))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r} must be N or WxH in pixels, e.g. 300 or "
                                         "640x480") from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_threat_env.record", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="random",
                        help="random, route-follow, paper, paper-literal, sb3:PATH.zip[:ALGO][:STATS.pkl] (as "
                             "in uav-threat-bench), or module:Class (default: random)")
    parser.add_argument("--seed", type=int, default=0, help="reset seed, >= 0 (default: 0)")
    parser.add_argument("--out", default="episode.gif", help="GIF to write (default: episode.gif)")
    parser.add_argument("--steps", type=int, default=None, help="stop after N steps (default: episode end)")
    parser.add_argument("--threats", choices=sorted(THREAT_PRESETS),
                        help="static: 1 static; dynamic: 1 moving; mixed: 1 of each (default: the env's)")
    parser.add_argument("--size", type=_parse_size, default=None,
                        help="frame size N or WxH in pixels (default: 600)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="EnvConfig override, repeatable, e.g. --set num_obstacles=20")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)

    if args.seed < 0:
        parser.error(f"--seed {args.seed} must be >= 0")
    if args.steps is not None and args.steps < 0:
        parser.error(f"--steps {args.steps} must be >= 0")
    if not args.out.lower().endswith(".gif"):
        parser.error(f"--out {args.out!r} must end in .gif")
    try:
        check_writable(args.out)
    except OSError as e:
        parser.error(f"--out {e.strerror}")
    if args.size is not None:
        try:
            _frame_size(None, *args.size)
        except ValueError as e:
            parser.error(str(e))
    overrides = _parse_set(args.overrides, parser)
    if args.threats is not None:
        overrides.setdefault("num_static_threats", THREAT_PRESETS[args.threats][0])
        overrides.setdefault("num_dynamic_threats", THREAT_PRESETS[args.threats][1])
    try:
        env = gym.make(ENV_ID, **overrides)
    except (TypeError, ValueError) as e:
        parser.error(str(e))
    try:
        try:
            policy = load_policy(args.policy, env, args.seed)
        except (ValueError, ImportError, TypeError) as e:
            parser.error(str(e))
        summary = record_episode(env, policy, args.out, seed=args.seed, max_steps=args.steps, size=args.size,
                                 progress=not args.no_progress)
    finally:
        env.close()
    end = ("success" if summary.is_success else f"collision: {summary.collision}" if summary.collision
           else "truncated" if summary.truncated else "stopped")
    print(f"wrote {summary.path}: {summary.frames} frames ({summary.steps} steps, {summary.sim_time:.1f} s), "
          f"{summary.size[0]}x{summary.size[1]} px, {summary.bytes / 1e6:.2f} MB; return "
          f"{summary.episode_return:.1f}, {end}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
