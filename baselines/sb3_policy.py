"""Trained Stable-Baselines3 models as benchmark policies: the metadata a model zip carries, its checks,
and ``SB3Policy``, which flies a model on the raw env exactly as it acted in training.

A model trained by ``python -m train`` records, as the attribute ``uav_threat_env`` that SB3 stores in the
zip's ``data`` and restores on load::

    {"format": 1, "algo": "ppo", "action": "continuous" | "candidate",
     "wrapper": CandidateActionWrapper.settings or None, "env": {gym.make overrides used in training},
     "vecnormalize": "model.vecnormalize.pkl" (a file next to the zip) or None, "versions": {...}}

so ``uav-threat-bench --policies sb3:PATH.zip`` needs nothing else. torch and SB3 are imported only when
a model is actually loaded; ``check_model`` reads the zip's JSON alone.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np

METADATA_KEY = "uav_threat_env"
FORMAT = 1
#: Algorithm names (as ``python -m train --algo`` takes them) and their SB3 classes.
ALGOS = {"ppo": "PPO", "a2c": "A2C", "dqn": "DQN", "sac": "SAC", "td3": "TD3"}
ACTIONS = ("continuous", "candidate")


def algo_class(name: str) -> type:
    """The SB3 algorithm class for ``name`` (one of ``ALGOS``)."""
    if name not in ALGOS:
        raise ValueError(f"unknown algo {name!r}; valid: {', '.join(ALGOS)}")
    import stable_baselines3

    return getattr(stable_baselines3, ALGOS[name])


def read_metadata(path: str | Path) -> dict:
    """The zip's ``uav_threat_env`` metadata, unchecked (FileNotFoundError / ValueError as ``check_model``)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"SB3 model {str(path)!r} does not exist")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, json.JSONDecodeError, OSError) as error:
        raise ValueError(f"{str(path)!r} is not a Stable-Baselines3 model zip (no readable 'data' entry: "
                         f"{error})") from error
    if not isinstance(data, dict) or "policy_class" not in data:
        raise ValueError(f"{str(path)!r} is not a Stable-Baselines3 model zip (its 'data' has no policy_class)")
    metadata = data.get(METADATA_KEY)
    if not isinstance(metadata, dict):
        raise ValueError(f"SB3 model {str(path)!r} has no {METADATA_KEY!r} metadata (action type, wrapper "
                         "settings); train it with `python -m train`, which records them")
    return metadata


def check_model(path: str | Path) -> dict:
    """The metadata of a model zip, checked without building the policy.

    FileNotFoundError naming the path (or the missing VecNormalize file next to it); ValueError naming the
    path if it is not an SB3 zip, has no metadata, or names an unknown format, algo or action type."""
    metadata = read_metadata(path)
    where = f"SB3 model {str(path)!r}"
    if metadata.get("format") != FORMAT:
        raise ValueError(f"{where}: metadata format {metadata.get('format')!r} is not supported; valid: {FORMAT}")
    if metadata.get("algo") not in ALGOS:
        raise ValueError(f"{where}: unknown algo {metadata.get('algo')!r}; valid: {', '.join(ALGOS)}")
    if metadata.get("action") not in ACTIONS:
        raise ValueError(f"{where}: unknown action type {metadata.get('action')!r}; valid: {', '.join(ACTIONS)}")
    if metadata["action"] == "candidate" and not isinstance(metadata.get("wrapper"), dict):
        raise ValueError(f"{where}: a candidate-action model must record its wrapper settings, got "
                         f"{metadata.get('wrapper')!r}")
    stats = metadata.get("vecnormalize")
    if stats is not None:
        stats_path = Path(path).parent / stats
        if not stats_path.is_file():
            raise FileNotFoundError(f"{where} needs its VecNormalize statistics {str(stats_path)!r}, which do "
                                    "not exist")
    return metadata


def load_vecnormalize(path: str | Path):
    """Observation statistics saved by ``VecNormalize.save``, detached from any env, frozen, with no reward
    normalisation (as at inference)."""
    with open(path, "rb") as f:
        stats = pickle.load(f)
    stats.training = False
    stats.norm_reward = False
    return stats


