"""The paper's planner on the env: ``ClusterPilot``, the decision loop shared by every policy that flies clusters.

Decision points, the cluster, flying a chosen candidate; it reads only ``planner_view()``. One loop,
``ClusterPilot.step(view, choose)``: pending cluster -> ``choose(decision)`` -> commit -> overlay -> record.
``PaperSplinePolicy`` passes ``cost_selector`` (eq. (20)), ``SB3Policy`` a trained model;
``CandidateActionWrapper`` splits the loop at the choice (``pending``, then ``decide`` with the agent's
action), so an agent that picks ``cost_selector(decision)`` flies the policy's episode. Per-episode state
lives in ``ClusterPilot.episode`` (an ``Episode``), replaced when the env's route changes.

Our extensions beyond the paper, which handles one threat at a
time: every visible threat enters the costs (R and the dynamic cost); the cluster surrounds the most urgent
threatening one - a static threat's centre, or for a moving threat the point where it would meet the UAV
flying straight on at its speed; each newly visible threat is a new decision point, and so is a moving
threat whose velocity changes. The map edge counts as an obstacle in R. When every candidate of the cluster
collides, longer clusters (``LONGER_CLUSTERS``) are tried before the least bad candidate is flown; while it
is flown the pilot looks again at every step and re-plans whenever the plan still conflicts with a visible
threat, since the threats move and a safe candidate may appear. (A fallback forced by known obstacles or the
map edge alone is not re-planned: the plan is only checked against threats.)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from baselines.planners.control import PurePursuit
from baselines.planners.paper.cluster import paper_omegas
from baselines.planners.paper.dynamic import GaussianAccelerationFilter
from baselines.planners.paper.evaluate import ClusterEvaluation, evaluate_cluster
from baselines.planners.paper.parameters import PAPER_PARAMETERS, CostParameters
from uav_threat_env.route import nearest_vertex

#: Velocity change of a moving threat (m/s) that makes its prediction stale and triggers a re-plan.
REPLAN_VELOCITY_CHANGE = 0.1
#: Distance past the route point nearest to A at which the flown path rejoins the route (m).
REJOIN_DISTANCE = 4.0
#: Length of the current plan checked against visible threats at a decision point (m).
PLAN_HORIZON = 60.0
#: Target speed, as a fraction of cruise, when no candidate is feasible.
FALLBACK_SPEED_FRACTION = 0.5
#: Planning steps of one cluster whose accelerations the dynamic cost's Gaussian filter averages.
ACCELERATION_WINDOW = 5
#: Stretch factors tried, in order, when every candidate of a cluster collides: the cluster's threat point
#: moved away from the UAV by this factor, so the common end point A lies beyond what blocks it.
LONGER_CLUSTERS = (1.4, 1.8)


def candidate_labels(n: int) -> list[str]:
    """The paper's names r1 … rN for candidates in ascending ω: r1 is the leftmost (largest ω), as the
    paper numbers its clusters from top to bottom."""
    return [f"r{n - k}" for k in range(n)]


@dataclass
class Decision:
    """A pending or committed choice: the evaluated cluster and the threat it surrounds."""

    evaluation: ClusterEvaluation
    threat_id: int
    stretch: float = 1.0
    """The cluster's threat point moved from the UAV by this factor (1: the paper's cluster)."""
    index: int | None = None


@dataclass
class Episode:
    """A pilot's state over one episode (one route)."""

    route: np.ndarray
    """The env's route ``(M, 2)``, metres; a new route object is a new episode."""
    route_s: np.ndarray
    """Distance along the route to each of its points, metres (``PlannerView.route_arc``)."""
    seen: dict[int, np.ndarray] = field(default_factory=dict)
    """Last seen velocity ``(2,)`` m/s of each visible threat, by id."""
    accelerations: GaussianAccelerationFilter = field(
        default_factory=lambda: GaussianAccelerationFilter(window=ACCELERATION_WINDOW))
    """Raw accelerations of the committed cluster's planning steps (the dynamic cost's filter)."""
    decision: Decision | None = None
    """The committed decision being flown."""
    fallback: bool = False
    """The committed candidate is infeasible or collides: flown slowly, re-planned every step."""
    decisions: int = 0
    """Decisions committed so far."""


