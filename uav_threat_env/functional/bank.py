"""The map bank: maps, routes and threat schedules of ``UAVSuddenThreat-v0`` episodes, drawn by the reference
env's own ``reset(seed=...)`` once and stored as padded numpy arrays, so that the functional core resets without
Python (a reset picks a bank row). Cached on disk as ``.npz`` (no pickle), keyed by configs and seeds.

Plain numpy: this module does not import jax.

Row ``i`` of a bank is the episode ``UAVSuddenThreatEnv(config=configs[i]).reset(seed=seeds[i])`` draws: its
obstacles (padded to the bank's largest count, ``n_obstacles`` real), start, goal, route (points, headings and
arc lengths padded to the longest route by repeating the last point, ``n_points`` real) and threat schedule
(padded with ``trigger`` = inf, ``n_threats`` real), and what the reset returns and leaves: its observation,
the route projection of the start and the threats appeared (the core's first states, not recomputed). Every
row shares the step's constants (``STEP_FIELDS`` of the configs must agree); fields that only shape the draw
(obstacle counts, threat kinds and ranges, scenario) may differ per row.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from uav_threat_env.config import EnvConfig
from uav_threat_env.env import UAVSuddenThreatEnv
from uav_threat_env.sensing import disturbances_on

#: Bump when the bank's arrays or their meaning change: old cache files are then not reused.
BANK_FORMAT = 2
#: EnvConfig fields every row of a bank must share: the step's constants (dynamics, sensing, observation,
#: rewards). The other fields only shape the draw and may differ per row.
STEP_FIELDS = ("world_size", "uav_radius", "cruise_speed", "max_speed", "max_acceleration", "max_yaw_rate", "dt",
               "goal_radius", "sensor_range", "safety_margin", "trigger_mode", "route_lookahead_points",
               "route_lookahead_spacing", "observed_obstacles", "observed_threats", "observation_range",
               "observation_speed_range", "lidar_rays", "approach_threats", "reward_progress", "reward_goal",
               "reward_collision", "reward_control", "reward_deviation", "shaping_clearance",
               "shaping_clearance_distance", "shaping_progress", "shaping_deviation", "shaping_gamma")
#: Cache directory when none is passed: ``$UAV_THREAT_BANK_CACHE``, else ``~/.cache/uav_threat_env/banks``.
CACHE_ENV = "UAV_THREAT_BANK_CACHE"


class Bank(NamedTuple):
    """Padded arrays of B episodes (float64 unless noted). K, M, T: the largest obstacle, route point and
    threat counts of the bank."""

    seeds: np.ndarray  # (B,) int64, the reset seed of each row
    obstacles: np.ndarray  # (B, K, 3) x, y, r (m); padding rows 0
    n_obstacles: np.ndarray  # (B,) int64
    start: np.ndarray  # (B, 2) m
    goal: np.ndarray  # (B, 2) m
    points: np.ndarray  # (B, M, 2) route samples (m), padded with the last one
    headings: np.ndarray  # (B, M) route tangent headings (rad), padded with the last one
    s: np.ndarray  # (B, M) arc length of each sample (m), padded with the route length
    inv_l2: np.ndarray  # (B, M) 1 / squared length of segment i (points i -> i + 1), as Route keeps it; 0 padded
    n_points: np.ndarray  # (B,) int64
    window: np.ndarray  # (B,) int64, segments the projection searches either side of its hint
    stride: np.ndarray  # (B,) int64, route samples between look-ahead points
    trigger: np.ndarray  # (B, T) route progress (m) at which each threat appears; inf padded
    spawn: np.ndarray  # (B, T, 2) centre when it appears (m)
    velocity: np.ndarray  # (B, T, 2) constant velocity (m/s)
    threat_speed: np.ndarray  # (B, T) |velocity| (math.hypot, as the env takes it for its sub-steps)
    threat_radius: np.ndarray  # (B, T) m
    dynamic: np.ndarray  # (B, T) bool
    n_threats: np.ndarray  # (B,) int64
    speed_scale: np.ndarray  # (B,) the observation's relative-velocity scale, EnvConfig.observation_speed_scale
    first_obs: np.ndarray  # (B, obs_size) float32, the observation reset returns
    first_s: np.ndarray  # (B,) route progress (m) of the start, as reset projects it
    first_cross: np.ndarray  # (B,) its signed lateral offset (m)
    first_index: np.ndarray  # (B,) int64, its route segment
    first_threats: np.ndarray  # (B,) int64, threats appeared at the reset (their triggers at or below first_s)
    configs: np.ndarray  # (B,) int64 index into ``config_json``
    config_json: np.ndarray  # uint8 bytes of a JSON list of the distinct configs' fields

    def __len__(self) -> int:
        return len(self.seeds)

    def config_list(self) -> list[EnvConfig]:
        """The distinct configs of the bank, indexed by ``configs``."""
        return [EnvConfig(**_from_json(fields)) for fields in json.loads(self.config_json.tobytes().decode())]

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self)


def build_bank(episodes: Iterable[tuple[EnvConfig, int]]) -> Bank:
    """The bank of the episodes ``(config, seed)``, each drawn by the reference env's ``reset(seed=seed)``.
    Raises ValueError naming the field when two configs differ in a ``STEP_FIELDS`` field, and for an option
    the functional core does not compute (time triggers)."""
    episodes = list(episodes)
    if not episodes:
        raise ValueError("a bank needs at least one episode, got none")
    distinct: list[EnvConfig] = []
    for config, _ in episodes:
        if not isinstance(config, EnvConfig):
            raise TypeError(f"episodes must be (EnvConfig, seed) pairs, got a {type(config).__name__}")
        if config not in distinct:
            distinct.append(config)
    check_compatible(distinct)
    envs = [UAVSuddenThreatEnv(config=c) for c in distinct]
    rows = []
    for config, seed in episodes:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seeds must be integers >= 0, got {seed!r}")
        env = envs[distinct.index(config)]
        obs, _ = env.reset(seed=int(seed))  # and the state it leaves (this package's env: its own fields)
        first = (obs, env.route_s, env.cross_track, env._route_index, env._next_threat)
        rows.append((distinct.index(config), int(seed), env.world, env.schedule, first))
    return _pad(rows, distinct)


def check_compatible(configs: Sequence[EnvConfig]) -> None:
    """ValueError naming the first ``STEP_FIELDS`` field on which the configs differ, or an option the core
    does not compute."""
    first = configs[0]
    for config in configs[1:]:
        for name in STEP_FIELDS:
            if getattr(config, name) != getattr(first, name):
                raise ValueError(f"one bank holds episodes of one set of step constants; EnvConfig.{name} differs: "
                                 f"{getattr(first, name)!r} and {getattr(config, name)!r}")
    for disturbed in filter(None, map(disturbances_on, configs)):
        raise ValueError(f"the functional core does not compute the wind and sensing options {', '.join(disturbed)}; "
                         "leave them off")
    if first.trigger_mode != "progress":
        raise ValueError(f"EnvConfig.trigger_mode={first.trigger_mode!r}: the functional core computes 'progress' "
                         "triggers only (a 'time' trigger places its threat from the UAV's progress when it fires)")


def _pad(rows: list, configs: list[EnvConfig]) -> Bank:
    b = len(rows)
    k = max(len(w.obstacles) for _, _, w, _, _ in rows)
    m = max(len(w.route.points) for _, _, w, _, _ in rows)
    t = max(len(s) for _, _, _, s, _ in rows)
    z = np.zeros
    out = dict(seeds=z(b, np.int64), obstacles=z((b, k, 3)), n_obstacles=z(b, np.int64), start=z((b, 2)),
               goal=z((b, 2)), points=z((b, m, 2)), headings=z((b, m)), s=z((b, m)), inv_l2=z((b, m)),
               n_points=z(b, np.int64), window=z(b, np.int64), stride=z(b, np.int64), trigger=np.full((b, t), np.inf),
               spawn=z((b, t, 2)), velocity=z((b, t, 2)), threat_speed=z((b, t)), threat_radius=z((b, t)),
               dynamic=z((b, t), bool), n_threats=z(b, np.int64), speed_scale=z(b),
               first_obs=np.stack([first[0] for *_, first in rows]).astype(np.float32), first_s=z(b),
               first_cross=z(b), first_index=z(b, np.int64), first_threats=z(b, np.int64), configs=z(b, np.int64))
    for i, (c, seed, world, schedule, first) in enumerate(rows):
        cfg = configs[c]
        route = world.route
        n, nk, nt = len(route.points), len(world.obstacles), len(schedule)
        out["seeds"][i], out["configs"][i] = seed, c
        out["obstacles"][i, :nk], out["n_obstacles"][i] = world.obstacles, nk
        out["start"][i], out["goal"][i] = world.start, world.goal
        out["points"][i, :n], out["points"][i, n:] = route.points, route.points[-1]
        out["headings"][i, :n], out["headings"][i, n:] = route.headings, route.headings[-1]
        out["s"][i, :n], out["s"][i, n:] = route.s, route.s[-1]
        d = np.diff(route.points, axis=0)  # Route.__post_init__'s segment table, computed as it computes it
        out["inv_l2"][i, : n - 1] = 1.0 / np.maximum(np.einsum("ij,ij->i", d, d), np.finfo(float).tiny)
        out["n_points"][i] = n
        spacing = route.length / (n - 1)  # env._start_episode's projection window and look-ahead stride
        out["window"][i] = math.ceil(cfg.max_speed * cfg.dt / spacing) + 2
        out["stride"][i] = max(1, round(cfg.route_lookahead_spacing / spacing))
        out["trigger"][i, :nt] = schedule.trigger
        out["spawn"][i, :nt], out["velocity"][i, :nt] = schedule.spawn, schedule.velocity
        out["threat_speed"][i, :nt] = [math.hypot(*v) for v in schedule.velocity.tolist()]
        out["threat_radius"][i, :nt], out["dynamic"][i, :nt] = schedule.radius, schedule.dynamic
        out["n_threats"][i] = nt
        out["first_s"][i], out["first_cross"][i], out["first_index"][i], out["first_threats"][i] = first[1:]
        out["speed_scale"][i] = cfg.observation_speed_scale
    text = json.dumps([_to_json(dataclasses.asdict(c)) for c in configs], sort_keys=True)
    return Bank(**out, config_json=np.frombuffer(text.encode(), dtype=np.uint8).copy())


def _to_json(fields: dict) -> dict:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in fields.items()}


def _from_json(fields: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}


def bank_key(episodes: Sequence[tuple[EnvConfig, int]]) -> str:
    """A hex digest of the bank format, the configs and the seeds: the cache file's name."""
    digest = hashlib.sha256(f"uav-bank-{BANK_FORMAT}".encode())
    for config, seed in episodes:
        digest.update(json.dumps(_to_json(dataclasses.asdict(config)), sort_keys=True).encode())
        digest.update(str(int(seed)).encode())
    return digest.hexdigest()[:24]


