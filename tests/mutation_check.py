# ruff: noqa: E501  (the mutation table holds source lines verbatim)
"""Mutation check of the rule tests (not collected by pytest): apply each one-line change of ``MUTATIONS`` to
the library in this checkout, run the tests that should catch it, and write the file's own text back.

    PYTHONPATH=$PWD python tests/mutation_check.py [--module NAME ...] [--match TEXT ...] [--list]
                                                   [--out tests/data/mutations.md]

A mutation is caught when its tests fail (any non-zero pytest exit). In a git checkout the script refuses to
start when a file it mutates has uncommitted changes; it restores every file it touched on exit, Ctrl-C
included. The library is mutated in place while it runs, so run it in a scratch copy when you keep working
(``mkdir /tmp/mut && git archive HEAD | tar -x -C /tmp/mut && cd /tmp/mut && PYTHONPATH=$PWD python
tests/mutation_check.py``).
Prints a table per module and the score; ``--out`` writes it as Markdown.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The unmutated text of each file touched, written back after each mutation and on exit.
ORIGINALS: dict[str, str] = {}


@dataclass(frozen=True)
class Mutation:
    module: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    why: str


def m(module, path, old, new, tests, why):
    return Mutation(module, path, old, new, tuple(tests.split()), why)


P = "tests/test_env_properties.py"
S = "tests/test_rules_sensing.py tests/test_threats.py tests/test_threat_options.py tests/test_observation.py"
PM = "tests/test_rules_paper_multi.py"
OR = "tests/test_rules_oracle.py"
IM = "tests/test_rules_imitate.py"
SM = "tests/test_rules_small.py"
R = "tests/test_rules_reactive.py tests/test_dwa.py tests/test_vo.py tests/test_reactive.py"
MUTATIONS = [
    # --- the env's invariants (tests/test_env_properties.py) -------------------------------------------------
    m("env", "uav_threat_env/physics.py", "return max(1, math.ceil(relative_speed * dt / uav_radius))",
      "return 1", P, "one physics sub-step per step: fast UAVs tunnel"),
    m("env", "uav_threat_env/physics.py", "return max(1, math.ceil(relative_speed * dt / uav_radius))",
      "return max(1, math.ceil(relative_speed * dt / (4 * uav_radius)))", P, "sub-steps 4 UAV radii apart"),
    m("env", "uav_threat_env/env.py", "reward = sum(rewards.values())",
      "reward = sum(rewards.values()) - rewards['control']", P, "a term left out of the reward"),
    m("env", "uav_threat_env/env.py", "self.cumulative_reward += reward", "self.cumulative_reward = reward", P,
      "episode return not accumulated"),
    m("env", "uav_threat_env/physics.py",
      "threats = [(i, tuple(self._threat_bodies[i].position), v, r) for i, _, v, r in self._threats]",
      "threats = list(self._threats)", P, "a pickled env's threats restart where they appeared"),
    m("env", "uav_threat_env/physics.py", '        state["_threats"] = threats\n', "", P,
      "pickling keeps no threat positions (same as above, other line)"),
    m("env", "uav_threat_env/env.py", "if not (-1.0 <= accel <= 1.0 and -1.0 <= yaw <= 1.0):",
      "if not (-1.5 <= accel <= 1.0 and -1.0 <= yaw <= 1.0):", P, "an action below -1 accepted"),
    m("env", "uav_threat_env/env.py", 'if a.dtype.kind not in "iuf":', 'if a.dtype.kind not in "iufb":', P,
      "bool actions accepted"),
    m("env", "uav_threat_env/vector.py", "if (np.minimum(path, w - path).min() < cfg.uav_radius + 1e-6):",
      "if (np.minimum(path, w - path).min() < 0.0):", P, "(batched) edge contact only once the centre is outside"),
    m("env", "uav_threat_env/vector.py", "taken = np.where(touched, first + 1, np.where(stepped, substeps, 0))",
      "taken = np.where(touched, first, np.where(stepped, substeps, 0))", P, "(batched) stops a sub-step early"),
    m("env", "uav_threat_env/env.py", "self.physics.add_threat(i, spawn, velocity, schedule.radius[i])",
      "pass", P, "threats never enter the physics: hits unreported"),
    # --- baselines.planners.reactive, dwa, vo (tests/test_rules_reactive.py) ------------------------------------------
    m("reactive", "baselines/planners/reactive.py", "<= reach + view.uav_radius + margin]", "<= reach + margin]", R,
      "discs' reach leaves out the UAV's radius"),
    m("reactive", "baselines/planners/reactive.py", "rows[:, 4] += view.uav_radius + margin", "rows[:, 4] += margin", R,
      "discs not inflated by the UAV's radius"),
    m("reactive", "baselines/planners/reactive.py", "heading = view.uav_heading + dt * np.cumsum(yaw_rates, axis=1)",
      "heading = view.uav_heading + dt * (np.cumsum(yaw_rates, axis=1) - yaw_rates)", R,
      "rollout moves before turning"),
    m("reactive", "baselines/planners/reactive.py", "t = view.dt * np.arange(1, positions.shape[1] + 1)",
      "t = view.dt * np.arange(positions.shape[1])", R, "threats predicted one step early"),
    m("reactive", "baselines/planners/reactive.py", "edge -= view.uav_radius + edge_margin", "edge -= edge_margin", R,
      "the edge not inset by the UAV's radius"),
    m("reactive", "baselines/planners/reactive.py", "target = min(s + lookahead, c.length)", "target = min(lookahead, c.length)",
      R, "look-ahead from the route's start"),
    m("dwa", "baselines/planners/dwa.py", "admissible[retry] = brake_min[retry] >= p.margin",
      "admissible[retry] = False", R, "no braking rollout"),
    m("dwa", "baselines/planners/dwa.py", "stop = max(math.ceil(vr.max() / (a_max * dt)) + 1, steps)",
      "stop = math.ceil(vr.max() / (a_max * dt)) + 1", R, "a stopped UAV not checked until the horizon"),
    m("dwa", "baselines/planners/dwa.py", "vb = np.maximum(vr[:, None] - a_max * dt * np.arange(stop), 0.0)",
      "vb = np.maximum(vr[:, None] - 2 * a_max * dt * np.arange(stop), 0.0)", R, "braking twice as hard"),
    m("dwa", "baselines/planners/dwa.py", "heading = 1.0 - np.abs(wrap(bearing - held_heading[:, -1])) / math.pi",
      "heading = 1.0 - np.abs(wrap(bearing - view.uav_heading)) / math.pi", R, "heading scored at the start"),
    m("dwa", "baselines/planners/dwa.py", "carrot, _ = self.tracker.lookahead_point(view, v_hi * steps * dt + p.lookahead)",
      "carrot, _ = self.tracker.lookahead_point(view, p.lookahead)", R, "carrot not past the longest arc"),
    m("dwa", "baselines/planners/dwa.py", "end = held[:, -1]", "end = held[:, 0]", R, "bearing from the arc's first point"),
    m("dwa", "baselines/planners/dwa.py", "chosen = int(np.argmax(np.maximum(held_min, brake_min)))",
      "chosen = int(np.argmax(held_min))", R, "fallback ignores braking"),
    m("dwa", "baselines/planners/dwa.py", "chosen = int(np.argmax(np.maximum(held_min, brake_min)))",
      "chosen = int(np.argmin(np.maximum(held_min, brake_min)))", R, "fallback takes the worst"),
    m("dwa", "baselines/planners/dwa.py", "-np.abs(v1 - view.cruise_speed))", "v1)", R, "speed term rewards the maximum"),
    m("vo", "baselines/planners/vo.py", "chosen = int(np.argmin(p.penalty_weight / np.maximum(tc, 1e-6) + error))",
      "chosen = int(np.argmin(p.penalty_weight / np.maximum(tc, 1e-6)))", R, "all-blocked choice ignores the error"),
    m("vo", "baselines/planners/vo.py", "chosen = int(np.argmin(p.penalty_weight / np.maximum(tc, 1e-6) + error))",
      "chosen = int(np.argmax(tc))", R, "all-blocked choice: latest contact only"),
    m("vo", "baselines/planners/vo.py", "c.lookahead_time * max(view.uav_speed, view.cruise_speed))",
      "c.lookahead_time * view.cruise_speed)", R, "look-ahead ignores speed"),
    m("vo", "baselines/planners/vo.py", "pref_speed = min(max(math.hypot(*preferred), speed[0]), speed[-1])",
      "pref_speed = math.hypot(*preferred)", R, "preferred speed not clipped to reach"),
    m("vo", "baselines/planners/vo.py", "turn = min(w_max * p.reach_time, math.pi)", "turn = min(w_max * p.horizon, math.pi)",
      R, "headings reachable over the horizon"),
    m("vo", "baselines/planners/vo.py", "speeds = np.concatenate([np.repeat(speed, len(head)), [pref_speed, 0.0]])",
      "speeds = np.concatenate([np.repeat(speed, len(head)), [pref_speed, speed[0]]])", R, "no full stop"),
    # --- uav_threat_env.lidar, threats (tests/test_rules_sensing.py) -----------------------------------------
    m("lidar", "uav_threat_env/lidar.py", "    tcpa = np.maximum(tcpa, 0.0)\n", "", S,
      "a receding threat's time to closest approach negative"),
    m("lidar", "uav_threat_env/lidar.py", "hit = (disc >= 0.0) & (along > 0.0)", "hit = disc >= 0.0", S,
      "circles behind a ray count"),
    m("lidar", "uav_threat_env/lidar.py", "        t = np.where(inside <= 0.0, 0.0, t)\n", "", S,
      "overlap not 0"),
    m("lidar", "uav_threat_env/lidar.py", "reach = circles[:, 2] + uav_radius", "reach = circles[:, 2]", S,
      "ranges to the centre, not the UAV boundary"),
    m("lidar", "uav_threat_env/lidar.py", "order = clearance.argsort(kind=\"stable\")[:count]",
      "order = np.hypot(offset[:, 0], offset[:, 1]).argsort(kind=\"stable\")[:count]", S,
      "nearest by centre distance"),
    m("lidar", "uav_threat_env/lidar.py", "out[: len(order), 0] = np.minimum(tcpa / horizon, 1.0)",
      "out[: len(order), 0] = tcpa / horizon", S, "time slot not saturated"),
    m("lidar", "uav_threat_env/lidar.py", "angles = 2.0 * math.pi * np.arange(n_rays) / n_rays",
      "angles = -2.0 * math.pi * np.arange(n_rays) / n_rays", S, "rays clockwise"),
    m("lidar", "uav_threat_env/lidar.py", "world = directions @ np.array(((c, s), (-s, c)))",
      "world = directions @ np.array(((c, -s), (s, c)))", S, "body frame rotated the wrong way"),
    m("lidar", "uav_threat_env/lidar.py", "np.where(world > 0.0, world_size - uav_radius, uav_radius)",
      "np.where(world > 0.0, world_size, 0.0)", S, "edge not inset by the UAV's radius"),
    m("threats", "uav_threat_env/threats.py", "angle = low if low == high else rng.uniform(low, high)",
      "angle = rng.uniform(low, high)", S, "a fixed crossing angle drawn (default stream changes)"),
    m("threats", "uav_threat_env/threats.py", "side = 1.0 if rng.random() < 0.5 else -1.0",
      "side = 1.0 if rng.random() > 0.5 else -1.0", S, "sides swapped"),
    m("threats", "uav_threat_env/threats.py", "lateral = side * rng.uniform(0.2, 0.6) * (radius + cfg.uav_radius)",
      "lateral = side * rng.uniform(0.2, 0.6) * radius", S, "along offset of the threat's radius only"),
    m("threats", "uav_threat_env/threats.py", 'dynamic.append("along" if rng.random() < 0.5 else "crossing")',
      'dynamic.append("crossing" if rng.random() < 0.5 else "along")', S, "mixed kinds swapped"),
    m("threats", "uav_threat_env/threats.py", "velocity = -spec.speed * (spec.side * normal)",
      "velocity = spec.speed * (spec.side * normal)", S, "perpendicular crossers fly away from the route"),
    m("threats", "uav_threat_env/threats.py", "return meet - velocity * (spec.distance / cruise_speed), velocity",
      "return meet - velocity * (spec.distance / cruise_speed) * 0.9, velocity", S, "threat arrives early"),
    m("threats", "uav_threat_env/threats.py", "- math.sin(spec.angle) * spec.side * normal)",
      "+ math.sin(spec.angle) * spec.side * normal)", S, "angled crossers from the other side"),
    # --- baselines.planners.paper_multi (tests/test_rules_paper_multi.py) ----------------------------------------------
    m("paper_multi", "baselines/planners/paper_multi.py", 'target = self._first_conflict(view, view.uav_radius + self.margin) if new else None',
      'target = self._first_conflict(view, view.uav_radius) if new else None', PM, 'near misses inside the buffer never re-plan'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'target = self._first_conflict(view, view.uav_radius)',
      'target = self._first_conflict(view, view.uav_radius + self.margin)', PM, 'every near miss re-plans, new or not'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'if old is None or np.hypot(*(row[2:4] - old)) > REPLAN_VELOCITY_CHANGE:',
      'if old is None:', PM, 'a changed velocity is not new'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'times = (s - s_here) / view.cruise_speed',
      'times = (s - s_here) / view.uav_speed', PM, 'conflicts timed at the current speed'),
    m("paper_multi", "baselines/planners/paper_multi.py", '                if k[row] < first:',
      '                if True:', PM, 'an obstacle conflict wins over an earlier threat'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'if found is None or np.hypot(*(found[1] - view.uav_position)) <= found[2] + view.uav_radius:',
      'if found is None:', PM, 'plans around a conflict the UAV is on top of'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'ends = [origin + END_FACTOR * s * (centre - origin) for s in self.stretches]',
      'ends = [origin + s * (centre - origin) for s in self.stretches]', PM, "the paper's A at the threat, not 1.5 beyond"),
    m("paper_multi", "baselines/planners/paper_multi.py", 'i = min(int(np.searchsorted(arc, s_c + d)), len(route) - 1)',
      'i = min(int(np.searchsorted(arc, d)), len(route) - 1)', PM, "route ends from the route's start"),
    m("paper_multi", "baselines/planners/paper_multi.py", 'normal = np.array([-tangent[1], tangent[0]]) / max(np.hypot(*tangent), 1e-9)',
      'normal = np.array([tangent[1], -tangent[0]]) / max(np.hypot(*tangent), 1e-9)', PM, 'lateral offsets to the right'),
    m("paper_multi", "baselines/planners/paper_multi.py", '/ END_FACTOR > unit]',
      '/ END_FACTOR > 2 * unit]', PM, 'pruning twice as wide'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'if not self._passes(view, screen, tiers[0]).any():',
      'if True:', PM, "every cluster screened even when the paper's passes"),
    m("paper_multi", "baselines/planners/paper_multi.py", 'chosen = 0 if ok[0].any() else int(np.argmin(np.where(ok, screen[4], np.inf).min(axis=1)))',
      'chosen = int(np.argmin(np.where(ok, screen[4], np.inf).min(axis=1)))', PM, "the paper's cluster not kept"),
    m("paper_multi", "baselines/planners/paper_multi.py", 'chosen = 0 if ok[0].any() else int(np.argmin(np.where(ok, screen[4], np.inf).min(axis=1)))',
      'chosen = 0 if ok[0].any() else int(np.argmax(np.where(ok, screen[4], -np.inf).max(axis=1)))', PM, 'the longest cluster, not the shortest'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'chosen = int(np.argmax(screen[0].max(axis=1)))',
      'chosen = 0', PM, "fallback: the paper's cluster"),
    m("paper_multi", "baselines/planners/paper_multi.py", 'passing = screen[0][chosen] == screen[0][chosen].max()',
      'passing = screen[0][chosen] == screen[0][chosen].min()', PM, 'fallback: the candidate nearest to everything'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'half = buffer + self.clearance / 2',
      'half = buffer + self.clearance', PM, 'no middle tier'),
    m("paper_multi", "baselines/planners/paper_multi.py", '(buffer, -np.inf, False)]',
      '(buffer, buffer, False)]', PM, 'last tier checks the continuation'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'ok = (gap > tier[0]) & (after > tier[1])',
      'ok = gap > tier[0]', PM, 'continuation not screened'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'ok &= (kappa <= self.curvature_limit * view.max_yaw_rate / view.cruise_speed) & (turn <= self.turn_limit)',
      'ok &= turn <= self.turn_limit', PM, 'too-curved candidates pass'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'ok = evaluation.feasible & (evaluation.collision == 0) & passing',
      'ok = evaluation.feasible & (evaluation.collision == 0)', PM, 'choice ignores the screen'),
    m("paper_multi", "baselines/planners/paper_multi.py", '            ok = passing  #',
      '            return evaluation  #', PM, 'no least-bad passing candidate'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'if clearance(view, braking, rows, 0.0).min() >= self.margin:',
      'if False:', PM, 'guard: braking arc ignored'),
    m("paper_multi", "baselines/planners/paper_multi.py", 'vb = np.maximum(speed - view.max_acceleration * dt * np.arange(stop), 0.0)[None]',
      'vb = np.maximum(speed - 0.5 * view.max_acceleration * dt * np.arange(stop), 0.0)[None]', PM, 'guard brakes at half the limit'),
    # --- baselines.bench.oracle (tests/test_rules_oracle.py) ------------------------------------------------------
    m("oracle", "baselines/bench/oracle.py", 'if i and self.limits.react_after_appearance and not node._next_threat:',
      'if False:', OR, 'swerves tried before any threat appeared'),
    m("oracle", "baselines/bench/oracle.py", '            return env.steps  # nothing to react to: no repair',
      '            return 0  # nothing to react to: no repair', OR, 'a failure before any threat is repaired'),
    m("oracle", "baselines/bench/oracle.py", '        return round(appeared[which] / env.config.dt)',
      '        return round(appeared[which] / env.config.dt) - 5', OR, 'branches 5 steps before the appearance'),
    m("oracle", "baselines/bench/oracle.py", 'cuts = [cut for cut in cuts if cut > earliest] + [earliest]',
      'cuts = [cut for cut in cuts if cut > earliest]', OR, 'never branches at the appearance itself'),
    m("oracle", "baselines/bench/oracle.py", 'cuts = [cut for cut in cuts if cut > earliest] + [earliest]',
      'cuts = cuts + [earliest]', OR, 'branches before the appearance'),
    m("oracle", "baselines/bench/oracle.py", 'if result.fail_s > threshold + self.limits.progress:',
      'if result.fail_s > threshold - self.limits.progress:', OR, 'repairs failures that got no further'),
    m("oracle", "baselines/bench/oracle.py", 'for fail_s, i, result in failed[: self.limits.top]:',
      'for fail_s, i, result in failed[: self.limits.top + 1]:', OR, 'one more failure repaired than top'),
    m("oracle", "baselines/bench/oracle.py", '        if depth >= self.limits.max_depth:',
      '        if depth > self.limits.max_depth:', OR, 'one repair deeper than max_depth'),
    m("oracle", "baselines/bench/oracle.py", '            if i == 0 and in_pursuit:',
      '            if False:', OR, 'route-follower repeated at every branch'),
    m("oracle", "baselines/bench/oracle.py", '        if self.rollouts >= self.limits.max_rollouts:',
      '        if self.rollouts > self.limits.max_rollouts:', OR, 'one rollout over the budget'),
    m("oracle", "baselines/bench/oracle.py", '            SearchLimits(max_rollouts=2 * max_rollouts, top=6, backtrack=(2, 4, 6, 8, 10, 15, 20, 30)))',
      '            SearchLimits(max_rollouts=max_rollouts, top=6, backtrack=(2, 4, 6, 8, 10, 15, 20, 30)))', OR, 'wide stage without twice the rollouts'),
    m("oracle", "baselines/bench/oracle.py", 'rollouts, steps = rollouts + solver.rollouts, steps + solver.steps',
      'rollouts, steps = solver.rollouts, steps + solver.steps', OR, "stages' rollouts not summed"),
    m("oracle", "baselines/bench/oracle.py", '    for yaw, steps in ((0.5, 10), (1.0, 10), (1.0, 5), (0.5, 20), (1.0, 20)):',
      '    for yaw, steps in ((1.0, 10), (0.5, 10), (1.0, 5), (0.5, 20), (1.0, 20)):', OR, 'harder swerves first'),
    m("oracle", "baselines/bench/oracle.py", 'shares = {status: sum(r["status"] == status for r in group) / n for status in STATUSES}',
      'shares = {status: sum(r["status"] == status for r in group) / len(rows) for status in STATUSES}', OR, 'shares over all suites'),
    # --- train.imitate (tests/test_rules_imitate.py) --------------------------------------------------------
    m("imitate", "train/imitate.py", 'action = label if rng.random() < beta else act(self.obs)',
      'action = label if rng.random() > beta else act(self.obs)', IM, 'the learner flies with probability beta'),
    m("imitate", "train/imitate.py", 'new_obs, new_labels = stream.collect(act, steps, 0.5 ** i, rng)',
      'new_obs, new_labels = stream.collect(act, steps, 0.5 ** (i + 1), rng)', IM, 'the learner already mixed in at iteration 0'),
    m("imitate", "train/imitate.py", 'observations, labels = np.concatenate([observations, new_obs]), np.concatenate([labels, new_labels])',
      'observations, labels = new_obs, new_labels', IM, 'dataset not aggregated'),
    m("imitate", "train/imitate.py", '"eval_success_rate": float(np.mean(successes))}',
      '"eval_success_rate": float(np.mean(successes[-1:]))}', IM, 'success rate of the last episode only'),
    m("imitate", "train/imitate.py", 'successes.append(float(local["info"].get("is_success", False)))',
      'successes.append(float(local["done"]))', IM, 'every finished episode a success'),
    m("imitate", "train/imitate.py", '    eval_env.env_method("rewind")\n',
      '', IM, 'evaluation not rewound'),
    m("imitate", "train/imitate.py", 'for key, value in zip(log, (len(observations), returns, lengths, successes)):',
      'for key, value in zip(log, (len(new_obs), returns, lengths, successes)):', IM, 'timesteps of the iteration, not cumulative'),
    m("imitate", "train/imitate.py", 'self.obs, self.episodes = None, self.episodes + 1',
      'self.obs, self.episodes = None, self.episodes', IM, 'episodes not counted'),
    m("imitate", "train/imitate.py", '        venv.obs_rms.update(new_obs.astype(np.float64))\n',
      '', IM, 'observation statistics not refitted'),
    # --- benchmark, ray_backend, seed_stats, model (tests/test_rules_small.py) ------------------------------
    m('benchmark', 'baselines/bench/benchmark.py', 'centre = (p + z * z / (2 * n)) / (1 + z * z / n)',
      'centre = (p + z * z / (2 * n)) / (1 + z * z)', SM, "Wilson centre's denominator"),
    m('benchmark', 'baselines/bench/benchmark.py', 'low = np.where(counts == 0, 0.0, np.maximum(0.0, centre - half))',
      'low = np.maximum(0.0, centre - half)', SM, 'low bound not exactly 0 at no successes'),
    m('benchmark', 'baselines/bench/benchmark.py', 'for lo in range(0, episodes, chunk):',
      'for lo in range(0, episodes - 1, chunk):', SM, 'last chunk dropped'),
    m('benchmark', 'baselines/bench/benchmark.py', '"curvature_sq": float(np.sum(kappa ** 2 * ds)),',
      '"curvature_sq": float(np.sum(kappa ** 2)),', SM, '∫κ² without ds'),
    m('benchmark', 'baselines/bench/benchmark.py', '"obstacle_boundary_collision_rate": sum(r["collision"] in ("obstacle", "boundary") for r in group) / n,',
      '"obstacle_boundary_collision_rate": sum(r["collision"] == "obstacle" for r in group) / n,', SM, 'boundary collisions not counted'),
    m('benchmark', 'baselines/bench/benchmark.py', '"complete": requested is None or n == requested,',
      '"complete": requested is None or n >= 1,', SM, 'incomplete groups marked complete'),
    m('ray_backend', 'baselines/bench/ray_backend.py', 'if path.is_file() and path.stat().st_size == len(data):',
      'if path.is_file():', SM, 'a truncated copy is kept'),
    m('ray_backend', 'baselines/bench/ray_backend.py', '            spec += f":{folder / self.spec_stats}"',
      '            spec += f":{self.spec_stats}"', SM, 'spec statistics path not in the folder'),
    m('ray_backend', 'baselines/bench/ray_backend.py', 'if not sep or not host or not port.isdigit() or address.startswith("ray://"):',
      'if not sep or not host or not port.isdigit():', SM, 'ray:// addresses probed'),
    m('seed_stats', 'train/seed_stats.py', '("iqm", lambda v, axis: stats.trim_mean(v, 0.25, axis=axis))',
      '("iqm", lambda v, axis: stats.trim_mean(v, 0.1, axis=axis))', SM, 'IQM trims 10 %'),
    m('seed_stats', 'train/seed_stats.py', '"collision_rate": round(float(np.mean([row["outcome"] == "collision" for row in rows])), 4),',
      '"collision_rate": round(float(np.mean([row["outcome"] != "success" for row in rows])), 4),', SM, 'timeouts counted as collisions'),
    m('seed_stats', 'train/seed_stats.py', 'for (policy, suite), rows in sorted(groups.items(), key=lambda item: (models[item[0][0]], suite_order[item[0][1]])):',
      'for (policy, suite), rows in groups.items():', SM, 'rows in episode order'),
    m('seed_stats', 'train/seed_stats.py', 'if len(matrix) < 2 and episodes is None:',
      'if False:', SM, 'one seed bootstrapped'),
    m('seed_stats', 'train/seed_stats.py', 'spec, sep, rest = text.rpartition("=")',
      'spec, sep, rest = text.partition("=")', SM, 'spec split at the first ='),
    m('model', 'train/model.py', 'return LinearSchedule(float(value[4:]), 0.0, 1.0)',
      'return LinearSchedule(float(value[4:]), 0.0, 0.5)', SM, 'schedule reaches 0 half-way'),
    m('model', 'train/model.py', 'value = NormalActionNoise(np.zeros(action_shape), sigma * np.ones(action_shape))',
      'value = NormalActionNoise(np.zeros(action_shape), np.ones(action_shape))', SM, 'noise sigma ignored'),
    m('model', 'train/model.py', 'elif key == "train_freq" and isinstance(value, list):',
      'elif key == "train_freq" and isinstance(value, tuple):', SM, 'train_freq lists stay lists'),
    m('model', 'train/model.py', '"gelu": nn.GELU, "silu": nn.SiLU}[kwargs["activation_fn"]]',
      '"gelu": nn.GELU, "silu": nn.ReLU}[kwargs["activation_fn"]]', SM, 'silu built as ReLU'),
]


def dirty(paths: set[str]) -> list[str]:
    """Files of ``paths`` with uncommitted changes (none outside a git checkout, e.g. a scratch copy)."""
    if not (ROOT / ".git").exists():
        return []
    out = subprocess.run(["git", "status", "--porcelain", "--", *sorted(paths)], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    return [line[3:] for line in out.splitlines()]


def run(mutation: Mutation, timeout: float) -> tuple[str, float]:
    """'caught', 'survived', 'timeout' or 'not applicable' (the old text is not in the file exactly once)."""
    path = ROOT / mutation.path
    text = ORIGINALS.setdefault(mutation.path, path.read_text())
    if text.count(mutation.old) != 1:
        return "not applicable", 0.0
    path.write_text(text.replace(mutation.old, mutation.new))
    start = time.perf_counter()
    try:
        result = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                                 *mutation.tests], cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                                env={**os.environ, "HYPOTHESIS_PROFILE": "mutation"})
        status = "caught" if result.returncode != 0 else "survived"
    except subprocess.TimeoutExpired:
        status = "timeout"
    finally:
        path.write_text(text)
    return status, time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--module", action="append", help="only these modules (repeatable)")
    parser.add_argument("--match", action="append", help="only mutations whose description holds this text")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per mutation's test run")
    parser.add_argument("--out", type=Path, help="write the results as a Markdown table")
    args = parser.parse_args(argv)
    chosen = [x for x in MUTATIONS if (not args.module or x.module in args.module)
              and (not args.match or any(text in x.why for text in args.match))]
    if args.module and not chosen:
        modules = sorted({x.module for x in MUTATIONS})
        parser.error(f"no mutations for {args.module}; modules: {', '.join(modules)}")
    if args.list:
        for x in chosen:
            print(f"{x.module:14} {x.path}: {x.why}")
        return 0
    touched = {x.path for x in chosen}
    if dirty(touched):
        parser.error(f"uncommitted changes in {', '.join(dirty(touched))}: commit or stash them first")
    rows = []
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # restore the files on kill too
    try:
        for k, x in enumerate(chosen, 1):
            status, seconds = run(x, args.timeout)
            rows.append((x, status))
            print(f"[{k}/{len(chosen)}] {status:14} {seconds:6.1f}s  {x.module}: {x.why}", flush=True)
    finally:
        for path, text in ORIGINALS.items():
            (ROOT / path).write_text(text)
    lines = ["| module | tried | caught | survived |", "|---|---|---|---|"]
    for module in dict.fromkeys(x.module for x, _ in rows):
        got = [s for x, s in rows if x.module == module and s != "not applicable"]
        lines.append(f"| {module} | {len(got)} | {got.count('caught')} | {len(got) - got.count('caught')} |")
    lines += ["", "| module | file | change | why | result |", "|---|---|---|---|---|"]
    for x, status in rows:
        change = f"`{x.old.strip()}` → `{x.new.strip() or '(deleted)'}`".replace("|", "\\|").replace("\n", " ")
        lines.append(f"| {x.module} | {x.path} | {change} | {x.why} | {status} |")
    report = "\n".join(lines)
    print(report)
    if args.out:
        args.out.write_text("# Mutation check\n\nMeasured by `PYTHONPATH=$PWD python tests/mutation_check.py "
                            f"--out {args.out}`.\n\n{report}\n")
    return 0 if all(s in ("caught", "not applicable") for _, s in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
