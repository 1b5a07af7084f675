"""Preset scenarios after the paper's figures: two fixed global maps, a static sudden threat on the route,
and (Fig. 17-18) a moving threat on the UAV's left or right.

The paper's maps are 10 × 10 units with small round obstacles (Figs. 22-25); we do not have their
coordinates, so these maps are drawn to resemble them at 10 m per unit: start and target in opposite
corners, a handful of round obstacles the A* route bends around. The static threat sits centred on the
route (the cluster is then symmetric about it, as in Figs. 5-6); the moving threat flies head-on along
the route tangent (section 3.4), offset to one side so that it sweeps across the candidates of that
side, and appears with the static threat. ``gym.make(..., scenario="paper-1-left")`` selects one.

Plain data: this module imports nothing from the package. ``uav_threat_env.world.scenario_for`` checks a
config's scenario, ``scenario_world`` builds its map and ``uav_threat_env.threats.preset_specs`` its threats.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Map fields a scenario fixes; setting them together with ``scenario`` is an error.
FIXED_FIELDS = ("world_size", "num_obstacles", "obstacle_radius_range", "num_static_threats",
                "num_dynamic_threats", "threat_radius_range")


@dataclass(frozen=True)
class PaperMap:
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...]


PAPER_MAPS = {
    1: PaperMap(start=(8.0, 8.0), goal=(92.0, 90.0), obstacles=(
        (22.0, 30.0, 5.0), (40.0, 22.0, 6.0), (35.0, 50.0, 5.5), (62.0, 40.0, 6.0), (55.0, 70.0, 5.0),
        (78.0, 62.0, 5.5), (80.0, 25.0, 4.5), (25.0, 75.0, 5.0))),
    2: PaperMap(start=(8.0, 20.0), goal=(92.0, 80.0), obstacles=(
        (25.0, 18.0, 5.0), (30.0, 42.0, 6.0), (50.0, 30.0, 5.0), (52.0, 58.0, 6.5), (72.0, 45.0, 5.0),
        (70.0, 78.0, 5.5), (88.0, 60.0, 4.0), (15.0, 60.0, 5.0))),
}
#: Route fraction at which the threats of a scenario appear, and their distances ahead (m).
TRIGGER_FRACTION = 0.35
STATIC_AHEAD = 20.0
STATIC_RADIUS = 3.0
MOVING_RADIUS = 2.0
MOVING_SPEED = 4.0
MOVING_LEAD = 18.0
MOVING_LATERAL = 6.5
"""Side offset of the moving threat's track (m): clear of the route, across the side's candidates."""


@dataclass(frozen=True)
class PresetThreat:
    """One threat of a scenario, relative to its route: ``uav_threat_env.threats.ThreatSpec``'s fields, with
    the trigger as a fraction of the route's length."""

    kind: str
    trigger_fraction: float
    distance: float
    radius: float
    lateral: float = 0.0
    speed: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A fixed map and its threats. ``side`` None: the static threat alone; +1 / -1: a moving threat on
    the UAV's left / right as well."""

    map_id: int
    side: int | None

    @property
    def paper_map(self) -> PaperMap:
        return PAPER_MAPS[self.map_id]

    def obstacles(self) -> np.ndarray:
        return np.array(self.paper_map.obstacles, dtype=np.float64)

    @property
    def threats(self) -> tuple[PresetThreat, ...]:
        """The static threat, then the moving one when ``side`` is set."""
        static = PresetThreat("static", TRIGGER_FRACTION, STATIC_AHEAD, STATIC_RADIUS)
        if self.side is None:
            return (static,)
        return (static, PresetThreat("along", TRIGGER_FRACTION, MOVING_LEAD, MOVING_RADIUS,
                                     lateral=self.side * MOVING_LATERAL, speed=MOVING_SPEED))


SCENARIOS = {
    **{f"paper-{m}": Scenario(m, None) for m in PAPER_MAPS},
    **{f"paper-{m}-{name}": Scenario(m, side) for m in PAPER_MAPS for name, side in (("left", 1), ("right", -1))},
}
