"""The sudden-threat schedule: when and where each threat appears, and how it moves afterwards.

The whole schedule is drawn at reset from the env's ``np_random``; a threat does not exist for the agent
until its trigger fires (route progress in metres, or time in seconds), after which it is a circle that
stays put (static) or moves at constant velocity (dynamic). Every threat is placed so that a UAV that keeps
flying its route at cruise speed would collide with it:

* static: centre on the route ``ahead`` metres past the trigger point, offset sideways by at most
  ``static_lateral_fraction`` of its radius, and only where a gap for the UAV exists on at least one side;
* dynamic, ``along`` (the paper's section 3.4): moving head-on along the route tangent at the meeting point,
  its centre offset to the UAV's left or right by less than the radius sum;
* dynamic, ``crossing``: moving across the route from the left or the right, at ``crossing_angle_range`` to the
  route tangent at the meeting point (perpendicular by default); both reach the meeting point when a cruising
  route-follower does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uav_threat_env.arrays import readonly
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
    specs: tuple = ()
    """The ``ThreatSpec`` of each threat. With time triggers the env places a threat from the UAV's actual
    route progress when it fires, so ``spawn`` and ``velocity`` hold for a cruising UAV only."""

    def __len__(self) -> int:
        return len(self.radius)

    @property
    def dynamic(self) -> np.ndarray:
        """(T,) True for moving threats."""
        return np.array([k != "static" for k in self.kind], dtype=bool)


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


@dataclass(frozen=True)
class ThreatSpec:
    """One threat before placement: when it appears and where, relative to the route."""

    kind: str
    """One of ``KINDS``."""
    s_trigger: float
    """Route arc length at which it appears (m); time triggers use s_trigger / cruise_speed."""
    distance: float
    """Arc distance past the trigger point where it sits (static) or meets a cruising UAV (moving) (m)."""
    radius: float
    """Radius (m)."""
    lateral: float = 0.0
    """Signed offset of its centre from the route at that point, left positive (m); 0 for crossing."""
    speed: float = 0.0
    """Speed (m/s); 0 for static."""
    side: float = 0.0
    """Crossing threats: +1 comes from the route's left, -1 from its right."""
    angle: float = math.pi / 2
    """Crossing threats: angle between the velocity and the route tangent at the meeting point (rad); below
    π/2 the threat moves the UAV's way, above it against it."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"ThreatSpec.kind={self.kind!r}; valid: {KINDS}")
        if self.kind == "crossing" and self.side not in (1.0, -1.0):
            raise ValueError(f"ThreatSpec.side={self.side!r} for a crossing threat; valid: +1 (from the left), -1")


def place(spec: ThreatSpec, route: Route, cruise_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(spawn centre, velocity) of a threat: static ones sit at the point; moving ones are placed so that
    they reach it (offset by ``lateral``) when a UAV cruising along the route from the trigger point does."""
    s_hit = spec.s_trigger + spec.distance
    point = route.point_at(s_hit)
    tangent = route.tangent_at(s_hit)
    normal = _normal(tangent)
    meet = point + normal * spec.lateral
    if spec.kind == "static":
        return meet, np.zeros(2)
    if spec.kind == "along":
        velocity = -spec.speed * tangent
    elif spec.angle == math.pi / 2:  # perpendicular, computed as it always was (bit for bit)
        velocity = -spec.speed * (spec.side * normal)
    else:
        velocity = spec.speed * (math.cos(spec.angle) * tangent - math.sin(spec.angle) * spec.side * normal)
    return meet - velocity * (spec.distance / cruise_speed), velocity


