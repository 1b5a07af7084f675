"""``MultiThreatSplinePolicy`` (``paper-multi``): the paper's cluster planner against every visible threat at once,
with a DWA step guard (6. below) - a hybrid; ``paper-multi-noguard`` is the cluster planner alone (``guard=0``).

``MultiThreatPilot`` is a ``ClusterPilot`` (decision loop, commit, path following, overlay, records) that keeps
the paper's candidate family (eqs. (1)-(7)) and its costs and selector (``evaluate_cluster``, eqs. (8)-(21)) but
chooses the cluster, and re-plans, against all visible threats and known obstacles jointly. It reads only
``planner_view()``; ``paper`` and ``paper-literal`` are untouched (nothing in ``baselines.planners.paper`` changed).

Departures from the paper (beyond those of ``paper``, which it keeps: every visible threat in R and the dynamic
cost, R for moving threats tested where they will be, the map edge in R, the planner's buffer ``margin``):

1. **Where the common end point A lies.** The paper puts A at ``1.5 Δx`` along O -> threat. Here a family of
   end points is tried: the paper's A and its stretches (``stretches``, 1 first), and points on the route
   beyond the conflict (``route_ends``, arc metres past the conflict point's route projection), each also
   shifted sideways (``lateral_offsets``, metres along the route's normal). The cluster ending at A is the
   paper's cluster around the virtual centre ``O + (A - O) / 1.5`` (eqs. (1)-(2), (7) unchanged, so every
   candidate ends exactly at A), ω in the unit of the conflicting threat (radius + UAV radius + margin), as in
   ``paper``. A far end point gives one cluster around a group of threats.
2. **Which cluster is flown: a space-time screen.** Each cluster's candidates (``screen_points`` samples) are
   flown from O at cruise speed against every visible threat's constant-velocity track (its clearance
   reduced by the distance the threat covers in ``lag`` seconds), the known obstacles, the threats at rest and
   the map edge; so is the continuation - the rejoin leg from A to the route point ``REJOIN_DISTANCE`` past
   A's nearest (where ``ClusterPilot.commit`` rejoins) and ``continuation`` metres of route after it, its
   times offset by the candidate's length. Tests in order (``_tiers``): candidate and continuation clear by
   the buffer plus ``clearance``, plus half of it, plus nothing, each also *flyable* (largest curvature at most
   ``curvature_limit`` of the UAV's tightest turn at cruise, ``max_yaw_rate / cruise_speed``, and no turn
   above ``turn_limit`` at O, at A or at the rejoin point: pure pursuit cuts bends and corners); then clear
   by the buffer; then the candidate alone clear by the buffer. At the first test some candidate passes, the
   paper's own cluster is kept if one of its candidates passes (so most single-threat decisions are the
   paper's), else the cluster whose passing candidate gives the shortest path to a common route point. The
   paper's cluster is screened first and the others only when it fails the first test. Only the chosen
   cluster is scored with ``evaluate_cluster`` (with the buffer, then bare contact, as ``paper``).
3. **Which candidate is flown.** The least total cost (eq. (20)) among candidates that are feasible (eq. (11)),
   collision-free (R = 0) and passed the screen's test; the evaluation's ``index`` is replaced by that choice
   (``dataclasses.replace``), so ``cost_selector`` - and a ``CandidateActionWrapper`` agent that copies it -
   flies it. When no candidate of the family passes any test, the candidate that keeps farthest from
   everything is flown (the paper's least-cost candidate is often the straight one through the threat),
   slowly and re-planned every step as ``paper``'s fallback.
4. **Chained clusters.** A continuation that runs into the next threat fails the screen, so A moves beyond it
   (or beside it); a cluster whose end point leads into a threat is not flown while another passes.
5. **When to re-plan.** The paper plans when a threat appears. Here the current plan (flown path, resampled
   every ``PLAN_SPACING`` m over ``PLAN_HORIZON`` m: a rejoin leg is one long segment) is checked at every step
   in space-time against every visible threat, the known obstacles and the map edge: after a new threat, a
   changed velocity or a fallback, a conflict with the buffer re-plans (as ``paper``); at any other step a
   conflict with bare contact does - so a threat that appears mid-dodge, a prediction gone stale or a
   continuation that now meets a threat re-plans the dodge. The cluster surrounds the first conflict: a
   threat where it will be then, or a known obstacle.
6. **A step guard (not in the paper).** Pure pursuit flies a re-planned dodge metres off the candidate, and a
   moving threat can then meet the UAV where the plan is clear. So every step the command that follows the plan
   is flown ahead (the UAV's unicycle, held for ``guard`` seconds, and braking on the same arc) against the
   visible threats where they will be, the known obstacles and the map edge; when neither keeps the buffer
   ``margin``, that step flies the Dynamic Window's command (``baselines.planners.dwa``, its default settings)
   instead, and the plan is taken up again from wherever the UAV then is. ``guard = 0`` turns it off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np

from baselines.planners.dwa import DynamicWindowPolicy
from baselines.planners.paper.cluster import END_FACTOR, _curvature, _rotate, cluster_frame, cubic_local, paper_omegas
from baselines.planners.paper.evaluate import ClusterEvaluation
from baselines.planners.paper.pilot import PLAN_HORIZON, REJOIN_DISTANCE, REPLAN_VELOCITY_CHANGE, ClusterPilot, Decision
from baselines.planners.paper_policy import PaperSplinePolicy
from baselines.planners.reactive import clearance, discs, rollout
from uav_threat_env.route import nearest_vertex

__all__ = ["MultiThreatPilot", "MultiThreatSplinePolicy"]

#: ``MultiThreatSplinePolicy`` keyword arguments that go to the pilot (the rest are ``CostParameters``).
PILOT_OPTIONS = ("margin", "stretches", "route_ends", "lateral_offsets", "continuation", "screen_points", "clearance",
                 "curvature_limit", "turn_limit", "lag", "guard")
#: Spacing of the plan's samples in the conflict test (m).
PLAN_SPACING = 0.5
#: Spacing of the continuation's samples in the screen (m).
CONTINUATION_SPACING = 1.0


def _arc(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length ``(..., P)`` along the last-but-one axis of ``(..., P, 2)`` polylines."""
    d = np.diff(points, axis=-2)
    steps = np.hypot(d[..., 0], d[..., 1])
    return np.concatenate([np.zeros(steps.shape[:-1] + (1,)), np.cumsum(steps, axis=-1)], axis=-1)


