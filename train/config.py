"""Training configurations: which algorithm takes which action type, the YAML files under
``train/configs/`` (``python -m train``'s own format: one file per algorithm, one section per action type;
rl-zoo3 reads ``train/zoo/*.yml`` instead), command-line overrides, and their validation before anything
starts.

A section (``continuous:`` or ``candidate:``) holds, all optional (defaults in ``DEFAULTS``):

| key | meaning |
|---|---|
| n_timesteps | total agent steps (env steps; decisions for ``candidate``) |
| n_envs, vec_env | parallel training envs; ``dummy`` (one process), ``subproc``, or ``batched`` (all copies in one
batched call, ``train.batched_vec_env``; ``continuous`` only) |
| normalize | false, or VecNormalize keywords (``norm_obs``, ``norm_reward``, ``clip_obs``, ...) |
| env_suite, env | training env: a suite's overrides (default ``mixed``; null: none), or a list of suites (each
episode one of them, ``train.envs.SuiteMix``; evaluation on the first), then ``env`` on top |
| disturbances | null, or a list of ``baselines.bench.suites.DISTURBANCES`` (``none``, ``wind``, ``noise``,
``latency``): domain randomisation, each training suite once with each (each episode one of them, as a mix);
evaluation and the model's metadata on the first |
| wrapper | ``CandidateActionWrapper`` keywords (``candidate``), ``ResidualActionWrapper``'s (``residual``) |
| policy, policy_kwargs | SB3 policy; ``net_arch`` list or {pi, vf, qf}, ``activation_fn`` by name (tanh, relu, ...) |
| hyperparams | the algorithm's keywords; ``lin_X``: linear schedule X → 0; ``normal_S``: Gaussian action noise |
| eval | ``freq`` (timesteps, 0: off) and ``episodes`` of the fixed evaluation suite (seeds from EVAL_SEEDS) |
| checkpoint | ``freq`` (timesteps, 0: only the final one) and ``keep_replay_buffers`` (newest kept) |
| torch_threads | torch CPU threads (1 is fastest for small nets on a shared 2-core machine) |
| init_from | null, or a model zip of the same algo, action type and network (e.g. from ``train.imitate``) whose
policy weights (all but ``log_std``) and VecNormalize statistics the run starts from |
| trust_pickle | false; true lets ``init_from`` unpickle its files (``--trust-pickle``; never kept for ``--resume``) |

A mistyped key is answered with the closest valid ones ("did you mean hyperparams.gamma?").
"""

from __future__ import annotations

import copy
import difflib
import inspect
import math
import os
import re
from pathlib import Path
from typing import Any

import yaml

from baselines.agents.sb3_policy import ACTIONS, ALGOS, MAX_TORCH_THREADS

CONFIG_DIR = Path(__file__).resolve().parent / "configs"

#: The action types each algorithm can take: continuous is Box(-1, 1, (2,)), candidate is Discrete.
#: residual is continuous actions through ResidualActionWrapper; only ppo.yaml has a section for it.
SUPPORTED = {"ppo": ("continuous", "candidate", "residual"), "a2c": ("continuous", "candidate"),
             "dqn": ("candidate",), "sac": ("continuous",), "td3": ("continuous",)}
ACTION_SPACES = {"continuous": "Box(-1, 1, (2,)) actions", "candidate": "Discrete(n_candidates) actions",
                 "residual": "Box(-1, 1, (2,)) corrections of the route follower's command"}
VEC_ENVS = ("dummy", "subproc", "batched")

DEFAULTS: dict[str, Any] = {
    "n_timesteps": 100_000,
    "n_envs": 4,
    "vec_env": "dummy",
    "normalize": False,
    "env_suite": "mixed",
    "env": {},
    "disturbances": None,
    "wrapper": {},
    "policy": "MlpPolicy",
    "policy_kwargs": {},
    "hyperparams": {},
    "eval": {"freq": 20_000, "episodes": 20},
    "checkpoint": {"freq": 50_000, "keep_replay_buffers": 1},
    "torch_threads": 1,
    "init_from": None,
    "trust_pickle": False,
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
    if not path.exists():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} is not a file")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"config file {str(path)!r} is not a UTF-8 text file") from None
    except OSError as error:
        raise ConfigError(f"config file {str(path)!r} cannot be read: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {str(path)!r} is not valid YAML: {error}") from error
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(path)!r} must be a mapping with sections {', '.join(ACTIONS)}")
    return data


