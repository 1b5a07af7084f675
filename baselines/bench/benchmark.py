"""uav-threat-bench: which avoidance policy is better, and by how much, on frozen seed suites.

    uav-threat-bench [--policies random,route-follow,paper,sb3:PATH.zip,module:Class] [--suites static,...]
                     [--episodes N] [--split test|validation|train] [--workers K] [--torch-threads T]
                     [--out DIR] [--seed-offset S] [--trust-pickle]
                     [--backend local|ray [--address auto|HOST:PORT]] [--resume | --fresh]

An SB3 model is ``sb3:PATH.zip[:ALGO][:STATS.pkl]``: a zip from ``python -m train`` needs nothing more; a
zip from plain SB3 or rl-zoo3 needs ``:ALGO`` when its policy class is shared (ppo, a2c, trpo) and
``:STATS.pkl`` for VecNormalize statistics (rl-zoo3's ``DIR/UAVSuddenThreat-v0/vecnormalize.pkl`` next
to ``DIR/MODEL.zip`` is used without it, as rl-zoo3's ``enjoy`` does). Models are loaded and checked
against every suite's env before any episode.

Episodes come from the suites' ``--split`` (``baselines.bench.suites``: ``test`` by default, the sealed seeds of
the published tables; ``validation`` for development; ``train`` for what training and tuning see); the
``split`` column says which.

Writes ``DIR/results.csv`` (one row per policy × suite), ``DIR/episodes.csv`` (one row per episode, so
anyone can recompute), ``DIR/summary.png`` and ``DIR/latency.png``, each atomically, after printing a
Markdown table and each policy's speed. Episodes are seeded and aggregated in a fixed order, so any
``--workers`` gives the same results. Every policy reads only the env's public surface (``planner_view()``,
observations). Bad input exits with status 2 before any work.

Finished episodes are journaled as they finish (``baselines.bench.journal``: ``DIR/episodes.jsonl``, fsynced per
batch of up to 10 episodes), so a run killed in any way keeps them, and ``--resume`` continues it to the
results of an uninterrupted run. ``DIR/run.json`` says which run the folder holds (its arguments, start
time, state) and ``complete: true`` only once every output is written; a second run on the same ``DIR``
exits with status 2 naming the first, and a fresh run over an unfinished one needs ``--resume`` or
``--fresh``. Ctrl-C (status 130) and SIGTERM (143) write the episodes finished so far (``complete`` is False
in results.csv for every policy × suite short of ``--episodes``; batches still running in worker processes
are dropped, and run again by ``--resume``); a full disk prints "disk full at PATH" and exits with 1, the
journal kept. Worker processes die with the benchmark, even when it is killed.

``--backend ray`` runs the same chunks of episodes as Ray tasks (``baselines.bench.ray_backend``; the
``distributed`` extra) on a local Ray with ``--workers`` CPUs, or with ``--address`` on a running cluster,
with the same results and outputs.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import csv
import dataclasses
import difflib
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import gymnasium as gym
import numpy as np

import uav_threat_env  # noqa: F401
from baselines.agents import policies
from baselines.agents.policies import POLICIES, env_kwargs_for, make_policy, policy_names
from baselines.agents.sb3_policy import LOADABLE, MAX_TORCH_THREADS, TRUST_FLAG
from baselines.bench import journal
from baselines.bench.suites import DEFAULT_SUITES, SPLITS, SUITES, check_split, get_suite
from uav_threat_env import ENV_ID
from uav_threat_env.progress import progress_bar
from uav_threat_env.route import distance_to_polyline

EPISODE_COLUMNS = ("policy", "suite", "split", "episode", "seed", "outcome", "collision", "steps", "return",
                   "min_clearance", "episode_cost", "path_length_ratio", "curvature_sq", "max_curvature",
                   "route_deviation", "rms_jerk", "decision_ms_p50", "decision_ms_p99", "decision_ms_max",
                   "decision_ms_mean", "episode_s", "decision_cpu_ms_p50", "decision_cpu_ms_p99", "guard_steps")
#: Columns that measure time: they vary between runs, everything else is fixed by the seeds.
TIMING_COLUMNS = ("decision_ms_p50", "decision_ms_p99", "decision_ms_max", "decision_ms_mean", "episode_s",
                  "decision_cpu_ms_p50", "decision_cpu_ms_p99", "decision_cpu_ms", "decision_cpu_ms_p99_pooled",
                  "decision_cpu_ms_p99_episode_median")
#: ``median_success_*``: these episode metrics as medians over the successful episodes (failed ones are cut short).
SUCCESS_MEDIANS = ("curvature_sq", "path_length_ratio", "min_clearance", "max_curvature", "rms_jerk")
RESULT_COLUMNS = ("policy", "suite", "split", "episodes", "complete", "success_rate", "success_ci_low",
                  "success_ci_high", "collision_rate", "threat_collision_rate", "obstacle_boundary_collision_rate",
                  "timeout_rate",
                  "mean_min_clearance", "p5_min_clearance", "mean_path_length_ratio", "mean_curvature_sq",
                  "mean_max_curvature", "mean_route_deviation", "mean_rms_jerk", "mean_episode_cost",
                  "decision_ms_p50", "decision_ms_p99", *("median_success_" + m for m in SUCCESS_MEDIANS),
                  "decision_cpu_ms_p50", "decision_cpu_ms_p99_pooled", "decision_cpu_ms_p99_episode_median",
                  "guard_share")
OUTPUTS = ("episodes.csv", "results.csv", "summary.png", "latency.png")


class BenchmarkError(ValueError):
    """Bad benchmark input, reported before any work with exit status 2."""


def wilson_interval(successes, n: int, z: float = 1.959963984540054):
    """95 % Wilson score interval of a binomial proportion: ``successes`` of ``n`` trials, a count (a pair of
    floats back) or an array of counts (a pair of arrays back). The bounds are exactly 0 at no successes and
    1 at all."""
    counts = np.asarray(successes, dtype=np.float64)
    if n == 0:
        low, high = np.zeros_like(counts), np.ones_like(counts)
    else:
        p = counts / n
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        low = np.where(counts == 0, 0.0, np.maximum(0.0, centre - half))
        high = np.where(counts == n, 1.0, np.minimum(1.0, centre + half))
    if counts.ndim == 0:
        return float(low), float(high)
    return low, high


# --- policies ----------------------------------------------------------------------------------------
def check_policy(spec: str, suites: tuple[str, ...] = (), trust_pickle: bool = False) -> None:
    """Raise BenchmarkError unless ``spec`` names a policy ``baselines.agents.policies.make_policy`` builds (an SB3
    model must load in full and fit the env of every suite in ``suites``)."""
    try:
        policies.check_policy(spec, [get_suite(name).env_kwargs(0) for name in suites], trust_pickle)
    except (ValueError, ImportError, TypeError) as error:
        raise BenchmarkError(str(error) + ("" if ":" in spec else did_you_mean(spec, POLICIES))) from error


def did_you_mean(name: str, valid) -> str:
    """``"; did you mean 'X'?"`` for the closest of ``valid`` to a mistyped ``name`` (difflib), or ``""``."""
    close = difflib.get_close_matches(name, list(valid), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


# --- episodes ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Task:
    policy: str
    suite: str
    episodes: tuple[int, ...]
    seeds: tuple[int, ...]
    torch_threads: int | None = 1
    trust_pickle: bool = False


def _path_metrics(positions: np.ndarray, headings: np.ndarray, velocities: np.ndarray, dt: float,
                  route: np.ndarray) -> dict:
    """Length ratio to the route, ∫κ² ds and max κ of the flown path, mean distance to the route polyline,
    RMS jerk."""
    steps = np.diff(positions, axis=0)
    ds = np.linalg.norm(steps, axis=1)
    route_length = float(np.linalg.norm(np.diff(route, axis=0), axis=1).sum())
    turn = np.angle(np.exp(1j * np.diff(headings)))
    moving = ds > 1e-6
    kappa = np.where(moving, np.abs(turn) / np.where(moving, ds, 1.0), 0.0)
    accel = np.diff(velocities, axis=0) / dt
    jerk = np.diff(accel, axis=0) / dt
    return {
        "path_length_ratio": float(ds.sum() / route_length),
        "curvature_sq": float(np.sum(kappa ** 2 * ds)),
        "max_curvature": float(kappa.max()) if len(kappa) else 0.0,
        "route_deviation": float(distance_to_polyline(positions, route).mean()),
        "rms_jerk": float(np.sqrt(np.mean(np.sum(jerk ** 2, axis=1)))) if len(jerk) else 0.0,
    }


def run_episode(policy_spec: str, suite_name: str, episode: int, seed: int, policy=None, env=None,
                torch_threads: int | None = 1, trust_pickle: bool = False) -> dict:
    """One seeded episode of a policy on a suite (the env, as ``env_kwargs_for`` gives it for the policy, and the
    policy built here unless given); returns its ``EPISODE_COLUMNS`` row."""
    suite = get_suite(suite_name)
    own_env = env is None
    if own_env:
        env = gym.make(ENV_ID, **env_kwargs_for(policy_spec, suite.env_kwargs(episode)))
    if policy is None:
        policy = make_policy(policy_spec, env, seed, torch_threads, trust_pickle)
    if hasattr(policy, "reset"):
        policy.reset(seed)  # an episode's result must not depend on the episodes run before it
    guarded = _guard_steps(policy)
    start = time.perf_counter()
    obs, info = env.reset(seed=seed)
    unwrapped = env.unwrapped
    view = unwrapped.planner_view()
    route = np.asarray(view.route)
    positions, headings, velocities = [view.uav_position], [view.uav_heading], [view.uav_velocity]
    decisions, cpu, total, cost, clearance, steps = [], [], 0.0, 0.0, info["min_clearance"], 0
    state, episode_start = None, True
    while True:
        t0, c0 = time.perf_counter(), time.thread_time()
        action, state = policy.predict(obs, state=state, episode_start=np.array([episode_start]),
                                       deterministic=True)
        cpu.append(time.thread_time() - c0)
        decisions.append(time.perf_counter() - t0)
        episode_start = False
        obs, reward, terminated, truncated, info = env.step(action)
        view = unwrapped.planner_view()
        positions.append(view.uav_position)
        headings.append(view.uav_heading)
        velocities.append(view.uav_velocity)
        total += reward
        cost += info["cost"]
        clearance = min(clearance, info["min_clearance"])
        steps += 1
        if terminated or truncated:
            break
    episode_s = time.perf_counter() - start
    if own_env:
        env.close()
    outcome = "success" if info["is_success"] else "collision" if info["collision"] else "timeout"
    decisions_ms = 1e3 * np.asarray(decisions)
    row = {"policy": policy_spec, "suite": suite.versioned_name, "episode": episode, "seed": seed,
           "outcome": outcome, "collision": info["collision"] or "", "steps": steps, "return": total,
           "min_clearance": clearance, "episode_cost": cost,
           "decision_ms_p50": float(np.percentile(decisions_ms, 50)),
           "decision_ms_p99": float(np.percentile(decisions_ms, 99)), "decision_ms_max": float(decisions_ms.max()),
           "decision_ms_mean": float(decisions_ms.mean()), "episode_s": episode_s}
    row.update(_path_metrics(np.array(positions), np.array(headings), np.array(velocities), view.dt, route))
    row.update(_protocol_columns(suite, seed))
    row.update(_cpu_columns(cpu))
    row["guard_steps"] = "" if guarded is None else _guard_steps(policy) - guarded
    return row


# --- protocol columns (the split; see baselines.bench.suites) -----------------------------------------------
def _protocol_columns(suite, seed: int) -> dict:
    """The split ``seed`` belongs to in ``suite`` (``baselines.bench.suites.SPLITS``; "" for none)."""
    return {"split": suite.split_of(seed) or ""}


def _cpu_columns(seconds: list[float]) -> dict:
    """An episode's decision times as CPU time of the deciding thread (``time.thread_time``: what other
    processes on the machine do not add to), in ms: p50, p99 and every sample (``decision_cpu_ms``, a list kept
    in memory for the pooled p99 of ``aggregate``; not written to episodes.csv)."""
    ms = 1e3 * np.asarray(seconds)
    return {"decision_cpu_ms_p50": float(np.percentile(ms, 50)), "decision_cpu_ms_p99": float(np.percentile(ms, 99)),
            "decision_cpu_ms": np.round(ms, 4).tolist()}



def _protocol_aggregates(group: list[dict]) -> dict:
    """A (policy, suite) group's ``median_success_*`` (NaN without a success) and CPU decision times: p50 and
    p99 of every decision pooled (NaN when the rows do not carry their samples, as rows read back from CSV),
    and the median over episodes of each episode's p99."""
    won = [r for r in group if r["outcome"] == "success"]
    out = {f"median_success_{m}": float(np.median([float(r[m]) for r in won])) if won else math.nan
           for m in SUCCESS_MEDIANS}
    samples = [r["decision_cpu_ms"] for r in group if len(r.get("decision_cpu_ms", ()))]
    pooled = np.concatenate(samples) if len(samples) == len(group) and samples else None
    out["decision_cpu_ms_p50"] = (float(np.percentile(pooled, 50)) if pooled is not None
                                  else _median_column(group, "decision_cpu_ms_p50"))
    out["decision_cpu_ms_p99_pooled"] = float(np.percentile(pooled, 99)) if pooled is not None else math.nan
    out["decision_cpu_ms_p99_episode_median"] = _median_column(group, "decision_cpu_ms_p99")
    out["guard_share"] = _guard_share(group)
    return out


