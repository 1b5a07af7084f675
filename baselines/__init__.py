"""Classical policies for UAVSuddenThreat-v0, the paper's spline-cluster planner, and the benchmark.

Everything here reads the env only through ``env.unwrapped.planner_view()`` and the overlay API.
"""

from baselines.control import PurePursuit
from baselines.policies import POLICIES, RandomPolicy, RouteFollowPolicy, make_policy

__all__ = ["POLICIES", "PurePursuit", "RandomPolicy", "RouteFollowPolicy", "make_policy"]
