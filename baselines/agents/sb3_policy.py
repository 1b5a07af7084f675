"""Trained Stable-Baselines3 models as benchmark policies: the model spec, the metadata a model zip carries,
its checks, the loader that reads a model without unpickling anything, and ``SB3Policy``, which flies a
model on the raw env exactly as it acted in training.

A model is named by one spec, the same in ``uav-threat-bench --policies`` and the recorder's ``--policy``::

    sb3:PATH.zip[:ALGO][:STATS.npz|STATS.pkl]

``ALGO`` (one of ``LOADABLE``) is needed only when the zip does not say which algorithm saved it; an item
ending in ``.npz`` (or ``.pkl``) names VecNormalize statistics to normalise observations with.

A model trained by ``python -m train`` records, as the attribute ``uav_threat_env`` that SB3 stores in the
zip's ``data`` and restores on load::

    {"format": 1, "algo": "ppo", "action": "continuous" | "candidate" | "residual",
     "wrapper": CandidateActionWrapper.settings or None, "env": {gym.make overrides used in training},
     "env_id": (optional, default UAVSuddenThreat-v0),
     "vecnormalize": "model.vecnormalize.npz" (a file next to the zip) or None, "versions": {...}}

so ``sb3:PATH.zip`` needs nothing else. The wrapper settings hold the cost selector's constants as
``"parameters"`` (``CostParameters.to_dict()``); zips recorded before that hold a ``"cost_options"`` subset of
the same fields instead, and load the same way (``baselines.agents.wrappers.settings_parameters``).

A zip saved by plain SB3 or rl-zoo3 has no such metadata: its
algorithm is read from the module of its stored policy class (PPO, A2C and TRPO share one, so those need
``:ALGO``), its action type must be ``continuous`` (an action space equal to the env's), and its
statistics are the named file or, in rl-zoo3's layout, ``DIR/UAVSuddenThreat-v0/vecnormalize.npz`` (or
``.pkl``) next to ``DIR/MODEL.zip`` (loaded automatically, as rl-zoo3's ``enjoy`` does). torch and SB3 are
imported only when a model is actually loaded; ``check_model`` and ``describe_model`` read the zip's JSON alone.

Loading contract (what a model exporter must write; nothing is unpickled unless ``trust_pickle``):

- ``MODEL.zip``, an SB3 zip: the ``data`` JSON entry and ``policy.pth``. Read from ``data``: ``policy_class``
  (only its ``__module__``: the algorithm's ``MlpPolicy`` is built), ``policy_kwargs`` (its plain values:
  JSON, or the ``str()`` of a literal, which ``ast.literal_eval`` reads; ``activation_fn`` and
  ``features_extractor_class`` by the ``str()`` of a class in ``TRUSTED_CLASSES``; ``optimizer_class`` and
  ``optimizer_kwargs`` are ignored: no optimiser at inference), ``observation_space`` and ``action_space`` (their
  ``:type:``, ``_shape``, ``dtype``, and for a ``Box`` action ``low``/``high``, or ``n``/``start`` for
  ``Discrete``: checked against the spaces rebuilt from the env and the metadata, which the policy is built
  on), ``use_sde`` (on-policy algorithms) and ``uav_threat_env``. ``policy.pth``: the policy's state dict,
  read by ``torch.load(weights_only=True)`` into the rebuilt policy (strict: every tensor must fit). No
  other entry is read (``policy.optimizer.pth``, ``pytorch_variables.pth``: training state). A ``data`` key
  holding a pickled value (``":serialized:"``) is never decoded; keys other than SB3's own
  (``SB3_PICKLED``) refuse the zip (``UntrustedFileError``), since no honest exporter writes them.
- statistics (optional): a ``.npz`` (``numpy.load(allow_pickle=False)``) with the keys ``STATISTICS_KEYS``:
  float64 arrays ``obs_mean``, ``obs_var`` (the observation's shape), ``ret_mean``, ``ret_var`` (shape ()),
  and scalars ``obs_count``, ``ret_count``, ``clip_obs``, ``clip_reward``, ``gamma``, ``epsilon``,
  ``norm_obs``, ``norm_reward``, ``format`` (= 1); ``save_statistics`` writes it. Where a ``.pkl`` is named
  (older metadata, rl-zoo3, a spec), the ``.npz`` of the same name next to it is read instead when present;
  a ``.pkl`` alone is refused.

With ``trust_pickle`` (``--trust-pickle``, config key ``trust_pickle: true``) the old path is taken:
``ALGO.load`` (which unpickles ``data``'s serialized values) and ``pickle.load`` of a ``.pkl``; only for
files from a source the user trusts.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import io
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
SPEC_SYNTAX = "sb3:PATH.zip[:ALGO][:STATS.npz]"
#: Statistics file suffixes: the safe format, and VecNormalize's pickle (loaded only with trust_pickle).
STATISTICS_SUFFIX, PICKLE_SUFFIX = ".npz", ".pkl"
#: The trust flag, named the same in every command line (and ``trust_pickle`` in a training config).
TRUST_FLAG = "--trust-pickle"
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
    """``sb3:PATH.zip[:ALGO][:STATS.npz]`` as a ``ModelSpec``; ValueError naming the spec and the syntax."""
    if not spec.startswith(PREFIX):
        raise ValueError(f"SB3 model spec {spec!r} must look like {SPEC_SYNTAX}")
    rest = spec[len(PREFIX):]
    cut = rest.find(".zip:")
    path, tail = (rest, "") if cut < 0 else (rest[:cut + 4], rest[cut + 5:])
    if not path.endswith(".zip") or path == ".zip":
        raise ValueError(f"SB3 model spec {spec!r} must look like {SPEC_SYNTAX} (the model path ends in .zip)")
    algo = stats = None
    for item in tail.split(":") if tail else []:
        if item.endswith((STATISTICS_SUFFIX, PICKLE_SUFFIX)) and stats is None:
            stats = Path(item)
        elif item in LOADABLE and algo is None:
            algo = item
        else:
            raise ValueError(f"SB3 model spec {spec!r}: {item!r} is neither an algorithm ({', '.join(LOADABLE)}) "
                             f"nor a VecNormalize file (.npz, .pkl), or repeats one; syntax: {SPEC_SYNTAX}")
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
        stats_path = statistics_file(Path(path).parent / stats)
        if not stats_path.is_file():
            raise FileNotFoundError(f"{where} needs its VecNormalize statistics {str(stats_path)!r}, which do "
                                    "not exist")
    return metadata


def statistics_file(path: str | Path) -> Path:
    """The statistics file to read for the named ``path``: a ``.pkl``'s ``.npz`` twin when it exists, else
    ``path`` itself."""
    path = Path(path)
    twin = path.with_suffix(STATISTICS_SUFFIX)
    return twin if path.suffix == PICKLE_SUFFIX and twin.is_file() else path


def statistics_files(path: str | Path) -> list[Path]:
    """``path`` and its ``.npz`` / ``.pkl`` twin, those that exist (what a copy of the model must carry)."""
    path = Path(path)
    twins = {path, path.with_suffix(STATISTICS_SUFFIX if path.suffix == PICKLE_SUFFIX else PICKLE_SUFFIX)}
    return sorted(p for p in twins if p.is_file())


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
        stats = statistics_file(path.parent / metadata["vecnormalize"]) if metadata.get("vecnormalize") else None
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
        zoo = statistics_file(path.parent.joinpath(*ZOO_VECNORMALIZE))
        stats, source = (zoo, "rl-zoo3") if zoo.is_file() else (None, None)
    if stored and algo not in stored:
        raise ValueError(f"{where} stores a {', '.join(stored)} policy, which {algo!r} cannot load")
    if spec.vecnormalize is not None:
        stats, source = statistics_file(spec.vecnormalize), "spec"
        if not stats.is_file():
            raise FileNotFoundError(f"{where}: VecNormalize statistics {str(stats)!r} do not exist")
    return ModelInfo(path, algo, action, metadata, stats, source)


class UntrustedFileError(ValueError):
    """A file that loading would have to unpickle (which runs any code it holds), refused without
    ``trust_pickle``."""


def refuse(what: str, path: str | Path, why: str) -> UntrustedFileError:
    """The refusal of ``what`` at ``path``: why it would need unpickling, and the two ways on."""
    return UntrustedFileError(
        f"{what} {str(path)!r} would have to be unpickled ({why}), which runs any code the file holds; refused. "
        f"Pass {TRUST_FLAG} (training config: trust_pickle: true) only for a file from a source you trust; "
        f"such a file converts once to pickle-free files with `python -m train.export --convert FILE {TRUST_FLAG}` "
        "(FILE: a model zip of python -m train, or a statistics .pkl)")


#: The keys of an ``.npz`` statistics file (see the module docstring).
STATISTICS_KEYS = ("format", "obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count", "clip_obs",
                   "clip_reward", "gamma", "epsilon", "norm_obs", "norm_reward")
STATISTICS_FORMAT = 1


def save_statistics(normalizer, path: str | Path) -> None:
    """A VecNormalize's statistics and settings as an ``.npz`` of plain arrays to exactly ``path``."""
    if not hasattr(normalizer.obs_rms, "mean"):
        raise ValueError("VecNormalize statistics of Dict observations have no .npz form")
    arrays = {"format": STATISTICS_FORMAT,
              "obs_mean": normalizer.obs_rms.mean, "obs_var": normalizer.obs_rms.var,
              "obs_count": normalizer.obs_rms.count, "ret_mean": normalizer.ret_rms.mean,
              "ret_var": normalizer.ret_rms.var, "ret_count": normalizer.ret_rms.count,
              "clip_obs": normalizer.clip_obs, "clip_reward": normalizer.clip_reward, "gamma": normalizer.gamma,
              "epsilon": normalizer.epsilon, "norm_obs": normalizer.norm_obs, "norm_reward": normalizer.norm_reward}
    with open(path, "wb") as f:
        np.savez(f, **{key: np.asarray(value) for key, value in arrays.items()})


