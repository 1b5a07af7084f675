"""The observation vector: its layout, its bounds, and how it is computed from the env's state.

All relative quantities are in the UAV's body frame (x forward, y left). Positions and clearances are
divided by the sensor range and clipped to [-1, 1] (things beyond the sensor range saturate); speeds are
divided by the largest possible speed; the vector is float32 and always inside its ``Box``.

See ``OBSERVATION_TABLE`` below (also in the env's class docstring).

Absent obstacles or threats (fewer than M) are all-zero rows, ``present`` = 0. Clearance is the distance
between the UAV's and the circle's boundaries (negative when they overlap).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from gymnasium import spaces

from uav_threat_env.config import EnvConfig

OBSERVATION_TABLE = """\
With K = ``route_lookahead_points``, M_o = ``observed_obstacles``, M_t = ``observed_threats`` (defaults 5, 4, 3:
62 slots):

| slots | name | meaning |
|---|---|---|
| 0 | speed | UAV speed / max_speed, in [0, 1] |
| 1, 2 | heading_error | sin, cos of (UAV heading − route tangent heading at the UAV's projection) |
| 3 | cross_track | signed distance from the route (left +) / sensor_range |
| 4 | progress | route arc length reached / route length, in [0, 1] |
| 5, 6 | goal_direction | unit vector to the goal, body frame |
| 7 | goal_distance | distance to the goal / world diagonal, in [0, 1] |
| 8 … 7+2K | route_ahead | K route points at 1…K × look-ahead spacing ahead: x, y / sensor_range |
| 8+2K … 7+2K+5M_o | obstacles | per obstacle, nearest first by clearance: x, y, clearance, radius (/ sensor_range), present |
| 8+2K+5M_o … 7+2K+5M_o+8M_t | threats | per *visible* threat, nearest first: x, y (/ sensor_range), relative vx, vy (/ (max_speed + max threat speed)), clearance, radius (/ sensor_range), dynamic (0/1), present |

"""

OBSTACLE_FEATURES = ("x", "y", "clearance", "radius", "present")
THREAT_FEATURES = ("x", "y", "vx", "vy", "clearance", "radius", "dynamic", "present")
EGO_SIZE = 8


@dataclass(frozen=True)
class ObservationLayout:
    """Sizes and scales of the observation vector for one config."""

    lookahead_points: int
    observed_obstacles: int
    observed_threats: int
    position_scale: float
    speed_scale: float
    max_speed: float
    world_diagonal: float

    @classmethod
    def from_config(cls, cfg: EnvConfig) -> ObservationLayout:
        return cls(lookahead_points=cfg.route_lookahead_points, observed_obstacles=cfg.observed_obstacles,
                   observed_threats=cfg.observed_threats, position_scale=cfg.sensor_range,
                   speed_scale=cfg.max_speed + cfg.dynamic_speed_range[1], max_speed=cfg.max_speed,
                   world_diagonal=cfg.world_size * math.sqrt(2.0))

    @property
    def route_slice(self) -> slice:
        return slice(EGO_SIZE, EGO_SIZE + 2 * self.lookahead_points)

    @property
    def obstacle_slice(self) -> slice:
        start = self.route_slice.stop
        return slice(start, start + len(OBSTACLE_FEATURES) * self.observed_obstacles)

    @property
    def threat_slice(self) -> slice:
        start = self.obstacle_slice.stop
        return slice(start, start + len(THREAT_FEATURES) * self.observed_threats)

    @property
    def size(self) -> int:
        return self.threat_slice.stop

    def space(self) -> spaces.Box:
        """The observation space: [-1, 1] everywhere, speed and progress in [0, 1]."""
        low = -np.ones(self.size, dtype=np.float32)
        low[[0, 4, 7]] = 0.0
        return spaces.Box(low=low, high=np.ones(self.size, dtype=np.float32), dtype=np.float32)

    def build(self, position: tuple[float, float], heading: float, speed: float, route_heading: float,
              cross_track: float, progress: float, goal: np.ndarray, route_ahead: np.ndarray, sensed: Sensed,
              n_obstacles: int, obstacle_rows: np.ndarray, threat_velocity: np.ndarray,
              threat_rows: np.ndarray) -> np.ndarray:
        """The observation for one state. ``route_ahead`` (K, 2) world points; ``sensed`` from the env's one
        pass over the obstacles (first ``n_obstacles`` rows) and the appeared threats; ``obstacle_rows`` and
        ``threat_rows`` the episode's feature tables from ``feature_tables`` (their constant columns filled,
        the others overwritten here)."""
        x, y = position
        c, s = math.cos(heading), math.sin(heading)
        inv = 1.0 / self.position_scale
        obs = np.zeros(self.size, dtype=np.float32)
        error = heading - route_heading
        gx, gy = goal[0] - x, goal[1] - y
        goal_distance = math.hypot(gx, gy)
        if goal_distance > 0:
            gx, gy = gx / goal_distance, gy / goal_distance
        obs[:EGO_SIZE] = (speed / self.max_speed, math.sin(error), math.cos(error), cross_track * inv, progress,
                          c * gx + s * gy, c * gy - s * gx, goal_distance / self.world_diagonal)
        rot = np.array(((c * inv, -s * inv), (s * inv, c * inv)))  # world offset . rot = body offset / scale
        obs[self.route_slice] = (route_ahead - position).dot(rot).ravel()
        body = sensed.offset.dot(rot)  # every obstacle and appeared threat at once
        clearance = sensed.clearance
        if n_obstacles:
            order = clearance[:n_obstacles].argsort()[: self.observed_obstacles]
            obstacle_rows[:, 0:2] = body[:n_obstacles]
            np.multiply(clearance[:n_obstacles], inv, out=obstacle_rows[:, 2])
            obs[self.obstacle_slice.start : self.obstacle_slice.start + 5 * len(order)] = obstacle_rows[order].ravel()
        visible = sensed.visible
        if len(visible):
            threat_clearance = clearance[n_obstacles:]
            if len(visible) < len(threat_clearance):
                order = visible[threat_clearance[visible].argsort()[: self.observed_threats]]
            else:
                order = threat_clearance.argsort()[: self.observed_threats]
            n = len(threat_clearance)
            threat_rows[:n, 0:2] = body[n_obstacles:]
            threat_rows[:n, 2:4] = (threat_velocity[:n] - (speed * c, speed * s)).dot(rot) * self._velocity_factor
            np.multiply(threat_clearance, inv, out=threat_rows[:n, 4])
            obs[self.threat_slice.start : self.threat_slice.start + 8 * len(order)] = threat_rows[order].ravel()
        np.minimum(obs, 1.0, out=obs)
        return np.maximum(obs, -1.0, out=obs)

    @property
    def _velocity_factor(self) -> float:
        return self.position_scale / self.speed_scale

    def feature_tables(self, obstacle_radius: np.ndarray, threat_radius: np.ndarray,
                       threat_dynamic: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One episode's (K, 5) obstacle and (T, 8) threat feature rows (``OBSTACLE_FEATURES``,
        ``THREAT_FEATURES``) with the columns that never change filled in: radius, dynamic, present."""
        obstacles = np.zeros((len(obstacle_radius), len(OBSTACLE_FEATURES)))
        obstacles[:, 3] = np.minimum(obstacle_radius / self.position_scale, 1.0)
        obstacles[:, 4] = 1.0
        threats = np.zeros((len(threat_radius), len(THREAT_FEATURES)))
        threats[:, 5] = np.minimum(threat_radius / self.position_scale, 1.0)
        threats[:, 6] = threat_dynamic
        threats[:, 7] = 1.0
        return obstacles, threats


class Sensed(NamedTuple):
    """One pass over the circles around the UAV: offsets (N, 2) world frame (m) and clearances between
    boundaries (m) of the known obstacles, then of the appeared threats; ``visible`` the indices of the
    threats (0-based among the threats) that are visible."""

    offset: np.ndarray
    clearance: np.ndarray
    visible: np.ndarray
