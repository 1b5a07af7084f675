"""``DynamicWindowPolicy``: the Dynamic Window Approach (Fox, Burgard and Thrun, 1997) on the env's unicycle,
following the global route; a textbook reactive anchor for the benchmark.

Each step (``DynamicWindowPolicy.command``):

1. **Window.** The speeds reachable in one step, ``[max(0, v - a dt), min(v_max, v + a dt)]`` (the UAV's speed
   cannot go below 0), sampled uniformly, times yaw rates sampled uniformly in ``[-ω_max, ω_max]`` (the env
   commands yaw rate directly, with no yaw-acceleration limit, so the whole range is reachable in one step).
2. **Rollout.** Each (v', ω) is held over ``horizon`` seconds (Fox et al.'s circular arc), integrated as the
   env does; known obstacles, the map edge and visible threats at their constant-velocity predicted positions
   give the clearance along it (``baselines.planners.reactive.clearance``).
3. **Admissible.** Fox et al.: v' is admissible when the UAV can still stop on its arc before an obstacle.
   Adapted: braking at ``max_acceleration`` from v' along the same arc (constant curvature) keeps clearance
   >= ``margin`` until the UAV stops and, stopped, until the horizon, threats predicted over that time; or,
   since a stopped UAV can still be hit by a moving threat, the held arc keeps clearance >= ``margin`` over
   the horizon. Points past the goal (within ``arrive_radius`` of it; the episode ends there) are not checked.
4. **Score.** ``heading_weight * heading + clearance_weight * clearance + speed_weight * speed`` over the
   admissible samples, each term normalised to [0, 1] over them (Fox et al. normalise the three terms):
   *heading* is Fox et al.'s, ``1 - |bearing error| / π`` at the held arc's end toward the route point
   ``lookahead`` m beyond the longest arc's length past the UAV's projection (the goal near the route's end;
   1 for an arc that reaches the goal). A point on the route rather than the goal itself, so that the global
   route (which already threads the known obstacles) steers, as in Brock and Khatib's global dynamic window;
   *clearance* is the held arc's smallest clearance, capped at ``clearance_cap`` (Fox et al.'s ``dist``);
   *speed* is ``-|v' - cruise speed|`` (Fox et al. reward speed up to the maximum; we reward the cruise speed
   every other planner flies).

With no admissible sample the UAV takes the one whose held arc or braking arc keeps the largest clearance
(the least bad). Stalls: at speed 0 the window still holds turning on the spot and speeding up, and the
speed term rewards moving, so the UAV waits only while every moving sample is inadmissible (a threat in
the way); a local minimum the route does not lead out of ends the episode by timeout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from baselines.planners.reactive import ReactivePolicy, clearance, discs, rollout, validate, wrap
from uav_threat_env.view import PlannerView


@dataclass(frozen=True)
class DWAParameters:
    """Settings of ``DynamicWindowPolicy``; an invalid value raises ValueError naming it and its range."""

    speed_samples: int = 5
    """Speeds sampled in the one-step window, >= 1 (odd keeps the current speed)."""
    yaw_samples: int = 15
    """Yaw rates sampled in [-ω_max, ω_max], >= 2 (odd keeps 0)."""
    horizon: float = 2.5
    """Rollout time of a held (v', ω) (s), in (0, 10]."""
    lookahead: float = 5.0
    """How far past the longest arc's length (m of route arc length past the UAV's projection) the route point
    lies that the heading term aims at, > 0."""
    heading_weight: float = 1.0
    """Weight of the heading term, >= 0."""
    clearance_weight: float = 0.4
    """Weight of the clearance term, >= 0."""
    speed_weight: float = 1.0
    """Weight of the speed term, >= 0."""
    clearance_cap: float = 4.0
    """Clearance beyond which the clearance term is 1 (m), > 0."""
    margin: float = 0.5
    """Inflation of every obstacle, threat and the map edge for admissibility (m), >= 0."""
    arrive_radius: float = 1.0
    """Distance to the goal at which a rollout counts as arrived (m), >= 0 (the env's default goal radius is
    2 m; the view does not carry it)."""

    def __post_init__(self) -> None:
        validate(self, _RANGES)


_RANGES = {"speed_samples": (1, 101, False, True), "yaw_samples": (2, 201, False, True),
           "horizon": (0.0, 10.0, True, False), "lookahead": (0.0, math.inf, True, False),
           "heading_weight": (0.0, math.inf, False, False), "clearance_weight": (0.0, math.inf, False, False),
           "speed_weight": (0.0, math.inf, False, False), "clearance_cap": (0.0, math.inf, True, False),
           "margin": (0.0, math.inf, False, False), "arrive_radius": (0.0, math.inf, False, False)}


@dataclass(frozen=True)
class DWADecision:
    """One step's window: samples (N,) and their scores; ``chosen`` indexes them."""

    speeds: np.ndarray
    yaw_rates: np.ndarray
    admissible: np.ndarray
    score: np.ndarray
    chosen: int
    acceleration: float
    yaw_rate: float
    paths: np.ndarray
    """(N, H, 2) the held arcs (m)."""


def _arrived(positions: np.ndarray, goal: np.ndarray, radius: float) -> np.ndarray:
    """(N, H) True from the first point of each rollout within ``radius`` of ``goal`` on."""
    d = positions - goal
    return np.logical_or.accumulate(np.einsum("nhk,nhk->nh", d, d) <= radius * radius, axis=1)


def _normalise(x: np.ndarray, pool: np.ndarray) -> np.ndarray:
    """``x`` scaled to [0, 1] over the samples in ``pool`` (Fox et al. normalise each term over the window);
    0 everywhere when they are all equal."""
    lo, hi = x[pool].min(), x[pool].max()
    return (x - lo) / (hi - lo) if hi - lo > 1e-12 else np.zeros_like(x)


class DynamicWindowPolicy(ReactivePolicy):
    """The Dynamic Window Approach on the route, with SB3's ``predict`` signature; reads only the view."""

    parameter_class = DWAParameters

    def paths(self, view: PlannerView, decision: DWADecision) -> tuple[np.ndarray, np.ndarray]:
        return decision.paths, decision.admissible

    def decide(self, view: PlannerView) -> DWADecision:
        """Window, rollouts, admissibility and scores for ``view``; the chosen command within the limits."""
        p = self.parameters
        dt, a_max, w_max, v = view.dt, view.max_acceleration, view.max_yaw_rate, view.uav_speed
        v_lo, v_hi = max(0.0, v - a_max * dt), min(view.max_speed, v + a_max * dt)
        speed = np.linspace(v_lo, v_hi, p.speed_samples) if p.speed_samples > 1 else np.array([min(max(v, v_lo),
                                                                                                    v_hi)])
        yaw = np.linspace(-w_max, w_max, p.yaw_samples)
        v1 = np.repeat(speed, len(yaw))
        w1 = np.tile(yaw, len(speed))
        n = len(v1)
        steps = max(1, math.ceil(p.horizon / dt - 1e-9))
        held, held_heading = rollout(view, np.broadcast_to(v1[:, None], (n, steps)),
                                     np.broadcast_to(w1[:, None], (n, steps)))
        reach = v_hi * steps * dt + p.clearance_cap  # braking stays on the held arc
        rows = discs(view, 0.0, reach)
        goal = np.asarray(view.goal, dtype=np.float64)
        held_clear = clearance(view, held, rows, 0.0)
        held_clear[_arrived(held, goal, p.arrive_radius)] = np.inf
        held_min = held_clear.min(axis=1)
        admissible = held_min >= p.margin
        brake_min = np.full(n, -np.inf)
        retry = np.flatnonzero(~admissible)
        if len(retry):
            # braking on the same arc: v' for the first step, then -a_max until stopped, curvature ω / v' held
            vr, wr = v1[retry], w1[retry]
            stop = max(math.ceil(vr.max() / (a_max * dt)) + 1, steps)  # stopped, then held until the horizon
            vb = np.maximum(vr[:, None] - a_max * dt * np.arange(stop), 0.0)
            kappa = np.divide(wr, vr, out=np.zeros(len(retry)), where=vr > 0)
            braking, _ = rollout(view, vb, kappa[:, None] * vb)
            brake_clear = clearance(view, braking, rows, 0.0)
            brake_clear[_arrived(braking, goal, p.arrive_radius)] = np.inf
            brake_min[retry] = brake_clear.min(axis=1)
            admissible[retry] = brake_min[retry] >= p.margin

        carrot, _ = self.tracker.lookahead_point(view, v_hi * steps * dt + p.lookahead)
        end = held[:, -1]
        bearing = np.arctan2(carrot[1] - end[:, 1], carrot[0] - end[:, 0])
        heading = 1.0 - np.abs(wrap(bearing - held_heading[:, -1])) / math.pi
        heading[np.isinf(held_clear[:, -1])] = 1.0  # the arc reaches the goal
        terms = (heading, np.minimum(held_min, p.clearance_cap), -np.abs(v1 - view.cruise_speed))
        pool = admissible if admissible.any() else np.ones(n, dtype=bool)
        score = sum(w * _normalise(x, pool) for w, x in zip((p.heading_weight, p.clearance_weight, p.speed_weight),
                                                             terms))
        if admissible.any():
            chosen = int(np.argmax(np.where(admissible, score, -np.inf)))
        else:
            chosen = int(np.argmax(np.maximum(held_min, brake_min)))
        acceleration = min(max((v1[chosen] - v) / dt, -a_max), a_max)
        return DWADecision(v1, w1, admissible, score, chosen, acceleration, float(w1[chosen]), held)
