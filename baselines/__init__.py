"""Classical policies for UAVSuddenThreat-v0, their agent adapters, and the benchmark that judges them.

``baselines.planners`` (the policies), ``baselines.agents`` (one ``predict`` and one name resolver for every
policy, SB3 models included), ``baselines.bench`` (suites, benchmark, statistics, oracle, recording, figures);
imports run bench -> agents -> planners. Everything here reads the env only through
``env.unwrapped.planner_view()`` and the overlay API. The 0.4 module paths (``baselines.planners.dwa``, ...) still
import, with a ``DeprecationWarning``, for one release (``baselines._aliases``).
"""

from baselines import _aliases

_aliases.install()

from baselines.agents.policies import POLICIES, RandomPolicy, RouteFollowPolicy, make_policy  # noqa: E402
from baselines.agents.sb3_policy import SB3Policy  # noqa: E402
from baselines.agents.wrappers import CandidateActionWrapper  # noqa: E402
from baselines.planners.control import PurePursuit  # noqa: E402
from baselines.planners.dwa import DWAParameters, DynamicWindowPolicy  # noqa: E402
from baselines.planners.paper_multi import MultiThreatSplinePolicy  # noqa: E402
from baselines.planners.paper_policy import PaperSplinePolicy  # noqa: E402
from baselines.planners.vo import VelocityObstaclePolicy, VOParameters  # noqa: E402

__all__ = ["POLICIES", "CandidateActionWrapper", "DWAParameters", "DynamicWindowPolicy", "MultiThreatSplinePolicy",
           "PaperSplinePolicy", "PurePursuit", "RandomPolicy", "RouteFollowPolicy", "SB3Policy", "VOParameters",
           "VelocityObstaclePolicy", "make_policy"]
