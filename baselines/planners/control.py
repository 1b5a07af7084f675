"""Path-following controller: pure pursuit on a polyline, for the env's unicycle UAV.

Pure pursuit (Coulter 1992): steer toward the path point one look-ahead distance ahead of the UAV's
projection; the commanded curvature is 2 sin(α) / L_d, with α the angle from the heading to that point.
Speed is held at a target by a proportional law. Outputs are the env's normalised action, saturated at ±1
(the controller's actuator limit, not input handling).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from uav_threat_env.route import arc_lengths, nearest_vertex


class PurePursuit:
    """Follows one polyline at a time; ``set_path`` switches paths, ``action`` gives the next command."""

    def __init__(self, lookahead_time: float = 0.8, min_lookahead: float = 3.0, speed_gain: float = 1.5,
                 window: int = 40) -> None:
        if not (lookahead_time > 0 and min_lookahead > 0 and speed_gain > 0 and window >= 2):
            raise ValueError(f"PurePursuit needs lookahead_time > 0, min_lookahead > 0, speed_gain > 0, "
                             f"window >= 2; got {lookahead_time}, {min_lookahead}, {speed_gain}, {window}")
        self.lookahead_time = lookahead_time
        self.min_lookahead = min_lookahead
        self.speed_gain = speed_gain
        self.window = window
        self.points: np.ndarray | None = None

    def set_path(self, points: np.ndarray, arc: np.ndarray | None = None) -> None:
        """Follow ``points`` (M, 2) m from its start; the projection restarts at the nearest point. ``arc`` (M,)
        is the distance along the path to each point (m), e.g. ``PlannerView.route_arc``; None computes it."""
        points = np.asarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError(f"path must be an (M >= 2, 2) array, got shape {points.shape}")
        if arc is not None and np.shape(arc) != (len(points),):
            raise ValueError(f"arc must have shape ({len(points)},) like the path's points, got {np.shape(arc)}")
        self.points = points
        self.s = arc_lengths(points) if arc is None else np.asarray(arc, dtype=np.float64)
        self.index = None

    @property
    def length(self) -> float:
        """Arc length of the current path (m)."""
        return float(self.s[-1])

    def project(self, position: np.ndarray) -> float:
        """Arc length of the nearest path vertex to ``position``, searched in a window ahead of the last
        one (the whole path on the first call)."""
        if self.index is None:
            lo, hi = 0, len(self.points)
        else:
            lo, hi = max(self.index - 2, 0), min(self.index + self.window, len(self.points))
        self.index = lo + nearest_vertex(self.points[lo:hi], position)
        return float(self.s[self.index])

    def remaining(self, position: np.ndarray) -> float:
        """Arc length left from the UAV's projection to the end of the path (m)."""
        return self.length - self.project(position)

    def action(self, position: np.ndarray, heading: float, speed: float, target_speed: float,
               max_acceleration: float, max_yaw_rate: float) -> np.ndarray:
        """Normalised (acceleration, yaw rate) command in [-1, 1]² that tracks the path at ``target_speed``."""
        s_here = self.project(position)
        lookahead = max(self.min_lookahead, self.lookahead_time * max(speed, target_speed))
        s_target = min(s_here + lookahead, self.length)
        target = np.array([np.interp(s_target, self.s, self.points[:, 0]),
                           np.interp(s_target, self.s, self.points[:, 1])])
        dx, dy = target - position
        alpha = math.atan2(dy, dx) - heading
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        distance = max(math.hypot(dx, dy), 1e-6)
        yaw_rate = 2.0 * math.sin(alpha) * max(speed, 1e-3) / distance
        acceleration = self.speed_gain * (target_speed - speed)
        return np.array([min(max(acceleration / max_acceleration, -1.0), 1.0),
                         min(max(yaw_rate / max_yaw_rate, -1.0), 1.0)], dtype=np.float32)


class RouteFollowPolicy:
    """Flies the global route at cruise speed with pure pursuit and never avoids anything: the lower bound."""

    def __init__(self, env: gym.Env, controller: PurePursuit | None = None) -> None:
        self.env = env
        self.controller = controller or PurePursuit()
        self._route = None

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        view = self.env.unwrapped.planner_view()
        if view.route is not self._route:
            self._route = view.route
            self.controller.set_path(view.route, view.route_arc)
        action = self.controller.action(view.uav_position, view.uav_heading, view.uav_speed,
                                        view.cruise_speed, view.max_acceleration, view.max_yaw_rate)
        return action, state
