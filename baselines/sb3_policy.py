"""Trained Stable-Baselines3 models as benchmark policies: the model spec, the metadata a model zip carries,
its checks, and ``SB3Policy``, which flies a model on the raw env exactly as it acted in training.

A model is named by one spec, the same in ``uav-threat-bench --policies`` and the recorder's ``--policy``::

    sb3:PATH.zip[:ALGO][:STATS.pkl]

``ALGO`` (one of ``LOADABLE``) is needed only when the zip does not say which algorithm saved it; an item
ending in ``.pkl`` names VecNormalize statistics to normalise observations with.

A model trained by ``python -m train`` records, as the attribute ``uav_threat_env`` that SB3 stores in the
zip's ``data`` and restores on load::

    {"format": 1, "algo": "ppo", "action": "continuous" | "candidate",
     "wrapper": CandidateActionWrapper.settings or None, "env": {gym.make overrides used in training},
     "vecnormalize": "model.vecnormalize.pkl" (a file next to the zip) or None, "versions": {...}}

so ``sb3:PATH.zip`` needs nothing else. The wrapper settings hold the cost selector's constants as
``"parameters"`` (``CostParameters.to_dict()``); zips recorded before that hold a ``"cost_options"`` subset of
the same fields instead, and load the same way (``baselines.wrappers.settings_parameters``).

A zip saved by plain SB3 or rl-zoo3 has no such metadata: its
algorithm is read from the module of its stored policy class (PPO, A2C and TRPO share one, so those need
``:ALGO``), its action type must be ``continuous`` (an action space equal to the env's), and its
statistics are the named ``.pkl`` or, in rl-zoo3's layout, ``DIR/UAVSuddenThreat-v0/vecnormalize.pkl``
next to ``DIR/MODEL.zip`` (loaded automatically, as rl-zoo3's ``enjoy`` does). torch and SB3 are imported
only when a model is actually loaded; ``check_model`` and ``describe_model`` read the zip's JSON alone.
"""

from __future__ import annotations

import importlib
import json
import os
import pickle
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

import gymnasium as gym
import numpy as np

from uav_threat_env.config import ENV_ID

METADATA_KEY = "uav_threat_env"
FORMAT = 1
#: Algorithm names (as ``python -m train --algo`` takes them) and their SB3 classes.
ALGOS = {"ppo": "PPO", "a2c": "A2C", "dqn": "DQN", "sac": "SAC", "td3": "TD3"}
#: Every algorithm ``SB3Policy`` loads: name -> (package, class). sb3-contrib's RecurrentPPO and
#: MaskablePPO are left out (they need LSTM states or action masks at inference).
LOADABLE = {**{name: ("stable_baselines3", cls) for name, cls in ALGOS.items()},
            "ddpg": ("stable_baselines3", "DDPG"), "trpo": ("sb3_contrib", "TRPO"),
            "tqc": ("sb3_contrib", "TQC"), "qrdqn": ("sb3_contrib", "QRDQN"), "ars": ("sb3_contrib", "ARS"),
            "crossq": ("sb3_contrib", "CrossQ")}
#: The module of a zip's stored policy class -> the algorithms that store it.
POLICY_MODULES = {"stable_baselines3.common.policies": ("ppo", "a2c", "trpo"),
                  "stable_baselines3.sac.policies": ("sac",), "stable_baselines3.td3.policies": ("td3", "ddpg"),
                  "stable_baselines3.dqn.policies": ("dqn",), "sb3_contrib.tqc.policies": ("tqc",),
                  "sb3_contrib.qrdqn.policies": ("qrdqn",), "sb3_contrib.ars.policies": ("ars",),
                  "sb3_contrib.crossq.policies": ("crossq",)}
ACTIONS = ("continuous", "candidate", "residual")
PREFIX = "sb3:"
SPEC_SYNTAX = "sb3:PATH.zip[:ALGO][:STATS.pkl]"
#: Where rl-zoo3 keeps a model's VecNormalize statistics, relative to the model's folder.
ZOO_VECNORMALIZE = (ENV_ID, "vecnormalize.pkl")


def algo_class(name: str) -> type:
    """The SB3 (or sb3-contrib) algorithm class for ``name`` (one of ``LOADABLE``)."""
    if name not in LOADABLE:
        raise ValueError(f"unknown algo {name!r}; valid: {', '.join(LOADABLE)}")
    package, cls = LOADABLE[name]
    return getattr(importlib.import_module(package), cls)


