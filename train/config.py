"""Training configurations: which algorithm takes which action type, the YAML files under
``train/configs/`` (``python -m train``'s own format: one file per algorithm, one section per action type;
rl-zoo3 reads ``train/zoo/*.yml`` instead), command-line overrides, and their validation before anything
starts.

A section (``continuous:`` or ``candidate:``) holds, all optional (defaults in ``DEFAULTS``):

| key | meaning |
|---|---|
| n_timesteps | total agent steps (env steps; decisions for ``candidate``) |
| n_envs, vec_env | parallel training envs; ``dummy`` (one process) or ``subproc`` |
| normalize | false, or VecNormalize keywords (``norm_obs``, ``norm_reward``, ``clip_obs``, ...) |
| env_suite, env | training env: a suite's overrides (default ``mixed``; null: none), then ``env`` on top |
| wrapper | ``CandidateActionWrapper`` keywords (``candidate`` only) |
| policy, policy_kwargs | SB3 policy; ``net_arch`` list or {pi, vf, qf}, ``activation_fn`` by name (tanh, relu, ...) |
| hyperparams | the algorithm's keywords; ``lin_X``: linear schedule X → 0; ``normal_S``: Gaussian action noise |
| eval | ``freq`` (timesteps, 0: off) and ``episodes`` of the fixed evaluation suite (seeds from EVAL_SEEDS) |
| checkpoint | ``freq`` (timesteps, 0: only the final one) and ``keep_replay_buffers`` (newest kept) |
| torch_threads | torch CPU threads (1 is fastest for small nets on a shared 2-core machine) |
"""

from __future__ import annotations

import copy
import inspect
from pathlib import Path
from typing import Any

import yaml

from baselines.sb3_policy import ACTIONS, ALGOS

CONFIG_DIR = Path(__file__).resolve().parent / "configs"

#: The action types each algorithm can take: continuous is Box(-1, 1, (2,)), candidate is Discrete.
SUPPORTED = {"ppo": ("continuous", "candidate"), "a2c": ("continuous", "candidate"), "dqn": ("candidate",),
             "sac": ("continuous",), "td3": ("continuous",)}
ACTION_SPACES = {"continuous": "Box(-1, 1, (2,)) actions", "candidate": "Discrete(n_candidates) actions"}
VEC_ENVS = ("dummy", "subproc")

DEFAULTS: dict[str, Any] = {
    "n_timesteps": 100_000,
    "n_envs": 4,
    "vec_env": "dummy",
    "normalize": False,
    "env_suite": "mixed",
    "env": {},
    "wrapper": {},
    "policy": "MlpPolicy",
    "policy_kwargs": {},
    "hyperparams": {},
    "eval": {"freq": 20_000, "episodes": 20},
    "checkpoint": {"freq": 50_000, "keep_replay_buffers": 1},
    "torch_threads": 1,
}
#: Keywords the trainer sets itself; a config may not pass them as hyperparameters.
RESERVED = ("policy", "env", "seed", "device", "verbose", "tensorboard_log", "policy_kwargs", "_init_setup_model")
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "gelu", "silu")


class ConfigError(ValueError):
    """A bad training configuration, reported before any training (exit status 2 on the command line)."""


def check_combination(algo: str, action: str) -> None:
    """ConfigError unless ``algo`` exists and can take ``action``'s action space."""
    if algo not in SUPPORTED:
        raise ConfigError(f"unknown --algo {algo!r}; valid: {', '.join(SUPPORTED)}")
    if action not in ACTIONS:
        raise ConfigError(f"unknown --action {action!r}; valid: {', '.join(ACTIONS)}")
    if action not in SUPPORTED[algo]:
        able = [a for a, actions in SUPPORTED.items() if action in actions]
        raise ConfigError(f"--algo {algo} cannot take --action {action} ({ACTION_SPACES[action]}); {algo} supports "
                          f"--action {', '.join(SUPPORTED[algo])}, and {action} is trained by {', '.join(able)}")


def load_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {str(path)!r} is not valid YAML: {error}") from error
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(path)!r} must be a mapping with sections {', '.join(ACTIONS)}")
    return data


