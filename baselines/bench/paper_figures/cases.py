"""The numbers behind the paper's figures and Table 1: the cases, their evaluations and flights, the cluster panels.

Owns every computed value; nothing here draws or writes prose (``plots`` draws, ``report`` writes).

What is computed, and how
-------------------------
* Cluster plots (Figs. 1-6) come straight from ``baselines.planners.paper`` (eqs. (1), (2), (7)) in the paper's
  10 × 10 units, threat radius ``CLUSTER_RADIUS``, ω ∈ [-2, 2] / [-4, 4] step 0.5.
* The cost charts (Figs. 9-11, 14, 15, 19, 24), the rendered paths (Figs. 23, 25) and Table 1 use the
  env's paper presets: ``gym.make("UAVSuddenThreat-v0", scenario=...)``, ``reset(seed=0)``, fly
  ``RouteFollowPolicy`` until every threat has appeared (``episode_log().appear_times``), then call what the policy
  calls: ``ClusterPilot(n_candidates, parameters=CostParameters(moving_threats=...)).pending(view)``.
  ``PaperSplinePolicy`` is then flown through the whole episode to check that it makes the same choice
  and to measure how close it really passes the moving threat.
* Candidate order: the paper numbers candidates "from top to bottom" with the UAV flying left to right,
  i.e. from the UAV's left to its right. We do the same: ``r_1`` is the largest ω (farthest left),
  ``r_N`` the smallest; the evaluation's 0-based index ``k`` is ``r_{N-k}``.
* Cases: 1-4 = Fig. 8 / 23 a-d = (map 1, 9), (map 1, 17), (map 2, 9), (map 2, 17) (Fig. 11's text fixes
  a, c = 9 candidates). The eight dynamic cases a-h (Fig. 18) follow the text's only constraints (Fig. 25
  a and c are case 1 with the moving threat on different sides; Fig. 19a has it on the left):
  a, b = cases 1, 2 left; c, d = cases 1, 2 right; e, f = cases 3, 4 left; g, h = cases 3, 4 right.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import uav_threat_env  # noqa: F401  (registers UAVSuddenThreat-v0)
from baselines.agents.policies import RouteFollowPolicy
from baselines.planners import paper
from baselines.planners.paper import ClusterPilot
from baselines.planners.paper_policy import PaperSplinePolicy
from uav_threat_env import ENV_ID, MAX_EPISODE_STEPS
from uav_threat_env.scenarios import SCENARIOS

SEED = 0
VARIANTS = ("current", "predicted")
"""``moving_threats`` of ``paper.CostParameters``: the paper's literal R (moving threats at their current
position) and our extension (tested in space-time), which the ``paper`` policy uses."""
VARIANT_LABEL = {"current": "paper R (current)", "predicted": "ours (predicted)"}
MAX_STEPS = MAX_EPISODE_STEPS
"""Safety stop for the route-follower and the flown episodes (the env's time limit)."""

# ------------------------------------------------------------------------------------------- the cases


@dataclass(frozen=True)
class Case:
    """One of the paper's cases: ``key`` "1".."4" (static, Fig. 8) or "a".."h" (dynamic, Fig. 18)."""

    key: str
    map_id: int
    n: int
    side: int | None  # +1 moving threat on the left, -1 right, None static only

    @property
    def scenario(self) -> str:
        return f"paper-{self.map_id}" + ("" if self.side is None else ("-left" if self.side > 0 else "-right"))

    @property
    def static_key(self) -> str:
        return str(1 + 2 * (self.map_id - 1) + (self.n == 17))

    @property
    def title(self) -> str:
        base = f"map {self.map_id}, {self.n} cand."
        if self.side is None:
            return f"case {self.key}: {base}"
        return f"({self.key}) case {self.static_key}, threat {'left' if self.side > 0 else 'right'}"


STATIC_CASES = tuple(Case(str(i + 1), m, n, None) for i, (m, n) in enumerate(((1, 9), (1, 17), (2, 9), (2, 17))))
DYNAMIC_CASES = tuple(Case(k, m, n, s) for k, (m, n, s) in zip("abcdefgh", (
    (1, 9, 1), (1, 17, 1), (1, 9, -1), (1, 17, -1), (2, 9, 1), (2, 17, 1), (2, 9, -1), (2, 17, -1)), strict=True))
PAPER_STATIC_OPTIMA = {"1": 3, "2": 7, "3": 7, "4": 11}
"""Fig. 15 a-d: the optimum of safety + smoothness + consistency, without the dynamic threat (r_i)."""
PAPER_SAFE_OPTIMA = {"1": 2, "2": 4}
"""Fig. 10 a, b: the minimum of f_safe alone (r_i); the text gives none for c, d."""
PAPER_SMOOTH_OPTIMA = {"1": 5, "2": 9, "3": 5, "4": 9}
"""Fig. 11 a-d: the minimum of f_smooth (r_i)."""


def paper_order(values: np.ndarray) -> np.ndarray:
    """Per-candidate values in the paper's order r_1 .. r_N (largest ω first: the UAV's left)."""
    return np.asarray(values)[::-1]


def r_index(index: int, n: int) -> int:
    """The paper's 1-based r_i of the evaluation's 0-based ``index`` (candidates in ascending ω)."""
    return n - int(index)


@dataclass
class Flight:
    """One episode flown by ``PaperSplinePolicy`` from reset to the end."""

    chosen: int  # 0-based index of its first decision
    trail: np.ndarray  # (K, 2) UAV positions, m
    moving: np.ndarray | None  # (K, 2) moving threat centre at the same steps (nan before it appears)
    moving_radius: float
    min_gap_moving: float  # m between the UAV's and the moving threat's boundaries (inf: none)
    closest_step: int  # index into trail of that minimum
    min_clearance: float  # the env's info["min_clearance"] minimum over the episode, m
    success: bool
    collision: str | None


@dataclass
class CaseResult:
    """Everything computed for one case at the moment its threats appeared."""

    case: Case
    env: gym.Env  # left at the decision moment (for rendering)
    view: object  # planner_view() then
    without: paper.ClusterEvaluation  # moving threat removed from the view (static cases: the evaluation)
    with_: dict = field(default_factory=dict)  # variant -> ClusterEvaluation (dynamic cases)
    no_fdyn: dict = field(default_factory=dict)  # variant -> index with f_dynamic excluded (same R)
    flights: dict = field(default_factory=dict)  # variant -> Flight


def decision_env(scenario: str, seed: int = SEED):
    """The env after ``RouteFollowPolicy`` flew until every threat of ``scenario`` appeared, and its view."""
    env = gym.make(ENV_ID, scenario=scenario)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    policy = RouteFollowPolicy(env)
    for _ in range(MAX_STEPS):
        if len(u.episode_log().appear_times) == len(SCENARIOS[scenario].threats):
            return env, u.planner_view()
        obs, _, terminated, truncated, _ = env.step(policy.predict(obs)[0])
        if terminated or truncated:
            break
    raise RuntimeError(f"{scenario}: the threats never appeared in front of the route-follower")


def without_moving(view):
    """``view`` with the moving threats removed (what the planner would see without the dynamic threat)."""
    static = np.hypot(view.threats[:, 2], view.threats[:, 3]) == 0.0
    threats = np.array(view.threats[static])
    ids = np.array(view.threat_ids[static])
    threats.flags.writeable = False
    ids.flags.writeable = False
    kinds = tuple(k for k, keep in zip(view.threat_kinds, static.tolist()) if keep)
    return dataclasses.replace(view, threats=threats, threat_ids=ids, threat_kinds=kinds)


def evaluate(view, n: int, moving_threats: str) -> paper.ClusterEvaluation:
    """The policy's evaluation at ``view``: ``ClusterPilot.pending``; it must surround the static threat."""
    parameters = paper.CostParameters(moving_threats=moving_threats)
    decision = ClusterPilot(n_candidates=n, parameters=parameters).pending(view)
    if decision is None:
        raise RuntimeError("the pilot saw no conflict at the moment the threats appeared")
    kind = dict(zip(view.threat_ids.tolist(), view.threat_kinds))[decision.threat_id]
    if kind != "static":
        raise RuntimeError(f"the cluster surrounds threat {decision.threat_id} ({kind}), "
                           "not the static one: the with/without comparison would change the cluster")
    return decision.evaluation


def fly(scenario: str, n: int, moving_threats: str, seed: int = SEED) -> Flight:
    """Fly ``PaperSplinePolicy`` through the whole episode of ``scenario``."""
    env = gym.make(ENV_ID, scenario=scenario)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    policy = PaperSplinePolicy(env, n_candidates=n, overlay=False, moving_threats=moving_threats)
    kinds = [t.kind for t in SCENARIOS[scenario].threats]  # the scenario's, in trigger order
    moving_id = next((i for i, k in enumerate(kinds) if k != "static"), None)
    moving, min_clearance = [], math.inf
    info = {"is_success": False, "collision": None}
    for _ in range(MAX_STEPS):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        min_clearance = min(min_clearance, info["min_clearance"])
        if moving_id is not None:
            states = u.episode_log().threats
            moving.append(states[moving_id, :2] if moving_id < len(states) else (np.nan, np.nan))
        if terminated or truncated:
            break
    log = u.episode_log()
    env.close()
    if not policy.diagnostics:
        raise RuntimeError(f"{scenario}: PaperSplinePolicy made no decision")
    trail = np.array(log.trail)
    if moving_id is None:
        return Flight(policy.diagnostics[0]["chosen"], trail, None, 0.0, math.inf, 0, min_clearance,
                      bool(info["is_success"]), info["collision"] or None)
    track = np.vstack([[np.nan, np.nan], np.array(moving, dtype=float)])
    radius = float(log.threats[moving_id, 4])
    gap = np.hypot(*(trail - track).T) - radius - u.config.uav_radius
    step = int(np.nanargmin(gap))
    return Flight(policy.diagnostics[0]["chosen"], trail, track, radius, float(gap[step]), step, min_clearance,
                  bool(info["is_success"]), info["collision"] or None)


def compute_results() -> dict[str, CaseResult]:
    """All twelve cases (keys "1".."4", "a".."h"): evaluations, f_dynamic-excluded choices and flights."""
    envs = {}
    for scenario in sorted({c.scenario for c in STATIC_CASES + DYNAMIC_CASES}):
        envs[scenario] = decision_env(scenario)
    results: dict[str, CaseResult] = {}
    for case in STATIC_CASES:
        env, view = envs[case.scenario]
        ev = evaluate(view, case.n, "current")
        res = CaseResult(case, env, view, ev)
        res.flights["current"] = fly(case.scenario, case.n, "current")
        _check_flight(res, "current", ev)
        results[case.key] = res
    for case in DYNAMIC_CASES:
        env, view = envs[case.scenario]
        res = CaseResult(case, env, view, evaluate(without_moving(view), case.n, "current"))
        for variant in VARIANTS:
            ev = evaluate(view, case.n, variant)
            res.with_[variant] = ev
            total = paper.total_cost(ev.f_safe, ev.f_smooth, ev.f_coherence, np.zeros(case.n))
            res.no_fdyn[variant] = paper.select_candidate(total, np.asarray(ev.feasible)).index
            res.flights[variant] = fly(case.scenario, case.n, variant)
            _check_flight(res, variant, ev)
        results[case.key] = res
    return results


def _check_flight(res: CaseResult, variant: str, ev: paper.ClusterEvaluation) -> None:
    flown = res.flights[variant].chosen
    if flown != ev.index:
        raise RuntimeError(f"case {res.case.key} ({variant}): PaperSplinePolicy chose index {flown}, the pilot's "
                           f"evaluation at the appearance moment chose {ev.index}")


# ------------------------------------------------------------------- the paper's example and cluster panels
def fig10a_example_data(sigma: float = paper.SIGMA) -> dict:
    """Figs. 9a/10a as printed: R = [0,0,0,1,1,1,1,1,1] (top to bottom), f_safe (eq. (8)) with σ = 0.5.

    ``f_safe`` uses ``paper.static_safety_cost``'s edge rule (R = 1 outside the cluster); ``f_safe_zero_pad``
    the zero padding, for comparison. ``argmin`` values are 0-based (the paper's "second" is 1).
    """
    r = np.array([0, 0, 0, 1, 1, 1, 1, 1, 1], dtype=float)
    f = paper.static_safety_cost(r, sigma)
    f0 = paper.static_safety_cost(r, sigma, pad_value=0.0)
    return {"R": r, "sigma": sigma, "f_safe": f, "argmin": int(np.argmin(f)),
            "f_safe_zero_pad": f0, "argmin_zero_pad": int(np.argmin(f0))}


@dataclass(frozen=True)
class ClusterPlot:
    """Data of one panel of Figs. 1-6 (the paper's units)."""

    candidates: np.ndarray  # (N, P, 2) the drawn part
    omegas: np.ndarray
    origin: np.ndarray
    threat: np.ndarray  # (x, y)
    radius: float
    end: np.ndarray | None  # A, drawn for closed clusters
    extremes: np.ndarray  # (N, 2) the points y_mid (x = x_mid)
    centre_line: np.ndarray  # (2, 2) the drawn centre line of the cluster
    threat_line: np.ndarray | None  # (2, 2) O -> threat, when it differs from the centre line
    collides: np.ndarray  # (N,) bool: the drawn part meets the threat circle
    symmetry_error: float  # max |mirror(c_ω) - c_{-ω}| about the O -> threat line, paper units


CLUSTER_ORIGIN = {False: np.array([1.0, 5.0]), True: np.array([1.0, 2.5])}
"""O for α = 0 and for α = atan(2/3)."""
CLUSTER_RADIUS = 0.9
CLUSTER_DX = 4.5
"""Figs. 1-6: O, threat radius and horizontal O-to-threat distance, in the paper's units. The radius is a little
under 1 so that the candidates with |ω| = 1 ≥ r clear it visibly (at |ω| = r they are tangent to it)."""
ROTATED_ALPHA = math.atan(2.0 / 3.0)


def cluster_plot_data(n: int, alpha: float, rotated: bool, closed: bool) -> ClusterPlot:
    """One panel of Figs. 1-6: 9 or 17 candidates (ω ∈ [-2, 2] / [-4, 4] step 0.5), threat radius ``CLUSTER_RADIUS``.

    ``alpha`` is the angle of the O -> threat line. ``rotated``: the cluster is built on that line
    (``paper.candidate_paths``, eq. (7) with Δx = |O -> threat|); otherwise it is built as eq. (1) alone,
    centred on the horizontal through O with Δx = x_mid - x_start (Figs. 3, 4). ``closed``: drawn from O to
    the common end point A (Figs. 2, 4, 6); semi-closed: from O to x_mid only (Figs. 1, 3, 5).
    """
    o = CLUSTER_ORIGIN[alpha != 0.0]
    omegas = paper.paper_omegas(n, 1.0)
    threat = o + CLUSTER_DX * np.array([1.0, math.tan(alpha)])
    p = paper.DEFAULT_NUM_POINTS
    mid = round((p - 1) / paper.END_FACTOR)  # sample index of x_mid (uniform in local x)
    if rotated or alpha == 0.0:
        pts = paper.candidate_paths(o, threat, omegas, p)
        line_alpha, dx = paper.cluster_frame(o, threat)
    else:
        line_alpha, dx = 0.0, CLUSTER_DX
        x = np.linspace(0.0, paper.END_FACTOR * dx, p)
        y, _, _ = paper.cubic_local(omegas, dx, x)
        pts = paper.rotate_to_world(o, 0.0, np.broadcast_to(x, y.shape), y)
    drawn = pts if closed else pts[:, : mid + 1]
    u = np.array([math.cos(line_alpha), math.sin(line_alpha)])
    t_alpha = paper.cluster_frame(o, threat)[0]
    ut = np.array([math.cos(t_alpha), math.sin(t_alpha)])
    rel = pts - o
    mirrored = o + 2.0 * (rel @ ut)[..., None] * ut - rel  # reflected about the O -> threat line
    sym = float(np.abs(mirrored - pts[::-1]).max())
    threat_row = np.array([[threat[0], threat[1], 0.0, 0.0, CLUSTER_RADIUS]])
    collides = paper.collision_indicator(drawn, threat_row, np.zeros((0, 3)), 0.0).astype(bool)
    end = pts[0, -1] if closed else None
    far = pts[0, -1] if closed else o + dx * u
    line = np.array([o, far])
    threat_line = None if rotated or alpha == 0.0 else np.array([o, threat])
    return ClusterPlot(drawn, omegas, o, threat, CLUSTER_RADIUS, end, pts[:, mid], line, threat_line,
                       collides, sym)


CLUSTER_FIGURES = {
    "fig01": (0.0, False, False),
    "fig02": (0.0, False, True),
    "fig03": (ROTATED_ALPHA, False, False),
    "fig04": (ROTATED_ALPHA, False, True),
    "fig05": (ROTATED_ALPHA, True, False),
    "fig06": (ROTATED_ALPHA, True, True),
}
"""Figs. 1-6: ``cluster_plot_data``'s (alpha, rotated, closed) per figure."""


def cluster_figure_data(name: str) -> list[ClusterPlot]:
    """The two panels (9 and 17 candidates) of the cluster figure ``name`` ("fig01" .. "fig06")."""
    alpha, rotated, closed = CLUSTER_FIGURES[name]
    return [cluster_plot_data(n, alpha, rotated, closed) for n in (9, 17)]


def table1_rows(results: dict[str, CaseResult]) -> list[dict]:
    """Table 1: per dynamic case, the optimal r_i without and with the moving threat (both R variants)."""
    rows = []
    for case in DYNAMIC_CASES:
        res = results[case.key]
        n = case.n
        row = {"case": case.key, "static_case": case.static_key, "map": case.map_id, "n": n,
               "side": "left" if case.side > 0 else "right", "without": r_index(res.without.index, n)}
        for v in VARIANTS:
            row[v] = r_index(res.with_[v].index, n)
            row[v + "_changed"] = row[v] != row["without"]
            row[v + "_no_fdyn"] = r_index(res.no_fdyn[v], n)
            row[v + "_gap"] = res.flights[v].min_gap_moving
            row[v + "_collision"] = res.flights[v].collision
        rows.append(row)
    return rows


