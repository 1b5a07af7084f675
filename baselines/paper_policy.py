"""``PaperSplinePolicy``: the paper's planner with SB3's ``predict`` signature - fly the route; when a sudden
threat appears, build the spline cluster around it, score it with the four costs (``baselines.paper``), fly
the cheapest candidate to its end point A and rejoin the route (``baselines.paper.pilot.ClusterPilot``).
"""

from __future__ import annotations

import gymnasium as gym

from baselines.paper.parameters import CostParameters
from baselines.paper.pilot import LONGER_CLUSTERS, ClusterPilot, Decision, candidate_labels

__all__ = ["LONGER_CLUSTERS", "ClusterPilot", "Decision", "PaperSplinePolicy", "candidate_labels"]


class PaperSplinePolicy:
    """The paper's planner with SB3's ``predict`` signature: the cost selector (eq. (20)) chooses."""

    def __init__(self, env: gym.Env, n_candidates: int = 17, overlay: bool = True,
                 moving_threats: str = "predicted", **cost_options) -> None:
        self.env = env
        self.pilot = ClusterPilot(n_candidates=n_candidates,
                                  parameters=CostParameters(moving_threats=moving_threats, **cost_options))
        self.overlay = overlay
        self.diagnostics: list[dict] = []

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        env = self.env.unwrapped
        view = env.planner_view()
        decision = self.pilot.pending(view)
        if decision is not None:
            evaluation = decision.evaluation
            self.pilot.commit(view, decision, evaluation.index)
            self.diagnostics.append({"time": view.time, "threat_id": decision.threat_id, "chosen": evaluation.index,
                                     "fallback": self.pilot.fallback, "total": evaluation.total.copy()})
            if self.overlay:
                note = "no safe feasible candidate: least cost, slowing down" if self.pilot.fallback else None
                env.set_overlay(paths=evaluation.candidates, chosen=evaluation.index,
                                labels=candidate_labels(len(evaluation.candidates)), note=note)
        return self.pilot.action(view), state