def _guard_steps(policy) -> int | None:
    """Steps so far on which a hybrid policy flew another planner's command (``paper-multi``'s DWA step guard:
    ``MultiThreatPilot.guard_steps``); None for a policy without one."""
    steps = getattr(getattr(policy, "pilot", None), "guard_steps", None)
    return None if steps is None else int(steps)


def _guard_share(group: list[dict]) -> float | str:
    """The share of a group's steps flown by the guard ("" for a policy without one)."""
    counted = [r for r in group if r.get("guard_steps", "") != ""]
    return sum(int(r["guard_steps"]) for r in counted) / sum(int(r["steps"]) for r in counted) if counted else ""


def _median_column(group: list[dict], key: str) -> float:
    """The median of ``key`` over the rows; NaN when some row lacks it (an episodes.csv from before it)."""
    values = [r.get(key, "") for r in group]
    return math.nan if any(v == "" for v in values) else float(np.median([float(v) for v in values]))


def _split_of_group(group: list[dict]) -> str:
    """The split of a (policy, suite) group's episodes, "+"-joined when they mix."""
    return "+".join(dict.fromkeys(r.get("split", "") for r in group))


def run_task(task: Task, rows: list[dict] | None = None) -> list[dict]:
    """Episodes of one policy on one suite, in one process (one env and policy reused when the suite's
    config is the same for every episode), appended to ``rows`` as each finishes."""
    suite = get_suite(task.suite)
    rows = [] if rows is None else rows
    env = policy = None
    if not suite.scenarios:
        env = gym.make(ENV_ID, **env_kwargs_for(task.policy, suite.env_kwargs(0)))
        policy = make_policy(task.policy, env, task.seeds[0], task.torch_threads, task.trust_pickle)
    for episode, seed in zip(task.episodes, task.seeds):
        rows.append(run_episode(task.policy, task.suite, episode, seed, policy=policy, env=env,
                                torch_threads=task.torch_threads, trust_pickle=task.trust_pickle))
    if env is not None:
        env.close()
    return rows