def model_observation_shape(metadata: dict, env_shape: tuple[int, ...]) -> tuple[int, ...]:
    """The observation shape the model sees for an env observation of ``env_shape``."""
    wrapper = metadata.get("wrapper")
    if metadata["action"] == "candidate" and wrapper.get("observe_costs"):
        return (env_shape[0] + 4 * int(wrapper["n_candidates"]),)
    return tuple(env_shape)


class SB3Policy:
    """A trained model with SB3's ``predict`` signature, acting on the raw ``UAVSuddenThreat-v0``.

    ``continuous``: the model's action on the (VecNormalize-normalised) observation. ``candidate``: like
    ``CandidateActionWrapper``, a ``ClusterPilot`` flies the route and the chosen candidates, and the model
    is asked for a candidate only at decision points, on the wrapper's observation (the env's, plus the
    cluster's normalised sub-costs with ``observe_costs``)."""

    def __init__(self, path: str | Path, env: gym.Env, overlay: bool = True) -> None:
        self.path = Path(path)
        self.metadata = check_model(self.path)
        self.env = env
        self.overlay = overlay
        self.algo = self.metadata["algo"]
        self.action_type = self.metadata["action"]
        self.model = algo_class(self.algo).load(self.path, device="cpu")
        stats = self.metadata.get("vecnormalize")
        self.obs_stats = load_vecnormalize(self.path.parent / stats) if stats else None

        expected = model_observation_shape(self.metadata, env.observation_space.shape)
        model_shape = tuple(self.model.observation_space.shape)
        if expected != model_shape:
            raise ValueError(f"SB3 model {str(self.path)!r} takes observations of shape {model_shape}, but this env "
                             f"gives {tuple(env.observation_space.shape)} (the model's view of it: {expected}); "
                             "use the observation settings the model was trained with "
                             f"(training env overrides: {self.metadata.get('env')})")
        self.pilot = None
        self.decisions: list[dict] = []
        if self.action_type == "candidate":
            from baselines.paper_policy import ClusterPilot

            wrapper = self.metadata["wrapper"]
            self.n_candidates = int(wrapper["n_candidates"])
            self.observe_costs = bool(wrapper["observe_costs"])
            self.pilot = ClusterPilot(n_candidates=self.n_candidates, margin=float(wrapper["margin"]),
                                      cost_options=dict(wrapper["cost_options"]))
        elif tuple(self.model.action_space.shape) != tuple(env.action_space.shape):
            raise ValueError(f"SB3 model {str(self.path)!r} outputs actions of shape {self.model.action_space.shape}, "
                             f"the env takes {env.action_space.shape}")
        # torch's first forward pass is slow (lazy initialisation): take it here, not in a timed decision
        self.model.predict(np.zeros(model_shape, dtype=np.float32), deterministic=True)

    def _model_action(self, observation: np.ndarray, deterministic: bool):
        if self.obs_stats is not None:
            observation = self.obs_stats.normalize_obs(observation)
        action, _ = self.model.predict(observation, deterministic=deterministic)
        return action

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        observation = np.asarray(observation, dtype=np.float32)
        if self.pilot is None:
            return self._model_action(observation, deterministic), state
        view = self.env.unwrapped.planner_view()
        decision = self.pilot.pending(view)
        if decision is not None:
            if self.observe_costs:
                from baselines.wrappers import cost_features

                observation = np.concatenate([observation, cost_features(decision, self.n_candidates)])
            index = int(self._model_action(observation, deterministic))
            self.pilot.commit(view, decision, index)
            self.decisions.append({"time": view.time, "threat_id": decision.threat_id, "chosen": index,
                                   "selector": decision.evaluation.index})
            if self.overlay:
                from baselines.paper_policy import candidate_labels

                self.env.unwrapped.set_overlay(paths=decision.evaluation.candidates, chosen=index,
                                               labels=candidate_labels(self.n_candidates))
        return self.pilot.action(view), state
