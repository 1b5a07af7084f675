"""``PaperSplinePolicy``: the paper's planner with SB3's ``predict`` signature - fly the route; when a sudden
threat appears, build the spline cluster around it, score it with the four costs (``baselines.planners.paper``), fly
the cheapest candidate to its end point A and rejoin the route (``baselines.planners.paper.pilot.ClusterPilot``).
"""

from __future__ import annotations

import gymnasium as gym

from baselines.planners.paper.parameters import CostParameters
from baselines.planners.paper.pilot import LONGER_CLUSTERS, ClusterPilot, Decision, candidate_labels, cost_selector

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
        """One record per decision (``ClusterPilot.decide``), over every episode flown."""

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        env = self.env.unwrapped
        show = env.set_overlay if self.overlay else None
        action, record = self.pilot.step(env.planner_view(), cost_selector, show)
        if record is not None:
            self.diagnostics.append(record)
        return action, state
