"""Feasibility oracles: does *some* flight reach the goal in a suite's episode? NOT policies.

    python -m baselines.bench.oracle [--suites crossing,fast,...] [--episodes N]
                               [--oracles oracle-foresight,oracle-causal] [--workers K] [--out DIR]
                               [--seed-offset S] [--split test|validation|train] [--max-rollouts R]

They answer whether an episode can be solved, so that a planner's failures on a suite are the planner's and
not impossible scenes. Both search by simulation on copies of the env (``copy.deepcopy(env.unwrapped)``) and
read the UAV's state from the env's internals (``physics``, ``route_s``, ``steps``), which no policy may:

* ``oracle-foresight`` (``search``) knows the future: a copy holds the whole threat schedule, so a rollout
  meets the threats that have not appeared yet, where and when they will appear, and the search keeps the
  manoeuvres that miss them. Its feasible share bounds what is solvable *with foreknowledge*.
* ``oracle-causal`` (``causal_search``) does not: at each node it searches a copy in which no further threat
  appears, flies what it finds until a new threat appears, keeps that flight (no backtracking past an
  appearance) and searches again. It is itself a causal planner (with an exact model of the threats it has
  seen), so its feasible share is a lower bound on what causal planning can solve. Its ``infeasible`` means
  that its own first choice led where the next threat could not be escaped, not that no causal flight exists:
  of the five test episodes of crossing-v1 and fast-v1 (30 each) it calls infeasible, dwa flies three.

The search (rollout and repair, depth first):

* a *rollout* from a saved state flies one ``Maneuver`` — a constant (acceleration, yaw rate) command for a
  while, then pure pursuit of the route at cruise speed — until the goal, a collision or the time limit;
  the plain route-follower is the maneuver of length 0, tried first;
* a rollout that fails is *repaired*: states a few steps before its failure (``SearchLimits.backtrack``) become
  new nodes, from which every maneuver is rolled out again (depth first, the rollouts that got furthest
  along the route first); a node's rollouts are kept only if they fail further along the route than the
  rollout it was cut from (by ``SearchLimits.progress`` m), so the tree is finite;
* a repair branches no earlier than the threat it dodges appeared (``SearchLimits.react_after_appearance``;
  the first threat's appearance for a failure on an obstacle or the map edge): it does not leave the route
  before a threat exists (a threat crossing the UAV's way at a low angle may appear close to contact). The
  foresight oracle's branches are still screened against the threats still to appear; the causal one's not;
* a solution is replayed from the episode's start before it counts;
* the search runs in two stages (``stages()``): the narrow tree, then, where it found no flight, a wider one.

Each episode ends ``feasible`` (a flight reaches the goal; replayed), ``infeasible`` (the whole tree was
searched without one) or ``unknown`` (``SearchLimits.max_rollouts`` reached first), as the last stage left it.
The tree is finite — these maneuvers, these branch points — so ``infeasible`` means no flight of this family,
not a proof: the feasible share is a lower bound on the share of solvable episodes.

Writes ``DIR/oracle.csv`` (one row per episode: status, rollouts, simulated steps, search depth, seconds)
atomically and prints the feasible / infeasible / unknown share per suite. Bad input exits with status 2
before any work; Ctrl-C writes the episodes finished so far and exits with status 130.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import copy
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import uav_threat_env  # noqa: F401
from baselines.bench.benchmark import (
    BenchmarkError,
    _ignore_sigint,
    add_split_option,
    available_cpus,
    check_out,
    parse_suites,
    write_csv,
)
from baselines.bench.suites import SUITES, get_suite
from baselines.planners.control import PurePursuit
from uav_threat_env import ENV_ID
from uav_threat_env.route import arc_lengths

STATUSES = ("feasible", "infeasible", "unknown")
COLUMNS = ("oracle", "suite", "episode", "seed", "status", "rollouts", "steps", "depth", "seconds")


@dataclass(frozen=True)
class Maneuver:
    """A constant normalised command (``accel``, ``yaw``) for ``steps`` env steps, then pure pursuit."""

    accel: float
    yaw: float
    steps: int


def _maneuvers() -> tuple[Maneuver, ...]:
    """The route-follower first, then swerves, speed changes and both, gentlest first."""
    out = [Maneuver(0.0, 0.0, 0)]
    for yaw, steps in ((0.5, 10), (1.0, 10), (1.0, 5), (0.5, 20), (1.0, 20)):
        out += [Maneuver(0.0, yaw, steps), Maneuver(0.0, -yaw, steps)]
    out += [Maneuver(a, 0.0, n) for a in (-1.0, 1.0) for n in (10, 20)]
    for yaw, steps in ((1.0, 10), (0.5, 20), (1.0, 5)):
        out += [Maneuver(a, y, steps) for a in (-1.0, 1.0) for y in (yaw, -yaw)]
    return tuple(out)


MANEUVERS = _maneuvers()


@dataclass(frozen=True)
class SearchLimits:
    """Bounds of the search tree and of its cost."""

    max_rollouts: int = 1000
    """Rollouts allowed per episode; reaching it makes the episode ``unknown``."""
    backtrack: tuple[int, ...] = (5, 10, 15, 20, 30)
    """Branch points of a failed rollout: this many steps before its failure."""
    top: int = 3
    """Failed rollouts of a node that are repaired (those that got furthest)."""
    progress: float = 1.0
    """A repaired node's rollouts count only if they fail this much further along the route (m)."""
    max_depth: int = 12
    """Repairs stacked on one another."""
    react_after_appearance: bool = True
    """A repair branches only once the threat it dodges has appeared, as a planner must (it still knows the
    threats' whole future, including those not yet appeared). False lets it move before threats appear."""
    maneuvers: tuple[Maneuver, ...] = MANEUVERS

    def __post_init__(self) -> None:
        if self.max_rollouts < 1 or self.top < 1 or self.max_depth < 0 or self.progress < 0:
            raise ValueError(f"SearchLimits needs max_rollouts >= 1, top >= 1, max_depth >= 0, progress >= 0; got "
                             f"{self.max_rollouts}, {self.top}, {self.max_depth}, {self.progress}")
        if not self.backtrack or min(self.backtrack) < 1:
            raise ValueError(f"SearchLimits.backtrack must be steps >= 1, got {self.backtrack}")
        if not self.maneuvers or self.maneuvers[0].steps != 0:
            raise ValueError("SearchLimits.maneuvers must start with the route-follower, Maneuver(0, 0, 0)")