def _draw_spec(cfg: EnvConfig, rng: np.random.Generator, route: Route, obstacles: np.ndarray,
               goal: np.ndarray, kind: str, s_trigger: float) -> ThreatSpec | None:
    """One threat's random parameters, or None when this draw does not fit the map."""
    radius = rng.uniform(*cfg.threat_radius_range)
    ahead = cfg.static_ahead_range if kind == "static" else cfg.dynamic_lead_range
    distance = rng.uniform(*ahead)
    s_hit = s_trigger + distance
    if s_hit > route.length:
        return None
    point = route.point_at(s_hit)
    if np.linalg.norm(point - goal) < radius + cfg.goal_radius + cfg.uav_radius + GOAL_KEEP_FREE:
        return None
    if kind == "static":
        lateral = rng.uniform(-1.0, 1.0) * cfg.static_lateral_fraction * radius
        normal = _normal(route.tangent_at(s_hit))
        if not _has_side_gap(cfg, point + normal * lateral, radius, normal, obstacles):
            return None
        return ThreatSpec(kind, s_trigger, distance, radius, lateral=lateral)
    side = 1.0 if rng.random() < 0.5 else -1.0
    speed = rng.uniform(*cfg.dynamic_speed_range)
    if kind == "along":
        lateral = side * rng.uniform(0.2, 0.6) * (radius + cfg.uav_radius)
        return ThreatSpec(kind, s_trigger, distance, radius, lateral=lateral, speed=speed)
    low, high = cfg.crossing_angle_range
    angle = low if low == high else rng.uniform(low, high)  # no draw for a fixed angle: defaults draw as before
    return ThreatSpec(kind, s_trigger, distance, radius, speed=speed, side=side, angle=angle)


def _kinds(cfg: EnvConfig, rng: np.random.Generator) -> list[str]:
    """The kinds of the episode's threats; 'mixed' draws along or crossing per moving threat."""
    dynamic = []
    for _ in range(cfg.num_dynamic_threats):
        if cfg.dynamic_mode == "mixed":
            dynamic.append("along" if rng.random() < 0.5 else "crossing")
        else:
            dynamic.append(cfg.dynamic_mode)
    return ["static"] * cfg.num_static_threats + dynamic


def draw_schedule(cfg: EnvConfig, rng: np.random.Generator, route: Route, obstacles: np.ndarray,
                  goal: np.ndarray) -> ThreatSchedule | None:
    """The episode's threats, or None when some threat finds no valid placement (the caller redraws)."""
    kinds = _kinds(cfg, rng)
    rng.shuffle(kinds)
    fractions = np.sort(rng.uniform(*cfg.trigger_progress_range, size=len(kinds)))
    specs = []
    for kind, fraction in zip(kinds, fractions):
        for _ in range(PLACEMENT_ATTEMPTS):
            spec = _draw_spec(cfg, rng, route, obstacles, goal, kind, fraction * route.length)
            if spec is not None:
                specs.append(spec)
                break
        else:
            return None
    return schedule_from_specs(cfg, route, specs)


def preset_specs(threats, route_length: float) -> list[ThreatSpec]:
    """The specs of a scenario's ``uav_threat_env.scenarios.PresetThreat``s on a route ``route_length`` m long."""
    return [ThreatSpec(t.kind, t.trigger_fraction * route_length, t.distance, t.radius, lateral=t.lateral,
                       speed=t.speed) for t in threats]


def schedule_from_specs(cfg: EnvConfig, route: Route, specs: list[ThreatSpec]) -> ThreatSchedule:
    """The schedule of given threats, ordered by trigger."""
    specs = sorted(specs, key=lambda spec: spec.s_trigger)
    placed = [place(spec, route, cfg.cruise_speed) for spec in specs]
    s_trigger = np.array([spec.s_trigger for spec in specs])
    trigger = s_trigger if cfg.trigger_mode == "progress" else s_trigger / cfg.cruise_speed
    side = [spec.side if spec.kind == "crossing" else float(np.sign(spec.lateral)) for spec in specs]
    return ThreatSchedule(trigger=readonly(trigger), trigger_mode=cfg.trigger_mode,
                          kind=tuple(spec.kind for spec in specs), side=readonly(side),
                          spawn=readonly(np.reshape([p[0] for p in placed], (-1, 2))),
                          velocity=readonly(np.reshape([p[1] for p in placed], (-1, 2))),
                          radius=readonly([spec.radius for spec in specs]), specs=tuple(specs))
