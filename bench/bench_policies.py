"""Decision time of every built-in policy and every shipped SB3 model, alone and next to a busy process.

Each policy flies the first N episodes of the `mixed` suite in this process (``baselines.bench.benchmark.run_episode``,
one env and policy built once); a figure is the decision time per ``predict()`` over all steps (mean, and the
median of the per-episode medians), the median over R repeats. SB3 models are timed with torch set to one thread
(what the benchmark and the recorder use) and with torch's default thread count. "busy" repeats the timing while
one other process spins on a core, as a second benchmark worker does. The ratio columns divide by route-follow's
mean decision time in the same setting.
Run: .venv/bin/python bench/bench_policies.py [--episodes N] [--repeats R]
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import sys
from pathlib import Path

import gymnasium as gym

import uav_threat_env  # noqa: F401
from baselines.agents.policies import POLICIES, make_policy
from baselines.bench.benchmark import run_episode
from baselines.bench.suites import get_suite
from uav_threat_env import ENV_ID

MODELS = Path(__file__).resolve().parent.parent / "models"
SUITE = "mixed"


def _spin(stop) -> None:
    while not stop.is_set():
        pass


def decision_ms(spec: str, episodes: int, torch_threads: int | None) -> tuple[float, float]:
    """(mean, median of per-episode medians) decision ms of ``spec`` over the first ``episodes`` episodes."""
    suite = get_suite(SUITE)
    env = gym.make(ENV_ID, **suite.env_kwargs(0))
    policy = make_policy(spec, env, seed=0, torch_threads=torch_threads)
    rows = [run_episode(spec, SUITE, i, seed, policy=policy, env=env)
            for i, seed in enumerate(suite.seeds(episodes))]
    env.close()
    steps = sum(r["steps"] for r in rows)
    return (sum(r["decision_ms_mean"] * r["steps"] for r in rows) / steps,
            statistics.median(r["decision_ms_p50"] for r in rows))


def measure(cases, episodes: int, repeats: int, busy: bool) -> dict:
    stop = multiprocessing.Event()
    spinner = multiprocessing.Process(target=_spin, args=(stop,), daemon=True) if busy else None
    if spinner is not None:
        spinner.start()
    try:
        out = {}
        for label, spec, threads in cases:
            runs = [decision_ms(spec, episodes, threads) for _ in range(repeats)]
            out[label] = (statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs))
        return out
    finally:
        stop.set()
        if spinner is not None:
            spinner.join()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="episodes per policy and repeat (>= 1)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats, the median is reported (>= 1)")
    args = parser.parse_args()
    if args.episodes < 1 or args.repeats < 1:
        parser.error(f"--episodes and --repeats must be >= 1, got {args.episodes} and {args.repeats}")
    import torch

    default_threads = torch.get_num_threads()
    cases = [(name, name, None) for name in POLICIES]
    for path in sorted(MODELS.glob("*.zip")):
        spec = f"sb3:{path}"
        cases += [(f"{path.stem}, 1 thread", spec, 1),
                  (f"{path.stem}, {default_threads} threads (torch default)", spec, default_threads)]
    alone = measure(cases, args.episodes, args.repeats, busy=False)
    busy = measure(cases, args.episodes, args.repeats, busy=True)
    print(f"decision time per predict() on `{SUITE}`, {args.episodes} episodes, median of {args.repeats}; "
          f"{multiprocessing.cpu_count()} CPUs")
    print("| policy | mean ms alone | mean ms busy | ×route-follow alone | ×route-follow busy | p50 ms alone |")
    print("|---|---|---|---|---|---|")
    for label, *_ in cases:
        print(f"| {label} | {alone[label][0]:.3f} | {busy[label][0]:.3f} | "
              f"{alone[label][0] / alone['route-follow'][0]:.1f} | {busy[label][0] / busy['route-follow'][0]:.1f} | "
              f"{alone[label][1]:.3f} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