@dataclass(frozen=True)
class ModelSpec:
    """A parsed ``sb3:`` spec: the zip, and the algorithm and statistics the user named (None: not named)."""

    path: Path
    algo: str | None = None
    vecnormalize: Path | None = None


def parse_spec(spec: str) -> ModelSpec:
    """``sb3:PATH.zip[:ALGO][:STATS.pkl]`` as a ``ModelSpec``; ValueError naming the spec and the syntax."""
    if not spec.startswith(PREFIX):
        raise ValueError(f"SB3 model spec {spec!r} must look like {SPEC_SYNTAX}")
    rest = spec[len(PREFIX):]
    cut = rest.find(".zip:")
    path, tail = (rest, "") if cut < 0 else (rest[:cut + 4], rest[cut + 5:])
    if not path.endswith(".zip") or path == ".zip":
        raise ValueError(f"SB3 model spec {spec!r} must look like {SPEC_SYNTAX} (the model path ends in .zip)")
    algo = stats = None
    for item in tail.split(":") if tail else []:
        if item.endswith(".pkl") and stats is None:
            stats = Path(item)
        elif item in LOADABLE and algo is None:
            algo = item
        else:
            raise ValueError(f"SB3 model spec {spec!r}: {item!r} is neither an algorithm ({', '.join(LOADABLE)}) "
                             f"nor a VecNormalize file (.pkl), or repeats one; syntax: {SPEC_SYNTAX}")
    return ModelSpec(Path(path), algo, stats)


def _read_data(path: Path) -> dict:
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
    return data


def read_metadata(path: str | Path) -> dict:
    """The zip's ``uav_threat_env`` metadata, unchecked (FileNotFoundError / ValueError as ``check_model``)."""
    path = Path(path)
    metadata = _read_data(path).get(METADATA_KEY)
    if not isinstance(metadata, dict):
        raise ValueError(f"SB3 model {str(path)!r} has no {METADATA_KEY!r} metadata (action type, wrapper "
                         "settings); train it with `python -m train`, which records them")
    return metadata


def check_model(path: str | Path) -> dict:
    """The metadata of a model zip from ``python -m train``, checked without building the policy.

    FileNotFoundError naming the path (or the missing VecNormalize file next to it); ValueError naming the
    path if it is not an SB3 zip, has no metadata, names an unknown format, algo or action type, or a
    VecNormalize file outside the model's folder."""
    metadata = read_metadata(path)
    where = f"SB3 model {str(path)!r}"
    if metadata.get("format") != FORMAT:
        raise ValueError(f"{where}: metadata format {metadata.get('format')!r} is not supported; valid: {FORMAT}")
    if metadata.get("algo") not in ALGOS:
        raise ValueError(f"{where}: unknown algo {metadata.get('algo')!r}; valid: {', '.join(ALGOS)}")
    if metadata.get("action") not in ACTIONS:
        raise ValueError(f"{where}: unknown action type {metadata.get('action')!r}; valid: {', '.join(ACTIONS)}")
    if metadata["action"] in ("candidate", "residual") and not isinstance(metadata.get("wrapper"), dict):
        raise ValueError(f"{where}: a {metadata['action']}-action model must record its wrapper settings, got "
                         f"{metadata.get('wrapper')!r}")
    stats = metadata.get("vecnormalize")
    if stats is not None:
        folder = Path(path).absolute().parent
        target = Path(os.path.normpath(folder / stats)) if isinstance(stats, str) else folder
        if target == folder or not target.is_relative_to(folder):
            raise ValueError(f"{where}: metadata vecnormalize {stats!r} must name a file inside the model's folder "
                             f"{str(folder)!r}")
        stats_path = Path(path).parent / stats
        if not stats_path.is_file():
            raise FileNotFoundError(f"{where} needs its VecNormalize statistics {str(stats_path)!r}, which do "
                                    "not exist")
    return metadata


def policy_module(path: str | Path) -> str | None:
    """The module of the zip's stored policy class, as SB3 records it in ``data``."""
    policy_class = _read_data(Path(path))["policy_class"]
    return policy_class.get("__module__") if isinstance(policy_class, dict) else None


