"""Overhead of the benchmark's Ray backend against the local one, on the same run.

Both backends run the same ``baselines.bench.benchmark.run_benchmark`` arguments (policies, suite, episodes,
workers) R times, alternating; a figure is the median wall time over the repeats. The local backend starts
its worker processes afresh in every run (as the command line does); the Ray backend runs on one local Ray
started once with ``--workers`` CPUs, whose worker processes stay warm between runs (as on a cluster that
outlives a benchmark), so its first run, which starts them and loads the models, is reported apart, as is
starting Ray itself. The rows of both backends are checked to be equal (timing columns aside).
Run: .venv/bin/python bench/bench_ray.py [--policies P,...] [--suite S] [--episodes N] [--workers K] [--repeats R]
"""

from __future__ import annotations

import argparse
import statistics
import time

from baselines.bench.benchmark import TIMING_COLUMNS, LocalExecutor, run_benchmark, run_task


def _timed(policies: list[str], suite: str, episodes: int, executor) -> tuple[float, list[dict]]:
    start = time.perf_counter()
    rows = run_benchmark(policies, [suite], episodes, progress=False, executor=executor)
    return time.perf_counter() - start, [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policies", default="route-follow,paper,sb3:models/ppo_continuous.zip")
    parser.add_argument("--suite", default="mixed")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    policies = args.policies.split(",")
    from baselines.bench.ray_backend import RayExecutor

    start = time.perf_counter()
    ray_executor = RayExecutor.connect(run_task, args.workers)
    startup = time.perf_counter() - start
    try:
        first, reference = _timed(policies, args.suite, args.episodes, ray_executor)
        local, ray = [], []
        for _ in range(args.repeats):
            seconds, rows = _timed(policies, args.suite, args.episodes, LocalExecutor(args.workers))
            assert rows == reference, "the local backend's rows differ from the Ray backend's"
            local.append(seconds)
            seconds, rows = _timed(policies, args.suite, args.episodes, ray_executor)
            assert rows == reference, "the Ray backend's rows differ between runs"
            ray.append(seconds)
    finally:
        ray_executor.close()
    n = len(policies) * args.episodes
    print(f"{n} episodes ({', '.join(policies)} on {args.suite}), {args.workers} workers, "
          f"medians of {args.repeats} repeats:\n")
    print("| backend | wall s | episodes/s | ratio to local |")
    print("|---|---|---|---|")
    for label, seconds in (("local (processes started per run)", statistics.median(local)),
                           ("ray (warm workers)", statistics.median(ray))):
        print(f"| {label} | {seconds:.2f} | {n / seconds:.1f} | {seconds / statistics.median(local):.2f} |")
    print(f"\nRay start-up (ray.init, local): {startup:.2f} s; first Ray run (workers start, models load): "
          f"{first:.2f} s (ratio to local {first / statistics.median(local):.2f}); rows identical to the local "
          "backend's: yes")


if __name__ == "__main__":
    main()
