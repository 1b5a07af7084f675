"""``VelocityObstaclePolicy``: velocity obstacles (Fiorini and Shiller, 1998) on the env's unicycle, following
the global route; a textbook reactive anchor for the benchmark.

Each step (``VelocityObstaclePolicy.decide``):

1. **Preferred velocity.** Cruise speed toward the pure-pursuit look-ahead point on the route (the point
   ``baselines.planners.control.PurePursuit`` steers at: ``max(min_lookahead, lookahead_time * max(v, cruise))`` of arc
   length past the UAV's projection; the goal near the route's end).
2. **Candidates.** Speeds reachable within ``reach_time`` seconds, ``[max(0, v - a reach_time),
   min(v_max, v + a reach_time)]``, times headings within ``±ω_max reach_time`` of the current one, on a
   grid; the reachable velocity nearest the preferred one (speed and heading clipped to those ranges); a full
   stop.
3. **Truncated VO.** A candidate velocity lies in the velocity obstacle of a disc (known obstacle, or visible
   threat moving at constant velocity; radius + UAV radius + ``margin``) when flying it straight would touch
   the disc within ``horizon`` seconds: the first root of ``|d - (v - u) t| = R`` (d the disc's offset, u its
   velocity) in ``[0, horizon]``, for all candidates and discs at once. The map edge is one more constraint
   (the straight line leaves the square, inset by the UAV's radius + ``margin``, within the horizon). A
   candidate that reaches the goal (within ``arrive_radius``) before it touches anything is not in the VO
   (the episode ends there). A disc the UAV is already inside, inflated, is tested with the radius shrunk to
   the current distance, so moving away from it stays allowed. Threats do not react: plain VO, not RVO/ORCA.
4. **Choice.** The candidate outside every VO closest to the preferred velocity; with none, the one with
   the least ``penalty_weight / time_to_collision + |v - v_pref|`` (the standard penalty for a velocity
   inside a VO, e.g. Fiorini and Shiller's time-to-collision criterion).
5. **Command.** The acceleration and yaw rate that reach the chosen speed and heading fastest within the
   limits (the speed and heading error over one step, saturated at ``max_acceleration``, ``max_yaw_rate``).

The VO assumes the new velocity is taken at once; the unicycle turns at ``max_yaw_rate``, so the margin covers
the arc flown meanwhile. Stalls: the full stop is always a candidate, so with every moving candidate inside a
VO (a threat ahead, an obstacle close) the UAV slows and waits; a stationary blockage on the route the
candidates cannot get around ends the episode by timeout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from baselines.planners.reactive import ReactivePolicy, discs, validate, wrap
from uav_threat_env.view import PlannerView


@dataclass(frozen=True)
class VOParameters:
    """Settings of ``VelocityObstaclePolicy``; an invalid value raises ValueError naming it and its range."""

    speed_samples: int = 7
    """Candidate speeds, >= 1."""
    heading_samples: int = 31
    """Candidate headings, >= 1 (odd keeps the current heading)."""
    reach_time: float = 0.5
    """Time within which a candidate must be reachable at the limits (s), in (0, 10]."""
    horizon: float = 3.0
    """Truncation of the velocity obstacles (s), in (0, 20]."""
    margin: float = 0.5
    """Inflation of every obstacle, threat and the map edge (m), >= 0."""
    penalty_weight: float = 5.0
    """Weight of 1 / time to collision when every candidate is in a VO (m), >= 0."""
    arrive_radius: float = 1.0
    """Distance to the goal at which a candidate counts as arrived (m), >= 0 (the env's default goal radius is
    2 m; the view does not carry it)."""

    def __post_init__(self) -> None:
        validate(self, _RANGES)


_RANGES = {"speed_samples": (1, 101, False, True), "heading_samples": (1, 361, False, True),
           "reach_time": (0.0, 10.0, True, False), "horizon": (0.0, 20.0, True, False),
           "margin": (0.0, math.inf, False, False), "penalty_weight": (0.0, math.inf, False, False),
           "arrive_radius": (0.0, math.inf, False, False)}


@dataclass(frozen=True)
class VODecision:
    """One step's candidates (N,) and the chosen one."""

    speeds: np.ndarray
    headings: np.ndarray
    time_to_collision: np.ndarray
    """(N,) first time each candidate touches a disc or the edge (s; inf: never)."""
    free: np.ndarray
    """(N,) outside every truncated VO."""
    preferred: np.ndarray
    """(2,) the preferred velocity (m/s)."""
    chosen: int
    acceleration: float
    yaw_rate: float


def time_to_collision(offset: np.ndarray, radius: np.ndarray, relative: np.ndarray) -> np.ndarray:
    """(N, D) first time t >= 0 at which ``|offset - relative t| = radius`` (s; inf when never): ``offset`` (D, 2)
    from the UAV to each disc, ``radius`` (D,) > ``|offset|``'s distance, ``relative`` (N, D, 2) the UAV's
    velocity relative to each disc."""
    wx, wy = relative[..., 0], relative[..., 1]
    b = wx * offset[:, 0] + wy * offset[:, 1]  # d . w
    a = wx * wx + wy * wy
    c = np.einsum("dk,dk->d", offset, offset) - radius * radius  # > 0 outside
    disc = b * b - a * c
    hit = (b > 0) & (disc >= 0)
    root = np.sqrt(np.maximum(disc, 0.0))
    # (b - sqrt(b^2 - a c)) / a, written as c / (b + sqrt(...)) to stay exact for small a
    return np.where(hit, c / np.where(hit, b + root, 1.0), np.inf)