@dataclass(frozen=True)
class Result:
    """The oracle's answer for one episode."""

    status: str
    """One of ``STATUSES``."""
    rollouts: int
    steps: int
    """Env steps simulated, replay included."""
    depth: int
    """Repairs in the solution (feasible), else -1."""
    actions: tuple = ()
    """The solution's actions from the episode's start (feasible only)."""
    flown: tuple = ()
    """``causal_search`` only: the actions it committed from the episode's start, up to where it stopped (the
    solution when feasible)."""


@dataclass
class _Rollout:
    actions: list
    success: bool
    fail_s: float
    """Route progress where it failed (m); inf on success."""
    earliest: int = 0
    """Env step from which a repair may branch: the appearance of the threat it hit, else of the first."""


class _BudgetSpent(Exception):
    pass


class _Search:
    """One episode's search: rollouts and repairs from copies of the env at its start, counted against the cap."""

    def __init__(self, env, max_steps: int, limits: SearchLimits) -> None:
        self.env = env
        self.max_steps = max_steps
        self.limits = limits
        self.rollouts = 0
        self.steps = 0
        self.seen: set = set()
        cfg = env.config
        self._command = (cfg.cruise_speed, cfg.max_acceleration, cfg.max_yaw_rate)
        self._route = env.world.route.points
        self._arc = arc_lengths(self._route)

    def rollout(self, start, maneuver: Maneuver) -> _Rollout:
        """``maneuver`` flown in a copy of ``start`` until goal, collision or the time limit."""
        if self.rollouts >= self.limits.max_rollouts:
            raise _BudgetSpent
        self.rollouts += 1
        env = copy.deepcopy(start)
        pursuit = PurePursuit()
        pursuit.set_path(self._route, self._arc)
        cruise, accel_max, yaw_max = self._command
        actions = []
        while env.steps < self.max_steps:
            if len(actions) < maneuver.steps:
                action = np.array([maneuver.accel, maneuver.yaw])
            else:
                physics = env.physics
                action = pursuit.action(np.asarray(physics.position), physics.heading, physics.speed, cruise,
                                        accel_max, yaw_max)
            _, _, terminated, _, info = env.step(action)
            self.steps += 1
            actions.append(action)
            if terminated:
                if info["is_success"]:
                    return _Rollout(actions, True, math.inf)
                break
        return _Rollout(actions, False, float(env.route_s), self._earliest(env))

    def _earliest(self, env) -> int:
        """The step a repair of this failure may start from: with ``react_after_appearance``, when the threat
        that was hit appeared (the first threat for any other failure); else the episode's start."""
        appeared = env.appear_time[: env._next_threat]
        if not self.limits.react_after_appearance:
            return 0
        if not len(appeared):
            return env.steps  # nothing to react to: no repair
        which = 0
        if env.physics.contact == "threat":
            states = env.threat_states()
            gap = np.hypot(*(states[:, :2] - np.asarray(env.physics.position)).T) - states[:, 4]
            which = int(np.argmin(gap))
        return round(appeared[which] / env.config.dt)

    def replay(self, start, actions):
        """A copy of ``start`` after ``actions``, and the last step's info."""
        env = copy.deepcopy(start)
        info = None
        for action in actions:
            info = env.step(action)[4]
            self.steps += 1
        return env, info

    def _key(self, env) -> tuple:
        x, y = env.physics.position
        return (env.steps, round(x / 0.5), round(y / 0.5), round(env.physics.heading / 0.15),
                round(env.physics.speed / 0.5))

    def solve(self, node, threshold: float, depth: int, in_pursuit: bool = False) -> tuple[list, int] | None:
        """Actions from ``node`` to the goal and the repairs they took, or None when the subtree has none.
        ``in_pursuit``: the node was cut from a rollout already following the route, which the route-follower
        from here would only repeat."""
        failed = []
        for i, maneuver in enumerate(self.limits.maneuvers):
            if i == 0 and in_pursuit:
                continue
            if i and self.limits.react_after_appearance and not node._next_threat:
                break  # nothing has appeared yet: only the route-follower
            result = self.rollout(node, maneuver)
            if result.success:
                return result.actions, depth
            if result.fail_s > threshold + self.limits.progress:
                failed.append((result.fail_s, i, result))
        if depth >= self.limits.max_depth:
            return None
        failed.sort(key=lambda item: (-item[0], item[1]))
        for fail_s, i, result in failed[: self.limits.top]:
            in_pursuit_from = self.limits.maneuvers[i].steps
            earliest = result.earliest - node.steps
            cuts = [len(result.actions) - back for back in self.limits.backtrack]
            cuts = [cut for cut in cuts if cut > earliest] + [earliest]
            for cut in cuts:
                if cut <= 0 or cut >= len(result.actions):
                    continue
                child, _ = self.replay(node, result.actions[:cut])
                key = self._key(child)
                if key in self.seen:
                    continue
                self.seen.add(key)
                found = self.solve(child, fail_s, depth + 1, in_pursuit=cut >= in_pursuit_from)
                if found is not None:
                    return result.actions[:cut] + found[0], found[1]
        return None


