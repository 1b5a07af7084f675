"""python -m train.imitate: a raw-control policy learnt from a planner by DAgger (Ross et al. 2011).

    python -m train.imitate --expert paper-multi --out runs/NAME [--iterations 8] [--steps 25000]
                            [--epochs 5] [--seed S] [--set KEY=VALUE ...]

The learner is the PPO policy of ``train/configs/ppo.yaml``'s ``continuous`` section (``--set`` as in
``python -m train``: the training env, ``policy_kwargs``, normalisation), so the result is an ordinary SB3
model zip with its VecNormalize statistics and metadata: the benchmark flies it as ``sb3:runs/NAME/model.zip``
on the env's ``Box`` action, with no planner at run time. Iteration 0 flies the expert; iteration i flies, at
each step, the expert with probability 0.5^i and the learner otherwise. Every visited state is labelled with
the expert's action (the expert, a built-in policy, sees ``planner_view()``; the learner sees the
observation), the dataset is aggregated, the observation statistics are refitted to it, and the policy's
mean action is regressed onto the labels (mean squared error, Adam). SB3 and gymnasium have no imitation
learner; the ``imitation`` package would add a dependency for these few lines.

After each iteration ``model.zip`` (atomically, with its ``.vecnormalize.npz`` statistics),
``eval/evaluations.npz`` (the training callback's format: success on the fixed evaluation episodes) and
``summary.yaml`` (``complete: false`` and ``iterations_done`` until the last) are written, so an interrupted
run keeps its last finished iteration; the file ``incomplete`` is there from the start until the last
iteration is saved, so a run that stopped early says so. It is not resumable (the dataset is not saved).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from baselines.agents.sb3_policy import TRUST_FLAG
from train.config import ConfigError, check_out, resolve

EXCLUDED_EXPERTS = ("random", "route-follow")
#: In ``out/`` from the start of a run until its last iteration is saved.
INCOMPLETE = "incomplete"


def experts() -> list[str]:
    """Built-in policies that can teach: all but those that do not avoid threats."""
    from baselines.agents.policies import POLICIES

    return [name for name in POLICIES if name not in EXCLUDED_EXPERTS]


class ExpertStream:
    """Episodes of ``env`` flown for DAgger with a built-in ``expert`` (made afresh each episode, kept
    across ``collect`` calls: an episode goes on where the last call stopped)."""

    def __init__(self, env, expert: str) -> None:
        self.env, self.expert_name = env, expert
        self.obs, self.expert, self.episodes = None, None, 0

    def collect(self, act, steps: int, beta: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``steps`` (observation, expert action) pairs: each step flies the expert with probability ``beta``,
        else ``act(observation)``."""
        from baselines.agents.policies import make_policy

        observations, labels = [], []
        for _ in range(steps):
            if self.obs is None:
                self.obs, _ = self.env.reset()
                self.expert = make_policy(self.expert_name, self.env)
            label = np.asarray(self.expert.predict(self.obs)[0], dtype=np.float32)
            observations.append(self.obs)
            labels.append(label)
            action = label if rng.random() < beta else act(self.obs)
            self.obs, _, terminated, truncated, _ = self.env.step(action)
            if terminated or truncated:
                self.obs, self.episodes = None, self.episodes + 1
        return np.asarray(observations, dtype=np.float32), np.asarray(labels, dtype=np.float32)


def fit(model, observations: np.ndarray, labels: np.ndarray, epochs: int, batch_size: int, optimiser,
        rng: np.random.Generator) -> float:
    """Regress the policy's mean action on ``labels`` for ``epochs`` passes with ``optimiser`` (over the
    policy's parameters; kept by the caller, not on the model, whose zip would carry it); returns the last
    epoch's mean loss."""
    import torch

    policy = model.policy
    policy.set_training_mode(True)
    x, y = torch.as_tensor(observations), torch.as_tensor(labels)
    loss_sum = 0.0
    for _ in range(epochs):
        order = torch.as_tensor(rng.permutation(len(x)))
        loss_sum, batches = 0.0, 0
        for start in range(0, len(x), batch_size):
            index = order[start:start + batch_size]
            mean = policy.get_distribution(x[index]).distribution.mean
            loss = torch.nn.functional.mse_loss(mean, y[index])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            loss_sum, batches = loss_sum + loss.item(), batches + 1
        loss_sum /= max(batches, 1)
    policy.set_training_mode(False)
    return loss_sum


