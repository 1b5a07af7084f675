"""What the reactive anchors (``baselines.planners.dwa``, ``baselines.planners.vo``) share: the route's look-ahead
point, the discs a planner must miss (known obstacles and visible threats, threats moving at constant velocity), the
map edge, the UAV's unicycle rollout, and parameter checks.

Everything is computed from a ``PlannerView``; the projection onto the route is ``PurePursuit.project``'s
(windowed, re-anchored when a new route is seen), so the anchors and route-follow agree on where the UAV is.
"""

from __future__ import annotations

import math
from dataclasses import fields

import gymnasium as gym
import numpy as np

from baselines.planners.control import PurePursuit
from uav_threat_env.view import PlannerView


def check_range(name: str, value, low: float, high: float = math.inf, *, low_open: bool = False,
                integer: bool = False):
    """``value`` as a float (an int with ``integer``) in [low, high] ((low, high] with ``low_open``);
    ValueError naming the parameter, the value and the range otherwise."""
    kind = "an integer" if integer else "a real number"
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating) or (
            integer and not isinstance(value, int | np.integer)):
        raise ValueError(f"{name} must be {kind}, got {value!r}")
    x = int(value) if integer else float(value)
    ok = math.isfinite(x) and (x > low if low_open else x >= low) and x <= high
    if not ok:
        raise ValueError(f"{name} must be {kind} in {'(' if low_open else '['}{low}, {high}], got {value!r}")
    return x


def validate(parameters, ranges: dict) -> None:
    """Check and convert every field of a frozen parameter dataclass in place: ``ranges[name]`` is
    ``(low, high, low_open, integer)`` for ``check_range``."""
    for f in fields(parameters):
        low, high, low_open, integer = ranges[f.name]
        object.__setattr__(parameters, f.name, check_range(f.name, getattr(parameters, f.name), low, high,
                                                           low_open=low_open, integer=integer))


class ReactivePolicy:
    """SB3's ``predict`` on top of a planner's ``decide(view)``, which returns a decision with ``acceleration``
    and ``yaw_rate`` (m/s², rad/s, inside the limits); reads only ``env.unwrapped.planner_view()``."""

    parameter_class: type

    def __init__(self, env: gym.Env | None = None, parameters=None, overlay: bool = True) -> None:
        if parameters is not None and not isinstance(parameters, self.parameter_class):
            raise TypeError(f"parameters must be a {self.parameter_class.__name__} or None, got "
                            f"{type(parameters).__name__}")
        self.env = env
        self.parameters = parameters or self.parameter_class()
        self.overlay = overlay
        self.tracker = RouteTracker()

    def reset(self, seed: int | None = None) -> None:
        """Forget the route (the benchmark calls this before each episode)."""
        self.tracker.reset()

    def command(self, view: PlannerView) -> np.ndarray:
        """The env's action for ``view``."""
        d = self.decide(view)
        return normalised_action(view, d.acceleration, d.yaw_rate)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        env = self.env.unwrapped
        view = env.planner_view()
        d = self.decide(view)
        if self.overlay and env.render_mode is not None:
            paths, allowed = self.paths(view, d)
            show_paths(env, view, paths, allowed, d.chosen)
        return normalised_action(view, d.acceleration, d.yaw_rate), state

    def decide(self, view: PlannerView):
        raise NotImplementedError

    def paths(self, view: PlannerView, decision) -> tuple[np.ndarray, np.ndarray]:
        """(N, H, 2) what each sample would fly and (N,) which are allowed, for the overlay."""
        raise NotImplementedError


class RouteTracker:
    """The UAV's place on the view's route: projection (arc length) and the point a look-ahead further on."""

    def __init__(self) -> None:
        self.controller = PurePursuit()
        self._route = None

    def reset(self) -> None:
        """Forget the route: the next view's projection searches the whole route."""
        self._route = None

    def lookahead_point(self, view: PlannerView, lookahead: float) -> tuple[np.ndarray, float]:
        """The route point ``lookahead`` m of arc length past the UAV's projection (the route's end, the goal,
        when less is left) and the arc length left from the projection to the route's end (m)."""
        if view.route is not self._route:  # a new episode (the env hands the same array all episode)
            self._route = view.route
            self.controller.set_path(view.route, view.route_arc)
        c = self.controller
        s = c.project(view.uav_position)
        target = min(s + lookahead, c.length)
        point = np.array([np.interp(target, c.s, c.points[:, 0]), np.interp(target, c.s, c.points[:, 1])])
        return point, c.length - s


