"""CandidateActionWrapper: the paper's cluster as a ``Discrete`` action space, for RL agents.

A decision is taken only where the paper's planner takes one: when a threat appears that the current plan
would meet (``ClusterPilot.pending``). ``step(k)`` flies candidate k of the pending cluster and then keeps
stepping the wrapped env — along the candidate, then the route — until the next decision point or the end
of the episode, returning the summed reward (a semi-MDP: one agent step per decision). ``reset()`` flies the
route up to the first decision point. If an episode ends before any decision (nothing ever threatens the
route), ``reset()`` returns its last observation and the next ``step()`` reports the end with zero reward
and ``info["no_decision"] = True``. An agent that always picks ``cost_selector(wrapper.decision)`` flies
``PaperSplinePolicy``'s episode: both run ``ClusterPilot``'s one decision loop. With ``pilot="paper-multi"``
the decisions, clusters and path following are ``MultiThreatPilot``'s (``baselines.planners.paper_multi``: clusters
screened against every visible threat, re-plans at any conflict, the step guard), and the selector's
choice flies ``MultiThreatSplinePolicy``'s episode.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines.planners.paper.parameters import CostParameters
from baselines.planners.paper.pilot import ClusterPilot, Decision
from baselines.planners.paper.total import normalise_cost

COST_FEATURES = ("f_safe", "f_smooth", "f_coherence", "f_dynamic")
#: The decision loops a candidate agent can choose in: the paper's (``ClusterPilot``) and paper-multi's.
PILOTS = ("paper", "paper-multi")


def make_pilot(pilot: str, n_candidates: int, margin: float, parameters: CostParameters) -> ClusterPilot:
    """The decision loop named ``pilot`` (one of ``PILOTS``) with the cluster size, buffer and costs given."""
    if pilot == "paper":
        return ClusterPilot(n_candidates=n_candidates, margin=margin, parameters=parameters)
    if pilot == "paper-multi":
        from baselines.planners.paper_multi import MultiThreatPilot

        return MultiThreatPilot(n_candidates=n_candidates, margin=margin, parameters=parameters)
    raise ValueError(f"pilot must be one of {', '.join(PILOTS)}, got {pilot!r}")


class CandidateActionWrapper(gym.Wrapper):
    """``Discrete(n_candidates)`` actions: pick a candidate of the cluster at each decision point.

    ``observe_costs``: append the pending cluster's four sub-costs, each divided by its maximum over the
    candidates (``4 × n_candidates`` values in [0, 1], candidate-major), so an agent can learn the choice
    the cost selector makes; without it the agent sees the env's observation only. ``observe_choice``:
    append (after them) the cost selector's choice as a one-hot ``n_candidates`` vector, so that matching
    the selector is one linear map away and learning goes into where to deviate from it. ``pilot``: whose
    decision loop (``PILOTS``; module docstring).
    """

    def __init__(self, env: gym.Env, n_candidates: int = 17, margin: float = 0.5, observe_costs: bool = False,
                 moving_threats: str = "predicted", observe_choice: bool = False, pilot: str = "paper",
                 **cost_options) -> None:
        super().__init__(env)
        parameters = CostParameters(moving_threats=moving_threats, **cost_options)
        self.pilot = make_pilot(pilot, n_candidates, margin, parameters)
        self.settings = {"n_candidates": n_candidates, "margin": margin, "observe_costs": bool(observe_costs),
                         "parameters": parameters.to_dict()}
        if observe_choice:
            self.settings["observe_choice"] = True  # recorded only when on: older settings read as off
        if pilot != "paper":
            self.settings["pilot"] = pilot  # likewise: older settings read as the paper's
        self.action_space = spaces.Discrete(n_candidates)
        self.observe_costs = bool(observe_costs)
        self.observe_choice = bool(observe_choice)
        size = cost_feature_size(n_candidates) * self.observe_costs + n_candidates * self.observe_choice
        if size:
            inner = env.observation_space
            low = np.concatenate([inner.low, np.zeros(size, dtype=np.float32)])
            high = np.concatenate([inner.high, np.ones(size, dtype=np.float32)])
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.decision: Decision | None = None
        self._ended: tuple | None = None

    def observe(self, observation: np.ndarray, decision: Decision | None) -> np.ndarray:
        """The agent's observation: the env's, plus the normalised sub-costs with ``observe_costs`` and the
        selector's choice with ``observe_choice``."""
        return decision_observation(observation, decision, self.action_space.n, self.observe_costs,
                                    self.observe_choice)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.decision, self._ended = None, None
        obs, _, terminated, truncated, info = self._fly(obs, info)
        if terminated or truncated:
            self._ended = (obs, terminated, truncated, info)
        return self.observe(obs, self.decision), info

    def step(self, action):
        if self._ended is not None:
            obs, terminated, truncated, info = self._ended
            return self.observe(obs, None), 0.0, terminated, truncated, {**info, "no_decision": True}
        if self.decision is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if not self.action_space.contains(np.int64(action) if np.ndim(action) == 0 else action):
            raise ValueError(f"action must be a candidate index in [0, {self.action_space.n - 1}], got {action!r}")
        unwrapped = self.env.unwrapped
        self.pilot.decide(unwrapped.planner_view(), self.decision, int(action), unwrapped.set_overlay)
        self.decision = None
        obs, reward, terminated, truncated, info = self._fly(None, None)
        return self.observe(obs, self.decision), reward, terminated, truncated, info

    def _fly(self, obs, info):
        """Step the env with the pilot's commands until a decision is pending or the episode ends."""
        total, steps = 0.0, 0
        terminated = truncated = False
        unwrapped = self.env.unwrapped
        while True:
            view = unwrapped.planner_view()
            if obs is not None:
                self.decision = self.pilot.pending(view)
                if self.decision is not None:
                    break
            obs, reward, terminated, truncated, info = self.env.step(self.pilot.action(view))
            total += float(reward)
            steps += 1
            if terminated or truncated:
                break
        return obs, total, terminated, truncated, {**info, "env_steps": steps}