def load_statistics(path: str | Path) -> dict:
    """The arrays of an ``.npz`` statistics file (never unpickled), checked: ValueError naming the file and
    the missing or malformed keys."""
    where = f"VecNormalize statistics {str(path)!r}"
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
        raise ValueError(f"{where} are not a readable .npz of plain arrays: {type(error).__name__}: {error}") \
            from error
    missing = [key for key in STATISTICS_KEYS if key not in arrays]
    if missing:
        raise ValueError(f"{where} lack the key(s) {missing}; a statistics .npz holds {', '.join(STATISTICS_KEYS)}")
    if int(arrays["format"]) != STATISTICS_FORMAT:
        raise ValueError(f"{where}: format {arrays['format']!r} is not supported; valid: {STATISTICS_FORMAT}")
    mean, var = arrays["obs_mean"], arrays["obs_var"]
    scalars = [key for key in STATISTICS_KEYS if key not in ("obs_mean", "obs_var") and arrays[key].shape != ()]
    if mean.ndim != 1 or mean.shape != var.shape or scalars or not np.issubdtype(mean.dtype, np.floating):
        raise ValueError(f"{where}: obs_mean and obs_var must be float vectors of one shape (got {mean.shape} and "
                         f"{var.shape}), the other keys scalars (not: {scalars})")
    return arrays