def _static_circles(threats: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """``(C, 3)`` circles that do not move: the known obstacles and the threats at rest."""
    still = threats[(threats[:, 2] == 0.0) & (threats[:, 3] == 0.0)]
    return np.concatenate([obstacles[:, :3], still[:, [0, 1, 4]]], axis=0)


def _still_gap(points: np.ndarray, circles: np.ndarray, side: float, reach: float) -> np.ndarray:
    """Smallest clearance (m, centre distance less radius) of each polyline ``(..., P, 2)`` to the still
    ``circles`` ``(C, 3)`` and to the map edge [0, side]^2; circles further than ``reach`` beyond the samples'
    bounding box are left out (their clearance exceeds ``reach``)."""
    gap = np.minimum(points.min(axis=-2), side - points.max(axis=-2)).min(axis=-1)
    flat = points.reshape(-1, 2)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    far = circles[:, 2:3] + reach
    near = circles[((circles[:, :2] > lo - far) & (circles[:, :2] < hi + far)).all(axis=1)]
    if len(near):
        extra = (slice(None),) + (None,) * (points.ndim - 1)  # circles on a new first axis
        d2 = points[..., 0] - near[extra + (0,)]  # in place: the largest arrays of a decision
        d2 *= d2
        dy = points[..., 1] - near[extra + (1,)]
        dy *= dy
        d2 += dy
        np.minimum(gap, (np.sqrt(d2.min(axis=-1)) - near[extra[:-1] + (2,)]).min(axis=0), out=gap)
    return gap


def _track_gap(x: np.ndarray, y: np.ndarray, times: np.ndarray, threats: np.ndarray, lag: float) -> np.ndarray:
    """Smallest clearance (m) of polylines with sample coordinates ``x``, ``y`` reached at ``times`` (s; the
    three broadcast to ``(..., P)``) to every moving threat where it is then (constant velocity), less the
    distance it covers in ``lag`` seconds (the UAV's timing is not exact); inf if none."""
    gap = np.full(np.broadcast_shapes(x.shape, y.shape, times.shape)[:-1], np.inf)
    for tx, ty, vx, vy, r in threats[(threats[:, 2] != 0.0) | (threats[:, 3] != 0.0)]:
        d2 = (x - tx - vx * times) ** 2 + (y - ty - vy * times) ** 2
        np.minimum(gap, np.sqrt(d2.min(axis=-1)) - r - lag * math.hypot(vx, vy), out=gap)
    return gap


def _wrapped(angle: np.ndarray) -> np.ndarray:
    """``|angle|`` wrapped to [0, π] (rad)."""
    return np.abs(np.remainder(angle + np.pi, 2.0 * np.pi) - np.pi)


@dataclass
class MultiThreatPilot(ClusterPilot):
    """``ClusterPilot`` whose clusters end where the path is free of every visible threat (module docstring).

    A decision's ``stretch`` holds its end point's key, ``("stretch", s)`` or ``("route", d, lateral)``: it
    names the cluster, so re-plans of one cluster share the dynamic cost's acceleration filter as in ``paper``.
    """

    stretches: tuple[float, ...] = (1.0, 1.4, 1.8, 2.2)
    """Factors on the O -> conflict distance of the paper's end point A (1: the paper's cluster, tried first)."""
    route_ends: tuple[float, ...] = (6.0, 12.0, 20.0, 30.0)
    """End points on the route this far (m, arc) beyond the conflict point's projection."""
    lateral_offsets: tuple[float, ...] = (0.0, -6.0, 6.0)
    """Sideways shifts (m, along the route normal, + to the left) of each route end point."""
    continuation: float = 20.0
    """Route checked after the rejoin point (m)."""
    screen_points: int = 31
    """Samples per candidate in the screen (the chosen cluster is then scored with the costs' own)."""
    clearance: float = 1.0
    """Clearance (m) beyond the buffer that the screen asks of candidate and continuation first: pure pursuit
    cuts the candidate's bends."""
    curvature_limit: float = 0.8
    """Largest candidate curvature the screen asks for first, as a fraction of the UAV's tightest turn at
    cruise speed (``max_yaw_rate / cruise_speed``)."""
    turn_limit: float = 1.2
    """Largest turn (rad) the screen asks for first: from the UAV's heading onto a cluster's start direction, at A
    onto the rejoin leg and at the rejoin point onto the route (pure pursuit cuts corners)."""
    lag: float = 0.15
    """Timing error (s) the screen allows the UAV: a moving threat's clearance shrinks by its speed times it."""
    guard: float = 1.5
    """Horizon (s) of the step guard (module docstring, 6); 0 turns it off. ``guard_steps`` counts the steps it
    flew the Dynamic Window's command."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("stretches", "route_ends", "lateral_offsets"):
            values = getattr(self, name)
            if not (isinstance(values, tuple) and values and all(
                    isinstance(v, (int, float)) and math.isfinite(v) for v in values)):
                raise ValueError(f"{name} must be a non-empty tuple of finite numbers, got {values!r}")
        if not all(v > 0 for v in self.stretches) or self.stretches[0] != 1.0:
            raise ValueError(f"stretches must be > 0 and start with the paper's 1.0, got {self.stretches!r}")
        if not all(v > 0 for v in self.route_ends):
            raise ValueError(f"route_ends must be > 0 m, got {self.route_ends!r}")
        for name in ("continuation", "clearance", "curvature_limit", "turn_limit", "lag", "guard"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        self._dwa = DynamicWindowPolicy() if self.guard > 0 else None
        self.guard_steps = 0
        if isinstance(self.screen_points, bool) or not isinstance(self.screen_points, int) or self.screen_points < 2:
            raise ValueError(f"screen_points must be an integer >= 2, got {self.screen_points!r}")

    # --- decisions ---------------------------------------------------------------------------------
    def pending(self, view) -> Decision | None:
        """A new decision when the current plan conflicts in space-time: with the buffer after a new threat,
        a changed velocity or a fallback (as ``ClusterPilot``), with bare contact at any step."""
        episode = self.sync(view)
        new = episode.fallback
        for threat_id, row in zip(view.threat_ids.tolist(), view.threats):
            old = episode.seen.get(threat_id)
            if old is None or np.hypot(*(row[2:4] - old)) > REPLAN_VELOCITY_CHANGE:
                new = True
            episode.seen[threat_id] = row[2:4].copy()
        target = self._first_conflict(view, view.uav_radius + self.margin) if new else None
        if target is None:
            target = self._first_conflict(view, view.uav_radius)
        if target is None:
            return None
        return self._plan(view, *target)

    def _first_conflict(self, view, pad: float):
        """(id, centre, radius) of the first conflict of the current plan flown at cruise speed from here,
        ``PLAN_HORIZON`` metres: a threat (id >= 0) where it will be then, or a known obstacle or the map edge
        (id -1, the obstacle's centre, or the conflict point with radius 0); None when it is clear or the UAV
        is already on top of the conflict."""
        controller = self.controller
        s_here = controller.project(view.uav_position)
        # resampled: a rejoin leg from A to the route is one long segment of the path
        s = np.arange(s_here, min(s_here + PLAN_HORIZON, controller.length), PLAN_SPACING)
        if not len(s):
            return None
        points = np.column_stack([np.interp(s, controller.s, controller.points[:, 0]),
                                  np.interp(s, controller.s, controller.points[:, 1])])
        times = (s - s_here) / view.cruise_speed
        first, found = len(points), None
        threats = view.threats
        if len(threats):
            future = threats[:, None, :2] + threats[:, None, 2:4] * times[None, :, None]  # (T, K, 2)
            d = future - points[None]
            hit = np.einsum("tkj,tkj->tk", d, d) < (threats[:, None, 4] + pad) ** 2
            if hit.any():
                k = np.where(hit.any(axis=1), hit.argmax(axis=1), len(points))
                row = int(np.argmin(k))
                first = int(k[row])
                found = int(view.threat_ids[row]), future[row, first], float(threats[row, 4])
        obstacles = view.obstacles
        if len(obstacles):
            d = points[:, None] - obstacles[None, :, :2]
            hit = np.einsum("koj,koj->ko", d, d) < (obstacles[:, 2] + pad) ** 2
            if hit.any():
                k = np.where(hit.any(axis=0), hit.argmax(axis=0), len(points))
                row = int(np.argmin(k))
                if k[row] < first:
                    first = int(k[row])
                    found = -1, obstacles[row, :2].copy(), float(obstacles[row, 2])
        edge = ((points < pad) | (points > view.world_size - pad)).any(axis=1)
        if edge.any() and int(edge.argmax()) < first:
            first = int(edge.argmax())
            found = -1, points[first].copy(), 0.0
        if found is None or np.hypot(*(found[1] - view.uav_position)) <= found[2] + view.uav_radius:
            return None  # clear, or already on top of it: no cluster can start here
        return found

    def _end_points(self, view, origin: np.ndarray, centre: np.ndarray) -> tuple[list[np.ndarray], list[tuple]]:
        """The family of end points A (module docstring, 1) and a key per end point naming its rule."""
        ends = [origin + END_FACTOR * s * (centre - origin) for s in self.stretches]
        keys = [("stretch", s) for s in self.stretches]
        route, arc = view.route, view.route_arc
        s_c = arc[nearest_vertex(route, centre)]
        for d in self.route_ends:
            i = min(int(np.searchsorted(arc, s_c + d)), len(route) - 1)
            j = min(i + 1, len(route) - 1)
            tangent = route[j] - route[max(j - 1, 0)]
            normal = np.array([-tangent[1], tangent[0]]) / max(np.hypot(*tangent), 1e-9)
            for lateral in self.lateral_offsets:
                ends.append(route[i] + lateral * normal)
                keys.append(("route", d, lateral))
        return ends, keys

    def _plan(self, view, threat_id: int, centre: np.ndarray, radius: float) -> Decision:
        """Screen the family of clusters, score the chosen one (module docstring, 2-3). The paper's own
        cluster is screened first and the others only when it has no candidate that passes."""
        origin = np.asarray(view.uav_position, dtype=float)
        ends, keys = self._end_points(view, origin, centre)
        unit = radius + view.uav_radius + self.margin
        omegas = paper_omegas(self.n_candidates, unit)
        tiers = self._tiers(view)
        screen = self._screen(view, origin, ends[:1], omegas)
        if not self._passes(view, screen, tiers[0]).any():
            # an end point that puts the virtual centre inside the conflict's own reach cannot surround it
            keep = [k for k in range(1, len(ends)) if np.hypot(*(ends[k] - origin)) / END_FACTOR > unit]
            ends, keys = [ends[0]] + [ends[k] for k in keep], [keys[0]] + [keys[k] for k in keep]
            screen = tuple(np.concatenate([p, q]) for p, q in
                           zip(screen, self._screen(view, origin, ends[1:], omegas)))
        for tier in tiers:
            ok = self._passes(view, screen, tier)
            if ok.any():  # the paper's cluster if it passes, else the shortest
                chosen = 0 if ok[0].any() else int(np.argmin(np.where(ok, screen[4], np.inf).min(axis=1)))
                passing = ok[chosen]
                break
        else:  # none passes: the candidate that keeps farthest from everything, flown as a fallback
            chosen = int(np.argmax(screen[0].max(axis=1)))
            passing = screen[0][chosen] == screen[0][chosen].max()
        end_centre = origin + (ends[chosen] - origin) / END_FACTOR
        evaluation = self._evaluate(view, end_centre, radius, threat_id, keys[chosen])
        return Decision(self._choose(evaluation, passing), threat_id, keys[chosen])

    def _tiers(self, view) -> list[tuple[float, float, bool]]:
        """The screen's tests, strictest first, each (clearance of the candidate and of its continuation, m;
        whether it must be flyable - its curvature and its turns at O, A and the rejoin point): clear by the buffer
        plus ``clearance``, then half of it, then the buffer alone, each flyable; clear by the buffer; the
        candidate alone clear by the buffer."""
        buffer = view.uav_radius + self.margin
        half = buffer + self.clearance / 2
        strict = buffer + self.clearance
        return [(strict, strict, True), (half, half, True), (buffer, buffer, True), (buffer, buffer, False),
                (buffer, -np.inf, False)]

    def _passes(self, view, screen, tier) -> np.ndarray:
        """``(C, N)``: which candidates pass ``tier`` (see ``_tiers``) of the ``screen``."""
        gap, after, kappa, turn, _ = screen
        ok = (gap > tier[0]) & (after > tier[1])
        if tier[2]:
            ok &= (kappa <= self.curvature_limit * view.max_yaw_rate / view.cruise_speed) & (turn <= self.turn_limit)
        return ok

    def _screen(self, view, origin: np.ndarray, ends: list[np.ndarray], omegas: np.ndarray):
        """Per cluster ending at each of ``ends`` and per candidate, ``(C, N)`` each: the clearance (m) of the
        candidate and of its continuation, the candidate's largest curvature (1/m), the largest of the cluster's
        turns at O (from the UAV's heading), at A and at the rejoin point (rad), and the path length to a common
        route point less a constant (m) (module docstring, 2)."""
        n, p = len(omegas), self.screen_points
        if not ends:
            return tuple(np.zeros((0, n)) for _ in range(5))
        u = np.linspace(0.0, END_FACTOR, p)
        lateral, slope, bend = cubic_local(omegas, 1.0, u)  # eq. (1) at unit Δx: y(x) = lateral(x / Δx)
        pts = np.empty((len(ends), n, p, 2))
        dxs = np.empty(len(ends))
        alphas = np.empty(len(ends))
        for c, a in enumerate(ends):
            alphas[c], dxs[c] = cluster_frame(origin, origin + (a - origin) / END_FACTOR)
            pts[c] = _rotate(origin, alphas[c], (u * dxs[c])[None, :], lateral)  # eq. (7)
        dxs = dxs[:, None, None]
        kappa = np.abs(_curvature(slope / dxs, bend / dxs**2)).max(axis=2)  # (C, N)
        arc = _arc(pts)
        reach = view.uav_radius + self.margin + self.clearance
        circles = _static_circles(view.threats, view.obstacles)
        gap = np.minimum(_still_gap(pts, circles, view.world_size, reach),
                         _track_gap(pts[..., 0], pts[..., 1], arc / view.cruise_speed, view.threats, self.lag))

        # continuation: A -> the route point REJOIN_DISTANCE past A's nearest, then `continuation` m of route
        route, route_arc = view.route, view.route_arc
        a = np.asarray(ends)  # (C, 2)
        nearest = (((route[None] - a[:, None]) ** 2).sum(axis=2)).argmin(axis=1)
        i = np.minimum(np.searchsorted(route_arc, route_arc[nearest] + REJOIN_DISTANCE), len(route) - 1)
        rejoin = route[i]
        to_route = np.hypot(*(rejoin - a).T)  # (C,)
        length = to_route + np.minimum(self.continuation, route_arc[-1] - route_arc[i])
        s = np.minimum(np.arange(0.0, length.max() + CONTINUATION_SPACING, CONTINUATION_SPACING)[None],
                       length[:, None])  # (C, S), held at each line's end
        leg = s < to_route[:, None]
        w = (s / np.maximum(to_route, 1e-9)[:, None])[..., None]
        on_route = route_arc[i][:, None] + s - to_route[:, None]
        line = np.where(leg[..., None], a[:, None] + w * (rejoin - a)[:, None],
                        np.stack([np.interp(on_route, route_arc, route[:, 0]),
                                  np.interp(on_route, route_arc, route[:, 1])], axis=-1))  # (C, S, 2)
        t = (arc[..., -1:] + s[:, None]) / view.cruise_speed  # (C, N, S)
        after = np.minimum(_still_gap(line, circles, view.world_size, reach)[:, None],
                           _track_gap(line[:, None, :, 0], line[:, None, :, 1], t, view.threats, self.lag))
        # turns: onto α at O (every candidate leaves O and reaches A along α), onto the rejoin leg at A, onto
        # the route at the rejoin point
        leg_heading = np.arctan2(rejoin[:, 1] - a[:, 1], rejoin[:, 0] - a[:, 0])
        ahead = np.minimum(i + 1, len(route) - 1)
        route_heading = np.arctan2(*(route[ahead] - route[ahead - 1]).T[::-1])
        turn = np.maximum.reduce([_wrapped(alphas - view.uav_heading), _wrapped(leg_heading - alphas),
                                  _wrapped(route_heading - leg_heading)])
        return (gap, after, kappa, np.broadcast_to(turn[:, None], gap.shape),
                arc[..., -1] + to_route[:, None] - route_arc[i][:, None])

    # --- control -----------------------------------------------------------------------------------
    def action(self, view) -> np.ndarray:
        """Path-following command, unless flying it (held, or braking on its arc) comes closer than the buffer
        to a threat, an obstacle or the edge within ``guard`` seconds: then the Dynamic Window's command."""
        command = super().action(view)
        if self._dwa is None:
            return command
        dt, v = view.dt, view.uav_speed
        speed = min(max(v + command[0] * view.max_acceleration * dt, 0.0), view.max_speed)
        yaw = command[1] * view.max_yaw_rate
        steps = max(1, math.ceil(self.guard / dt - 1e-9))
        rows = discs(view, 0.0, speed * self.guard + self.margin)  # obstacles beyond it cannot break the buffer
        held, _ = rollout(view, np.full((1, steps), speed), np.full((1, steps), yaw))
        if clearance(view, held, rows, 0.0).min() >= self.margin:
            return command
        stop = max(math.ceil(speed / (view.max_acceleration * dt)) + 1, steps)
        vb = np.maximum(speed - view.max_acceleration * dt * np.arange(stop), 0.0)[None]
        braking, _ = rollout(view, vb, (yaw / speed if speed > 0 else 0.0) * vb)
        if clearance(view, braking, rows, 0.0).min() >= self.margin:
            return command
        self.guard_steps += 1
        self._dwa.tracker.reset()  # called now and then: its windowed projection would be stale
        return self._dwa.command(view)

    @staticmethod
    def _choose(evaluation: ClusterEvaluation, passing: np.ndarray) -> ClusterEvaluation:
        """The evaluation with ``index`` the least total among feasible, collision-free candidates that passed
        the screen (module docstring, 3); when there is none, the least total among those that passed the
        screen (in a fallback: the farthest-clear ones); unchanged when none did."""
        ok = evaluation.feasible & (evaluation.collision == 0) & passing
        if not ok.any():
            ok = passing  # the screen's least bad candidate (a fallback), else the paper's least cost
            if not ok.any():
                return evaluation
        index = int(np.argmin(np.where(ok, evaluation.total, np.inf)))
        return evaluation if index == evaluation.index else replace(evaluation, index=index)


class MultiThreatSplinePolicy(PaperSplinePolicy):
    """``paper-multi``: ``PaperSplinePolicy`` flying a ``MultiThreatPilot`` (moving threats predicted in R), with
    the DWA step guard; ``guard=0`` (``paper-multi-noguard``) flies the cluster planner's commands only. The
    benchmark reports the guard's steps (``pilot.guard_steps``) per episode and its share per suite."""

    def __init__(self, env: gym.Env, n_candidates: int = 17, overlay: bool = True, **options) -> None:
        pilot_options = {k: options.pop(k) for k in PILOT_OPTIONS if k in options}
        super().__init__(env, n_candidates=n_candidates, overlay=overlay, **options)
        self.pilot = MultiThreatPilot(n_candidates=n_candidates, parameters=self.pilot.parameters,
                                      **pilot_options)