def make_tasks(policies: list[str], suites: list[str], episodes: int, seed_offset: int, chunk: int,
               torch_threads: int | None = 1, split: str = "test", trust_pickle: bool = False) -> list[Task]:
    """Tasks of ``chunk`` episodes, chunk-major (every policy × suite's first chunk, then every second chunk, …),
    so a run stopped part-way leaves every cell with about the same number of episodes."""
    seeds = {name: get_suite(name).seeds(episodes, seed_offset, split) for name in suites}
    tasks = []
    for lo in range(0, episodes, chunk):
        ids = tuple(range(lo, min(lo + chunk, episodes)))
        for policy in policies:
            for name in suites:
                tasks.append(Task(policy, name, ids, tuple(seeds[name][i] for i in ids), torch_threads,
                                  trust_pickle))
    return tasks


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def sort_rows(rows: list[dict], policies: list[str], suites: list[str]) -> None:
    """Sort episode rows in place by (policy order, suite order, episode)."""
    order = {(p, get_suite(s).versioned_name): (i, j) for i, p in enumerate(policies) for j, s in enumerate(suites)}
    rows.sort(key=lambda r: (*order[(r["policy"], r["suite"])], r["episode"]))


def _unfinished(task: Task, done: set) -> Task:
    """``task`` without the episodes in ``done`` ((policy, versioned suite, episode) keys)."""
    suite = get_suite(task.suite).versioned_name
    keep = [(e, s) for e, s in zip(task.episodes, task.seeds) if (task.policy, suite, e) not in done]
    return dataclasses.replace(task, episodes=tuple(e for e, _ in keep), seeds=tuple(s for _, s in keep))