def discs(view: PlannerView, margin: float, reach: float) -> np.ndarray:
    """(D, 5) x, y, vx, vy, R of every visible threat and of the known obstacles whose boundary is within
    ``reach`` m of the UAV's centre, with R their radius plus the UAV's radius plus ``margin`` (m); obstacles
    have zero velocity."""
    obstacles = np.asarray(view.obstacles, dtype=np.float64).reshape(-1, 3)
    offset = obstacles[:, :2] - view.uav_position
    obstacles = obstacles[np.hypot(offset[:, 0], offset[:, 1]) - obstacles[:, 2] <= reach + view.uav_radius + margin]
    threats = np.asarray(view.threats, dtype=np.float64).reshape(-1, 5)
    rows = np.zeros((len(obstacles) + len(threats), 5))
    rows[: len(obstacles), :2] = obstacles[:, :2]
    rows[: len(obstacles), 4] = obstacles[:, 2]
    rows[len(obstacles):] = threats
    rows[:, 4] += view.uav_radius + margin
    return rows


def rollout(view: PlannerView, speeds: np.ndarray, yaw_rates: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                      np.ndarray]:
    """Positions (N, H, 2) and headings (N, H) after each of H steps of ``view.dt`` of the env's unicycle from
    the view's pose, flying speed ``speeds[n, k]`` (m/s) and yaw rate ``yaw_rates[n, k]`` (rad/s) during step
    k. The env's update within a step: speed and heading first, then the position moves with them (its
    sub-steps of one step differ from this by less than ``max_acceleration * dt^2``)."""
    dt = view.dt
    heading = view.uav_heading + dt * np.cumsum(yaw_rates, axis=1)
    step = dt * speeds
    positions = np.empty((*speeds.shape, 2))
    np.cumsum(step * np.cos(heading), axis=1, out=positions[..., 0])
    np.cumsum(step * np.sin(heading), axis=1, out=positions[..., 1])
    positions += view.uav_position
    return positions, heading


def clearance(view: PlannerView, positions: np.ndarray, rows: np.ndarray, edge_margin: float) -> np.ndarray:
    """(N, H) distance (m) from the UAV at ``positions`` (N, H, 2), reached after 1..H steps of ``view.dt``,
    to the nearest of the discs ``rows`` (``discs``; threats where they will be then) and to the map edge
    (less the UAV's radius and ``edge_margin``); negative inside one."""
    x, y = positions[..., 0], positions[..., 1]
    w = view.world_size
    edge = np.minimum(np.minimum(x, w - x), np.minimum(y, w - y))
    edge -= view.uav_radius + edge_margin
    if not len(rows):
        return edge
    t = view.dt * np.arange(1, positions.shape[1] + 1)
    cx = rows[:, 0] + t[:, None] * rows[:, 2]  # (H, D)
    cy = rows[:, 1] + t[:, None] * rows[:, 3]
    dx = x[..., None] - cx
    dx *= dx
    dy = y[..., None] - cy
    dy *= dy
    dx += dy
    np.sqrt(dx, out=dx)
    dx -= rows[:, 4]
    return np.minimum(np.minimum.reduce(dx, axis=2), edge, out=edge)


def wrap(angle):
    """Angle(s) wrapped to (-π, π]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def normalised_action(view: PlannerView, acceleration: float, yaw_rate: float) -> np.ndarray:
    """The env's action for a command inside the limits (m/s², rad/s): divided by them, float32."""
    return np.array([acceleration / view.max_acceleration, yaw_rate / view.max_yaw_rate], dtype=np.float32)


def show_paths(env, view: PlannerView, paths: np.ndarray, allowed: np.ndarray, chosen: int,
               most: int = 24) -> None:
    """Draw up to ``most`` of the allowed ``paths`` (N, H, 2), from the UAV, and the chosen one on top."""
    keep = np.flatnonzero(allowed)
    keep = keep[:: max(1, math.ceil(len(keep) / most))]
    keep = np.append(keep[keep != chosen], chosen)
    start = np.broadcast_to(np.asarray(view.uav_position, dtype=np.float64), (len(keep), 1, 2))
    env.set_overlay(paths=np.concatenate([start, paths[keep]], axis=1), chosen=len(keep) - 1)