def read_run_config(out) -> dict:
    """``out/config.yaml``, a run's saved configuration, without the entries derived from it (``versions``,
    ``env_kwargs``); ConfigError naming the file when it is missing, unreadable or not a mapping."""
    path = Path(out) / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"--resume: nothing to resume: {str(path)!r} does not exist, so {str(out)!r} is not a "
                          "training run")
    try:
        config = yaml.safe_load(path.read_text())
    except (UnicodeDecodeError, yaml.YAMLError) as error:
        raise ConfigError(f"--resume: {str(path)!r} is not a readable config: {error}") from None
    except OSError as error:
        raise ConfigError(f"--resume: {str(path)!r} cannot be read: {error.strerror}") from None
    if not isinstance(config, dict):
        raise ConfigError(f"--resume: {str(path)!r} is not a run configuration")
    for derived in ("versions", "env_kwargs"):
        config.pop(derived, None)
    return config


def numbered_files(directory: str | Path, name: re.Pattern) -> list[tuple[int, Path]]:
    """(N, path) of the files in ``directory`` whose name matches ``name``, N its first group (a checkpoint's
    timesteps), in order of N; none if there is no such directory."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    return sorted((int(match.group(1)), path) for path in directory.iterdir() if (match := name.match(path.name)))


def check_out(out: str | Path) -> None:
    """ConfigError unless ``out`` is a directory, or can be made one, that this process can write into:
    a probe directory is made and removed in ``out``, or in its nearest existing ancestor."""
    import tempfile

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a file, not a run folder")
    base = out.absolute()
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise ConfigError(f"--out {str(out)!r} cannot be made: {str(base)!r} is a file, not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".write-probe-", dir=base))
    except OSError as error:
        raise ConfigError(f"--out {str(out)!r} cannot be written: making a directory in {str(base)!r} fails "
                          f"({error.strerror})") from None


def _merge(base: dict, update: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


#: A number in exponent notation without a dot (``3e-4``), which YAML 1.1 reads as text; ``--set`` and
#: ``train.sweep --grid`` read it as a float, as YAML 1.2 does.
EXPONENT_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def parse_set(assignment: str) -> tuple[list[str], Any]:
    """``section.key=value`` → (["section", "key"], YAML-parsed value)."""
    key, sep, text = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set takes KEY=VALUE (e.g. hyperparams.gamma=0.98), got {assignment!r}")
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as error:
        raise ConfigError(f"--set {assignment!r}: the value is not valid YAML: {error}") from error
    if isinstance(value, str) and EXPONENT_FLOAT.fullmatch(value.strip()):
        value = float(value)
    return key.strip().split("."), value


def did_you_mean(word: str, choices) -> str:
    """`` (did you mean X or Y?)`` for the choices closest to ``word`` (difflib), else ``""``."""
    close = difflib.get_close_matches(word, list(choices), n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(close)}?)" if close else ""


def _dotted_keys(config: dict) -> list[str]:
    """The keys ``--set`` can name, dotted: the top-level ones, the algorithm's hyperparameters and the env's
    fields (to suggest ``hyperparams.gamma`` for ``gamma``)."""
    from dataclasses import fields

    from baselines.agents.sb3_policy import algo_class
    from uav_threat_env.config import EnvConfig

    keys = list(DEFAULTS)
    if config.get("algo") in ALGOS:
        keys += [f"hyperparams.{name}" for name in inspect.signature(algo_class(config["algo"]).__init__).parameters
                 if name not in ("self", *RESERVED)]
    keys += [f"env.{field.name}" for field in fields(EnvConfig)]
    return keys


def suggest_key(key: str, config: dict) -> str:
    """The dotted keys closest to ``key``, or that end in it (``gamma`` -> ``hyperparams.gamma``)."""
    keys = _dotted_keys(config)
    ending = [k for k in keys if k.rpartition(".")[2] == key.rpartition(".")[2] and k != key]
    close = difflib.get_close_matches(key, keys, n=3, cutoff=0.6)
    found = list(dict.fromkeys(ending + close))[:3]
    return f" (did you mean {' or '.join(found)}?)" if found else ""


def apply_set(config: dict, assignment: str) -> None:
    path, value = parse_set(assignment)
    if path[0] not in DEFAULTS:
        raise ConfigError(f"--set {assignment!r}: unknown key {path[0]!r}{suggest_key('.'.join(path), config)}; "
                          f"valid: {', '.join(DEFAULTS)}")
    node = config
    for part in path[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[path[-1]] = value


def resolve(algo: str, action: str, *, config_file: str | Path | None = None, timesteps: int | None = None,
            n_envs: int | None = None, seed: int = 0, sets: list[str] | tuple[str, ...] = (),
            vec_env: str | None = None) -> dict:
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
        hints = "".join(suggest_key(key, {"algo": algo}) for key in unknown)
        raise ConfigError(f"unknown key(s) {unknown} in section {action!r} of {str(path)!r}{hints}; valid: "
                          f"{', '.join(DEFAULTS)}")
    config = {"algo": algo, "action": action, "seed": seed, "config_file": str(path),
              **_merge(DEFAULTS, section)}
    if timesteps is not None:
        config["n_timesteps"] = timesteps
    if n_envs is not None:
        config["n_envs"] = n_envs
    if vec_env is not None:
        config["vec_env"] = vec_env
    for assignment in sets:
        apply_set(config, assignment)
    validate(config)
    return config


def _integer(config: dict, key: str, low: int, value: Any = None, name: str | None = None) -> None:
    value = config[key] if value is None else value
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
        raise ConfigError(f"{name or key} must be an integer >= {low}, got {value!r}")


def validate(config: dict) -> None:
    """ConfigError naming the bad key and the valid values. Checks the keys' types and ranges, then builds
    the envs and the model once (no files) for what only SB3 and the env know."""
    check_combination(config["algo"], config["action"])
    _integer(config, "n_timesteps", 1, name="n_timesteps (--timesteps)")
    _integer(config, "n_envs", 1, name="n_envs (--n-envs)")
    _integer(config, "seed", 0, name="seed (--seed)")
    threads = config["torch_threads"]
    if not (_is_int(threads) and 1 <= threads <= MAX_TORCH_THREADS):
        raise ConfigError(f"torch_threads must be an integer in [1, {MAX_TORCH_THREADS}], got {threads!r}")
    if not isinstance(config.get("trust_pickle", False), bool):
        raise ConfigError(f"trust_pickle must be true or false, got {config['trust_pickle']!r}")
    if config["vec_env"] not in VEC_ENVS:
        raise ConfigError(f"vec_env (--vec) must be one of {', '.join(VEC_ENVS)}, got {config['vec_env']!r}")
    if config["vec_env"] == "batched" and config["action"] == "candidate":
        raise ConfigError("vec_env (--vec) batched steps the raw env only: the candidate-action wrapper plans per "
                          "env and cannot be batched; use --vec dummy or subproc with --action candidate")
    if config["vec_env"] == "batched" and isinstance(training_env_kwargs(config), list):
        raise ConfigError(f"vec_env (--vec) batched steps one env config, got the mix env_suite="
                          f"{config['env_suite']!r}, disturbances={config.get('disturbances')!r}; use --vec dummy "
                          "or subproc with a mix")
    normalize = config["normalize"]
    if not (normalize is False or isinstance(normalize, dict)):
        raise ConfigError(f"normalize must be false or a mapping of VecNormalize keywords, got {normalize!r}")
    if isinstance(normalize, dict):
        allowed = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")
        bad = sorted(set(normalize) - set(allowed))
        if bad:
            raise ConfigError(f"unknown normalize key(s) {bad}; valid: {', '.join(allowed)} (gamma is the algorithm's)")
        for key, value in normalize.items():
            flag = key.startswith("norm_")
            if not (isinstance(value, bool) if flag else _in_range(value, 0, math.inf, False)):
                raise ConfigError(f"normalize.{key} must be {'true or false' if flag else 'a number > 0'}, "
                                  f"got {value!r}")
    for section, keys in (("eval", ("freq", "episodes")), ("checkpoint", ("freq", "keep_replay_buffers"))):
        value = config[section]
        if not isinstance(value, dict) or set(value) - set(keys):
            raise ConfigError(f"{section} must be a mapping with keys {', '.join(keys)}, got {value!r}")
        for key in keys:
            _integer(value, key, 1 if key == "episodes" else 0, name=f"{section}.{key}")
    if config["action"] == "continuous" and config["wrapper"]:
        raise ConfigError(f"wrapper settings {config['wrapper']!r} apply only to --action candidate or residual")
    for key in ("env", "wrapper", "policy_kwargs", "hyperparams"):
        if not isinstance(config[key], dict):
            raise ConfigError(f"{key} must be a mapping, got {config[key]!r}")
    if not isinstance(config["policy"], str):
        raise ConfigError(f"policy must be an SB3 policy name (e.g. MlpPolicy), got {config['policy']!r}")
    activation = config["policy_kwargs"].get("activation_fn")
    if activation is not None and activation not in ACTIVATIONS:
        raise ConfigError(f"policy_kwargs.activation_fn must be one of {', '.join(ACTIVATIONS)}, got {activation!r}")
    _check_net_arch(config["policy_kwargs"].get("net_arch"))
    _check_hyperparams(config)
    _check_init_from(config)


NET_ARCH_KEYS = ("pi", "vf", "qf")


def _check_net_arch(net_arch: Any) -> None:
    """ConfigError unless ``net_arch`` is None, a list of layer widths >= 1, or a mapping of ``NET_ARCH_KEYS``
    to such lists."""
    def widths(value: Any) -> bool:
        return isinstance(value, list) and all(_is_int(w) and w >= 1 for w in value)

    if net_arch is None or widths(net_arch):
        return
    if isinstance(net_arch, dict) and net_arch and set(net_arch) <= set(NET_ARCH_KEYS) \
            and all(widths(v) for v in net_arch.values()):
        return
    raise ConfigError(f"policy_kwargs.net_arch must be a list of layer widths (integers >= 1) or a mapping of "
                      f"{', '.join(NET_ARCH_KEYS)} to such lists, got {net_arch!r}")


def _check_init_from(config: dict) -> None:
    """ConfigError unless ``init_from`` is null or a model zip of the run's algo and action type."""
    source = config["init_from"]
    if source is None:
        return
    from baselines.agents.sb3_policy import check_model

    if not isinstance(source, str):
        raise ConfigError(f"init_from must be null or the path of a model zip, got {source!r}")
    try:
        metadata = check_model(source)
    except (FileNotFoundError, ValueError) as error:
        raise ConfigError(f"init_from: {error}") from None
    for key in ("algo", "action"):
        if metadata[key] != config[key]:
            raise ConfigError(f"init_from {source!r} is a {metadata['algo']} / {metadata['action']} model; this run "
                              f"trains {config['algo']} / {config['action']}")