def evaluate(model, eval_env, episodes: int) -> tuple[list, list, list]:
    """Returns, lengths and successes of ``episodes`` deterministic episodes on the rewound evaluation env."""
    from stable_baselines3.common.evaluation import evaluate_policy

    successes: list[float] = []

    def record(local, _globals):
        if local["done"]:
            successes.append(float(local["info"].get("is_success", False)))

    eval_env.env_method("rewind")
    returns, lengths = evaluate_policy(model, eval_env, n_eval_episodes=episodes, deterministic=True,
                                       return_episode_rewards=True, callback=record, warn=False)
    return list(returns), list(lengths), successes


def imitate(config: dict, out: Path, expert: str, iterations: int, steps: int, epochs: int,
            batch_size: int = 256, lr: float = 1e-3) -> dict:
    """DAgger per the module docstring into ``out``; returns the summary written to ``out/summary.yaml``."""
    import torch
    import yaml
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from baselines.agents.sb3_policy import METADATA_KEY
    from train.config import env_kwargs, training_env_kwargs
    from train.envs import build_env, eval_seeds, make_venv
    from train.model import build_model, set_torch_threads
    from train.trainer import _atomic, _write_text, model_metadata, save_model, versions, write_config

    started = time.perf_counter()
    set_torch_threads(config)
    torch.manual_seed(config["seed"])
    rng = np.random.default_rng(config["seed"])
    normalize = {k: v for k, v in (config["normalize"] or {}).items() if k != "norm_reward"}
    env = build_env("continuous", training_env_kwargs(config), {})
    env.reset(seed=config["seed"])  # starts TrainSeeds' episode stream
    # the model's VecEnv: never stepped (ExpertStream flies env), it carries the observation statistics
    venv = VecNormalize(DummyVecEnv([lambda: env]), training=False, norm_reward=False, **normalize)
    model = build_model(config, venv, seed=config["seed"])
    version_info = versions()
    setattr(model, METADATA_KEY, model_metadata(config, None, version_info))
    eval_env = VecNormalize(make_venv("continuous", env_kwargs(config), {}, 1, None, "dummy",
                                      seeds=eval_seeds(config["eval"]["episodes"])),
                            training=False, norm_reward=False, **normalize)
    eval_env.obs_rms = venv.obs_rms  # one statistics object, refitted in place
    write_config(out, {**config, "imitation": {"expert": expert, "iterations": iterations, "steps": steps,
                                               "epochs": epochs, "batch_size": batch_size, "lr": lr}},
                 version_info)

    _write_text(out / INCOMPLETE, f"python -m train.imitate has not finished its {iterations} iterations "
                f"(summary.yaml says how many it saved); started by: {' '.join(sys.argv)}\n")
    optimiser = torch.optim.Adam(model.policy.parameters(), lr=lr)

    def act(obs):
        return model.predict(venv.normalize_obs(obs), deterministic=True)[0]

    observations = np.zeros((0,) + env.observation_space.shape, dtype=np.float32)
    labels = np.zeros((0,) + env.action_space.shape, dtype=np.float32)
    log = {"timesteps": [], "results": [], "ep_lengths": [], "successes": []}
    stream, iterations_done, summary = ExpertStream(env, expert), [], {}
    (out / "eval").mkdir(parents=True, exist_ok=True)
    for i in range(iterations):
        new_obs, new_labels = stream.collect(act, steps, 0.5 ** i, rng)
        observations, labels = np.concatenate([observations, new_obs]), np.concatenate([labels, new_labels])
        venv.obs_rms.update(new_obs.astype(np.float64))
        loss = fit(model, venv.normalize_obs(observations).astype(np.float32), labels, epochs, batch_size, optimiser,
                   rng)
        returns, lengths, successes = evaluate(model, eval_env, config["eval"]["episodes"])
        for key, value in zip(log, (len(observations), returns, lengths, successes)):
            log[key].append(value)
        save_model(model, out / "model")
        _atomic(out / "eval" / "evaluations.npz", lambda tmp: _save_npz(tmp, log))
        iterations_done.append({"iteration": i, "beta": 0.5 ** i, "samples": int(len(observations)),
                                "episodes": stream.episodes, "loss": round(loss, 6),
                                "eval_success_rate": float(np.mean(successes))})
        summary = {"expert": expert, "wall_time_s": round(time.perf_counter() - started, 1),
                   "complete": i + 1 == iterations, "iterations_done": i + 1, "iterations_planned": iterations,
                   "iterations": iterations_done, "command": " ".join(sys.argv)}
        _write_text(out / "summary.yaml", yaml.safe_dump(summary, sort_keys=False))
        if i + 1 == iterations:
            (out / INCOMPLETE).unlink()
        print(f"iteration {i}: {len(observations)} samples, loss {loss:.4f}, eval success "
              f"{np.mean(successes):.2f}", file=sys.stderr)
    venv.close()  # and env
    eval_env.close()
    return summary