#: Picks a candidate index of a pending decision: ``cost_selector``, an agent, a trained model.
Chooser = Callable[[Decision], int]


def cost_selector(decision: Decision) -> int:
    """The paper's choice: the least total cost (eq. (20)) among the feasible candidates."""
    return decision.evaluation.index


@dataclass
class ClusterPilot:
    """Decision points, clusters and path following for one env. Reads only ``planner_view()``."""

    n_candidates: int = 17
    """9 or 17: the paper's two clusters (ω in [-2, 2] or [-4, 4], step 0.5, times radius sum)."""
    margin: float = 0.5
    """Planner's clearance buffer (m): added to threat + UAV radius in the cluster's ω unit, and to the UAV
    radius in the collision tests of the costs (dropped for a cluster where no candidate clears it)."""
    parameters: CostParameters = PAPER_PARAMETERS
    """The constants of ``evaluate_cluster`` (weights, sigma, theta_max, lambdas, moving_threats, ...)."""
    controller: PurePursuit = field(default_factory=PurePursuit)

    def __post_init__(self) -> None:
        if not isinstance(self.parameters, CostParameters):
            raise TypeError(f"parameters must be a CostParameters, got {type(self.parameters).__name__}")
        paper_omegas(self.n_candidates, 1.0)  # validates the count
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"margin must be a finite number >= 0 m, got {self.margin!r}")
        self.episode: Episode | None = None

    # --- per episode -------------------------------------------------------------------------------
    def sync(self, view) -> Episode:
        """The current episode's state; a new one (and the route as the path) when ``view.route`` is new."""
        if self.episode is None or view.route is not self.episode.route:
            self.controller.set_path(view.route, view.route_arc)
            self.episode = Episode(view.route, view.route_arc)
        return self.episode

    # --- decisions ---------------------------------------------------------------------------------
    def pending(self, view) -> Decision | None:
        """A new decision when a threat appeared (or a moving threat changed velocity, or the pilot is flying
        a fallback) and the current plan conflicts with some visible threat; None otherwise."""
        episode = self.sync(view)
        new = episode.fallback  # flying the least bad candidate: look again every step
        for threat_id, row in zip(view.threat_ids.tolist(), view.threats):
            old = episode.seen.get(threat_id)
            if old is None or np.hypot(*(row[2:4] - old)) > REPLAN_VELOCITY_CHANGE:
                new = True
            episode.seen[threat_id] = row[2:4].copy()
        if not new:
            return None
        target = self._most_urgent(view)
        if target is None:
            return None
        threat_id, centre, radius = target
        origin = np.asarray(view.uav_position)
        first = None
        for stretch in (1.0, *LONGER_CLUSTERS):
            decision = Decision(self._evaluate(view, origin + stretch * (centre - origin), radius, threat_id,
                                               stretch), threat_id, stretch)
            if not decision.evaluation.collision.all():
                return decision
            if first is None:
                first = decision
        return first  # nothing clears: the paper's own cluster, least cost

    def _evaluate(self, view, centre: np.ndarray, radius: float, threat_id: int,
                  stretch: float) -> ClusterEvaluation:
        """The cluster around ``centre`` scored with the planner's buffer, or with bare contact (as the paper
        tests) when no candidate clears the buffer. The acceleration filter smooths re-plans of one cluster
        (same threat, same stretch), not across clusters."""
        omegas = paper_omegas(self.n_candidates, radius + view.uav_radius + self.margin)
        history = self.episode.accelerations.history if self._continues(threat_id, stretch) else None
        for pad in (self.margin, 0.0):
            evaluation = evaluate_cluster(
                view.uav_position, centre, omegas, view.route, view.obstacles, view.threats,
                uav_radius=view.uav_radius + pad, uav_heading=view.uav_heading, v0=view.cruise_speed,
                acceleration_history=history, map_size=view.world_size, params=self.parameters)
            if not evaluation.collision.all():
                break
        return evaluation

    def _continues(self, threat_id: int, stretch: float) -> bool:
        """Whether a cluster around ``threat_id`` at ``stretch`` re-plans the committed one (its accelerations
        share the filter)."""
        last = self.episode.decision
        return last is not None and (last.threat_id, last.stretch) == (threat_id, stretch)

    def _most_urgent(self, view):
        """(id, cluster centre, radius) of the visible threat that the current plan, flown at cruise speed,
        would meet first closer than its radius plus the UAV's (and ``margin``); None if the plan is clear.
        The centre is where that threat is at the moment of the conflict (a static threat's own centre)."""
        controller = self.controller
        s_here = controller.project(view.uav_position)
        ahead = (controller.s >= s_here) & (controller.s <= s_here + PLAN_HORIZON)
        points = controller.points[ahead]
        times = (controller.s[ahead] - s_here) / view.cruise_speed
        threats = view.threats
        if not len(points) or not len(threats):
            return None
        future = threats[:, None, :2] + threats[:, None, 2:4] * times[None, :, None]  # (T, K, 2)
        gap = np.linalg.norm(future - points[None], axis=2) - threats[:, None, 4]
        conflict = gap < view.uav_radius + self.margin
        if not conflict.any():
            return None
        first = np.where(conflict.any(axis=1), conflict.argmax(axis=1), len(times))
        row = int(np.argmin(first))
        centre = future[row, first[row]]
        if np.hypot(*(centre - view.uav_position)) <= threats[row, 4] + view.uav_radius:
            return None  # already on top of it: no cluster can start here
        return int(view.threat_ids[row]), centre, float(threats[row, 4])

    def commit(self, view, decision: Decision, index: int) -> None:
        """Fly candidate ``index`` of ``decision`` to A, then rejoin the route."""
        n = len(decision.evaluation.candidates)
        if not (isinstance(index, (int, np.integer)) and 0 <= index < n):
            raise ValueError(f"candidate index must be an integer in [0, {n - 1}], got {index!r}")
        episode = self.sync(view)
        decision.index = int(index)
        if not self._continues(decision.threat_id, decision.stretch):
            episode.accelerations.reset()
        episode.decision = decision
        episode.decisions += 1
        # Infeasible (eq. (11)) or colliding (R = 1): the least bad choice, flown slowly.
        episode.fallback = bool(not decision.evaluation.feasible[index] or decision.evaluation.collision[index])
        episode.accelerations.push(decision.evaluation.dynamic.acceleration)
        chosen = decision.evaluation.candidates[index]
        end = chosen[-1]
        nearest = nearest_vertex(episode.route, end)
        rejoin = int(np.searchsorted(episode.route_s, episode.route_s[nearest] + REJOIN_DISTANCE))
        self.controller.set_path(np.vstack([chosen, episode.route[min(rejoin, len(episode.route) - 1):]]))

    def decide(self, view, decision: Decision, index: int, show: Callable[..., None] | None = None) -> dict:
        """Commit candidate ``index`` of ``decision``, draw the cluster with ``show`` (the env's
        ``set_overlay``; None: no drawing) and return the record: time, threat id, the chosen index, the
        cost selector's, whether it is a fallback, and the total costs."""
        self.commit(view, decision, index)
        evaluation = decision.evaluation
        fallback = self.episode.fallback
        if show is not None:
            show(paths=evaluation.candidates, chosen=decision.index,
                 labels=candidate_labels(len(evaluation.candidates)),
                 note="no safe feasible candidate: least cost, slowing down" if fallback else None)
        return {"time": view.time, "threat_id": decision.threat_id, "chosen": decision.index,
                "selector": evaluation.index, "fallback": fallback, "total": evaluation.total.copy()}

    def step(self, view, choose: Chooser, show: Callable[..., None] | None = None) -> tuple[np.ndarray, dict | None]:
        """One env step of the decision loop: at a decision point ``choose`` picks the candidate, which is
        committed (``decide``); returns the path-following command and the decision's record (None if none)."""
        decision = self.pending(view)
        record = None if decision is None else self.decide(view, decision, choose(decision), show)
        return self.action(view), record

    # --- control -----------------------------------------------------------------------------------
    def action(self, view) -> np.ndarray:
        """Path-following command toward the current path (route or candidate + route)."""
        speed = view.cruise_speed * (FALLBACK_SPEED_FRACTION if self.sync(view).fallback else 1.0)
        return self.controller.action(view.uav_position, view.uav_heading, view.uav_speed, speed,
                                      view.max_acceleration, view.max_yaw_rate)
