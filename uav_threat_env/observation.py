"""The observation vector: its layout, its bounds, and how it is computed from the env's state.

All relative quantities are in the UAV's body frame (x forward, y left). Positions and clearances are
divided by the observation's range R and clipped to [-1, 1] (things beyond R saturate); R is
``EnvConfig.observation_scale``: ``observation_range``, or ``sensor_range`` when that is None (the default), so
a model trained at one sensor range can fly another on its own scale. The UAV's speed is divided by
``max_speed``; relative threat velocities by V = ``EnvConfig.observation_speed_scale``: ``observation_speed_range``,
or the largest possible closing speed ``max_speed + dynamic_speed_range[1]`` when that is None (the default), so a
model trained on one threat speed range can fly faster threats on its own scale. The vector is float32 and always
inside its ``Box``.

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
62 slots), R the observation's range (``observation_range``, default ``sensor_range``) and V its speed scale
(``observation_speed_range``, default ``max_speed + dynamic_speed_range[1]``):

| slots | name | meaning |
|---|---|---|
| 0 | speed | UAV speed / max_speed, in [0, 1] |
| 1, 2 | heading_error | sin, cos of (UAV heading − route tangent heading at the UAV's projection) |
| 3 | cross_track | signed distance from the route (left +) / R |
| 4 | progress | route arc length reached / route length, in [0, 1] |
| 5, 6 | goal_direction | unit vector to the goal, body frame |
| 7 | goal_distance | distance to the goal / world diagonal, in [0, 1] |
| 8 … 7+2K | route_ahead | K route points at 1…K × look-ahead spacing ahead: x, y / R |
| 8+2K … 7+2K+5M_o | obstacles | per obstacle, nearest first by clearance: x, y, clearance, radius (/ R), present |
| 8+2K+5M_o … 7+2K+5M_o+8M_t | threats | per *visible* threat, nearest first: x, y (/ R), relative vx, vy (/ V), clearance, radius (/ R), dynamic (0/1), present |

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
                   observed_threats=cfg.observed_threats, position_scale=cfg.observation_scale,
                   speed_scale=cfg.observation_speed_scale, max_speed=cfg.max_speed,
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


class ObservationBuilder:
    """One env's observations: the layout, the episode's feature tables and a scratch vector.

    A step costs about twenty numpy calls whatever the number of obstacles: every obstacle and appeared
    threat is rotated into the body frame in one product, the nearest rows are gathered with one index
    each into its view of the scratch vector, and a clipped float32 copy is returned (the caller may keep
    it).
    """

    def __init__(self, layout: ObservationLayout) -> None:
        self.layout = layout
        self._size = layout.size  # read once: the property walks the slices on every call
        self._scratch = np.zeros(self._size)
        self._rot = np.empty((2, 2))
        self._views()
        self.start_episode(np.empty(0), np.empty(0), np.empty(0, dtype=bool))

    def _views(self) -> None:
        layout, scratch = self.layout, self._scratch
        self._route = scratch[layout.route_slice].reshape(layout.lookahead_points, 2)
        self._obstacles = scratch[layout.obstacle_slice].reshape(layout.observed_obstacles, len(OBSTACLE_FEATURES))
        self._threats = scratch[layout.threat_slice].reshape(layout.observed_threats, len(THREAT_FEATURES))

    def start_episode(self, obstacle_radius: np.ndarray, threat_radius: np.ndarray,
                      threat_dynamic: np.ndarray) -> None:
        """The episode's (K, 5) obstacle and (T, 8) threat feature tables (``OBSTACLE_FEATURES``,
        ``THREAT_FEATURES``) with the columns that never change filled in: radius, dynamic, present."""
        scale = self.layout.position_scale
        self._obstacle_table = np.zeros((len(obstacle_radius), len(OBSTACLE_FEATURES)))
        self._obstacle_table[:, 3] = np.minimum(obstacle_radius / scale, 1.0)
        self._obstacle_table[:, 4] = 1.0
        self._threat_table = np.zeros((len(threat_radius), len(THREAT_FEATURES)))
        self._threat_table[:, 5] = np.minimum(threat_radius / scale, 1.0)
        self._threat_table[:, 6] = threat_dynamic
        self._threat_table[:, 7] = 1.0
        self._shown_obstacles = self._obstacles[: min(len(obstacle_radius), self.layout.observed_obstacles)]
        self._obstacles[:] = 0.0
        self._threats[:] = 0.0
        self._threats_shown = 0

    def build(self, position, heading: float, speed: float, route_heading: float,
              cross_track: float, progress: float, goal, route_ahead: np.ndarray, sensed: Sensed,
              threat_velocity: np.ndarray) -> np.ndarray:
        """The observation for one state. ``position`` and ``goal`` (x, y), m (the env passes ``position`` as a
        (2,) float64 array, which numpy subtracts faster than a tuple); ``route_ahead`` (K, 2) world points;
        ``sensed`` from the env's one pass over the episode's obstacles then its appeared threats (whose
        velocities, m/s, are the first rows of ``threat_velocity``)."""
        layout = self.layout
        if type(position) is not np.ndarray:
            position = np.array(position, dtype=np.float64)
        x, y = position.tolist()
        c, s = math.cos(heading), math.sin(heading)
        inv = 1.0 / layout.position_scale
        error = heading - route_heading
        gx, gy = goal[0] - x, goal[1] - y
        goal_distance = math.hypot(gx, gy)
        if goal_distance > 0:
            gx, gy = gx / goal_distance, gy / goal_distance
        scratch = self._scratch
        scratch[:EGO_SIZE] = (speed / layout.max_speed, math.sin(error), math.cos(error), cross_track * inv,
                              progress, c * gx + s * gy, c * gy - s * gx, goal_distance / layout.world_diagonal)
        rot = self._rot  # world offset . rot = body offset / scale
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c * inv, -s * inv, s * inv, c * inv
        np.dot(route_ahead - position, rot, out=self._route)
        body = sensed.offset.dot(rot)  # every obstacle and appeared threat at once
        clearance = sensed.clearance
        scaled_clearance = clearance * inv
        k = len(self._obstacle_table)
        if k:
            table = self._obstacle_table
            table[:, 0:2] = body[:k]
            table[:, 2] = scaled_clearance[:k]
            self._shown_obstacles[:] = table[clearance[:k].argsort()[: len(self._shown_obstacles)]]
        visible = sensed.visible
        shown = min(len(visible), layout.observed_threats)
        if shown:
            threat_clearance = clearance[k:]
            n = len(threat_clearance)
            if len(visible) < n:
                order = visible[threat_clearance[visible].argsort()[:shown]]
            else:
                order = threat_clearance.argsort()[:shown]
            table = self._threat_table
            table[:n, 0:2] = body[k:]
            relative = threat_velocity[:n].dot(rot)  # body frame, divided by position_scale like positions
            relative[:, 0] -= speed * inv  # minus the UAV's own velocity, (speed, 0) in its body frame
            np.multiply(relative, layout.position_scale / layout.speed_scale, out=table[:n, 2:4])
            table[:n, 4] = scaled_clearance[k:]
            self._threats[:shown] = table[order]
        if shown < self._threats_shown:
            self._threats[shown : self._threats_shown] = 0.0
        self._threats_shown = shown
        return np.maximum(np.minimum(scratch, 1.0), -1.0).astype(np.float32)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for view in ("_route", "_obstacles", "_threats", "_shown_obstacles"):
            del state[view]
        state["shown_obstacle_rows"] = len(self._shown_obstacles)
        return state

    def __setstate__(self, state: dict) -> None:
        rows = state.pop("shown_obstacle_rows")
        self.__dict__.update(state)
        self._views()  # views of the scratch vector, which a copy would have turned into arrays of their own
        self._shown_obstacles = self._obstacles[:rows]


class Sensed(NamedTuple):
    """One pass over the circles around the UAV: offsets (N, 2) world frame (m) and clearances between
    boundaries (m) of the known obstacles, then of the appeared threats; ``visible`` the indices of the
    threats (0-based among the threats) that are visible."""

    offset: np.ndarray
    clearance: np.ndarray
    visible: np.ndarray