def _save_npz(path: str, arrays: dict) -> None:
    """``np.savez`` to exactly ``path`` (given a name, it would append ``.npz``)."""
    with open(path, "wb") as f:
        np.savez(f, **{k: np.asarray(v) for k, v in arrays.items()})


def parse_args(argv: list[str] | None = None):
    class Help(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
        """The module docstring as written, and each option's default."""

    parser = argparse.ArgumentParser(prog="python -m train.imitate", description=__doc__, formatter_class=Help)
    parser.add_argument("--expert", default="paper-multi", help="a built-in policy: " + ", ".join(experts()))
    parser.add_argument("--out", type=Path, required=True, help="run folder, e.g. runs/NAME")
    parser.add_argument("--iterations", type=int, default=8, help="DAgger iterations (>= 1)")
    parser.add_argument("--steps", type=int, default=25_000, help="labelled env steps per iteration (>= 1)")
    parser.add_argument("--epochs", type=int, default=5, help="passes over the dataset per iteration (>= 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the learner and of the episode stream")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a key of ppo.yaml's continuous section, as in python -m train")
    parser.add_argument(TRUST_FLAG, dest="trust_pickle", action="store_true",
                        help="let init_from unpickle its files (only files from a source you trust)")
    args = parser.parse_args(argv)
    if args.expert not in experts():
        parser.error(f"--expert must be one of {', '.join(experts())}, got {args.expert!r}")
    for flag in ("iterations", "steps", "epochs"):
        if getattr(args, flag) < 1:
            parser.error(f"--{flag} must be an integer >= 1, got {getattr(args, flag)}")
    try:
        check_out(args.out)
        if (args.out / "config.yaml").exists():
            raise ConfigError(f"--out {str(args.out)!r} already holds a run; choose another --out")
        args.config = resolve("ppo", "continuous", seed=args.seed,
                              sets=[*args.set, "trust_pickle=true"] if args.trust_pickle else args.set)
        if args.config["vec_env"] == "batched":
            raise ConfigError("vec_env batched: imitation flies one env with its expert; leave vec_env at dummy")
        from train.model import check_buildable

        check_buildable(args.config)
    except ConfigError as error:
        parser.error(str(error))
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    summary = imitate(args.config, args.out, args.expert, args.iterations, args.steps, args.epochs)
    last = summary["iterations"][-1]
    print(f"imitation of {args.expert}: {last['samples']} samples in {summary['wall_time_s']:.1f} s; eval success "
          f"{last['eval_success_rate']:.2f}; wrote {args.out}/model.zip", file=sys.stderr)


if __name__ == "__main__":
    main()
