"""Classical policies with Stable-Baselines3's ``predict`` signature, built per env, and the one resolver of
policy specs that the benchmark, the recorder and the demo share.

A spec is a built-in name (``POLICIES``), a trained model ``sb3:PATH.zip[:ALGO][:STATS.pkl]`` (see
``baselines.agents.sb3_policy``) or an import path ``module:Class`` naming a class or function that builds a
policy from the env. The classical policies read only ``env.unwrapped.planner_view()`` (the env's public
planner surface), never its internals, so the benchmark can treat them and SB3 models alike.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Mapping
from typing import Any

import gymnasium as gym

from baselines.agents.sb3_policy import PREFIX as SB3_PREFIX
from baselines.agents.sb3_policy import SPEC_SYNTAX
from baselines.planners.control import RouteFollowPolicy
from baselines.planners.dwa import DynamicWindowPolicy
from baselines.planners.vo import VelocityObstaclePolicy


class RandomPolicy:
    """Uniform random actions from the env's action space, seeded."""

    def __init__(self, env: gym.Env, seed: int | None = None) -> None:
        self.action_space = env.action_space
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        """Reseed the action stream (the benchmark calls this with each episode's seed)."""
        self.action_space.seed(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return self.action_space.sample(), state


def _paper(env: gym.Env, seed=None, **options):
    from baselines.planners.paper_policy import PaperSplinePolicy

    return PaperSplinePolicy(env, **options)


#: Built-in classical policies by name, each built with the env (and a seed where it draws randomly).
#: "paper-literal" tests moving threats in R at their current position, as the paper does; "paper" tests
#: them where they will be (our extension, see ``baselines.planners.paper.predicted_collision_indicator``).
POLICIES = {
    "random": lambda env, seed=None: RandomPolicy(env, seed=seed),
    "route-follow": lambda env, seed=None: RouteFollowPolicy(env),
    "paper": lambda env, seed=None: _paper(env),
    "paper-literal": lambda env, seed=None: _paper(env, moving_threats="current", total_sum="printed"),
    "paper-multi": lambda env, seed=None: importlib.import_module(
        "baselines.planners.paper_multi").MultiThreatSplinePolicy(env),
    "paper-multi-noguard": lambda env, seed=None: importlib.import_module(
        "baselines.planners.paper_multi").MultiThreatSplinePolicy(env, guard=0.0),
    "dwa": lambda env, seed=None: DynamicWindowPolicy(env),
    "vo": lambda env, seed=None: VelocityObstaclePolicy(env),
}


#: What each built-in policy does, in one line (for tables and ``--help``).
DESCRIPTIONS = {
    "random": "uniform random actions (a floor)",
    "route-follow": "pure pursuit of the A* route, blind to threats (fails every threat suite by design)",
    "paper": "the paper's spline-cluster planner, moving threats tested where they will be (our extension)",
    "paper-literal": "the paper's planner as printed: moving threats tested where they are",
    "paper-multi": "a hybrid: the cluster planner against every visible threat, plus a step guard that flies DWA's "
                   "command when the plan's next 1.5 s would break the buffer (guard_share in results.csv)",
    "paper-multi-noguard": "paper-multi's cluster planner alone (guard=0): every command is the cluster planner's",
    "dwa": "the Dynamic Window Approach (Fox, Burgard, Thrun 1997)",
    "vo": "velocity obstacles (Fiorini, Shiller 1998)",
}


#: How an import-path spec looks.
IMPORT_SYNTAX = "module:Class"


def policy_names() -> list[str]:
    """Valid policy specs: the built-in names, the SB3 model spec and the import path."""
    return [*POLICIES, SPEC_SYNTAX, IMPORT_SYNTAX]


def _is_import_path(spec: str) -> bool:
    return ":" in spec and not spec.startswith(SB3_PREFIX)


def _factory(spec: str):
    """The callable an import-path spec names; ValueError for a malformed spec, ImportError when the module
    or attribute cannot be imported, TypeError when it is not callable."""
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise ValueError(f"policy import path {spec!r} must look like {IMPORT_SYNTAX!r}")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ImportError(f"policy {spec!r} needs module {module_name!r}, which cannot be imported: {e}") from e
    try:
        factory = getattr(module, attr)
    except AttributeError:
        raise ImportError(f"policy {spec!r}: module {module_name!r} has no attribute {attr!r}") from None
    if not callable(factory):
        raise TypeError(f"policy {spec!r}: {module_name}.{attr} is a {type(factory).__name__}, not a class "
                        "or function that builds a policy from the env")
    return factory


def env_kwargs_for(spec: str, env_kwargs: Mapping[str, Any]) -> dict:
    """The ``gym.make(ENV_ID, ...)`` keywords to fly ``spec`` on the env ``env_kwargs`` describes: a trained model
    sees the observation on its training scale (``baselines.agents.sb3_policy.model_env_kwargs``: sensing stays
    the env's); every other policy gets ``env_kwargs`` unchanged. ``ValueError`` for a model that is missing or
    malformed."""
    if not spec.startswith(SB3_PREFIX):
        return dict(env_kwargs)
    from baselines.agents.sb3_policy import model_env_kwargs

    try:
        return model_env_kwargs(spec, dict(env_kwargs))
    except FileNotFoundError as error:
        raise ValueError(str(error)) from error


def check_policy(spec: str, env_kwargs: Iterable[Mapping[str, Any]] = (), trust_pickle: bool = False) -> None:
    """Check ``spec`` without running it: a built-in name, an import path that imports, or an SB3 model that
    loads in full and fits ``gym.make(ENV_ID, **env_kwargs_for(spec, kwargs))`` for every ``kwargs`` in
    ``env_kwargs`` (with none: whose spec and zip are well-formed). Raises ``ValueError`` for an unknown name
    (listing the valid ones) or a model that is missing, malformed or does not fit; ``ImportError`` /
    ``TypeError`` as ``make_policy`` for an import path."""
    if spec.startswith(SB3_PREFIX):
        from baselines.agents.sb3_policy import SB3Policy, describe_model
        from uav_threat_env import ENV_ID

        try:
            describe_model(spec)
            for kwargs in env_kwargs:
                env = gym.make(ENV_ID, **env_kwargs_for(spec, kwargs))
                try:
                    SB3Policy(spec, env, trust_pickle=trust_pickle)  # fails here, not in a worker
                finally:
                    env.close()
        except FileNotFoundError as error:
            raise ValueError(str(error)) from error
    elif _is_import_path(spec):
        _factory(spec)
    elif spec not in POLICIES:
        raise ValueError(f"unknown policy {spec!r}; valid: {', '.join(policy_names())}")


def make_policy(spec: str, env: gym.Env, seed: int | None = None, torch_threads: int | None = 1,
                trust_pickle: bool = False):
    """The policy ``spec`` names, for ``env``: a built-in (``seed`` seeds the random one), an SB3 model (it
    sets this process's torch threads; None leaves them) or ``module:Class`` called with the env. Raises
    ``ValueError`` for an unknown name (listing the valid ones) or a model that is missing, malformed or
    does not fit ``env``; ``ImportError`` when an import path's module or attribute cannot be imported;
    ``TypeError`` when it names something that does not build a policy with ``predict`` from the env."""
    if spec.startswith(SB3_PREFIX):
        from baselines.agents.sb3_policy import SB3Policy

        try:
            return SB3Policy(spec, env, torch_threads=torch_threads, trust_pickle=trust_pickle)
        except FileNotFoundError as error:
            raise ValueError(str(error)) from error
    if _is_import_path(spec):
        factory = _factory(spec)
        try:
            policy = factory(env)
        except TypeError as e:
            raise TypeError(f"policy {spec!r}: {spec.replace(':', '.', 1)}(env) failed: {e}") from e
        if not hasattr(policy, "predict"):
            raise TypeError(f"policy {spec!r} built an object without predict(): {type(policy).__name__}")
        return policy
    if spec not in POLICIES:
        raise ValueError(f"unknown policy {spec!r}; valid: {', '.join(policy_names())}")
    return POLICIES[spec](env, seed=seed)