def stages(max_rollouts: int = SearchLimits.max_rollouts) -> tuple[SearchLimits, ...]:
    """The default search: the narrow tree with ``max_rollouts``, then, where it found no flight, a wider one
    (6 rollouts repaired per node, branch points 2-30 steps back) with twice the rollouts. The wide tree holds
    the narrow one but, searched depth first, can spend its rollouts before reaching a flight the narrow one
    finds, so both run."""
    return (SearchLimits(max_rollouts=max_rollouts),
            SearchLimits(max_rollouts=2 * max_rollouts, top=6, backtrack=(2, 4, 6, 8, 10, 15, 20, 30)))


def _stage_list(limits: SearchLimits | tuple[SearchLimits, ...] | None) -> tuple[SearchLimits, ...]:
    """``limits`` as the stages to try in turn: one search, several, or ``stages()`` for None."""
    return stages() if limits is None else (limits,) if isinstance(limits, SearchLimits) else tuple(limits)


def _staged_search(start, node, max_steps: float, stage_list: tuple[SearchLimits, ...]):
    """The stages of ``stage_list`` searched in turn from ``node`` (rollouts counted from the episode ``start``)
    until one finds a flight: ``(found, status, rollouts, steps)``, ``found`` the ``(actions, repairs)`` of
    ``_Search.solve`` or None, ``status`` "feasible" or, when none found, the last stage's ("unknown" when it ran
    out of rollouts, else "infeasible"); rollouts and simulated steps summed over the stages run."""
    rollouts = steps = 0
    status = "unknown"
    for stage in stage_list:
        solver = _Search(start, max_steps, stage)
        try:
            found = solver.solve(node, -math.inf, 0)
        except _BudgetSpent:
            found, status = None, "unknown"
        else:
            status = "infeasible"
        rollouts, steps = rollouts + solver.rollouts, steps + solver.steps
        if found is not None:
            return found, "feasible", rollouts, steps
    return None, status, rollouts, steps