#: Range rules of the hyperparameters, by name (the same meaning in every algorithm that takes it).
#: Integers: the minimum. Numbers: (low, high, low included); high is included.
INT_MINIMUM = {"n_steps": 1, "batch_size": 1, "n_epochs": 1, "buffer_size": 1, "learning_starts": 0,
               "target_update_interval": 1, "policy_delay": 1, "stats_window_size": 1, "sde_sample_freq": -1}
NUMBER_RANGE = {"gamma": (0, 1, True), "gae_lambda": (0, 1, True), "tau": (0, 1, False),
                "exploration_fraction": (0, 1, True), "exploration_initial_eps": (0, 1, True),
                "exploration_final_eps": (0, 1, True), "learning_rate": (0, math.inf, False),
                "clip_range": (0, math.inf, False), "clip_range_vf": (0, math.inf, False),
                "ent_coef": (0, math.inf, True), "vf_coef": (0, math.inf, True),
                "max_grad_norm": (0, math.inf, False), "rms_prop_eps": (0, math.inf, False),
                "target_kl": (0, math.inf, False), "target_policy_noise": (0, math.inf, True),
                "target_noise_clip": (0, math.inf, True)}
BOOLEANS = ("normalize_advantage", "use_sde", "use_rms_prop", "optimize_memory_usage", "use_sde_at_warmup")
NULLABLE = ("clip_range_vf", "target_kl", "action_noise")
#: Keys that take ``lin_X`` (a linear schedule from X to 0).
SCHEDULES = ("learning_rate", "clip_range", "clip_range_vf")


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _range_text(low: float, high: float, low_included: bool) -> str:
    if high == math.inf:
        return f"{'>=' if low_included else '>'} {low}"
    return f"in {'[' if low_included else '('}{low}, {high}]"