@dataclass(frozen=True)
class ModelInfo:
    """What loading a model needs, from its spec and zip: algorithm, action type, training metadata (None
    for a zip without it), the statistics file and where its name came from."""

    path: Path
    algo: str
    action: str
    metadata: dict | None
    vecnormalize: Path | None
    vecnormalize_source: str | None  # "metadata", "spec", "rl-zoo3" or None


def describe_model(spec: str | ModelSpec) -> ModelInfo:
    """Resolve a spec against its zip's JSON (no unpickling): FileNotFoundError or ValueError naming the
    model and the valid choices."""
    spec = parse_spec(spec) if isinstance(spec, str) else spec
    path, where = spec.path, f"SB3 model {str(spec.path)!r}"
    data = _read_data(path)
    module = policy_module(path)
    stored = POLICY_MODULES.get(module, ())
    if METADATA_KEY in data:
        metadata = check_model(path)
        algo = metadata["algo"]
        if spec.algo is not None and spec.algo != algo:
            raise ValueError(f"{where} was trained with {algo!r} (its metadata says so), not {spec.algo!r}")
        action = metadata["action"]
        stats = (path.parent / metadata["vecnormalize"]) if metadata.get("vecnormalize") else None
        source = "metadata" if stats else None
    else:
        metadata, action = None, "continuous"
        if spec.algo is not None:
            algo = spec.algo
        elif len(stored) == 1:
            algo = stored[0]
        elif stored:
            raise ValueError(f"{where} stores a policy shared by {', '.join(stored)}; name the algorithm: "
                             f"sb3:{path}:ALGO with ALGO one of {', '.join(stored)}")
        else:
            raise ValueError(f"{where} stores a policy class from {module!r}, which names no algorithm; "
                             f"name the algorithm: sb3:{path}:ALGO with ALGO one of {', '.join(LOADABLE)}")
        zoo = path.parent.joinpath(*ZOO_VECNORMALIZE)
        stats, source = (zoo, "rl-zoo3") if zoo.is_file() else (None, None)
    if stored and algo not in stored:
        raise ValueError(f"{where} stores a {', '.join(stored)} policy, which {algo!r} cannot load")
    if spec.vecnormalize is not None:
        stats, source = spec.vecnormalize, "spec"
        if not stats.is_file():
            raise FileNotFoundError(f"{where}: VecNormalize statistics {str(stats)!r} do not exist")
    return ModelInfo(path, algo, action, metadata, stats, source)


def load_vecnormalize(path: str | Path):
    """Observation statistics saved by ``VecNormalize.save``, detached from any env, frozen, with no reward
    normalisation (as at inference). ValueError if the file holds something else."""
    from stable_baselines3.common.vec_env import VecNormalize

    with open(path, "rb") as f:
        stats = pickle.load(f)
    if not isinstance(stats, VecNormalize):
        raise ValueError(f"{str(path)!r} holds a {type(stats).__name__}, not a VecNormalize")
    stats.training = False
    stats.norm_reward = False
    return stats