def running_stats(arrays: dict, prefix: str):
    """SB3's ``RunningMeanStd`` of ``prefix`` (``obs`` or ``ret``) from ``load_statistics`` arrays."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    rms = RunningMeanStd(shape=arrays[f"{prefix}_mean"].shape)
    rms.mean = arrays[f"{prefix}_mean"].astype(np.float64)
    rms.var = arrays[f"{prefix}_var"].astype(np.float64)
    rms.count = float(arrays[f"{prefix}_count"])
    return rms


def load_vecnormalize(path: str | Path, trust_pickle: bool = False):
    """Observation statistics (an ``.npz`` of ``save_statistics``, or with ``trust_pickle`` a pickle of
    ``VecNormalize.save``), detached from any env, frozen, with no reward normalisation (as at inference).
    ``UntrustedFileError`` for a pickle without ``trust_pickle``; ValueError if the file holds something else."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecNormalize

    path = statistics_file(path)
    if path.suffix != STATISTICS_SUFFIX:
        if not trust_pickle:
            raise refuse("VecNormalize statistics", path, "a pickle, not an .npz of plain arrays")
        with open(path, "rb") as f:
            stats = pickle.load(f)
        if not isinstance(stats, VecNormalize):
            raise ValueError(f"{str(path)!r} holds a {type(stats).__name__}, not a VecNormalize")
    else:
        arrays = load_statistics(path)
        obs_rms = running_stats(arrays, "obs")
        stats = VecNormalize.__new__(VecNormalize)
        # the state unpickling would restore (VecNormalize.__setstate__), from plain arrays
        stats.__setstate__({"obs_rms": obs_rms, "ret_rms": running_stats(arrays, "ret"),
                            "clip_obs": float(arrays["clip_obs"]), "clip_reward": float(arrays["clip_reward"]),
                            "gamma": float(arrays["gamma"]), "epsilon": float(arrays["epsilon"]),
                            "norm_obs": bool(arrays["norm_obs"]), "norm_reward": bool(arrays["norm_reward"]),
                            "norm_obs_keys": None, "training": False, "action_space": None,
                            "observation_space": spaces.Box(-np.inf, np.inf, obs_rms.mean.shape, np.float32)})
    stats.training = False
    stats.norm_reward = False
    return stats