def settings_parameters(settings: dict) -> CostParameters:
    """The ``CostParameters`` of recorded wrapper ``settings``: their ``"parameters"``
    (``CostParameters.to_dict()``), or, in settings recorded before it existed, their ``"cost_options"``."""
    if "parameters" in settings:
        return CostParameters.from_dict(settings["parameters"])
    return CostParameters.from_dict(settings.get("cost_options", {}))


def choice_features(decision: Decision | None, n_candidates: int) -> np.ndarray:
    """(n,) float32 one-hot of the cost selector's choice (``cost_selector``); zeros without a decision."""
    out = np.zeros(n_candidates, dtype=np.float32)
    if decision is not None and decision.evaluation.index is not None:
        out[int(decision.evaluation.index)] = 1.0
    return out


def decision_observation(observation: np.ndarray, decision: Decision | None, n_candidates: int,
                         observe_costs: bool, observe_choice: bool) -> np.ndarray:
    """The env's observation with ``cost_features`` and ``choice_features`` appended as asked."""
    parts = [observation]
    if observe_costs:
        parts.append(cost_features(decision, n_candidates))
    if observe_choice:
        parts.append(choice_features(decision, n_candidates))
    return np.concatenate(parts) if len(parts) > 1 else observation


def cost_feature_size(n_candidates: int) -> int:
    """Length of ``cost_features`` for a cluster of ``n_candidates``."""
    return len(COST_FEATURES) * n_candidates


def cost_features(decision: Decision | None, n_candidates: int) -> np.ndarray:
    """(4 × n) float32, candidate-major: each sub-cost of the pending cluster divided by its maximum over the
    candidates (``normalise_cost``, as eq. (20) does); zeros without a decision."""
    if decision is None:
        return np.zeros(cost_feature_size(n_candidates), dtype=np.float32)
    evaluation = decision.evaluation
    rows = [normalise_cost(getattr(evaluation, name)) for name in COST_FEATURES]
    return np.stack(rows, axis=1).ravel().astype(np.float32)


class ResidualActionWrapper(gym.ActionWrapper):
    """Residual control on top of the route follower (``RouteFollowPolicy``: pure pursuit along the global
    route at cruise speed): the env gets ``clip(follower + scale × action, -1, 1)``, the clip being the
    actuator limit the follower's own command saturates at. The action space stays ``Box(-1, 1, (2,))``;
    ``action = 0`` flies the route."""

    def __init__(self, env: gym.Env, scale: float = 1.0) -> None:
        super().__init__(env)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 2:
            raise ValueError(f"ResidualActionWrapper scale must be a number in (0, 2], got {scale!r}")
        from baselines.planners.control import RouteFollowPolicy

        self.follower = RouteFollowPolicy(env)
        self.scale = float(scale)
        self.settings = {"scale": self.scale}

    def action(self, action):
        return residual_action(self.follower, action, self.scale)


def residual_action(follower, action, scale: float) -> np.ndarray:
    """``clip(follower's command + scale × action, -1, 1)`` as float32 (``ResidualActionWrapper``)."""
    base, _ = follower.predict(None)
    return np.clip(base + scale * np.asarray(action, dtype=np.float64), -1.0, 1.0).astype(np.float32)