def set_torch_threads(n: int) -> None:
    """torch's intra-op threads for this process: one per process is fastest for these small networks when
    several processes share the cores."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"torch threads must be an integer >= 1, got {n!r}")
    import torch

    torch.set_num_threads(n)


_LOADED: dict[tuple, object] = {}


def _load_model(algo: str, path: Path):
    """``ALGO.load(path)`` on the CPU, once per process for a zip unchanged since (a suite with per-episode
    env configs builds a policy per episode; inference does not change the model)."""
    stat = path.stat()
    key = (algo, str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _LOADED:
        _LOADED[key] = algo_class(algo).load(path, device="cpu")
    return _LOADED[key]


#: The ``EnvConfig`` fields of optional observation slots that ``ObservationAdapter`` can add.
FEATURE_FIELDS = ("lidar_rays", "approach_threats")


def model_env_config(metadata: dict | None):
    """The ``EnvConfig`` a model was trained on: its env id's registered keywords, then the recorded
    overrides (zips from before ``env_id`` was recorded were trained on ``ENV_ID``); None without metadata."""
    from uav_threat_env.config import EnvConfig

    if not metadata:
        return None
    env_id = metadata.get("env_id", ENV_ID)
    try:
        registered = dict(gym.spec(env_id).kwargs)
    except gym.error.Error as error:
        raise ValueError(f"SB3 model's env id {env_id!r} is not registered: {error}") from error
    return EnvConfig.from_kwargs(**{**registered, **metadata.get("env", {})})


class ObservationAdapter:
    """The optional observation slots (``FEATURE_FIELDS``) a model was trained with and the env it flies in
    lacks, computed from ``planner_view()`` with ``uav_threat_env.lidar.features`` — the function the env
    itself uses, on the same arrays — and appended to the env's observation. The rest of the observation
    (layout, scales) must be the env's own; ValueError naming the fields otherwise."""

    def __init__(self, model_config, env: gym.Env, where: str) -> None:
        from uav_threat_env.env import feature_options

        env_config = env.unwrapped.config
        wanted = {name: getattr(model_config, name) for name in FEATURE_FIELDS}
        have = {name: getattr(env_config, name) for name in FEATURE_FIELDS}
        if any(have.values()) and have != wanted:
            raise ValueError(f"{where} was trained with observation slots {wanted}, the env has {have}; use an env "
                             "with the model's settings or none of them")
        self.env = env
        self.options = {} if have == wanted else feature_options(replace(env_config, **wanted))
        layout = ("route_lookahead_points", "route_lookahead_spacing", "observed_obstacles", "observed_threats",
                  "sensor_range", "max_speed", "world_size", "uav_radius")
        differ = [f"{name}={getattr(model_config, name)!r} (env: {getattr(env_config, name)!r})" for name in layout
                  if getattr(model_config, name) != getattr(env_config, name)]
        if self.options and differ:
            raise ValueError(f"{where}: its optional observation slots can be added only on an env with the model's "
                             f"other observation settings; these differ: {', '.join(differ)}")

    @property
    def size(self) -> int:
        from uav_threat_env.lidar import feature_size

        return feature_size(self.options["lidar_rays"], self.options["approach_threats"]) if self.options else 0

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        if not self.options:
            return observation
        from uav_threat_env.lidar import features

        view = self.env.unwrapped.planner_view()
        extra = features(view.uav_position, view.uav_heading, view.uav_speed, view.obstacles, view.threats,
                         **self.options)
        return np.concatenate([observation, extra.astype(np.float32)])


def model_observation_shape(metadata: dict | None, env_shape: tuple[int, ...], extra: int = 0) -> tuple[int, ...]:
    """The observation shape the model sees for an env observation of ``env_shape`` with ``extra`` slots
    added by an ``ObservationAdapter``."""
    wrapper = metadata.get("wrapper") if metadata else None
    size = env_shape[0] + extra
    if metadata and metadata["action"] == "candidate" and (wrapper.get("observe_costs") or
                                                           wrapper.get("observe_choice")):
        from baselines.wrappers import cost_feature_size

        n = int(wrapper["n_candidates"])
        return (size + cost_feature_size(n) * bool(wrapper.get("observe_costs")) +
                n * bool(wrapper.get("observe_choice")),)
    return (size, *env_shape[1:])


