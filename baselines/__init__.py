"""Classical policies for UAVSuddenThreat-v0, the paper's spline-cluster planner, and the benchmark.

Everything here reads the env only through ``env.unwrapped.planner_view()`` and the overlay API.
"""

from baselines.control import PurePursuit
from baselines.dwa import DWAParameters, DynamicWindowPolicy
from baselines.paper_multi import MultiThreatSplinePolicy
from baselines.paper_policy import PaperSplinePolicy
from baselines.policies import POLICIES, RandomPolicy, RouteFollowPolicy, make_policy
from baselines.sb3_policy import SB3Policy
from baselines.vo import VelocityObstaclePolicy, VOParameters
from baselines.wrappers import CandidateActionWrapper

__all__ = ["POLICIES", "CandidateActionWrapper", "DWAParameters", "DynamicWindowPolicy", "MultiThreatSplinePolicy",
           "PaperSplinePolicy", "PurePursuit", "RandomPolicy", "RouteFollowPolicy", "SB3Policy", "VOParameters",
           "VelocityObstaclePolicy", "make_policy"]
