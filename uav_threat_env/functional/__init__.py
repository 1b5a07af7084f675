"""A functional, batched JAX core of ``UAVSuddenThreat-v0`` (the ``jax`` extra): ``pip install -e ".[jax]"``.

The only part of ``uav_threat_env`` that imports jax; ``import uav_threat_env`` does not import this package.

* ``bank``: maps, routes and threat schedules drawn by the reference env, once, into padded arrays cached on
  disk (``cached_bank``, ``build_bank``, ``suite_episodes``-style ``(config, seed)`` lists).
* ``core``: ``Core(bank, dtype)``: pure ``reset`` / ``step`` (autoreset) / ``transition`` / ``observation``,
  one copy per call, ``reset_batch`` / ``step_batch`` over copies (jit and ``lax.scan`` them).
* ``envs``: ``UAVFuncEnv`` (gymnasium ``FuncEnv``), ``make_env`` / ``make_vector_env`` (gymnasium's
  ``FunctionalJaxEnv`` and vector env).

See ``API.md`` beside this file.
"""

from uav_threat_env.functional.bank import Bank, build_bank, cached_bank, load_bank, save_bank
from uav_threat_env.functional.core import COLLISION_NAMES, Core, Params, State, strict_float_math
from uav_threat_env.functional.envs import UAVFuncEnv, UAVFunctionalJaxVectorEnv, make_env, make_vector_env

__all__ = ["Bank", "COLLISION_NAMES", "Core", "Params", "State", "UAVFuncEnv", "UAVFunctionalJaxVectorEnv",
           "build_bank", "cached_bank", "load_bank", "make_env", "make_vector_env", "save_bank",
           "strict_float_math"]