def search(env: gym.Env, limits: SearchLimits | tuple[SearchLimits, ...] | None = None) -> Result:
    """Whether the episode ``env`` was just reset to can reach the goal (the env itself is not stepped).
    ``limits``: one search, or several tried in turn until one finds a flight (the last one's status
    otherwise; rollouts and steps summed); None is ``stages()``."""
    start = env.unwrapped
    if start.steps != 0:
        raise ValueError(f"search needs an env just reset, this one has taken {start.steps} steps")
    max_steps = env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else math.inf
    stage_list = _stage_list(limits)
    found, status, rollouts, steps = _staged_search(start, start, max_steps, stage_list)
    if found is None:
        return Result(status, rollouts, steps, -1)
    actions, depth = found
    _, info = _Search(start, max_steps, stage_list[0]).replay(start, actions)
    if not (info and info["is_success"]):
        raise RuntimeError("the oracle's solution does not reach the goal when replayed: the env is not "
                           "deterministic under deepcopy")
    return Result("feasible", rollouts, steps + len(actions), depth, tuple(map(tuple, actions)))


def _blind(env):
    """A copy of ``env`` in which no threat appears after this step: the world as a planner here knows it (the
    threats that have appeared, moving on as they do; none of those still to come)."""
    belief = copy.deepcopy(env)
    belief._next_trigger = math.inf  # the env's next trigger never fires: its later threats never appear
    return belief


def causal_search(env: gym.Env, limits: SearchLimits | tuple[SearchLimits, ...] | None = None) -> Result:
    """``search`` without foresight (``oracle-causal``): from each node it searches a copy of the world holding
    only the threats that have appeared (``_blind``), flies the flight it finds until a new threat appears,
    keeps every action up to that appearance (no backtracking past it) and searches again from there. It still
    knows the appeared threats' motion exactly (they move at constant velocity) and may try many manoeuvres
    in simulation: a causal planner itself, one choice per stretch between appearances, so ``feasible`` is a
    flight causal planning finds and ``infeasible`` only that this planner's choices found none (module
    docstring). The env is not stepped."""
    start = env.unwrapped
    if start.steps != 0:
        raise ValueError(f"causal_search needs an env just reset, this one has taken {start.steps} steps")
    max_steps = env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else math.inf
    stage_list = _stage_list(limits)
    state = copy.deepcopy(start)  # the flight so far, in the world as it is
    committed: list = []
    rollouts = steps = depth = 0
    while True:
        found, status, spent, simulated = _staged_search(start, _blind(state), max_steps, stage_list)
        rollouts, steps = rollouts + spent, steps + simulated
        flown = tuple(map(tuple, committed))
        if found is None:
            return Result(status, rollouts, steps, -1, flown=flown)
        actions, repairs = found
        depth += repairs
        known = state._next_threat
        for action in actions:
            _, _, terminated, _, info = state.step(action)
            steps += 1
            committed.append(action)
            if terminated or state._next_threat > known:
                break
        if terminated:
            if not info["is_success"]:  # hit by a threat as it appeared: nothing left to search
                return Result("infeasible", rollouts, steps, -1, flown=tuple(map(tuple, committed)))
            replayed, info = _Search(start, max_steps, stage_list[0]).replay(start, committed)
            if not (info and info["is_success"]):
                raise RuntimeError("the causal oracle's flight does not reach the goal when replayed: the env is "
                                   "not deterministic under deepcopy")
            flown = tuple(map(tuple, committed))
            return Result("feasible", rollouts, steps + len(committed), depth, flown, flown)
        if state.steps >= max_steps:
            return Result("infeasible", rollouts, steps, -1, flown=tuple(map(tuple, committed)))