def _in_range(value: Any, low: float, high: float, low_included: bool) -> bool:
    return _is_number(value) and (value >= low if low_included else value > low) and value <= high


def _suffix_number(value: str, prefix: str) -> float | None:
    try:
        return float(value[len(prefix):]) if value.startswith(prefix) else None
    except ValueError:
        return None


def _hyperparam_error(algo: str, key: str, value: Any) -> str | None:
    """What is wrong with ``hyperparams.key=value`` for ``algo`` (None: nothing this table knows of)."""
    if value is None:
        return None if key in NULLABLE else "may not be null"
    if key == "ent_coef" and algo == "sac" and isinstance(value, str):
        start = _suffix_number(value, "auto_") if value != "auto" else 1.0
        return None if start is not None and start > 0 else "must be a number >= 0, auto or auto_<number > 0>"
    if key == "target_entropy":
        return None if value == "auto" or _is_number(value) else "must be auto or a number"
    if key == "action_noise":
        sigma = _suffix_number(value, "normal_") if isinstance(value, str) else None
        return None if sigma is not None and sigma >= 0 else "must be null or normal_<sigma >= 0>"
    if key == "gradient_steps":
        return None if _is_int(value) and (value >= 1 or value == -1) else "must be an integer >= 1, or -1"
    if key == "train_freq":
        if _is_int(value) and value >= 1:
            return None
        if isinstance(value, list) and len(value) == 2 and _is_int(value[0]) and value[0] >= 1 \
                and value[1] in ("step", "episode"):
            return None
        return "must be an integer >= 1 or [integer >= 1, step|episode]"
    if key in INT_MINIMUM:
        minimum = INT_MINIMUM[key]
        if algo == "ppo" and key == "batch_size":
            minimum = 2  # PPO's advantage normalisation needs two samples per minibatch
        return None if _is_int(value) and value >= minimum else f"must be an integer >= {minimum}"
    if key in NUMBER_RANGE:
        bounds = NUMBER_RANGE[key]
        text = _range_text(*bounds)
        if key in SCHEDULES:
            start = _suffix_number(value, "lin_") if isinstance(value, str) else value
            return None if _in_range(start, *bounds) else f"must be a number {text} or lin_<number {text}>"
        return None if _in_range(value, *bounds) else f"must be a number {text}"
    if key in BOOLEANS:
        return None if isinstance(value, bool) else "must be true or false"
    return None


