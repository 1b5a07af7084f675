"""uav-threat-env: a Gymnasium environment for UAV avoidance of sudden static and moving threats.

Importing the package registers (idempotently, so spawned subprocesses that import it again, or
``gym.make("uav_threat_env:UAVSuddenThreat-v0")``, work too):

* ``UAVSuddenThreat-v0``, with the batched ``uav_threat_env.vector.UAVSuddenThreatVectorEnv`` as its
  ``vector_entry_point`` (gymnasium's default for ``gym.make_vec``; gymnasium refuses ``make_vec``'s ``wrappers=``
  for a vector entry point: pass ``vectorization_mode="sync"`` to wrap each copy, or wrap the batched env in
  ``gymnasium.wrappers.vector`` wrappers).
* ``UAVSuddenThreatLidar-v0``: ``-v0`` with the observation defaults of ``LIDAR_DEFAULTS`` (a 32-ray range scan
  and the three nearest threats' closest approach appended); same dynamics and rewards, and the same maps and
  threats for the same seeds and scenario fields. The batched env does not compute those slots, so it vectorises
  with ``vectorization_mode="sync"``.
* ``UAVSuddenThreat-v1``: the old id of ``UAVSuddenThreatLidar-v0``, kept for one release; making it warns
  (``FutureWarning``) that it is deprecated. It is not a newer version of ``-v0`` (gymnasium would then call
  ``-v0`` "out of date"), so its registry entry counts as a ``UAVSuddenThreatLidar`` spec (see ``_register``).
"""

import warnings
from importlib.metadata import PackageNotFoundError, version

from gymnasium.envs.registration import EnvSpec, parse_env_id, register, registry

from uav_threat_env.config import ENV_ID, EnvConfig
from uav_threat_env.env import MAX_EPISODE_STEPS, UAVSuddenThreatEnv
from uav_threat_env.view import EpisodeLog, PlannerView
from uav_threat_env.world import ScenarioError


def _version(distribution: str = "uav-threat-env") -> str:
    """The installed distribution's version; "0+unknown" for a source tree that was never installed."""
    try:
        return version(distribution)
    except PackageNotFoundError:
        return "0+unknown"


__version__ = _version()

#: The id of the variant with a range scan and closest-approach slots.
ENV_ID_LIDAR = "UAVSuddenThreatLidar-v0"
#: ``EnvConfig`` fields whose defaults ``UAVSuddenThreatLidar-v0`` changes (``gym.make`` keywords override them).
LIDAR_DEFAULTS = {"lidar_rays": 32, "approach_threats": 3}
#: The deprecated id of ``UAVSuddenThreatLidar-v0`` (0.4); removed in the next release.
DEPRECATED_ENV_ID = "UAVSuddenThreat-v1"
_DEPRECATED_NAMES = {"ENV_ID_V1": (ENV_ID_LIDAR, "ENV_ID_LIDAR"), "V1_DEFAULTS": (LIDAR_DEFAULTS, "LIDAR_DEFAULTS")}


def _deprecated_v1(**kwargs) -> UAVSuddenThreatEnv:
    """``UAVSuddenThreatLidar-v0``'s env, made under its old id ``UAVSuddenThreat-v1`` with a FutureWarning."""
    warnings.warn(f"{DEPRECATED_ENV_ID} is deprecated: it was renamed {ENV_ID_LIDAR} (the same env, not a newer "
                  f"version of {ENV_ID}); the old id goes in the next release", FutureWarning, stacklevel=3)
    return UAVSuddenThreatEnv(**kwargs)


_deprecated_v1.metadata = UAVSuddenThreatEnv.metadata  # gymnasium.make reads the creator's render modes


def _register() -> None:
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="uav_threat_env.env:UAVSuddenThreatEnv", max_episode_steps=MAX_EPISODE_STEPS,
                 vector_entry_point="uav_threat_env.vector:UAVSuddenThreatVectorEnv")
    if ENV_ID_LIDAR not in registry:
        register(id=ENV_ID_LIDAR, entry_point="uav_threat_env.env:UAVSuddenThreatEnv",
                 max_episode_steps=MAX_EPISODE_STEPS, kwargs=dict(LIDAR_DEFAULTS))
    if DEPRECATED_ENV_ID not in registry:
        alias = EnvSpec(id=DEPRECATED_ENV_ID, entry_point="uav_threat_env:_deprecated_v1",
                        max_episode_steps=MAX_EPISODE_STEPS, kwargs=dict(LIDAR_DEFAULTS))
        # gymnasium's "v0 is out of date" check reads a spec's parsed name and version, not its registry key:
        # parsed as UAVSuddenThreatLidar-v0 the alias is no newer version of UAVSuddenThreat-v0
        alias.namespace, alias.name, alias.version = parse_env_id(ENV_ID_LIDAR)
        registry[DEPRECATED_ENV_ID] = alias  # register() would check the alias against its parsed name


def __getattr__(name: str):
    """The deprecated names ``ENV_ID_V1`` and ``V1_DEFAULTS`` (0.4), with a FutureWarning naming their
    replacements."""
    if name in _DEPRECATED_NAMES:
        value, replacement = _DEPRECATED_NAMES[name]
        warnings.warn(f"uav_threat_env.{name} is deprecated: use {replacement} (the env was renamed {ENV_ID_LIDAR})",
                      FutureWarning, stacklevel=2)
        return value
    raise AttributeError(f"module 'uav_threat_env' has no attribute {name!r}")


_register()

__all__ = ["DEPRECATED_ENV_ID", "ENV_ID", "ENV_ID_LIDAR", "LIDAR_DEFAULTS", "EnvConfig", "EpisodeLog",
           "MAX_EPISODE_STEPS", "PlannerView", "ScenarioError", "UAVSuddenThreatEnv", "__version__"]