def run_benchmark(policies: list[str], suites: list[str], episodes: int, workers: int = 1,
                  seed_offset: int = 0, progress: bool = True, torch_threads: int | None = 1,
                  rows: list[dict] | None = None, executor: Executor | None = None,
                  split: str = "test", trust_pickle: bool = False,
                  folder: journal.RunFolder | None = None) -> list[dict]:
    """All episodes (the suites' ``split`` seeds), sorted by (policy order, suite order, episode): independent
    of ``workers`` and of the executor (default: ``LocalExecutor(workers)``; an executor's own ``workers`` then
    sets the chunking).
    Episodes already in ``rows`` (a resumed run's) are not run again. Each batch of finished rows goes to
    ``folder.append`` (the run folder's journal) as it finishes, and what is left unjournaled when it stops.
    On an exception or Ctrl-C the episodes finished so far are in ``rows`` (when given), sorted, before it
    propagates."""
    rows = [] if rows is None else rows
    executor = LocalExecutor(workers) if executor is None else executor
    chunk = max(1, min(10, math.ceil(episodes / max(1, 2 * executor.workers))))
    tasks = make_tasks(policies, suites, episodes, seed_offset, chunk, torch_threads, check_split(split),
                       trust_pickle)
    if rows:
        done = {(r["policy"], r["suite"], r["episode"]) for r in rows}
        tasks = [t for t in (_unfinished(t, done) for t in tasks) if t.episodes]
    bar = _progress(len(policies) * len(suites) * episodes, progress)
    bar(len(rows))
    journaled = len(rows)

    def finished(n: int) -> None:  # executors append a task's rows, then call this
        nonlocal journaled
        if folder is not None:
            folder.append(rows[journaled:])
        journaled = len(rows)
        bar(n)

    try:
        if tasks:
            executor.run(tasks, rows, finished)
    finally:
        try:
            if folder is not None:
                folder.append(rows[journaled:])  # a task cut short in this process: its finished episodes
        finally:
            bar(None)
            sort_rows(rows, policies, suites)
    return rows


# --- backends: where tasks run ----------------------------------------------------------------------
#: ``--backend`` choices: this machine's processes, or Ray tasks (``baselines.bench.ray_backend``).
BACKENDS = ("local", "ray")


class Executor(Protocol):
    """Runs benchmark tasks: ``run`` appends each task's rows to ``rows`` as soon as it finishes (in any
    order, each task once), then calls ``bar(n_episodes)``; on an exception or Ctrl-C it keeps the finished
    tasks' rows, drops the rest and re-raises. ``workers`` is how many tasks it runs at once."""

    workers: int

    def run(self, tasks: list[Task], rows: list[dict], bar) -> None: ...

    def describe(self) -> str: ...

    def close(self) -> None: ...


class LocalExecutor:
    """Tasks in this process (one worker, or a single task) or in spawned worker processes, at most one
    per task."""

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers

    def run(self, tasks: list[Task], rows: list[dict], bar) -> None:
        if self.workers == 1 or len(tasks) == 1:
            for task in tasks:
                run_task(task, rows)
                bar(len(task.episodes))
        else:
            _run_pool(tasks, min(self.workers, len(tasks)), rows, bar)

    def describe(self) -> str:
        return f"{self.workers} worker process(es) on {available_cpus()} CPUs"

    def close(self) -> None:
        pass


def open_executor(backend: str, workers: int | None, address: str | None = None) -> Executor:
    """The executor of ``backend`` (one of ``BACKENDS``); for ``ray``, connected to the cluster at
    ``address`` or to a local Ray it starts with ``workers`` CPUs. BenchmarkError when Ray is missing or the
    cluster cannot be reached."""
    if backend == "local":
        return LocalExecutor(workers or 1)
    if backend != "ray":
        raise BenchmarkError(f"unknown --backend {backend!r}; valid: {', '.join(BACKENDS)}")
    try:
        from baselines.bench.ray_backend import RayExecutor
    except ImportError as error:
        raise BenchmarkError(f"--backend ray needs Ray, which cannot be imported ({error}); install the "
                             "distributed extra: pip install -e \".[distributed]\"") from error
    try:
        return RayExecutor.connect(run_task, workers, address)
    except ConnectionError as error:
        raise BenchmarkError(str(error)) from error


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C reaches the whole process group; only the parent handles it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_init(parent: int) -> None:
    """Worker initializer: ``_ignore_sigint``, and the worker dies with its parent, even one killed by SIGKILL
    (Linux's PR_SET_PDEATHSIG; elsewhere a thread that watches the parent's pid)."""
    _ignore_sigint()
    try:
        import ctypes

        if ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL) != 0:  # 1: PR_SET_PDEATHSIG
            raise OSError(ctypes.get_errno(), "prctl")
    except (OSError, AttributeError):
        import threading

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, daemon=True).start()
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)