def _merge(base: dict, update: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def parse_set(assignment: str) -> tuple[list[str], Any]:
    """``section.key=value`` → (["section", "key"], YAML-parsed value)."""
    key, sep, text = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set takes KEY=VALUE (e.g. hyperparams.gamma=0.98), got {assignment!r}")
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as error:
        raise ConfigError(f"--set {assignment!r}: the value is not valid YAML: {error}") from error
    return key.strip().split("."), value


def apply_set(config: dict, assignment: str) -> None:
    path, value = parse_set(assignment)
    if path[0] not in DEFAULTS:
        raise ConfigError(f"--set {assignment!r}: unknown key {path[0]!r}; valid: {', '.join(DEFAULTS)}")
    node = config
    for part in path[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[path[-1]] = value


def resolve(algo: str, action: str, *, config_file: str | Path | None = None, timesteps: int | None = None,
            n_envs: int | None = None, seed: int = 0, sets: list[str] | tuple[str, ...] = ()) -> dict:
    """The full configuration of a run: defaults < the YAML section < command-line flags < ``--set``."""
    check_combination(algo, action)
    path = Path(config_file) if config_file else CONFIG_DIR / f"{algo}.yaml"
    data = load_yaml(path)
    if action not in data:
        raise ConfigError(f"config file {str(path)!r} has no {action!r} section; it has: {', '.join(map(str, data))}")
    section = data[action] or {}
    if not isinstance(section, dict):
        raise ConfigError(f"section {action!r} of {str(path)!r} must be a mapping")
    unknown = sorted(set(section) - set(DEFAULTS))
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in section {action!r} of {str(path)!r}; valid: "
                          f"{', '.join(DEFAULTS)}")
    config = {"algo": algo, "action": action, "seed": seed, "config_file": str(path),
              **_merge(DEFAULTS, section)}
    if timesteps is not None:
        config["n_timesteps"] = timesteps
    if n_envs is not None:
        config["n_envs"] = n_envs
    for assignment in sets:
        apply_set(config, assignment)
    validate(config)
    return config


def _integer(config: dict, key: str, low: int, value: Any = None, name: str | None = None) -> None:
    value = config[key] if value is None else value
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
        raise ConfigError(f"{name or key} must be an integer >= {low}, got {value!r}")


def validate(config: dict) -> None:
    """ConfigError naming the bad key and the valid values; builds one env to check env and wrapper settings."""
    check_combination(config["algo"], config["action"])
    _integer(config, "n_timesteps", 1, name="n_timesteps (--timesteps)")
    _integer(config, "n_envs", 1, name="n_envs (--n-envs)")
    _integer(config, "seed", 0, name="seed (--seed)")
    _integer(config, "torch_threads", 1)
    if config["vec_env"] not in VEC_ENVS:
        raise ConfigError(f"vec_env must be one of {', '.join(VEC_ENVS)}, got {config['vec_env']!r}")
    normalize = config["normalize"]
    if not (normalize is False or isinstance(normalize, dict)):
        raise ConfigError(f"normalize must be false or a mapping of VecNormalize keywords, got {normalize!r}")
    if isinstance(normalize, dict):
        allowed = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")
        bad = sorted(set(normalize) - set(allowed))
        if bad:
            raise ConfigError(f"unknown normalize key(s) {bad}; valid: {', '.join(allowed)} (gamma is the algorithm's)")
    for section, keys in (("eval", ("freq", "episodes")), ("checkpoint", ("freq", "keep_replay_buffers"))):
        value = config[section]
        if not isinstance(value, dict) or set(value) - set(keys):
            raise ConfigError(f"{section} must be a mapping with keys {', '.join(keys)}, got {value!r}")
        for key in keys:
            _integer(value, key, 1 if key == "episodes" else 0, name=f"{section}.{key}")
    if config["action"] != "candidate" and config["wrapper"]:
        raise ConfigError(f"wrapper settings {config['wrapper']!r} apply only to --action candidate")
    for key in ("env", "wrapper", "policy_kwargs", "hyperparams"):
        if not isinstance(config[key], dict):
            raise ConfigError(f"{key} must be a mapping, got {config[key]!r}")
    activation = config["policy_kwargs"].get("activation_fn")
    if activation is not None and activation not in ACTIVATIONS:
        raise ConfigError(f"policy_kwargs.activation_fn must be one of {', '.join(ACTIVATIONS)}, got {activation!r}")
    _check_hyperparams(config)
    _check_env(config)


def _check_hyperparams(config: dict) -> None:
    from baselines.sb3_policy import algo_class

    cls = algo_class(config["algo"])
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self", *RESERVED}
    bad = sorted(set(config["hyperparams"]) - accepted)
    if bad:
        raise ConfigError(f"{ALGOS[config['algo']]} takes no hyperparameter(s) {bad}; "
                          f"valid: {', '.join(sorted(accepted))}")
    reserved = sorted(set(config["hyperparams"]) & set(RESERVED))
    if reserved:
        raise ConfigError(f"hyperparams may not set {reserved}; use the config's own keys")
    for key, value in config["hyperparams"].items():
        if isinstance(value, str) and value.startswith(("lin_", "normal_")):
            try:
                float(value.split("_", 1)[1])
            except ValueError:
                raise ConfigError(f"hyperparams.{key}={value!r}: expected lin_<number> or normal_<number>") from None


def env_kwargs(config: dict) -> dict:
    """The ``gym.make`` overrides of the training env: the suite's, then the config's ``env``."""
    from baselines.suites import SUITES

    suite = config["env_suite"]
    if suite is not None and suite not in SUITES:
        raise ConfigError(f"env_suite must be null or one of {', '.join(SUITES)}, got {suite!r}")
    return {**(SUITES[suite].overrides if suite else {}), **config["env"]}


def _check_env(config: dict) -> None:
    from train.envs import build_env

    try:
        env = build_env(config["action"], env_kwargs(config), config["wrapper"])
    except (TypeError, ValueError) as error:
        raise ConfigError(f"bad env or wrapper settings: {error}") from error
    env.close()