def edge_time(position: np.ndarray, velocity: np.ndarray, low: float, high: float) -> np.ndarray:
    """(N,) first time the straight line ``position + velocity t`` leaves the square [low, high]^2 (s; inf:
    never; 0 if outside already)."""
    out = np.full(len(velocity), np.inf)
    for axis in range(2):
        v = velocity[:, axis]
        p = position[axis]
        bound = np.where(v > 0, high, low)
        t = np.divide(bound - p, v, out=np.full(len(v), np.inf), where=v != 0)
        out = np.minimum(out, np.maximum(t, 0.0))
    return out


class VelocityObstaclePolicy(ReactivePolicy):
    """Velocity obstacles on the route, with SB3's ``predict`` signature; reads only the view."""

    parameter_class = VOParameters

    def paths(self, view: PlannerView, decision: VODecision) -> tuple[np.ndarray, np.ndarray]:
        t = np.linspace(0.0, self.parameters.horizon, 7)[1:, None]
        direction = np.column_stack([np.cos(decision.headings), np.sin(decision.headings)])
        return view.uav_position + (decision.speeds[:, None] * direction)[:, None, :] * t, decision.free

    def preferred_velocity(self, view: PlannerView) -> np.ndarray:
        """Cruise speed toward the pure-pursuit look-ahead point on the route (m/s, world frame)."""
        c = self.tracker.controller
        lookahead = max(c.min_lookahead, c.lookahead_time * max(view.uav_speed, view.cruise_speed))
        target, _ = self.tracker.lookahead_point(view, lookahead)
        offset = target - view.uav_position
        distance = math.hypot(*offset)
        return np.zeros(2) if distance < 1e-9 else view.cruise_speed * offset / distance

    def decide(self, view: PlannerView) -> VODecision:
        """Candidates, their VO membership and the chosen velocity for ``view``; the command within the limits."""
        p = self.parameters
        v, heading = view.uav_speed, view.uav_heading
        a_max, w_max, dt = view.max_acceleration, view.max_yaw_rate, view.dt
        preferred = self.preferred_velocity(view)
        speed = np.linspace(max(0.0, v - a_max * p.reach_time), min(view.max_speed, v + a_max * p.reach_time),
                            p.speed_samples) if p.speed_samples > 1 else np.array([v])
        turn = min(w_max * p.reach_time, math.pi)
        head = heading + np.linspace(-turn, turn, p.heading_samples) if p.heading_samples > 1 else np.array([heading])
        # the grid, the preferred velocity where reachable (its nearest reachable speed and heading), a full stop
        pref_speed = min(max(math.hypot(*preferred), speed[0]), speed[-1])
        pref_turn = min(max(float(wrap(math.atan2(preferred[1], preferred[0]) - heading)), -turn), turn)
        speeds = np.concatenate([np.repeat(speed, len(head)), [pref_speed, 0.0]])
        headings = np.concatenate([np.tile(head, len(speed)), [heading + pref_turn, heading]])
        velocity = speeds[:, None] * np.column_stack([np.cos(headings), np.sin(headings)])

        rows = discs(view, p.margin, view.max_speed * p.horizon)
        position = np.asarray(view.uav_position, dtype=np.float64)
        offset = rows[:, :2] - position
        distance = np.hypot(offset[:, 0], offset[:, 1])
        radius = np.minimum(rows[:, 4], distance * (1.0 - 1e-6))  # inside one already: shrink to here
        tc = time_to_collision(offset, radius, velocity[:, None, :] - rows[None, :, 2:4]).min(axis=1, initial=np.inf)
        inset = view.uav_radius + p.margin
        tc = np.minimum(tc, edge_time(position, velocity, inset, view.world_size - inset))
        goal_offset = np.asarray(view.goal, dtype=np.float64)[None, :] - position
        goal_distance = math.hypot(*goal_offset[0])
        if goal_distance > p.arrive_radius:
            arrive = time_to_collision(goal_offset, np.array([p.arrive_radius]), velocity[:, None, :])[:, 0]
        else:
            arrive = np.zeros(len(speeds))
        free = (tc > p.horizon) | (arrive < tc)
        error = np.hypot(velocity[:, 0] - preferred[0], velocity[:, 1] - preferred[1])
        if free.any():
            chosen = int(np.argmin(np.where(free, error, np.inf)))
        else:
            chosen = int(np.argmin(p.penalty_weight / np.maximum(tc, 1e-6) + error))
        acceleration = min(max((speeds[chosen] - v) / dt, -a_max), a_max)
        yaw_rate = min(max(float(wrap(headings[chosen] - heading)) / dt, -w_max), w_max)
        return VODecision(speeds, headings, tc, free, preferred, chosen, acceleration, yaw_rate)
