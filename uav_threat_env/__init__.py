"""uav-threat-env: a Gymnasium environment for UAV avoidance of sudden static and moving threats.

Importing the package registers ``UAVSuddenThreat-v0`` and ``UAVSuddenThreat-v1`` (idempotently, so spawned
subprocesses that import it again, or ``gym.make("uav_threat_env:UAVSuddenThreat-v0")``, work too), ``-v0``
with the batched ``uav_threat_env.vector.UAVSuddenThreatVectorEnv`` as its ``vector_entry_point``.

``-v1`` is ``-v0`` with the observation defaults of ``V1_DEFAULTS`` (a 32-ray range scan and the three
nearest threats' closest approach appended); same dynamics and rewards, and the same maps and threats for
the same seeds and scenario fields. The batched env does not compute those slots, so ``-v1`` vectorises
with ``vectorization_mode="sync"``.
"""

import warnings

from gymnasium.envs.registration import register, registry

from uav_threat_env.config import ENV_ID, EnvConfig
from uav_threat_env.env import MAX_EPISODE_STEPS, UAVSuddenThreatEnv
from uav_threat_env.view import EpisodeLog, PlannerView
from uav_threat_env.world import ScenarioError

#: The id of the second version.
ENV_ID_V1 = "UAVSuddenThreat-v1"
#: ``EnvConfig`` fields whose defaults ``-v1`` changes (``gym.make`` keywords still override them).
V1_DEFAULTS = {"lidar_rays": 32, "approach_threats": 3}

#: gymnasium's make warns that a version is "out of date" when a newer one is registered; -v0 is not: it stays
#: the benchmark's env, and -v1 only adds observation slots. This silences that one notice for -v0 only.
warnings.filterwarnings("ignore", message=f".*{ENV_ID} is out of date", category=DeprecationWarning)

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="uav_threat_env.env:UAVSuddenThreatEnv", max_episode_steps=MAX_EPISODE_STEPS,
             vector_entry_point="uav_threat_env.vector:UAVSuddenThreatVectorEnv")
if ENV_ID_V1 not in registry:
    register(id=ENV_ID_V1, entry_point="uav_threat_env.env:UAVSuddenThreatEnv", max_episode_steps=MAX_EPISODE_STEPS,
             kwargs=dict(V1_DEFAULTS))

__all__ = ["ENV_ID", "ENV_ID_V1", "V1_DEFAULTS", "EnvConfig", "EpisodeLog", "MAX_EPISODE_STEPS", "PlannerView",
           "ScenarioError", "UAVSuddenThreatEnv"]