def _run_pool(tasks: list[Task], processes: int, rows: list[dict], bar) -> None:
    """``tasks`` in spawned worker processes; on an exception or Ctrl-C, the tasks already finished are
    added to ``rows``, the queued ones cancelled and the workers stopped."""
    import multiprocessing

    pool = concurrent.futures.ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn"),
                                                  initializer=_worker_init, initargs=(os.getpid(),))
    futures = {pool.submit(run_task, task): i for i, task in enumerate(tasks)}
    collected: set[int] = set()  # marked before its rows are added: an interrupt cannot add a task twice
    try:
        for future in concurrent.futures.as_completed(futures):
            i = futures[future]
            result = future.result()
            collected.add(i)
            rows.extend(result)
            bar(len(tasks[i].episodes))
    except BaseException:
        for future in futures:
            future.cancel()
        for future, i in futures.items():
            if i not in collected and future.done() and not future.cancelled() and future.exception() is None:
                collected.add(i)
                rows.extend(future.result())
        _stop_workers(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _stop_workers(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Terminate the pool's worker processes (their running tasks are abandoned)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()


def _progress(total: int, enabled: bool):
    """A callable advancing a progress bar (None closes it); a no-op when disabled or tqdm is absent."""
    if enabled:
        bar = progress_bar(total, unit="ep", file=sys.stderr)
        if bar is None:
            print("(install tqdm for a progress bar)", file=sys.stderr)
        else:
            return lambda n: bar.close() if n is None else bar.update(n)
    return lambda n: None


# --- aggregation and output --------------------------------------------------------------------------
def aggregate(rows: list[dict], requested: int | None = None) -> list[dict]:
    """One ``RESULT_COLUMNS`` row per (policy, suite), in first-appearance order; ``complete`` says whether
    it has ``requested`` episodes (None: always True)."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row["policy"], row["suite"]), []).append(row)
    results = []
    for (policy, suite), group in groups.items():
        n = len(group)
        outcomes = [r["outcome"] for r in group]
        successes = outcomes.count("success")
        lo, hi = wilson_interval(successes, n)
        clearance = np.array([r["min_clearance"] for r in group], dtype=float)

        def mean(key, group=group):
            return float(np.mean([r[key] for r in group]))

        decisions = np.array([r["decision_ms_p50"] for r in group])
        results.append({
            "policy": policy, "suite": suite, "split": _split_of_group(group), "episodes": n,
            "complete": requested is None or n == requested,
            "success_rate": successes / n, "success_ci_low": lo, "success_ci_high": hi,
            "collision_rate": outcomes.count("collision") / n,
            "threat_collision_rate": sum(r["collision"] == "threat" for r in group) / n,
            "obstacle_boundary_collision_rate": sum(r["collision"] in ("obstacle", "boundary") for r in group) / n,
            "timeout_rate": outcomes.count("timeout") / n,
            "mean_min_clearance": float(np.mean(clearance)), "p5_min_clearance": float(np.percentile(clearance, 5)),
            "mean_path_length_ratio": mean("path_length_ratio"), "mean_curvature_sq": mean("curvature_sq"),
            "mean_max_curvature": mean("max_curvature"), "mean_route_deviation": mean("route_deviation"),
            "mean_rms_jerk": mean("rms_jerk"), "mean_episode_cost": mean("episode_cost"),
            "decision_ms_p50": float(np.median(decisions)),
            "decision_ms_p99": float(np.percentile([r["decision_ms_p99"] for r in group], 99)),
            **_protocol_aggregates(group),
        })
    return results


def _temporary(path: Path) -> Path:
    """A file name next to ``path`` for writing it before an atomic ``os.replace``."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _replace_atomically(path: Path, write) -> None:
    """``write(tmp)`` to a temporary file next to ``path``, then rename it onto ``path``."""
    tmp = _temporary(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_csv(path: Path, rows: list[dict], columns: tuple[str, ...]) -> None:
    """``rows`` as CSV with ``columns`` (floats to 6 significant digits), written atomically."""
    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            for row in rows:
                writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()
                                 if k in columns})

    _replace_atomically(Path(path), write)


def write_outputs(out: Path, rows: list[dict], results: list[dict]) -> None:
    """All of ``OUTPUTS`` into ``out``, each atomically. Without rows the plots of an earlier run are
    removed, so that nothing in ``out`` looks like this run's but is not."""
    with journal.writing(out / "episodes.csv"):  # a full disk: DiskFull naming the file
        write_csv(out / "episodes.csv", rows, EPISODE_COLUMNS)
    with journal.writing(out / "results.csv"):
        write_csv(out / "results.csv", results, RESULT_COLUMNS)
    if rows:
        with journal.writing(out / "summary.png"):
            _replace_atomically(out / "summary.png", lambda tmp: plot_summary(results, tmp))
        with journal.writing(out / "latency.png"):
            _replace_atomically(out / "latency.png", lambda tmp: plot_latency(rows, tmp))
    else:
        for name in ("summary.png", "latency.png"):
            (out / name).unlink(missing_ok=True)


#: The headline columns of ``markdown_table``.
TABLE_COLUMNS = ("policy", "suite", "n", "success [95% CI]", "threat hit", "obstacle/edge hit", "timeout",
                 "min clearance m (p5)", "path length ratio", "∫κ² ds", "decision ms p50 / p99")


def markdown_table(results: list[dict]) -> str:
    """The headline columns as a Markdown table (``n`` says "(partial)" for an incomplete row)."""
    lines = ["| " + " | ".join(TABLE_COLUMNS) + " |", "|" + "---|" * len(TABLE_COLUMNS)]
    for r in results:
        lines.append("| " + " | ".join([
            r["policy"], r["suite"], str(r["episodes"]) + ("" if r.get("complete", True) else " (partial)"),
            f"{r['success_rate']:.2f} [{r['success_ci_low']:.2f}, {r['success_ci_high']:.2f}]",
            f"{r['threat_collision_rate']:.2f}", f"{r['obstacle_boundary_collision_rate']:.2f}",
            f"{r['timeout_rate']:.2f}", f"{r['mean_min_clearance']:.2f} ({r['p5_min_clearance']:.2f})",
            f"{r['mean_path_length_ratio']:.3f}", f"{r['mean_curvature_sq']:.3f}",
            f"{r['decision_ms_p50']:.3f} / {r['decision_ms_p99']:.2f}"]) + " |")
    return "\n".join(lines)


#: The columns of ``speed_table``.
SPEED_COLUMNS = ("policy", "episodes", "steps", "s per episode", "episodes/s", "decision ms mean",
                 "decision ms p50 / p99", "policy share of episode time")


def speed(rows: list[dict]) -> list[dict]:
    """Per policy (first-appearance order), over all its episodes: wall time per episode (env steps and
    decisions, in its worker process), the mean decision time, the median of the per-episode p50 and
    the 99th percentile of the per-episode p99 decision times (as in results.csv), and the share of the
    episode time spent in ``predict``."""
    out = []
    for policy in dict.fromkeys(r["policy"] for r in rows):
        group = [r for r in rows if r["policy"] == policy]
        steps = sum(r["steps"] for r in group)
        seconds = sum(r["episode_s"] for r in group)
        deciding = sum(r["decision_ms_mean"] * r["steps"] for r in group) / 1e3
        out.append({"policy": policy, "episodes": len(group), "steps": steps, "episode_s": seconds / len(group),
                    "episodes_per_s": len(group) / seconds if seconds > 0 else math.inf,
                    "decision_ms_mean": 1e3 * deciding / steps,
                    "decision_ms_p50": float(np.median([r["decision_ms_p50"] for r in group])),
                    "decision_ms_p99": float(np.percentile([r["decision_ms_p99"] for r in group], 99)),
                    "policy_share": deciding / seconds if seconds > 0 else math.nan})
    return out


def speed_table(rows: list[dict]) -> str:
    """``speed(rows)`` as a Markdown table."""
    lines = ["| " + " | ".join(SPEED_COLUMNS) + " |", "|" + "---|" * len(SPEED_COLUMNS)]
    for r in speed(rows):
        lines.append("| " + " | ".join([
            r["policy"], str(r["episodes"]), str(r["steps"]), f"{r['episode_s']:.3f}", f"{r['episodes_per_s']:.1f}",
            f"{r['decision_ms_mean']:.3f}", f"{r['decision_ms_p50']:.3f} / {r['decision_ms_p99']:.2f}",
            f"{100 * r['policy_share']:.0f} %"]) + " |")
    return "\n".join(lines)


def plot_summary(results: list[dict], path: Path) -> None:
    """Grouped bars of success and collision rate per suite, with the success Wilson interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = list(dict.fromkeys(r["policy"] for r in results))
    suites = list(dict.fromkeys(r["suite"] for r in results))
    by = {(r["policy"], r["suite"]): r for r in results}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    width = 0.8 / len(policies)
    x = np.arange(len(suites))
    for i, policy in enumerate(policies):
        rows = [by.get((policy, s)) for s in suites]
        success = np.array([r["success_rate"] if r else np.nan for r in rows])
        err = np.array([[r["success_rate"] - r["success_ci_low"], r["success_ci_high"] - r["success_rate"]]
                        if r else [0, 0] for r in rows]).T
        collision = np.array([r["collision_rate"] if r else np.nan for r in rows])
        axes[0].bar(x + i * width, success, width, yerr=np.maximum(err, 0.0), capsize=3, label=policy)
        axes[1].bar(x + i * width, collision, width, label=policy)
    for ax, title in zip(axes, ("success rate (95% Wilson CI)", "collision rate")):
        ax.set_xticks(x + 0.4 - width / 2, suites, rotation=30, ha="right")
        ax.set_title(title)
        ax.set_ylim(0, 1.05)
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()  # below both panels, clear of the bars
    fig.legend(handles, labels, loc="lower center", ncol=min(len(policies), 3), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05 + 0.045 * math.ceil(len(policies) / 3), 1, 1))
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def plot_latency(rows: list[dict], path: Path) -> None:
    """Per-episode median and p99 decision time per policy (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = list(dict.fromkeys(r["policy"] for r in rows))
    fig, ax = plt.subplots(figsize=(7, 4))
    data50 = [[r["decision_ms_p50"] for r in rows if r["policy"] == p] for p in policies]
    data99 = [[r["decision_ms_p99"] for r in rows if r["policy"] == p] for p in policies]
    pos = np.arange(len(policies))
    ax.boxplot(data50, positions=pos - 0.18, widths=0.3, showfliers=False)
    ax.boxplot(data99, positions=pos + 0.18, widths=0.3, showfliers=False)
    ax.set_xticks(pos, policies)
    ax.set_yscale("log")
    ax.set_ylabel("decision time per predict() [ms]")
    ax.set_title("per-episode p50 (left) and p99 (right) decision time")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


# --- command line ------------------------------------------------------------------------------------
def parse_suites(text: str, episodes: int, seed_offset: int, split: str = "test") -> list[str]:
    """``--suites`` as a list of known suites whose ``episodes`` seeds after ``seed_offset`` exist in
    ``split``; BenchmarkError naming what is wrong."""
    suites = [s for s in text.split(",") if s]
    if not suites:
        raise BenchmarkError(f"--suites is empty; valid: {', '.join(SUITES)}")
    for suite in suites:
        try:
            get_suite(suite).seeds(episodes, seed_offset, check_split(split))
        except ValueError as error:
            raise BenchmarkError(str(error) + ("" if suite in SUITES else did_you_mean(suite, SUITES))) from error
    return suites


def check_out(out: Path) -> None:
    """Create the output folder and prove a file can be written in it; BenchmarkError otherwise."""
    if out.exists() and not out.is_dir():
        raise BenchmarkError(f"--out {str(out)!r} exists and is not a folder")
    probe = _temporary(out / "write-test")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
    except OSError as error:
        raise BenchmarkError(f"--out {str(out)!r} cannot be written: {error.strerror or error}") from error
    finally:
        try:
            probe.unlink(missing_ok=True)
        except OSError:
            pass


def add_split_option(parser: argparse.ArgumentParser, default: str = "test") -> None:
    """``--split``: which seeds of each suite (``baselines.bench.suites.SPLITS``); an unknown one exits 2 naming
    the valid choices."""
    parser.add_argument("--split", default=default, choices=SPLITS,
                        help=f"seeds of each suite: {', '.join(SPLITS)} (default {default}; test: the sealed seeds "
                             "of the published tables)")


#: Where a bare run writes: outside any source tree, the same folder from any working directory.
DEFAULT_OUT = "~/uav-threat-bench"


def _given(parser: argparse.ArgumentParser, argv: list[str] | None) -> set[str]:
    """The options ``argv`` sets explicitly (their dests), defaults aside."""
    unset = object()
    probe = parser.parse_args(argv, namespace=argparse.Namespace(**{a.dest: unset for a in parser._actions}))
    return {dest for dest, value in vars(probe).items() if value is not unset}


def _resume_arguments(args: argparse.Namespace, given: set[str]) -> None:
    """Take the episodes-defining arguments (``journal.IDENTITY``) of the run in ``--out``; BenchmarkError
    when one given explicitly differs."""
    try:
        stored = journal.read_run(args.out)["arguments"]
    except journal.JournalError as error:
        raise BenchmarkError(f"--resume: {error}") from error
    for key in journal.IDENTITY:
        value = stored.get(key)
        if key in given:
            mine = getattr(args, key)
            if (mine if not isinstance(value, list) else [p for p in mine.split(",") if p]) != value:
                flags = ", ".join("--" + k.replace("_", "-") for k in journal.IDENTITY)
                raise BenchmarkError(f"--resume: --{key.replace('_', '-')} {mine} is not the run's in {args.out} "
                                     f"({','.join(value) if isinstance(value, list) else value}); a resumed run "
                                     f"keeps its {flags}: leave them out")
        setattr(args, key, ",".join(value) if isinstance(value, list) else value)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="uav-threat-bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policies", default=",".join(POLICIES),
                        help=f"comma-separated: {', '.join(policy_names())} (ALGO: {', '.join(LOADABLE)}; "
                             "default: %(default)s)")
    parser.add_argument("--suites", default=",".join(DEFAULT_SUITES),
                        help="comma-separated: " + ", ".join(SUITES) + " (default: %(default)s)")
    parser.add_argument("--episodes", type=int, default=100,
                        help="episodes per policy × suite (>= 1, default: %(default)s)")
    add_split_option(parser)
    parser.add_argument("--workers", type=int, default=None,
                        help="processes (>= 1, default min(2, CPUs); more than the CPUs available are capped, "
                             "with a warning); with --address: tasks at once (default: the cluster's CPUs)")
    parser.add_argument("--backend", default="local", help=f"where episodes run: {', '.join(BACKENDS)} "
                        "(default local: this machine's processes; ray: Ray tasks, needs the distributed extra)")
    parser.add_argument("--address", help="with --backend ray: join the Ray cluster at auto or HOST:PORT "
                        "(default: start a local Ray with --workers CPUs)")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help=f"torch threads per process running an SB3 model (1 to {MAX_TORCH_THREADS}, "
                             "default: %(default)s)")
    parser.add_argument(TRUST_FLAG, dest="trust_pickle", action="store_true",
                        help="let sb3: models and statistics be unpickled (only files from a source you trust)")
    parser.add_argument("--out", type=Path, default=Path(DEFAULT_OUT),
                        help="output folder, locked while the run lasts (default: %(default)s)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the unfinished run in --out from its journal, with its policies, suites, "
                             "episodes, split, seed offset and torch threads")
    parser.add_argument("--fresh", action="store_true",
                        help="start afresh even when --out holds an unfinished run (its journal is discarded)")
    parser.add_argument("--seed-offset", type=int, default=0,
                        help="skip this many seeds of each suite (default: %(default)s)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    args.out = args.out.expanduser()
    try:
        if args.resume and args.fresh:
            raise BenchmarkError("--resume continues the run in --out and --fresh discards it; give one")
        if args.resume:
            _resume_arguments(args, _given(parser, argv))
        if args.episodes < 1:
            raise BenchmarkError(f"--episodes must be >= 1, got {args.episodes}")
        if args.workers is not None and args.workers < 1:
            raise BenchmarkError(f"--workers must be >= 1, got {args.workers}")
        if args.backend not in BACKENDS:
            raise BenchmarkError(f"unknown --backend {args.backend!r}; valid: {', '.join(BACKENDS)}")
        if args.address is not None and args.backend != "ray":
            raise BenchmarkError(f"--address {args.address!r} joins a Ray cluster and needs --backend ray "
                                 f"(got --backend {args.backend})")
        if args.address is not None and not args.address.strip():
            raise BenchmarkError("--address is empty; give auto or HOST:PORT")
        if not 1 <= args.torch_threads <= MAX_TORCH_THREADS:
            raise BenchmarkError(f"--torch-threads must be in [1, {MAX_TORCH_THREADS}], got {args.torch_threads}")
        args.policies = [p for p in args.policies.split(",") if p]
        if not args.policies:
            raise BenchmarkError(f"--policies is empty; valid: {', '.join(policy_names())}")
        args.suites = parse_suites(args.suites, args.episodes, args.seed_offset, args.split)
        for policy in args.policies:
            check_policy(policy, tuple(args.suites), args.trust_pickle)
        check_out(args.out)
    except BenchmarkError as error:
        parser.error(str(error))  # prints usage and the message, exits with status 2
    if args.address is not None:
        return args  # the cluster's CPUs, not this machine's, bound the workers (RayExecutor.connect)
    cpus = available_cpus()
    if args.workers is None:
        args.workers = min(2, cpus)
    if args.workers > cpus:
        print(f"uav-threat-bench: warning: --workers {args.workers} is more than the {cpus} CPUs available; "
              f"using {cpus}", file=sys.stderr)
        args.workers = cpus
    return args


def _arguments(args: argparse.Namespace) -> dict:
    """The arguments a run's ``run.json`` records."""
    return {key: getattr(args, key) for key in (*journal.IDENTITY, "workers", "backend", "address")}


def _check_resumed(rows: list[dict], args: argparse.Namespace) -> None:
    """BenchmarkError unless every journaled row is a distinct episode of this run, with its seed."""
    expected = {}
    for policy in args.policies:
        for name in args.suites:
            suite = get_suite(name)
            for episode, seed in enumerate(suite.seeds(args.episodes, args.seed_offset, args.split)):
                expected[(policy, suite.versioned_name, episode)] = seed
    seen = set()
    for line, row in enumerate(rows, start=2):
        key = (row.get("policy"), row.get("suite"), row.get("episode"))
        if expected.get(key, -1) != row.get("seed") or key in seen or not set(EPISODE_COLUMNS) <= set(row):
            raise BenchmarkError(f"--resume: line {line} of {args.out / journal.JOURNAL} is not an episode of "
                                 f"this run, or a second copy of one: {key}")
        seen.add(key)


def _exit(error: BaseException, status: int):
    print(f"uav-threat-bench: error: {error}", file=sys.stderr)  # as argparse's errors
    raise SystemExit(status) from error


def run(argv: list[str] | None = None) -> list[dict]:
    """Parse, lock ``--out``, run, print the tables, write the outputs; returns the aggregated rows. Finished
    episodes are journaled as they finish (``baselines.bench.journal``). A stopped run writes the episodes
    finished so far, then exits with 130 (Ctrl-C), 143 (SIGTERM), 1 (disk full) or re-raises (an error)."""
    args = parse_args(argv)
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        held = journal.lock(args.out, argv)
    except journal.FolderInUse as error:
        _exit(error, 2)
    except journal.LockUnavailable as error:
        print(f"uav-threat-bench: warning: --out {str(args.out)!r} cannot be locked ({error.strerror}); make "
              "sure no other run uses it", file=sys.stderr)
        held = contextlib.nullcontext()
    with held:
        total = len(args.policies) * len(args.suites) * args.episodes
        folder = journal.RunFolder(args.out, argv, _arguments(args), total)
        try:
            if args.resume:
                _check_resumed(folder.load(), args)
            elif not args.fresh and (unfinished := folder.unfinished()):
                raise BenchmarkError(f"--out {str(args.out)!r} holds {unfinished}: --resume continues it, "
                                     "--fresh discards it")
            executor = open_executor(args.backend, args.workers, args.address)
        except (BenchmarkError, journal.JournalError) as error:
            _exit(error, 2)
        args.workers = executor.workers
        try:
            return _run(args, folder, executor, total)
        finally:
            folder.close()


def _run(args: argparse.Namespace, folder: journal.RunFolder, executor: Executor, total: int) -> list[dict]:
    start = time.perf_counter()
    rows: list[dict] = []
    stopped: BaseException | None = None
    with journal.SigtermAsInterrupt() as sigterm:  # after ray.init, which installs a handler of its own
        try:
            rows.extend(folder.start(args.resume, OUTPUTS))
            run_benchmark(args.policies, args.suites, args.episodes, args.workers, args.seed_offset,
                          progress=not args.no_progress, torch_threads=args.torch_threads, rows=rows,
                          executor=executor, split=args.split, trust_pickle=args.trust_pickle, folder=folder)
        except (KeyboardInterrupt, Exception) as error:
            stopped = sigterm.stopped_by(error)
        finally:
            sigterm.hold()
            executor.close()
        results = aggregate(rows, requested=args.episodes)
        print(markdown_table(results))  # before any file is written, so that a full disk cannot take it
        if rows:
            print(f"\nSpeed per worker process ({executor.describe()}, torch threads {args.torch_threads}):\n")
            print(speed_table(rows))
        disk = stopped if isinstance(stopped, journal.DiskFull) else None
        written: tuple[str, ...] = ()
        try:
            write_outputs(args.out, rows, results)
            written = OUTPUTS
        except journal.DiskFull as error:
            disk = disk or error
        state = ("disk full" if disk else "terminated" if isinstance(stopped, journal.Terminated)
                 else "interrupted" if isinstance(stopped, KeyboardInterrupt) else "failed" if stopped
                 else "complete" if len(rows) == total else "incomplete")
        try:
            folder.finish(state, complete=state == "complete", outputs=written)
        except journal.DiskFull as error:
            disk = disk or error
    print(f"\n{len(rows)} of {total} episodes ({args.split} split) in {time.perf_counter() - start:.1f} s"
          + (f"; wrote {args.out}/" + ", ".join(OUTPUTS) if written else ""))
    if disk is not None:
        print(f"uav-threat-bench: {disk}; the {folder.journaled} episodes journaled are in "
              f"{folder.journal_path} (--resume continues from there once there is space)", file=sys.stderr)
        raise SystemExit(1)
    if isinstance(stopped, KeyboardInterrupt):
        how = "terminated (SIGTERM)" if isinstance(stopped, journal.Terminated) else "interrupted"
        print(f"uav-threat-bench: {how}; {args.out}/results.csv has the {len(rows)} episodes finished "
              "(complete=False where short); --resume continues the run", file=sys.stderr)
        raise SystemExit(143 if isinstance(stopped, journal.Terminated) else 130)
    if stopped is not None:
        raise stopped
    return results


def main(argv: list[str] | None = None) -> None:
    """Console entry point ``uav-threat-bench``."""
    run(argv)


if __name__ == "__main__":
    # run the importable module, not this __main__ copy: Ray workers then import run_task and Task by name
    # instead of receiving copies pickled by value
    from baselines.bench.benchmark import main as _main

    _main()
