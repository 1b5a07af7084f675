"""uav-threat-env: a Gymnasium environment for UAV avoidance of sudden static and moving threats.

Importing the package registers ``UAVSuddenThreat-v0`` (idempotently, so spawned subprocesses that import
it again, or ``gym.make("uav_threat_env:UAVSuddenThreat-v0")``, work too), with the batched
``uav_threat_env.vector.UAVSuddenThreatVectorEnv`` as its ``vector_entry_point``.
"""

from gymnasium.envs.registration import register, registry

from uav_threat_env.config import ENV_ID, EnvConfig
from uav_threat_env.env import MAX_EPISODE_STEPS, UAVSuddenThreatEnv
from uav_threat_env.view import EpisodeLog, PlannerView
from uav_threat_env.world import ScenarioError

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="uav_threat_env.env:UAVSuddenThreatEnv", max_episode_steps=MAX_EPISODE_STEPS,
             vector_entry_point="uav_threat_env.vector:UAVSuddenThreatVectorEnv")

__all__ = ["ENV_ID", "EnvConfig", "EpisodeLog", "MAX_EPISODE_STEPS", "PlannerView", "ScenarioError",
           "UAVSuddenThreatEnv"]