#: The oracles, named for what they know: the whole threat schedule, or only the threats already appeared.
ORACLES = {"oracle-foresight": search, "oracle-causal": causal_search}


def run_episode(suite_name: str, episode: int, seed: int, limits=None, oracle: str = "oracle-foresight") -> dict:
    """One suite episode through ``oracle`` (one of ``ORACLES``); its ``COLUMNS`` row."""
    suite = get_suite(suite_name)
    env = gym.make(ENV_ID, **suite.env_kwargs(episode))
    env.reset(seed=seed)
    t0 = time.perf_counter()
    result = ORACLES[oracle](env, limits)
    seconds = time.perf_counter() - t0
    env.close()
    return {"oracle": oracle, "suite": suite.versioned_name, "episode": episode, "seed": seed,
            "status": result.status, "rollouts": result.rollouts, "steps": result.steps, "depth": result.depth,
            "seconds": seconds}


def _run_batch(batch: list[tuple[str, int, int, str]], limits) -> list[dict]:
    return [run_episode(name, episode, seed, limits, oracle) for name, episode, seed, oracle in batch]


def summary(rows: list[dict]) -> list[dict]:
    """Per (oracle, suite), in first-appearance order: episodes, the share of each status, mean seconds per
    episode."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row.get("oracle", "oracle-foresight"), row["suite"]), []).append(row)
    out = []
    for (oracle, name), group in groups.items():
        n = len(group)
        shares = {status: sum(r["status"] == status for r in group) / n for status in STATUSES}
        out.append({"oracle": oracle, "suite": name, "episodes": n, **shares,
                    "seconds_mean": float(np.mean([r["seconds"] for r in group])),
                    "seconds_max": float(np.max([r["seconds"] for r in group]))})
    return out


def markdown(results: list[dict]) -> str:
    lines = ["| oracle | suite | episodes | feasible | infeasible | unknown | s per episode (mean / max) |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['oracle']} | {r['suite']} | {r['episodes']} | {r['feasible']:.2f} | "
                     f"{r['infeasible']:.2f} | {r['unknown']:.2f} | {r['seconds_mean']:.2f} / {r['seconds_max']:.1f} |")
    return "\n".join(lines)


def run_oracle(suites: list[str], episodes: int, workers: int = 1, seed_offset: int = 0,
               limits=None, rows: list[dict] | None = None, split: str = "test",
               oracles: tuple[str, ...] = ("oracle-foresight",)) -> list[dict]:
    """Every episode's row per oracle of ``oracles`` (the suites' ``split`` seeds), sorted by (oracle order, suite
    order, episode); on Ctrl-C or an exception the finished ones are in ``rows`` (when given) before it
    propagates."""
    rows = [] if rows is None else rows
    jobs = [(name, i, seed, oracle) for oracle in oracles for name in suites
            for i, seed in enumerate(get_suite(name).seeds(episodes, seed_offset, split))]
    order = {(oracle, get_suite(name).versioned_name): (k, j)
             for k, oracle in enumerate(oracles) for j, name in enumerate(suites)}
    try:
        if workers == 1:
            for name, episode, seed, oracle in jobs:
                rows.append(run_episode(name, episode, seed, limits, oracle))
        else:
            import multiprocessing

            batches = [jobs[i : i + 5] for i in range(0, len(jobs), 5)]
            with concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                                        initializer=_ignore_sigint) as pool:
                futures = [pool.submit(_run_batch, batch, limits) for batch in batches]
                try:
                    for future in concurrent.futures.as_completed(futures):
                        rows.extend(future.result())
                except BaseException:
                    for future in futures:
                        future.cancel()
                    raise
    finally:
        rows.sort(key=lambda r: (*order[r["oracle"], r["suite"]], r["episode"]))
    return rows


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m baselines.bench.oracle", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suites", default="crossing,fast,dense,multi", help="comma-separated: " + ", ".join(SUITES))
    parser.add_argument("--episodes", type=int, default=100, help="episodes per suite (>= 1)")
    parser.add_argument("--oracles", default=",".join(ORACLES),
                        help=f"comma-separated: {', '.join(ORACLES)} (default both: foresight knows every threat's "
                             "future, causal only the threats already appeared)")
    parser.add_argument("--workers", type=int, default=1, help="processes (>= 1, at most the CPUs available)")
    parser.add_argument("--out", type=Path, default=Path("bench/out/oracle"), help="output folder")
    parser.add_argument("--seed-offset", type=int, default=0, help="skip this many seeds of each suite")
    add_split_option(parser)
    parser.add_argument("--max-rollouts", type=int, default=SearchLimits.max_rollouts,
                        help="rollouts of the narrow search (the wide one gets twice as many) before an episode "
                             "is 'unknown' (>= 1)")
    args = parser.parse_args(argv)
    try:
        if args.episodes < 1:
            raise BenchmarkError(f"--episodes must be >= 1, got {args.episodes}")
        if not 1 <= args.workers <= available_cpus():
            raise BenchmarkError(f"--workers must be in [1, {available_cpus()}] (the CPUs available), "
                                 f"got {args.workers}")
        if args.max_rollouts < 1:
            raise BenchmarkError(f"--max-rollouts must be >= 1, got {args.max_rollouts}")
        args.suites = parse_suites(args.suites, args.episodes, args.seed_offset, args.split)
        args.oracles = tuple(o for o in args.oracles.split(",") if o)
        unknown = [o for o in args.oracles if o not in ORACLES] or ([] if args.oracles else [""])
        if unknown:
            raise BenchmarkError(f"unknown oracle {unknown[0]!r}; valid: {', '.join(ORACLES)}")
        check_out(args.out)
    except BenchmarkError as error:
        parser.error(str(error))  # prints usage and the message, exits with status 2
    return args


def main(argv: list[str] | None = None) -> list[dict]:
    """Parse, search every episode, write ``oracle.csv``, print the shares; returns the per-suite summary."""
    args = parse_args(argv)
    rows: list[dict] = []
    start = time.perf_counter()
    stopped: BaseException | None = None
    try:
        run_oracle(args.suites, args.episodes, args.workers, args.seed_offset,
                   stages(args.max_rollouts), rows, args.split, args.oracles)
    except (KeyboardInterrupt, Exception) as error:
        stopped = error
    write_csv(args.out / "oracle.csv", rows, COLUMNS)
    results = summary(rows)
    print(markdown(results))
    total = len(args.oracles) * len(args.suites) * args.episodes
    print(f"\n{len(rows)} of {total} episodes in {time.perf_counter() - start:.1f} s; wrote {args.out}/oracle.csv")
    if isinstance(stopped, KeyboardInterrupt):
        print(f"python -m baselines.bench.oracle: interrupted; {args.out}/oracle.csv has the {len(rows)} episodes "
              "finished", file=sys.stderr)
        raise SystemExit(130)
    if stopped is not None:
        raise stopped
    return results


if __name__ == "__main__":
    main()
