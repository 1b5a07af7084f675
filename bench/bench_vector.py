"""The batched vector env against gymnasium's sync vector env, and PPO on BatchedVecEnv against DummyVecEnv,
each beside its reference in the same run (medians over repeats; the machine is shared: read ratios).

    python bench/bench_vector.py [--envs 1,8,32,128] [--steps 200] [--repeats 3]
                                 [--ppo-envs 8] [--ppo-timesteps 8192] [--no-ppo]

Env table: copy-steps/s of ``gym.make_vec(ENV_ID, num_envs=N)`` with ``vectorization_mode="sync"`` and
``"vector_entry_point"`` (the batched env), default config, NEXT_STEP autoreset (resets included), for
random actions (pre-drawn; episodes end within ~80 steps, so resets weigh) and for route-following
actions (computed from the observation as array operations; longer episodes). Each cell takes ``--steps``
batch steps after a seeded reset: both envs then play the very same episodes (they are bit-identical),
resets included, whatever N. Both draw the same maps at reset (the same functions);
the columns "w/o resets" take out the reset time (sync: the single envs' ``reset``; batched: the map
draws), for the cost of stepping alone.

PPO table: ``train/configs/ppo.yaml``'s continuous PPO (VecNormalize, 128x128 nets, n_steps 512) for
``--ppo-timesteps`` with ``--ppo-envs`` envs on ``train.envs.make_venv``'s DummyVecEnv and on
``BatchedVecEnv`` (the same episodes): timesteps/s and the share of wall time spent in the VecEnv's
``step_wait`` (env steps, autoresets, info conversion).
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

import uav_threat_env  # noqa: F401  (registers the env)
from uav_threat_env import ENV_ID

MODES = {"sync": "sync", "batched": "vector_entry_point"}


def follow(obs: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """Steer back onto the route from the heading error and cross-track slots (obs 1 and 3), with noise."""
    yaw = np.clip(-2.0 * obs[:, 1] - 6.0 * obs[:, 3] + 0.2 * noise[:, 1], -1.0, 1.0)
    return np.column_stack([0.2 * noise[:, 0], yaw]).astype(np.float32)


class ResetTimer:
    """Times resets: the single envs' ``reset`` (sync) or the batched env's per-copy ``_draw``."""

    def __init__(self, owners, name: str) -> None:
        self.seconds = 0.0
        for owner in owners:
            setattr(owner, name, self._timed(getattr(owner, name)))

    def _timed(self, reset):
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            result = reset(*args, **kwargs)
            self.seconds += time.perf_counter() - t0
            return result
        return timed


def env_rate(mode: str, n: int, policy: str, batch_steps: int, seed: int) -> tuple[float, float]:
    """(copy-steps/s, copy-steps/s with the single envs' reset time taken out) of one vector env."""
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode=MODES[mode])
    obs, _ = envs.reset(seed=seed)
    resets = (ResetTimer([envs.unwrapped], "_draw") if mode == "batched" else
              ResetTimer([env.unwrapped for env in envs.envs], "reset"))
    noise = np.random.default_rng(seed).uniform(-1, 1, (batch_steps, n, 2)).astype(np.float32)
    start = time.perf_counter()
    for draw in noise:
        obs = envs.step(draw if policy == "random" else follow(obs, draw))[0]
    elapsed = time.perf_counter() - start
    envs.close()
    return batch_steps * n / elapsed, batch_steps * n / (elapsed - resets.seconds)


class StepWaitTimer(VecEnvWrapper):
    """Accumulates the wall time of the wrapped VecEnv's ``step_wait``."""

    def __init__(self, venv) -> None:
        super().__init__(venv)
        self.step_seconds = 0.0

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        t0 = time.perf_counter()
        result = self.venv.step_wait()
        self.step_seconds += time.perf_counter() - t0
        return result


def ppo_rate(vec_env: str, n_envs: int, timesteps: int, seed: int) -> tuple[float, float]:
    """(timesteps/s, step_wait share of wall time) of one PPO run on ``make_venv(..., vec_env)``."""
    from bench_train import timed_learn  # this folder is on sys.path when run as a script

    from train.config import env_kwargs, resolve
    from train.envs import make_venv

    config = resolve("ppo", "continuous", n_envs=n_envs, seed=seed, vec_env=vec_env)
    timer = StepWaitTimer(make_venv("continuous", env_kwargs(config), {}, n_envs, seed, vec_env))
    rate, wall = timed_learn(config, timer, timesteps, seed)
    timer.close()
    return rate, timer.step_seconds / wall


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", default="1,8,32,128")
    parser.add_argument("--steps", type=int, default=200, help="batch steps per cell")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ppo-envs", type=int, default=8)
    parser.add_argument("--ppo-timesteps", type=int, default=8192)
    parser.add_argument("--no-ppo", action="store_true")
    args = parser.parse_args(argv)
    counts = [int(n) for n in args.envs.split(",")]
    if not counts or min(counts) < 1 or args.repeats < 1 or args.steps < 1:
        parser.error(f"--envs must be integers >= 1, --repeats and --steps >= 1; got {args.envs!r}, "
                     f"{args.repeats}, {args.steps}")
    rows = []
    for policy in ("random", "follow"):
        for n in counts:
            sync, batched = [], []
            for r in range(args.repeats):  # interleaved, so load changes hit both alike
                sync.append(env_rate("sync", n, policy, args.steps, seed=r))
                batched.append(env_rate("batched", n, policy, args.steps, seed=r))
            row = [policy, n]
            for k in (0, 1):  # with resets, without
                row += [statistics.median(s[k] for s in sync), statistics.median(b[k] for b in batched),
                        statistics.median(b[k] / s[k] for b, s in zip(batched, sync))]
            rows.append(row)
            print(f"  {policy:6s} N={n:4d}: sync {row[2]:8.0f}  batched {row[3]:8.0f}  x{row[4]:.2f}   without "
                  f"resets: {row[5]:8.0f} {row[6]:8.0f} x{row[7]:.2f}", flush=True)
    print(f"\nCopy-steps/s, default config, NEXT_STEP autoreset, median of {args.repeats} x {args.steps} steps; "
          "'without resets': the single envs' reset time (the map draws both pay alike) taken out")
    print("| actions | N | sync | batched | batched / sync | sync w/o resets | batched w/o resets | ratio w/o resets |")
    print("|---|---|---|---|---|---|---|---|")
    for policy, n, s, b, ratio, s0, b0, ratio0 in rows:
        print(f"| {policy} | {n} | {s:.0f} | {b:.0f} | {ratio:.2f} | {s0:.0f} | {b0:.0f} | {ratio0:.2f} |")
    if args.no_ppo:
        return
    results = {kind: [ppo_rate(kind, args.ppo_envs, args.ppo_timesteps, seed) for seed in range(args.repeats)]
               for kind in ("dummy", "batched")}
    print(f"\nPPO (train/configs/ppo.yaml continuous), n_envs={args.ppo_envs}, ~{args.ppo_timesteps} timesteps per "
          f"run, median of {args.repeats}")
    print("| vec env | timesteps/s | step_wait share of wall |")
    print("|---|---|---|")
    for kind, runs in results.items():
        print(f"| {kind} | {statistics.median(r[0] for r in runs):.0f} | "
              f"{100 * statistics.median(r[1] for r in runs):.1f}% |")


if __name__ == "__main__":
    main()