def set_torch_threads(n: int) -> None:
    """torch's intra-op threads for this process: one per process is fastest for these small networks when
    several processes share the cores; at most ``MAX_TORCH_THREADS`` (torch crashes far above the CPUs)."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_TORCH_THREADS:
        raise ValueError(f"torch threads must be an integer in [1, {MAX_TORCH_THREADS}], got {n!r}")
    import torch

    torch.set_num_threads(n)


#: The most torch threads a process may ask for: more than a machine's CPUs only slows torch down, and
#: ``torch.set_num_threads(100000)`` segfaults.
MAX_TORCH_THREADS = 256

#: ``data`` keys SB3 itself may store as pickles (``":serialized:"``): the spaces, the policy class and its
#: keywords (all four read from their JSON fields, never decoded), and training state the loader never reads.
SB3_PICKLED = frozenset({
    "policy_class", "policy_kwargs", "observation_space", "action_space", "learning_rate", "lr_schedule",
    "clip_range", "clip_range_vf", "_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer",
    "ep_success_buffer", "rollout_buffer_class", "rollout_buffer_kwargs", "replay_buffer_class",
    "replay_buffer_kwargs", "action_noise", "exploration_schedule", "train_freq", "target_entropy", "ent_coef",
    "_episode_storage", "batch_norm_stats", "batch_norm_stats_target"})
#: Class-valued policy keywords the loader accepts, by their ``str()`` in ``data`` (filled on first use).
TRUSTED_CLASSES: dict[str, dict[str, type]] = {}
#: Policy keywords of the optimiser, which inference does not build from the file.
OPTIMIZER_KWARGS = ("optimizer_class", "optimizer_kwargs")


def _trusted_classes() -> dict[str, dict[str, type]]:
    if not TRUSTED_CLASSES:
        import torch.nn as nn
        from stable_baselines3.common.torch_layers import FlattenExtractor

        activations = (nn.Tanh, nn.ReLU, nn.ELU, nn.LeakyReLU, nn.GELU, nn.SiLU, nn.Sigmoid, nn.Softplus)
        TRUSTED_CLASSES.update(activation_fn={str(c): c for c in activations},
                               features_extractor_class={str(FlattenExtractor): FlattenExtractor})
    return TRUSTED_CLASSES


def pickled_entries(data: dict) -> list[str]:
    """The ``data`` keys whose value is a pickle (a dict with ``":serialized:"``)."""
    return [key for key, value in data.items() if isinstance(value, dict) and ":serialized:" in value]


def check_untrusted(path: str | Path, data: dict | None = None) -> None:
    """``UntrustedFileError`` naming the ``data`` keys of zip ``path`` that hold pickles SB3 does not write."""
    data = _read_data(Path(path)) if data is None else data
    unknown = sorted(set(pickled_entries(data)) - SB3_PICKLED)
    if unknown:
        raise refuse("SB3 model", path, f"its data entry(ies) {unknown} are pickled objects that SB3 does not "
                     "write and the loader cannot rebuild from plain values")


def _plain(value, key: str, path: Path):
    """A ``policy_kwargs`` value from ``data``: JSON as is, the ``str()`` of a literal read back, a trusted
    class by name; ``UntrustedFileError`` for anything else."""
    classes = _trusted_classes().get(key)
    if classes is not None:
        if value not in classes:
            raise refuse("SB3 model", path, f"policy_kwargs.{key} = {value!r} is not one of the classes the loader "
                         f"rebuilds ({', '.join(classes)})")
        return classes[value]
    if isinstance(value, str):
        try:
            return ast.literal_eval(value)
        except (ValueError, SyntaxError):
            raise refuse("SB3 model", path, f"policy_kwargs.{key} = {value!r} is not a plain value") from None
    return value


def stored_policy_kwargs(data: dict, path: Path) -> dict:
    """The policy keywords of ``data`` (of zip ``path``), rebuilt from plain values (see the module docstring)."""
    entry = data.get("policy_kwargs") or {}
    if not isinstance(entry, dict):
        raise ValueError(f"SB3 model {str(path)!r}: policy_kwargs {entry!r} is not a mapping")
    items = {k: v for k, v in entry.items() if k not in (":type:", ":serialized:") and k not in OPTIMIZER_KWARGS}
    return {key: _plain(value, key, path) for key, value in items.items()}


def _stored_field(entry: dict, key: str):
    value = entry.get(key)
    if isinstance(value, str):
        try:
            return ast.literal_eval(value)
        except (ValueError, SyntaxError):
            return value
    return value


def stored_space(data: dict, key: str) -> dict:
    """What ``data`` says of space ``key`` in plain JSON: ``type`` (``Box`` or ``Discrete``), ``shape``,
    ``dtype`` and ``low``/``high`` (their ``str()``) or ``n``/``start``."""
    entry = data.get(key)
    if not isinstance(entry, dict):
        return {}
    kind = str(entry.get(":type:", "")).rpartition(".")[2].rstrip("'>")
    found = {"type": kind, "shape": tuple(_stored_field(entry, "_shape") or ()), "dtype": entry.get("dtype")}
    if kind == "Box":
        found.update(low=entry.get("low"), high=entry.get("high"))
    elif kind == "Discrete":
        found.update(n=_stored_field(entry, "n"), start=_stored_field(entry, "start"))
    return found


def describe_space(stored: dict) -> str:
    if stored.get("type") == "Discrete":
        return f"Discrete({stored['n']})"
    if stored.get("type") == "Box":
        return f"Box(low {stored['low']}, high {stored['high']}, shape {stored['shape']}, {stored['dtype']})"
    return repr(stored) if stored else "an unreadable space"


def space_fits(stored: dict, space: gym.Space) -> bool:
    """Whether the plain JSON of a stored space describes ``space`` (Box: type, shape, dtype; and bounds,
    when ``bounds``)."""
    if isinstance(space, gym.spaces.Discrete):
        return stored.get("type") == "Discrete" and stored.get("n") == int(space.n) and \
            stored.get("start") == int(space.start)
    if isinstance(space, gym.spaces.Box):
        return stored.get("type") == "Box" and stored.get("shape") == tuple(space.shape) and \
            stored.get("dtype") == str(space.dtype) and stored.get("low") == str(space.low) and \
            stored.get("high") == str(space.high)
    return False


def build_policy(path: Path, algo: str, observation_space: gym.Space, action_space: gym.Space):
    """The SB3 ``MlpPolicy`` of the ``algo`` zip ``path`` on the given spaces, from ``data``'s plain values
    and ``policy.pth`` (``torch.load(weights_only=True)``); nothing is unpickled. UntrustedFileError or
    ValueError naming what does not fit."""
    import torch
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    where = f"SB3 model {str(path)!r}"
    data = _read_data(path)
    check_untrusted(path, data)
    cls = algo_class(algo)
    policy_class = cls.policy_aliases["MlpPolicy"]
    module = policy_module(path)
    if module is not None and module != policy_class.__module__:
        raise ValueError(f"{where} stores a policy class from {module!r}; {LOADABLE[algo][1]}'s MlpPolicy is in "
                         f"{policy_class.__module__!r}")
    kwargs = stored_policy_kwargs(data, path)
    if issubclass(cls, OnPolicyAlgorithm):
        kwargs.setdefault("use_sde", bool(data.get("use_sde", False)))
    if "lr_schedule" in inspect.signature(policy_class.__init__).parameters:
        kwargs["lr_schedule"] = lambda _: 0.0  # the optimiser it builds is not used at inference
    try:
        with zipfile.ZipFile(path) as archive:
            weights = archive.read("policy.pth")
        state = torch.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
        policy = policy_class(observation_space, action_space, **kwargs)
        policy.load_state_dict(state)
    except Exception as error:  # a missing entry, foreign tensors, keywords the policy does not take
        raise ValueError(f"{where} cannot be loaded as {LOADABLE[algo][1]} (its MlpPolicy from policy.pth): "
                         f"{type(error).__name__}: {str(error).strip().splitlines()[0]}") from error
    policy.set_training_mode(False)
    return policy


_LOADED: dict[tuple, object] = {}


def _load_model(algo: str, path: Path, spaces: tuple | None = None):
    """The policy of zip ``path``, once per process for a zip unchanged since (a suite with per-episode env
    configs builds a policy per episode; inference does not change it): ``build_policy`` on ``spaces``
    (observation, action), or with ``spaces`` None (trust_pickle), ``ALGO.load(path).policy``."""
    stat = path.stat()
    key = (algo, str(path.resolve()), stat.st_mtime_ns, stat.st_size, spaces is None,
           None if spaces is None else tuple(map(repr, spaces)))
    if key not in _LOADED:
        _LOADED[key] = algo_class(algo).load(path, device="cpu").policy if spaces is None else \
            build_policy(path, algo, *spaces)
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


#: The ``EnvConfig`` fields (and the ``observation_scale`` and ``observation_speed_scale`` properties) that lay out
#: and scale the observation: a model flies only an env that has its own values of them.
LAYOUT_FIELDS = ("route_lookahead_points", "route_lookahead_spacing", "observed_obstacles", "observed_threats",
                 "observation_scale", "observation_speed_scale", "max_speed", "world_size", "uav_radius")
#: The observation's scales (``EnvConfig`` properties) and the field that sets each apart from what it follows
#: by default (``sensor_range``; ``max_speed + dynamic_speed_range[1]``).
SCALE_FIELDS = {"observation_scale": "observation_range", "observation_speed_scale": "observation_speed_range"}


def model_env_kwargs(spec: str | ModelSpec, env_kwargs: dict) -> dict:
    """``env_kwargs`` (``gym.make(ENV_ID, ...)`` keywords) for flying the model ``spec`` as in training: with
    each ``SCALE_FIELDS`` field set to the model's scale when the env's differs: ``observation_range`` on an env
    of another ``sensor_range`` (late-v1's 30 m for a model trained at 40 m), ``observation_speed_range`` on one
    of other threat speeds (fast-v1's 28 m/s for a model trained at 18 m/s). Sensing and threat speeds stay the
    env's. Unchanged for a model without metadata, an env already on the model's scales, and a field the keywords
    set themselves (``ObservationAdapter`` then refuses a mismatch by name)."""
    from uav_threat_env.config import EnvConfig

    spec = parse_spec(spec) if isinstance(spec, str) else spec
    model = model_env_config(describe_model(spec).metadata)
    kwargs = dict(env_kwargs)
    if model is None:
        return kwargs
    names = set(EnvConfig.field_names())
    registered = {k: v for k, v in gym.spec(ENV_ID).kwargs.items() if k in names}
    env = EnvConfig.from_kwargs(kwargs.get("config"), **{**registered, **{k: v for k, v in kwargs.items()
                                                                        if k in names}})
    for scale, field in SCALE_FIELDS.items():
        if field not in kwargs and getattr(env, scale) != getattr(model, scale):
            kwargs[field] = getattr(model, scale)
    return kwargs


class ObservationAdapter:
    """The optional observation slots (``FEATURE_FIELDS``) a model was trained with and the env it flies in
    lacks, computed from ``planner_view()`` with ``uav_threat_env.lidar.features`` — the function the env
    itself uses, on the same arrays — and appended to the env's observation. The rest of the observation
    (``LAYOUT_FIELDS``: layout, scales) must be the env's own, whether slots are added or not: ``check_layout``
    raises ValueError naming the fields otherwise (for the observation's scales, with the ``observation_range`` /
    ``observation_speed_range`` to build the env with: ``model_env_kwargs``). ``__init__`` runs it unless
    ``check_layout`` is False (``SB3Policy`` runs it after its own check of the observation's shape, whose message
    names both shapes)."""

    def __init__(self, model_config, env: gym.Env, where: str, check_layout: bool = True) -> None:
        from uav_threat_env.env import feature_options

        env_config = env.unwrapped.config
        wanted = {name: getattr(model_config, name) for name in FEATURE_FIELDS}
        have = {name: getattr(env_config, name) for name in FEATURE_FIELDS}
        if any(have.values()) and have != wanted:
            raise ValueError(f"{where} was trained with observation slots {wanted}, the env has {have}; use an env "
                             "with the model's settings or none of them")
        self.env, self.model_config, self.where = env, model_config, where
        self.options = {} if have == wanted else feature_options(replace(env_config, **wanted))
        if check_layout:
            self.check_layout()

    def check_layout(self) -> None:
        """ValueError naming every ``LAYOUT_FIELDS`` value on which the model's training env and this env
        differ, and the ``SCALE_FIELDS`` keywords to build the env with when only scales differ."""
        model, env = self.model_config, self.env.unwrapped.config
        names = [name for name in LAYOUT_FIELDS if getattr(model, name) != getattr(env, name)]
        differ = [f"{name}={getattr(model, name)!r} (env: {getattr(env, name)!r})" for name in names]
        if differ:
            scales = [f"{SCALE_FIELDS[name]}={getattr(model, name)!r}" for name in names if name in SCALE_FIELDS]
            hint = (f"build the env with {', '.join(scales)} (its sensing and threat speeds stay its own; "
                    "baselines.agents.policies.env_kwargs_for(spec, kwargs) adds them to gym.make keywords)"
                    if len(scales) == len(names) else "use an env with the model's observation settings")
            raise ValueError(f"{self.where} was trained on another observation layout or scale than this env's: "
                             f"{', '.join(differ)}; {hint}")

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
        from baselines.agents.wrappers import cost_feature_size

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
    ValueError naming what does not fit; ``UntrustedFileError`` for a file that would need unpickling, unless
    ``trust_pickle``). ``model`` is the SB3 policy (its ``predict`` is the model's). ``torch_threads`` sets
    torch's threads for this process (None: leave them)."""

    def __init__(self, path: str | Path, env: gym.Env, overlay: bool = True, *, torch_threads: int | None = 1,
                 trust_pickle: bool = False) -> None:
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
        data = _read_data(self.path)
        if not trust_pickle:
            check_untrusted(self.path, data)
        config = model_env_config(self.metadata)
        self.adapter = ObservationAdapter(config, env, where, check_layout=False) if config is not None else None
        expected = model_observation_shape(self.metadata, env.observation_space.shape,
                                           self.adapter.size if self.adapter else 0)
        stored_obs, stored_action = stored_space(data, "observation_space"), stored_space(data, "action_space")
        model_shape = stored_obs.get("shape")
        if expected != model_shape:
            raise ValueError(f"{where} takes observations of shape {model_shape}, but this env "
                             f"gives {tuple(env.observation_space.shape)} (the model's view of it: {expected}); "
                             "use the observation settings the model was trained with "
                             f"(training env overrides: {self.metadata.get('env') if self.metadata else 'unknown'})")
        if self.adapter is not None:
            self.adapter.check_layout()  # the same shape on another layout or scale (late-v1, fast-v1)
        self.pilot = self.residual = None
        self.decisions: list[dict] = []
        if self.action_type == "candidate":
            from baselines.agents.wrappers import make_pilot, settings_parameters

            wrapper = self.metadata["wrapper"]
            self.n_candidates = int(wrapper["n_candidates"])
            self.observe_costs = bool(wrapper["observe_costs"])
            self.observe_choice = bool(wrapper.get("observe_choice", False))
            action_space = gym.spaces.Discrete(self.n_candidates)
            if not space_fits(stored_action, action_space):
                raise ValueError(f"{where} is labelled a candidate-action model with {self.n_candidates} "
                                 f"candidates, but its action space is {describe_space(stored_action)}")
            self.pilot = make_pilot(wrapper.get("pilot", "paper"), self.n_candidates, float(wrapper["margin"]),
                                    settings_parameters(wrapper))
        else:
            action_space = env.action_space
            if not space_fits(stored_action, action_space):
                raise ValueError(f"{where} outputs actions in {describe_space(stored_action)}, the env takes "
                                 f"{env.action_space}"
                                 + ("" if self.metadata else "; a model without uav_threat_env metadata must be a "
                                    "continuous one (a candidate-action model needs its wrapper settings: train it "
                                    "with `python -m train`)"))
        if self.action_type == "residual":
            from baselines.planners.control import RouteFollowPolicy

            self.residual = (RouteFollowPolicy(env), float(self.metadata["wrapper"]["scale"]))
        # the network reads a Box observation's shape and dtype only; its bounds are the env's where they can be
        observation_space = env.observation_space if tuple(env.observation_space.shape) == expected else \
            gym.spaces.Box(-np.inf, np.inf, expected, np.float32)
        try:
            self.model = _load_model(self.algo, self.path, None if trust_pickle else (observation_space, action_space))
        except ValueError as error:
            if not str(error).startswith(where):
                raise ValueError(f"{where} cannot be loaded as {LOADABLE[self.algo][1]}: {error}") from error
            raise
        except Exception as error:  # any failure of a doctored or foreign zip, reported before any episode
            raise ValueError(f"{where} cannot be loaded as {LOADABLE[self.algo][1]}: {type(error).__name__}: "
                             f"{error}") from error
        if trust_pickle and tuple(self.model.observation_space.shape) != expected:
            raise ValueError(f"{where} takes observations of shape {tuple(self.model.observation_space.shape)}, "
                             f"the env's view of it is {expected}")
        self.obs_stats = None
        if info.vecnormalize is not None:
            self.obs_stats = self._load_stats(info.vecnormalize, expected, trust_pickle)
        # torch's first forward pass is slow (lazy initialisation): take it here, not in a timed decision
        self.model.predict(np.zeros(expected, dtype=np.float32), deterministic=True)

    def _load_stats(self, path: Path, model_shape: tuple[int, ...], trust_pickle: bool):
        where = f"SB3 model {str(self.path)!r}: VecNormalize statistics {str(path)!r}"
        try:
            stats = load_vecnormalize(path, trust_pickle)
        except UntrustedFileError:
            raise
        except Exception as error:  # a damaged or foreign file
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
            from baselines.agents.wrappers import residual_action

            follower, scale = self.residual
            return residual_action(follower, self._model_action(observation, deterministic), scale), state
        if self.pilot is None:
            return self._model_action(observation, deterministic), state
        env = self.env.unwrapped

        def choose(decision) -> int:
            from baselines.agents.wrappers import decision_observation

            seen = decision_observation(observation, decision, self.n_candidates, self.observe_costs,
                                        self.observe_choice)
            return int(self._model_action(seen, deterministic))

        action, record = self.pilot.step(env.planner_view(), choose, env.set_overlay if self.overlay else None)
        if record is not None:
            self.decisions.append(record)
        return action, state
