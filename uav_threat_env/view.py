"""The env's public snapshots: ``PlannerView`` (what a classical planner may know now) and ``EpisodeLog``
(what has happened in the episode so far). Both are frozen, their arrays read-only; the renderer, the
baselines and the benchmark read the env through them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uav_threat_env.arrays import readonly
from uav_threat_env.route import arc_lengths


@dataclass(frozen=True)
class PlannerView:
    """What a classical planner may know at one instant. Arrays are read-only; lengths in m, angles in rad."""

    time: float
    uav_position: np.ndarray
    uav_velocity: np.ndarray
    uav_heading: float
    uav_speed: float
    uav_radius: float
    route: np.ndarray
    """(M, 2) the smoothed global route, uniformly spaced by arc length."""
    route_s: float
    """Arc length along ``route`` of the UAV's projection (m)."""
    obstacles: np.ndarray
    """(K, 3) known obstacles x, y, r."""
    threats: np.ndarray
    """(T, 5) visible threats x, y, vx, vy, r (m, m/s); appeared and within sensor range only."""
    threat_ids: np.ndarray
    """(T,) stable index of each visible threat in the episode's schedule."""
    goal: np.ndarray
    dt: float
    cruise_speed: float
    max_speed: float
    max_acceleration: float
    max_yaw_rate: float
    world_size: float
    sensor_range: float
    route_arc: np.ndarray | None = None
    """(M,) distance along the ``route`` polyline from its start to each point (m); computed from ``route``
    when a hand-made view leaves it out."""
    threat_kinds: tuple[str, ...] | None = None
    """Per visible threat, one of ``uav_threat_env.threats.KINDS``: 'static', 'along' or 'crossing'. A
    hand-made view may leave it out: then 'static' for a threat at rest, 'moving' for one that is not."""

    def __post_init__(self) -> None:
        if self.route_arc is None:
            object.__setattr__(self, "route_arc", readonly(arc_lengths(self.route)))
        if self.threat_kinds is None:
            moving = np.asarray(self.threats)[:, 2:4].any(axis=1).tolist()
            object.__setattr__(self, "threat_kinds", tuple("moving" if m else "static" for m in moving))


@dataclass(frozen=True)
class EpisodeLog:
    """The episode so far, for rendering and analysis (not a planner's input). Arrays are read-only."""

    start: np.ndarray
    """(2,) start position (m)."""
    raw_route: np.ndarray
    """(R, 2) the A* polyline the route was smoothed from (m)."""
    trail: np.ndarray
    """(steps + 1, 2) UAV positions after reset and after each step (m)."""
    steps: int
    time: float
    """Simulated time (s)."""
    episode_return: float
    """Sum of the rewards so far."""
    event: str | None
    """What the last step brought: 'collision: <kind>', 'goal reached', 'threat appeared', or None."""
    collision: str | None
    """None, 'obstacle', 'threat' or 'boundary'."""
    min_clearance: float
    """Now: between the UAV's boundary and the nearest obstacle or visible threat boundary (m; inf if none)."""
    appear_times: np.ndarray
    """(A,) time at which each threat that has appeared did (s), in schedule order (index = threat id)."""
    threats: np.ndarray
    """(A, 5) x, y, vx, vy, r of every threat that has appeared, visible or not (m, m/s)."""
    threat_kinds: tuple[str, ...]
    """(A,) kind of each threat that has appeared."""