def default_cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "uav_threat_env" / "banks")


def cached_bank(episodes: Iterable[tuple[EnvConfig, int]], cache_dir: str | os.PathLike | None = None,
                verbose: bool = False) -> Bank:
    """The bank of ``episodes``, loaded from ``cache_dir/bank-<key>.npz`` when built before, else built and
    written there (atomically: a temporary file renamed into place). Loading never unpickles."""
    episodes = list(episodes)
    directory = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = directory / f"bank-{bank_key(episodes)}.npz"
    if path.exists():
        return load_bank(path)
    start = time.perf_counter()
    bank = build_bank(episodes)
    save_bank(bank, path)
    if verbose:
        print(f"built a bank of {len(bank)} episodes in {time.perf_counter() - start:.1f} s "
              f"({bank.nbytes / 1e6:.1f} MB): {path}")
    return bank


def save_bank(bank: Bank, path: str | os.PathLike) -> None:
    """Write ``bank`` to ``path`` (.npz) atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **bank._asdict())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_bank(path: str | os.PathLike) -> Bank:
    """A bank written by ``save_bank`` (``allow_pickle=False``); ValueError naming the missing arrays."""
    with np.load(path, allow_pickle=False) as data:
        missing = [name for name in Bank._fields if name not in data.files]
        if missing:
            raise ValueError(f"{path} is not a bank of format {BANK_FORMAT}: it lacks {missing}")
        return Bank(**{name: data[name] for name in Bank._fields})