def _check_hyperparams(config: dict) -> None:
    from baselines.agents.sb3_policy import algo_class

    cls = algo_class(config["algo"])
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self", *RESERVED}
    bad = sorted(set(config["hyperparams"]) - accepted)
    if bad:
        hints = "".join(did_you_mean(key, accepted) for key in bad)
        raise ConfigError(f"{ALGOS[config['algo']]} takes no hyperparameter(s) {bad}{hints}; "
                          f"valid: {', '.join(sorted(accepted))}")
    reserved = sorted(set(config["hyperparams"]) & set(RESERVED))
    if reserved:
        raise ConfigError(f"hyperparams may not set {reserved}; use the config's own keys")
    for key, value in config["hyperparams"].items():
        error = _hyperparam_error(config["algo"], key, value)
        if error:
            raise ConfigError(f"hyperparams.{key} {error}, got {value!r}")
    defaults = {name: p.default for name, p in inspect.signature(cls.__init__).parameters.items()}
    batch_size = config["hyperparams"].get("batch_size", defaults.get("batch_size"))
    if config["algo"] == "ppo":
        n_steps = config["hyperparams"].get("n_steps", 2048)
        if n_steps * config["n_envs"] < 2:
            raise ConfigError(f"PPO needs hyperparams.n_steps * n_envs >= 2, got {n_steps} * {config['n_envs']}")
        if batch_size > n_steps * config["n_envs"]:
            raise ConfigError(f"hyperparams.batch_size {batch_size} is larger than a rollout (n_steps * n_envs = "
                              f"{n_steps} * {config['n_envs']} = {n_steps * config['n_envs']}); a minibatch is "
                              f"at most one rollout")
    elif "buffer_size" in defaults and _is_int(batch_size):
        buffer_size = config["hyperparams"].get("buffer_size", defaults["buffer_size"])
        if batch_size > buffer_size:
            raise ConfigError(f"hyperparams.batch_size {batch_size} is larger than the replay buffer "
                              f"(buffer_size {buffer_size}); a batch is sampled from it")


