"""PPO training throughput on UAVSuddenThreat-v0: timesteps/s with 1, 2 and 4 envs, DummyVecEnv vs
SubprocVecEnv, and the share of wall time spent inside the env's ``step`` (target <= 20 %).

    python bench/bench_train.py [--timesteps 8192] [--repeats 3] [--envs 1,2,4] [--action continuous]

Each cell trains a fresh PPO (``train/configs/ppo.yaml``'s continuous section: VecNormalize, 128x128 nets,
n_steps 512; rollouts are ``n_steps x n_envs``, so every cell runs whole rollouts) for ``--timesteps``
and reports the median over ``--repeats`` runs. The env-step share times ``env.step`` of the innermost
env with a wrapper (in each worker process for Subproc; summed over envs and divided by wall time, so
with Subproc it is the share of the workers' busy time over the learner's wall time). The machine is
shared and has 2 cores: read the medians, not single runs.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym

from train.config import env_kwargs, resolve


class StepTimer(gym.Wrapper):
    """Accumulates the wall time spent in the wrapped env's ``step``."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.step_seconds = 0.0

    def step(self, action):
        t0 = time.perf_counter()
        result = self.env.step(action)
        self.step_seconds += time.perf_counter() - t0
        return result


def timed_env(kwargs: dict) -> gym.Env:
    from train.envs import TrainSeeds
    from uav_threat_env import ENV_ID

    return TrainSeeds(StepTimer(gym.make(ENV_ID, **kwargs)))


def timed_learn(config: dict, venv, timesteps: int, seed: int) -> tuple[float, float]:
    """(timesteps/s, wall s) of PPO of ``config`` on ``venv`` under VecNormalize, ``timesteps`` rounded to whole
    rollouts (at least one); the caller closes ``venv``. Shared with ``bench_vector.py``."""
    from stable_baselines3.common.vec_env import VecNormalize

    from train.model import build_model  # sets the config's torch threads

    model = build_model(config, VecNormalize(venv, gamma=config["hyperparams"]["gamma"], **config["normalize"]),
                        seed=seed)
    rollout = config["hyperparams"]["n_steps"] * venv.num_envs
    total = max(rollout, timesteps // rollout * rollout)
    t0 = time.perf_counter()
    model.learn(total)
    wall = time.perf_counter() - t0
    return model.num_timesteps / wall, wall


def run_cell(n_envs: int, vec_env: str, timesteps: int, seed: int) -> tuple[float, float]:
    """(timesteps/s, env.step share of wall time) of one PPO training run."""
    from functools import partial

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    config = resolve("ppo", "continuous", n_envs=n_envs, seed=seed)
    cls = {"dummy": DummyVecEnv, "subproc": SubprocVecEnv}[vec_env]
    venv = make_vec_env(partial(timed_env, env_kwargs(config)), n_envs=n_envs, seed=seed, vec_env_cls=cls)
    rate, wall = timed_learn(config, venv, timesteps, seed)
    step_seconds = sum(venv.get_attr("step_seconds"))
    venv.close()
    return rate, step_seconds / wall


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=8192)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--envs", default="1,2,4")
    parser.add_argument("--vec-envs", default="dummy,subproc")
    args = parser.parse_args(argv)
    counts = [int(n) for n in args.envs.split(",")]
    kinds = args.vec_envs.split(",")
    rows = []
    for n in counts:
        for kind in kinds:
            results = [run_cell(n, kind, args.timesteps, seed) for seed in range(args.repeats)]
            fps = statistics.median(r[0] for r in results)
            share = statistics.median(r[1] for r in results)
            rows.append((n, kind, fps, share, min(r[0] for r in results), max(r[0] for r in results)))
            print(f"  {kind:8s} n_envs={n}: {fps:7.0f} steps/s, env.step {100 * share:4.1f}% of wall", flush=True)
    print(f"\nPPO (train/configs/ppo.yaml continuous), ~{args.timesteps} timesteps per run, median of {args.repeats}")
    print("| n_envs | vec env | timesteps/s (median) | min–max | env.step share of wall |")
    print("|---|---|---|---|---|")
    for n, kind, fps, share, lo, hi in rows:
        print(f"| {n} | {kind} | {fps:.0f} | {lo:.0f}–{hi:.0f} | {100 * share:.1f}% |")


if __name__ == "__main__":
    main()