class SB3Policy:
    """A trained model with SB3's ``predict`` signature, acting on the raw ``UAVSuddenThreat-v0``.

    ``path`` is a model zip or an ``sb3:`` spec. ``continuous``: the model's action on the
    (VecNormalize-normalised) observation. ``candidate``: like ``CandidateActionWrapper``, a ``ClusterPilot``
    flies the route and the chosen candidates, and the model is asked for a candidate only at decision
    points, on the wrapper's observation (the env's, plus the cluster's normalised sub-costs with
    ``observe_costs``). The model is loaded and checked against ``env`` in full here (FileNotFoundError or
    ValueError naming what does not fit). ``torch_threads`` sets torch's threads for this process (None:
    leave them)."""

    def __init__(self, path: str | Path, env: gym.Env, overlay: bool = True, *, torch_threads: int | None = 1) -> None:
        spec = parse_spec(path) if isinstance(path, str) and path.startswith(PREFIX) else ModelSpec(Path(path))
        info = describe_model(spec)
        self.path = info.path
        self.info = info
        self.metadata = info.metadata
        self.env = env
        self.overlay = overlay
        self.algo = info.algo
        self.action_type = info.action
        where = f"SB3 model {str(self.path)!r}"
        if torch_threads is not None:
            set_torch_threads(torch_threads)
        try:
            self.model = _load_model(self.algo, self.path)
        except Exception as error:  # any failure of a doctored or foreign zip, reported before any episode
            raise ValueError(f"{where} cannot be loaded as {LOADABLE[self.algo][1]}: {type(error).__name__}: "
                             f"{error}") from error
        model_shape = tuple(self.model.observation_space.shape)
        self.obs_stats = None
        if info.vecnormalize is not None:
            self.obs_stats = self._load_stats(info.vecnormalize, model_shape)

        config = model_env_config(self.metadata)
        self.adapter = ObservationAdapter(config, env, where) if config is not None else None
        expected = model_observation_shape(self.metadata, env.observation_space.shape,
                                           self.adapter.size if self.adapter else 0)
        if expected != model_shape:
            raise ValueError(f"{where} takes observations of shape {model_shape}, but this env "
                             f"gives {tuple(env.observation_space.shape)} (the model's view of it: {expected}); "
                             "use the observation settings the model was trained with "
                             f"(training env overrides: {self.metadata.get('env') if self.metadata else 'unknown'})")
        self.pilot = self.residual = None
        self.decisions: list[dict] = []
        space = self.model.action_space
        if self.action_type == "candidate":
            from baselines.wrappers import make_pilot, settings_parameters

            wrapper = self.metadata["wrapper"]
            self.n_candidates = int(wrapper["n_candidates"])
            self.observe_costs = bool(wrapper["observe_costs"])
            self.observe_choice = bool(wrapper.get("observe_choice", False))
            if not isinstance(space, gym.spaces.Discrete) or int(space.n) != self.n_candidates:
                raise ValueError(f"{where} is labelled a candidate-action model with {self.n_candidates} "
                                 f"candidates, but its action space is {space}")
            self.pilot = make_pilot(wrapper.get("pilot", "paper"), self.n_candidates, float(wrapper["margin"]),
                                    settings_parameters(wrapper))
        elif not (isinstance(space, gym.spaces.Box) and space.shape == env.action_space.shape
                  and np.array_equal(space.low, env.action_space.low)
                  and np.array_equal(space.high, env.action_space.high)):
            raise ValueError(f"{where} outputs actions in {space}, the env takes {env.action_space}"
                             + ("" if self.metadata else "; a model without uav_threat_env metadata must be a "
                                "continuous one (a candidate-action model needs its wrapper settings: train it "
                                "with `python -m train`)"))
        if self.action_type == "residual":
            from baselines.control import RouteFollowPolicy

            self.residual = (RouteFollowPolicy(env), float(self.metadata["wrapper"]["scale"]))
        # torch's first forward pass is slow (lazy initialisation): take it here, not in a timed decision
        self.model.predict(np.zeros(model_shape, dtype=np.float32), deterministic=True)

    def _load_stats(self, path: Path, model_shape: tuple[int, ...]):
        where = f"SB3 model {str(self.path)!r}: VecNormalize statistics {str(path)!r}"
        try:
            stats = load_vecnormalize(path)
        except Exception as error:  # a damaged or foreign pickle
            raise ValueError(f"{where} cannot be loaded: {type(error).__name__}: {error}") from error
        shape = tuple(np.shape(getattr(stats.obs_rms, "mean", None)))
        if stats.norm_obs and shape != model_shape:
            raise ValueError(f"{where} are for observations of shape {shape}, the model takes {model_shape}")
        return stats

    def _model_action(self, observation: np.ndarray, deterministic: bool):
        if self.obs_stats is not None:
            observation = self.obs_stats.normalize_obs(observation)
        action, _ = self.model.predict(observation, deterministic=deterministic)
        return action

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        observation = np.asarray(observation, dtype=np.float32)
        if self.adapter is not None:
            observation = self.adapter(observation)
        if self.residual is not None:
            from baselines.wrappers import residual_action

            follower, scale = self.residual
            return residual_action(follower, self._model_action(observation, deterministic), scale), state
        if self.pilot is None:
            return self._model_action(observation, deterministic), state
        env = self.env.unwrapped

        def choose(decision) -> int:
            from baselines.wrappers import decision_observation

            seen = decision_observation(observation, decision, self.n_candidates, self.observe_costs,
                                        self.observe_choice)
            return int(self._model_action(seen, deterministic))

        action, record = self.pilot.step(env.planner_view(), choose, env.set_overlay if self.overlay else None)
        if record is not None:
            self.decisions.append(record)
        return action, state