def training_suites(config: dict) -> list[str | None]:
    """``env_suite`` as a list: one suite (or None) or the suites of a mix, checked."""
    from baselines.bench.suites import SUITES

    suite = config["env_suite"]
    names = list(suite) if isinstance(suite, list) else [suite]
    bad = [name for name in names if not (name is None and len(names) == 1) and name not in SUITES]
    if not names or bad:
        raise ConfigError(f"env_suite must be null, one of {', '.join(SUITES)} or a non-empty list of them, "
                          f"got {suite!r}")
    if len(set(names)) < len(names):
        raise ConfigError(f"env_suite lists a suite twice: {suite!r}")
    return names


def training_disturbances(config: dict) -> list[str]:
    """``disturbances`` as a list of ``DISTURBANCES`` names (``["none"]`` when null), checked."""
    from baselines.bench.suites import DISTURBANCES

    names = config.get("disturbances")
    if names is None:
        return ["none"]
    if not isinstance(names, list) or not names:
        raise ConfigError(f"disturbances must be null or a non-empty list of {', '.join(DISTURBANCES)}, got "
                          f"{names!r}")
    for name in names:
        if name not in DISTURBANCES:
            close = difflib.get_close_matches(str(name), DISTURBANCES, n=1)
            raise ConfigError(f"unknown disturbance {name!r}" + (f" (did you mean {close[0]}?)" if close else "")
                              + f"; valid: {', '.join(DISTURBANCES)}")
    if len(set(names)) < len(names):
        raise ConfigError(f"disturbances lists one twice: {names!r}")
    return list(names)


def training_env_kwargs(config: dict) -> dict | list[dict]:
    """The ``gym.make`` overrides of the training env (the suite's, the disturbance's, then the config's
    ``env``); for a mix of suites or disturbances, a list of them, one per (suite, disturbance)
    (``train.envs.SuiteMix``)."""
    from baselines.bench.suites import DISTURBANCES, SUITES

    mix = [{**(SUITES[name].overrides if name else {}), **DISTURBANCES[disturbance], **config["env"]}
           for name in training_suites(config) for disturbance in training_disturbances(config)]
    return mix if len(mix) > 1 else mix[0]


def env_kwargs(config: dict) -> dict:
    """The ``gym.make`` overrides of the (first) training suite, which the evaluation env and the saved
    model's metadata use."""
    kwargs = training_env_kwargs(config)
    return kwargs[0] if isinstance(kwargs, list) else kwargs
