"""The sudden-threat schedule: when and where each threat appears, and how it moves afterwards.

The whole schedule is drawn at reset from the env's ``np_random``; a threat does not exist for the agent
until its trigger fires (route progress in metres, or time in seconds), after which it is a circle that
stays put (static) or moves at constant velocity (dynamic). Every threat is placed so that a UAV that keeps
flying its route at cruise speed would collide with it:

* static: centre on the route ``ahead`` metres past the trigger point, offset sideways by at most
  ``static_lateral_fraction`` of its radius, and only where a gap for the UAV exists on at least one side;
* dynamic, ``along`` (the paper's section 3.4): moving head-on along the route tangent at the meeting point,
  its centre offset to the UAV's left or right by less than the radius sum;
* dynamic, ``crossing``: moving across the route, perpendicular to it at the meeting point, from the left or
  the right; both reach the meeting point when a cruising route-follower does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uav_threat_env.config import EnvConfig
from uav_threat_env.route import Route

#: Kinds of threats, as in ``ThreatSchedule.kind``.
KINDS = ("static", "along", "crossing")
#: Attempts at drawing one threat's placement before the map is redrawn.
PLACEMENT_ATTEMPTS = 20
#: Free distance kept between a threat and the goal (m), beyond both radii.
GOAL_KEEP_FREE = 3.0


@dataclass(frozen=True)
class ThreatSchedule:
    """The threats of one episode, ordered by trigger. Arrays are read-only, length T."""

    trigger: np.ndarray
    """Route progress (m) or time (s) at which each threat appears, per ``trigger_mode``."""
    trigger_mode: str
    kind: tuple[str, ...]
    """Per threat, one of ``KINDS``."""
    side: np.ndarray
    """+1 when the threat comes from / sits on the route's left, -1 right, 0 for a centred static one."""
    spawn: np.ndarray
    """(T, 2) centre at the moment of appearance (m)."""
    velocity: np.ndarray
    """(T, 2) constant velocity (m/s); zero for static threats."""
    radius: np.ndarray
    """(T,) radius (m)."""

    def __len__(self) -> int:
        return len(self.radius)

    @property
    def dynamic(self) -> np.ndarray:
        """(T,) True for moving threats."""
        return np.array([k != "static" for k in self.kind], dtype=bool)


def _readonly(array) -> np.ndarray:
    array = np.array(array, dtype=np.float64)
    array.flags.writeable = False
    return array


def _normal(tangent: np.ndarray) -> np.ndarray:
    """Left normal of a unit tangent."""
    return np.array([-tangent[1], tangent[0]])


def _has_side_gap(cfg: EnvConfig, centre: np.ndarray, radius: float, normal: np.ndarray,
                  obstacles: np.ndarray) -> bool:
    """True when the UAV fits past the threat on at least one side, clear of obstacles and the map edge."""
    gap = cfg.route_clearance
    probes = centre + np.outer([1.0, -1.0], normal) * (radius + gap)
    inside = np.all((probes >= gap) & (probes <= cfg.world_size - gap), axis=1)
    if len(obstacles):
        dist = np.linalg.norm(probes[:, None, :] - obstacles[None, :, :2], axis=2) - obstacles[None, :, 2]
        inside &= np.all(dist >= gap, axis=1)
    return bool(inside.any())


def _draw_one(cfg: EnvConfig, rng: np.random.Generator, route: Route, obstacles: np.ndarray,
              goal: np.ndarray, kind: str, s_trigger: float):
    """(spawn, velocity, radius, side) for one threat, or None when this draw does not fit."""
    radius = rng.uniform(*cfg.threat_radius_range)
    if kind == "static":
        s_hit = s_trigger + rng.uniform(*cfg.static_ahead_range)
    else:
        lead = rng.uniform(*cfg.dynamic_lead_range)
        s_hit = s_trigger + lead
    if s_hit > route.length:
        return None
    point = route.point_at(s_hit)
    tangent = route.tangent_at(s_hit)
    normal = _normal(tangent)
    if np.linalg.norm(point - goal) < radius + cfg.goal_radius + cfg.uav_radius + GOAL_KEEP_FREE:
        return None
    if kind == "static":
        lateral = rng.uniform(-1.0, 1.0) * cfg.static_lateral_fraction * radius
        centre = point + normal * lateral
        if not _has_side_gap(cfg, centre, radius, normal, obstacles):
            return None
        return centre, np.zeros(2), radius, float(np.sign(lateral))
    side = 1.0 if rng.random() < 0.5 else -1.0
    speed = rng.uniform(*cfg.dynamic_speed_range)
    time_to_meet = lead / cfg.cruise_speed
    if kind == "along":
        offset = side * rng.uniform(0.2, 0.6) * (radius + cfg.uav_radius)
        velocity = -speed * tangent
        meet = point + normal * offset
    else:
        velocity = -side * speed * normal
        meet = point
    return meet - velocity * time_to_meet, velocity, radius, side


def _kinds(cfg: EnvConfig, rng: np.random.Generator) -> list[str]:
    dynamic = ["along" if cfg.dynamic_mode == "along" else "crossing" if cfg.dynamic_mode == "crossing"
               else ("along" if rng.random() < 0.5 else "crossing") for _ in range(cfg.num_dynamic_threats)]
    return ["static"] * cfg.num_static_threats + dynamic


def draw_schedule(cfg: EnvConfig, rng: np.random.Generator, route: Route, obstacles: np.ndarray,
                  goal: np.ndarray) -> ThreatSchedule | None:
    """The episode's threats, or None when some threat finds no valid placement (the caller redraws)."""
    kinds = _kinds(cfg, rng)
    rng.shuffle(kinds)
    fractions = np.sort(rng.uniform(*cfg.trigger_progress_range, size=len(kinds)))
    spawn, velocity, radius, side = [], [], [], []
    for kind, fraction in zip(kinds, fractions):
        for _ in range(PLACEMENT_ATTEMPTS):
            placed = _draw_one(cfg, rng, route, obstacles, goal, kind, fraction * route.length)
            if placed is not None:
                break
        else:
            return None
        spawn.append(placed[0])
        velocity.append(placed[1])
        radius.append(placed[2])
        side.append(placed[3])
    s_trigger = fractions * route.length
    trigger = s_trigger if cfg.trigger_mode == "progress" else s_trigger / cfg.cruise_speed
    return ThreatSchedule(trigger=_readonly(trigger), trigger_mode=cfg.trigger_mode, kind=tuple(kinds),
                          side=_readonly(side), spawn=_readonly(np.reshape(spawn, (-1, 2))),
                          velocity=_readonly(np.reshape(velocity, (-1, 2))), radius=_readonly(radius))
