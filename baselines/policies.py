"""Classical policies with Stable-Baselines3's ``predict`` signature, built per env.

Each reads only ``env.unwrapped.planner_view()`` (the env's public planner surface), never its internals,
so the benchmark can treat them and SB3 models alike.
"""

from __future__ import annotations

import gymnasium as gym

from baselines.control import PurePursuit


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


class RouteFollowPolicy:
    """Flies the global route at cruise speed with pure pursuit and never avoids anything: the lower bound."""

    def __init__(self, env: gym.Env, controller: PurePursuit | None = None) -> None:
        self.env = env
        self.controller = controller or PurePursuit()
        self._route = None

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        view = self.env.unwrapped.planner_view()
        if view.route is not self._route:
            self._route = view.route
            self.controller.set_path(view.route, view.route_arc)
        action = self.controller.action(view.uav_position, view.uav_heading, view.uav_speed,
                                        view.cruise_speed, view.max_acceleration, view.max_yaw_rate)
        return action, state


def _paper(env: gym.Env, seed=None, **options):
    from baselines.paper_policy import PaperSplinePolicy

    return PaperSplinePolicy(env, **options)


#: Built-in classical policies by name, each built with the env (and a seed where it draws randomly).
#: "paper-literal" tests moving threats in R at their current position, as the paper does; "paper" tests
#: them where they will be (our extension, see ``baselines.paper.predicted_collision_indicator``).
POLICIES = {
    "random": lambda env, seed=None: RandomPolicy(env, seed=seed),
    "route-follow": lambda env, seed=None: RouteFollowPolicy(env),
    "paper": lambda env, seed=None: _paper(env),
    "paper-literal": lambda env, seed=None: _paper(env, moving_threats="current"),
}


def make_policy(name: str, env: gym.Env, seed: int | None = None):
    """A built-in policy by name; an unknown name raises ValueError listing the valid ones."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; valid: {', '.join(POLICIES)}")
    return POLICIES[name](env, seed=seed)
