"""Regenerate the paper's figures and Table 1 from our implementation: ``python -m baselines.paper_figures``.

Writes small PNGs (matplotlib, Agg, no pyplot state), ``table1.md`` and ``README.md`` into ``--out``
(default ``docs/paper``); ``--only NAME[,NAME]`` limits the outputs (names in ``OUTPUTS``).

What is computed, and how
-------------------------
* Cluster plots (Figs. 1-6) come straight from ``baselines.paper`` (eqs. (1), (2), (7)) in the paper's
  10 × 10 units, threat radius 1, ω ∈ [-2, 2] / [-4, 4] step 0.5.
* The cost charts (Figs. 9-11, 14, 15, 19, 24), the rendered paths (Figs. 23, 25) and Table 1 use the
  env's paper presets: ``gym.make("UAVSuddenThreat-v0", scenario=...)``, ``reset(seed=0)``, fly
  ``RouteFollowPolicy`` until every threat has appeared (``appear_time``), then call what the policy
  calls: ``ClusterPilot(n_candidates, cost_options={"moving_threats": ...}).pending(view)``.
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

import argparse
import dataclasses
import io
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from PIL import Image

import uav_threat_env  # noqa: F401  (registers UAVSuddenThreat-v0)
from baselines import paper
from baselines.paper_policy import ClusterPilot, PaperSplinePolicy
from baselines.policies import RouteFollowPolicy
from uav_threat_env.render import COLORS, Renderer

ENV_ID = "UAVSuddenThreat-v0"
SEED = 0
DPI = 100
VARIANTS = ("current", "predicted")
"""``moving_threats`` of ``paper.evaluate_cluster``: the paper's literal R (moving threats at their current
position) and our extension (tested in space-time), which the ``paper`` policy uses."""
VARIANT_LABEL = {"current": "paper R (current)", "predicted": "ours (predicted)"}
MAX_STEPS = 400
"""Safety stop for the route-follower and the flown episodes (the env's time limit)."""
PNG_COLORS = 128
"""PNGs are quantised to this many colours (no dithering): lossless for the charts, tiny for the maps."""
ZOOM_SIDE = 46.0
"""Side (m) of the window of Fig. 25, centred on the static threat."""
RENDER_PX = 600
"""Frame side (px) rendered for the full 100 m map before cropping."""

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
        if np.isfinite(u.appear_time).all():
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
    return dataclasses.replace(view, threats=threats, threat_ids=ids)


def evaluate(view, n: int, moving_threats: str, kinds) -> paper.ClusterEvaluation:
    """The policy's evaluation at ``view``: ``ClusterPilot.pending``; it must surround the static threat."""
    decision = ClusterPilot(n_candidates=n, cost_options={"moving_threats": moving_threats}).pending(view)
    if decision is None:
        raise RuntimeError("the pilot saw no conflict at the moment the threats appeared")
    if kinds[decision.threat_id] != "static":
        raise RuntimeError(f"the cluster surrounds threat {decision.threat_id} ({kinds[decision.threat_id]}), "
                           "not the static one: the with/without comparison would change the cluster")
    return decision.evaluation


def fly(scenario: str, n: int, moving_threats: str, seed: int = SEED) -> Flight:
    """Fly ``PaperSplinePolicy`` through the whole episode of ``scenario``."""
    env = gym.make(ENV_ID, scenario=scenario)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    policy = PaperSplinePolicy(env, n_candidates=n, overlay=False, moving_threats=moving_threats)
    moving_id = next((i for i, k in enumerate(u.schedule.kind) if k != "static"), None)
    trail, moving, min_clearance = [u.physics.position], [], math.inf
    info = {"is_success": False, "collision": None}
    for _ in range(MAX_STEPS):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        trail.append(u.physics.position)
        min_clearance = min(min_clearance, info["min_clearance"])
        if moving_id is not None:
            states = u.threat_states()
            moving.append(states[moving_id, :2] if moving_id < len(states) else (np.nan, np.nan))
        if terminated or truncated:
            break
    env.close()
    if not policy.diagnostics:
        raise RuntimeError(f"{scenario}: PaperSplinePolicy made no decision")
    trail = np.array(trail, dtype=float)
    if moving_id is None:
        return Flight(policy.diagnostics[0]["chosen"], trail, None, 0.0, math.inf, 0, min_clearance,
                      bool(info["is_success"]), info["collision"])
    track = np.vstack([[np.nan, np.nan], np.array(moving, dtype=float)])
    radius = float(u.schedule.radius[moving_id])
    gap = np.hypot(*(trail - track).T) - radius - u.config.uav_radius
    step = int(np.nanargmin(gap))
    return Flight(policy.diagnostics[0]["chosen"], trail, track, radius, float(gap[step]), step, min_clearance,
                  bool(info["is_success"]), info["collision"])


def compute_results() -> dict[str, CaseResult]:
    """All twelve cases (keys "1".."4", "a".."h"): evaluations, f_dynamic-excluded choices and flights."""
    envs = {}
    for scenario in sorted({c.scenario for c in STATIC_CASES + DYNAMIC_CASES}):
        envs[scenario] = decision_env(scenario)
    results: dict[str, CaseResult] = {}
    for case in STATIC_CASES:
        env, view = envs[case.scenario]
        kinds = env.unwrapped.schedule.kind
        ev = evaluate(view, case.n, "current", kinds)
        res = CaseResult(case, env, view, ev)
        res.flights["current"] = fly(case.scenario, case.n, "current")
        _check_flight(res, "current", ev)
        results[case.key] = res
    for case in DYNAMIC_CASES:
        env, view = envs[case.scenario]
        kinds = env.unwrapped.schedule.kind
        res = CaseResult(case, env, view, evaluate(without_moving(view), case.n, "current", kinds))
        for variant in VARIANTS:
            ev = evaluate(view, case.n, variant, kinds)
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


# --------------------------------------------------------------------------------------- data functions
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

    title: str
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
    """One panel of Figs. 1-6: the 9- or 17-candidate cluster (ω ∈ [-2, 2] / [-4, 4] step 0.5, radius-1 threat).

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
    fig = {(False, False): 1, (False, True): 2}.get((alpha != 0.0, closed))
    if fig is None:
        fig = (5 if rotated else 3) + closed
    kind = "closed" if closed else "semi-closed"
    title = f"Fig. {fig}{'ab'[n == 17]}: {n} candidates, {kind}, α = {'0' if alpha == 0 else 'atan(2/3)'}"
    if alpha != 0.0:
        title += ", rotated (eq. 7)" if rotated else ", not rotated"
    return ClusterPlot(title, drawn, omegas, o, threat, CLUSTER_RADIUS, end, pts[:, mid], line, threat_line,
                       collides, sym)


CLUSTER_FIGURES = {
    "fig01": ("fig01_cluster_semiclosed.png", 0.0, False, False),
    "fig02": ("fig02_cluster_closed.png", 0.0, False, True),
    "fig03": ("fig03_unrotated_semiclosed.png", ROTATED_ALPHA, False, False),
    "fig04": ("fig04_unrotated_closed.png", ROTATED_ALPHA, False, True),
    "fig05": ("fig05_rotated_semiclosed.png", ROTATED_ALPHA, True, False),
    "fig06": ("fig06_rotated_closed.png", ROTATED_ALPHA, True, True),
}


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


# ------------------------------------------------------------------------------------------- drawing
def _rgb(name: str) -> tuple[float, float, float]:
    return tuple(c / 255.0 for c in COLORS[name])


def _figure(width: float, height: float, **margins: float) -> Figure:
    """A bare Agg figure (no pyplot state) with fixed margins (``subplots_adjust`` keywords, figure fractions);
    fixed margins rather than a layout engine keep the whole run fast."""
    fig = Figure(figsize=(width, height), dpi=DPI)
    fig.subplots_adjust(**margins)
    return fig


def _save(fig: Figure, path: Path) -> None:
    """PNG at DPI, quantised without dithering (deterministic, a fraction of the size)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    image = Image.open(buf).convert("RGB")
    image.quantize(colors=PNG_COLORS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
        path, optimize=True)


def _draw_cluster(ax, d: ClusterPlot, ylim: tuple[float, float]) -> None:
    blue, red, purple = _rgb("cluster"), (0.85, 0.1, 0.1), (0.55, 0.15, 0.7)
    ax.add_patch(Circle(d.threat, d.radius, facecolor=(1, 0.85, 0.85), edgecolor=red, lw=1.2, zorder=2))
    for path, hit in zip(d.candidates, d.collides, strict=True):
        ax.plot(path[:, 0], path[:, 1], color=blue, lw=0.9, ls="--" if hit else "-", alpha=0.55 if hit else 1,
                zorder=3)
    ax.plot(*d.centre_line.T, color=red, lw=1.2, zorder=4, label="centre line O→A" if d.end is not None
            else "centre line")
    if d.threat_line is not None:
        ax.plot(*d.threat_line.T, color=red, lw=1.0, ls=":", zorder=4, label="threat centre line")
    ax.scatter(*d.extremes.T, s=9, color=purple, zorder=5, label="extreme points $y_{mid}$")
    ax.annotate("O", d.origin, xytext=(-10, -4), textcoords="offset points", fontsize=8)
    ax.plot(*d.origin, "ko", ms=3, zorder=6)
    if d.end is not None:
        ax.plot(*d.end, "ko", ms=3, zorder=6)
        ax.annotate("A", d.end, xytext=(4, -4), textcoords="offset points", fontsize=8)
    hits = int(d.collides.sum())
    ax.text(0.02, 0.02, f"{hits} of {len(d.collides)} meet the threat (dashed)\n"
            f"asymmetry about O→threat: {d.symmetry_error:.1e}", transform=ax.transAxes, fontsize=6.5, va="bottom")
    ax.set_aspect("equal")
    ax.set_xlim(0, 10)
    ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=7)
    ax.set_title(d.title, fontsize=8)


def draw_cluster_figure(out: Path, name: str) -> list[Path]:
    filename, alpha, rotated, closed = CLUSTER_FIGURES[name]
    fig = _figure(7.6, 4.4, left=0.05, right=0.99, bottom=0.07, top=0.94, wspace=0.12)
    axes = fig.subplots(1, 2)
    panels = [cluster_plot_data(n, alpha, rotated, closed) for n in (9, 17)]
    ys = np.concatenate([d.candidates[..., 1].ravel() for d in panels])
    ylim = (min(0.0, ys.min() - 0.6), max(10.0, ys.max() + 0.5))  # the same scale in both panels
    for ax, d in zip(axes, panels, strict=True):
        _draw_cluster(ax, d, ylim)
    axes[0].legend(fontsize=6.5, loc="upper left")
    path = out / filename
    _save(fig, path)
    return [path]


def _bars(ax, values, *, mark=None, color=None, infeasible=None, label=None, offset=0.0, width=0.8,
          ylabel=None):
    """Bars over r_1 .. r_N (values already in paper order); ``mark`` = a 0-based bar to flag (▼)."""
    n = len(values)
    x = np.arange(1, n + 1) + offset
    bars = ax.bar(x, values, width=width, color=color or _rgb("cluster"), label=label)
    if infeasible is not None:
        for b, bad in zip(bars, infeasible, strict=True):
            if bad:
                b.set_hatch("xx")
    if mark is not None:
        top = max(float(np.max(values)), 1e-12)
        ax.plot(x[mark], values[mark] + 0.06 * top, "v", color=(0.85, 0.1, 0.1), ms=5)
    ax.set_xticks(np.arange(1, n + 1))
    ax.set_xticklabels([str(i) for i in range(1, n + 1)], fontsize=6 if n > 9 else 7)
    ax.tick_params(axis="y", labelsize=7)
    ax.set_xlim(0.3, n + 0.7)
    if ylabel:
        ax.set_ylabel(ylabel, fontsize=7)


def _cost_grid(out: Path, filename: str, cases, title: str, values, *, mark, ylabel: str) -> Path:
    """A 4- or 8-panel bar chart; ``values(res)`` -> paper-ordered array, ``mark(res, v)`` -> 0-based bar."""
    cols = 4
    rows = math.ceil(len(cases) / cols)
    height = 2.3 * rows + 0.4
    fig = _figure(11.0, height, left=0.045, right=0.995, bottom=0.55 / height, top=1 - 0.5 / height,
                  wspace=0.25, hspace=0.75 / 2.3)
    axes = np.atleast_2d(fig.subplots(rows, cols))
    for ax, (case, res) in zip(axes.ravel(), cases, strict=True):
        v = values(res)
        m = mark(res, v)
        _bars(ax, v, mark=m, ylabel=ylabel)
        note = f" → r{m + 1}" if m is not None else ""
        ax.set_title(case.title + note, fontsize=8)
        ax.set_xlabel("candidate $r_i$ (left → right of the UAV)", fontsize=6.5)
    fig.suptitle(title, fontsize=9)
    path = out / filename
    _save(fig, path)
    return path


def _argmin(v) -> int:
    return int(np.argmin(v))


def draw_static_costs(out: Path, results, name: str) -> list[Path]:
    cases = [(c, results[c.key]) for c in STATIC_CASES]
    specs = {
        "fig09": ("fig09_R.png", "Fig. 9: collision indicator R (1 = the candidate meets the threat or an obstacle)",
                  lambda r: paper_order(r.without.collision), lambda r, v: None, "R"),
        "fig10": ("fig10_f_safe.png", "Fig. 10: static safety cost f_safe, eq. (8), σ = 0.5 (▼ = minimum)",
                  lambda r: paper_order(r.without.f_safe), lambda r, v: _argmin(v), "f_safe"),
        "fig11": ("fig11_f_smooth.png", "Fig. 11: smoothness cost ∫K² dx, eq. (10), 1/m (▼ = minimum)",
                  lambda r: paper_order(r.without.f_smooth), lambda r, v: _argmin(v), "f_smooth"),
        "fig14": ("fig14_f_coherence.png", "Fig. 14: consistency cost f_coherence, eq. (12) (▼ = minimum)",
                  lambda r: paper_order(r.without.f_coherence), lambda r, v: _argmin(v), "f_coherence"),
        "fig15": ("fig15_total_static.png",
                  "Fig. 15: total cost without a dynamic threat, eq. (20) (▼ = chosen; paper: r3, r7, r7, r11)",
                  lambda r: paper_order(r.without.total), lambda r, v: r.case.n - 1 - r.without.index, "f_z"),
    }
    filename, title, values, mark, ylabel = specs[name]
    return [_cost_grid(out, filename, cases, title, values, mark=mark, ylabel=ylabel)]


def draw_fig19(out: Path, results) -> list[Path]:
    cases = [(c, results[c.key]) for c in DYNAMIC_CASES]
    path = _cost_grid(out, "fig19_f_dynamic.png", cases,
                      "Fig. 19: dynamic safety cost f_dynamic, eqs. (13)-(19), m²/s² (0: the candidate never "
                      "crosses the moving threat's near edge first)",
                      lambda r: paper_order(r.with_["current"].f_dynamic), mark=lambda r, v: None,
                      ylabel="f_dynamic")
    return [path]


def draw_fig24(out: Path, results) -> list[Path]:
    fig = _figure(11.0, 5.0, left=0.045, right=0.995, bottom=0.06, top=0.9, wspace=0.25, hspace=0.3)
    axes = fig.subplots(2, 4)
    colors = {"current": _rgb("cluster"), "predicted": (0.95, 0.55, 0.15)}
    for ax, case in zip(axes.ravel(), DYNAMIC_CASES, strict=True):
        res = results[case.key]
        chosen = []
        for k, v in enumerate(VARIANTS):
            ev = res.with_[v]
            _bars(ax, paper_order(ev.total), mark=case.n - 1 - ev.index, color=colors[v], label=VARIANT_LABEL[v],
                  offset=-0.2 + 0.4 * k, width=0.4, infeasible=paper_order(~np.asarray(ev.feasible)),
                  ylabel="f_z")
            chosen.append(f"r{r_index(ev.index, case.n)}")
        ax.set_title(f"{case.title}: {' / '.join(chosen)}", fontsize=8)
        ax.set_ylim(0, 1.12)
    axes[0, 0].legend(fontsize=6.5, loc="upper right")
    fig.suptitle("Fig. 24: total cost f_z, eq. (20), β = (0.65, 0.15, 0.1, 0.1), with the moving threat "
                 "(▼ = chosen; title: paper R / ours)", fontsize=9)
    path = out / "fig24_total.png"
    _save(fig, path)
    return [path]


def fig10a_panel(out: Path) -> list[Path]:
    d = fig10a_example_data()
    fig = _figure(5.2, 2.8, left=0.08, right=0.98, bottom=0.15, top=0.9)
    ax = fig.subplots()
    x = np.arange(1, 10)
    ax.bar(x - 0.2, d["R"], width=0.4, color=(0.7, 0.7, 0.7), label="R (Fig. 9a)")
    ax.bar(x + 0.2, d["f_safe"], width=0.4, color=_rgb("cluster"), label="f_safe, R = 1 outside (ours)")
    ax.plot(x + 0.2, d["f_safe_zero_pad"], "o-", color=(0.95, 0.55, 0.15), ms=3, lw=1,
            label="f_safe, R = 0 outside")
    ax.plot(x[d["argmin"]] + 0.2, d["f_safe"][d["argmin"]] + 0.08, "v", color=(0.85, 0.1, 0.1), ms=6)
    ax.set_xticks(x)
    ax.set_xlabel("candidate $r_i$ (top to bottom)", fontsize=7)
    ax.tick_params(labelsize=7)
    ax.set_ylim(0, 1.45)
    ax.legend(fontsize=6.5, loc="upper left", ncol=3)
    ax.set_title(f"Figs. 9a/10a: σ = {d['sigma']}, f_safe minimum at r{d['argmin'] + 1} "
                 f"(zero padding: r{d['argmin_zero_pad'] + 1})", fontsize=8)
    path = out / "fig10a_example.png"
    _save(fig, path)
    return [path]


def _render_window(res: CaseResult, ev: paper.ClusterEvaluation, renderer: Renderer, zoom: bool):
    """The env's frame at the decision moment with the cluster overlay, cropped; and its world extent."""
    u = res.env.unwrapped
    u.set_overlay(paths=np.asarray(ev.candidates), chosen=ev.index)
    frame = renderer.draw(u)
    u.clear_overlay()
    size = u.config.world_size
    if zoom:
        centre = res.view.threats[0, :2]
        lo = np.clip(centre - ZOOM_SIDE / 2, 0.0, size - ZOOM_SIDE)
        hi = lo + ZOOM_SIDE
    else:
        lo, hi = np.zeros(2), np.full(2, size)
    (c0, r1), (c1, r0) = renderer.world_to_pixel(np.array([lo, hi]))
    c0, r0, c1, r1 = int(round(c0)), int(round(r0)), int(round(c1)), int(round(r1))
    crop = frame[r0:r1, c0:c1]
    px0, py0 = renderer.world_to_pixel(np.zeros(2))  # pixel of the world origin (the transform is affine)
    inv = 1.0 / renderer.scale
    extent = ((c0 - px0) * inv, (c1 - px0) * inv, (py0 - r1) * inv, (py0 - r0) * inv)
    return crop, extent


def _label_candidates(ax, ev, n):
    mid = round((ev.candidates.shape[1] - 1) / paper.END_FACTOR)
    for k in (n - 1, 0, ev.index):
        p = ev.candidates[k, mid]
        color = _rgb("chosen") if k == ev.index else _rgb("cluster")
        ax.annotate(f"r{r_index(k, n)}", p, xytext=(3, 3), textcoords="offset points", fontsize=6.5,
                    color=color, fontweight="bold" if k == ev.index else None)


def draw_final_paths(out: Path, results, name: str) -> list[Path]:
    """Figs. 23 (static cases, whole map) and 25 a-h (dynamic cases, a ZOOM_SIDE window, one file per variant)."""
    renderers: dict[str, Renderer] = {}

    def renderer_for(res):
        key = res.case.scenario
        if key not in renderers:
            renderers[key] = Renderer(res.env.unwrapped.config, "rgb_array", RENDER_PX, RENDER_PX, hud=False)
        return renderers[key]

    paths = []
    if name == "fig23":
        fig = _figure(11.0, 3.3, left=0.005, right=0.995, bottom=0.01, top=0.84, wspace=0.03)
        axes = fig.subplots(1, 4)
        for ax, case in zip(axes, STATIC_CASES, strict=True):
            res = results[case.key]
            ev = res.without
            crop, extent = _render_window(res, ev, renderer_for(res), zoom=False)
            ax.imshow(crop, extent=extent, interpolation="antialiased")
            _label_candidates(ax, ev, case.n)
            fl = res.flights["current"]
            ax.plot(*fl.trail.T, color="k", lw=0.6, ls=":")
            ax.set_title(f"{case.title}: r{r_index(ev.index, case.n)}", fontsize=8)
            ax.set_axis_off()
        fig.suptitle("Figs. 8/23 a-d: the cluster around the static threat (blue), the chosen path (red), the "
                     "route (green), the flown path (dotted)", fontsize=9)
        path = out / "fig23_static_cases.png"
        _save(fig, path)
        return [path]
    for variant in VARIANTS:
        fig = _figure(11.0, 6.4, left=0.005, right=0.995, bottom=0.005, top=0.87, wspace=0.03, hspace=0.16)
        axes = fig.subplots(2, 4)
        for ax, case in zip(axes.ravel(), DYNAMIC_CASES, strict=True):
            res = results[case.key]
            ev = res.with_[variant]
            crop, extent = _render_window(res, ev, renderer_for(res), zoom=True)
            ax.imshow(crop, extent=extent, interpolation="antialiased")
            _label_candidates(ax, ev, case.n)
            fl = res.flights[variant]
            k = fl.closest_step
            ax.plot(*fl.trail.T, color="k", lw=0.6, ls=":")
            track = fl.moving[np.isfinite(fl.moving[:, 0])]
            ax.plot(*track.T, color=_rgb("moving_threat"), lw=0.9, ls="--")
            ax.add_patch(Circle(fl.moving[k], fl.moving_radius, fill=False, ec=_rgb("moving_threat"), lw=0.8,
                                ls=":"))
            ax.plot(*fl.trail[k], "x", color="k", ms=4)
            ax.set_xlim(extent[0], extent[1])
            ax.set_ylim(extent[2], extent[3])
            ax.set_title(f"{case.title}: r{r_index(ev.index, case.n)}\nflown: closest gap to the moving threat "
                         f"{fl.min_gap_moving:.2f} m", fontsize=7.5)
            ax.set_axis_off()
        fig.suptitle(f"Fig. 25 a-h, {VARIANT_LABEL[variant]}: cluster (blue), chosen (red), route (green), static "
                     "threat (orange), flown path (dotted)\nmoving threat (purple) with its track (dashed) and, "
                     "dotted circle and ×, the threat and the UAV at their closest approach", fontsize=8.5)
        path = out / ("fig25_final_paths.png" if variant == "current" else "fig25_final_paths_predicted.png")
        _save(fig, path)
        paths.append(path)
    return paths


# ------------------------------------------------------------------------------------------ Markdown
def table1_markdown(rows: list[dict]) -> str:
    lines = [
        "# Table 1: the optimal candidate without and with the dynamic threat",
        "",
        "Generated by `python -m baselines.paper_figures`. Candidates are numbered as in the paper, r_1 .. r_N from "
        "the UAV's left to its right (top to bottom when flying left to right; r_1 = the largest ω). "
        "*Without* = the moving threat removed from the planner's view at the same instant (the same cluster, "
        "the same static threat; identical to the static preset). *With* = both threats, for the two R "
        "variants: `current` (the paper's literal R, moving threat at its current position) and `predicted` "
        "(our extension used by the `paper` policy).",
        "",
        "| case | Fig. 8 case | map | N | moving threat | without | with, paper R (`current`) | changed | "
        "with, ours (`predicted`) | changed |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['case']} | {r['static_case']} | {r['map']} | {r['n']} | {r['side']} | r{r['without']} | "
                     f"r{r['current']} | {'yes' if r['current_changed'] else 'no'} | r{r['predicted']} | "
                     f"{'yes' if r['predicted_changed'] else 'no'} |")
    nc = sum(r["current_changed"] for r in rows)
    npred = sum(r["predicted_changed"] for r in rows)
    lines += [
        "",
        f"Changed by the dynamic threat: {nc} of {len(rows)} cases with the paper's R, {npred} of {len(rows)} "
        "with ours.",
        "",
        "## What made the choice change, and what happened when flown",
        "",
        "*f_dynamic excluded* = the same evaluation with f_dynamic set to zero (R still sees the moving threat): "
        "where it equals *with*, the change comes from R, not from eq. (19). *Gap* = the closest distance between "
        "the UAV's and the moving threat's boundaries when `PaperSplinePolicy` flies the episode (its first "
        "decision is the one above; negative = collision).",
        "",
        "| case | without | paper R: with | f_dynamic excluded | gap (m) | ours: with | f_dynamic excluded "
        "| gap (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['case']} | r{r['without']} | r{r['current']} | r{r['current_no_fdyn']} | "
                     f"{r['current_gap']:.2f} | r{r['predicted']} | r{r['predicted_no_fdyn']} | "
                     f"{r['predicted_gap']:.2f} |")
    return "\n".join(lines) + "\n"


FIGURE_INDEX = [
    ("fig01_cluster_semiclosed.png", "Fig. 1 a/b: 9 and 17 candidates (ω ∈ [-2, 2] / [-4, 4], step 0.5), α = 0, "
     "from O to x_mid (semi-closed), extreme points y_mid in purple."),
    ("fig02_cluster_closed.png", "Fig. 2 a/b: the same clusters from O to the common end point A "
     "(x = 1.5 Δx, closed), centre line O→A in red."),
    ("fig03_unrotated_semiclosed.png", "Fig. 3 a/b: the threat on a line at α = atan(2/3), cluster built on the "
     "horizontal (eq. (1) alone), semi-closed: it does not surround the threat."),
    ("fig04_unrotated_closed.png", "Fig. 4 a/b: the same, closed: the 9 candidates miss the threat altogether; "
     "of the 17, most are worthless (they do not go round it)."),
    ("fig05_rotated_semiclosed.png", "Fig. 5 a/b: after the rotation of eq. (7) about O: the cluster is centred on "
     "the threat, semi-closed."),
    ("fig06_rotated_closed.png", "Fig. 6 a/b: the same, closed; the cluster stays symmetric about the threat "
     "(mirror error printed in the panel)."),
    ("fig09_R.png", "Fig. 9 a-d: collision indicator R per candidate for cases 1-4."),
    ("fig10a_example.png", "Figs. 9a/10a as printed: R = [0,0,0,1,1,1,1,1,1], σ = 0.5, f_safe minimum at the "
     "2nd candidate (and what zero padding would give)."),
    ("fig10_f_safe.png", "Fig. 10 a-d: static safety cost f_safe (eq. (8)) for cases 1-4."),
    ("fig11_f_smooth.png", "Fig. 11 a-d: smoothness cost ∫K² dx (eq. (10))."),
    ("fig14_f_coherence.png", "Fig. 14 a-d: consistency cost (eq. (12))."),
    ("fig15_total_static.png", "Fig. 15 a-d: total cost without a dynamic threat and the chosen candidate."),
    ("fig19_f_dynamic.png", "Fig. 19 a-h: dynamic safety cost (eqs. (13)-(19)) for the eight dynamic cases."),
    ("fig24_total.png", "Fig. 24 a-h: total cost with the moving threat, paper R (blue) and ours (orange), "
     "chosen ▼."),
    ("fig23_static_cases.png", "Figs. 8/23 a-d: the four static cases rendered on the map (cluster blue, chosen "
     "red, route green, flown path dotted)."),
    ("fig25_final_paths.png", "Fig. 25 a-h with the paper's R: cluster, chosen path, static and moving threat "
     f"with its track and the closest approach of the flown episode ({ZOOM_SIDE:.0f} m window)."),
    ("fig25_final_paths_predicted.png", "Fig. 25 a-h with our predicted R (the `paper` policy)."),
    ("table1.md", "Table 1: optimal candidate without / with the dynamic threat, both R variants, flown gaps."),
]


PAPER_SAFE_OPTIMA = {"1": 2, "2": 4}
"""Fig. 10 a, b: the minimum of f_safe alone (r_i); the text gives none for c, d."""
PAPER_SMOOTH_OPTIMA = {"1": 5, "2": 9, "3": 5, "4": 9}
"""Fig. 11 a-d: the minimum of f_smooth (r_i)."""


def _flipped(before, after) -> list[int]:
    """r_i (1-based, paper order) whose R went from 0 to 1."""
    b, a = paper_order(before), paper_order(after)
    return [i + 1 for i in np.flatnonzero((a == 1) & (b == 0))]


def _listing(items) -> str:
    return ", ".join(items) if items else "none"


def readme_markdown(results: dict[str, CaseResult], rows: list[dict]) -> str:
    """docs/paper/README.md: how the files were made, an index, and where we differ from the paper (numbers
    from this run)."""
    ex = fig10a_example_data()
    stat = {c.key: results[c.key] for c in STATIC_CASES}
    ours15 = {k: r_index(r.without.index, r.case.n) for k, r in stat.items()}
    totals = {k: paper_order(r.without.total) for k, r in stat.items()}
    smooth_min = {k: _argmin(paper_order(r.without.f_smooth)) + 1 for k, r in stat.items()}
    safe_min = {k: _argmin(paper_order(r.without.f_safe)) + 1 for k, r in stat.items()}
    r1 = paper_order(stat["1"].without.collision).astype(int).tolist()
    fd = paper_order(results["a"].with_["current"].f_dynamic)
    side_ok = []
    for case in DYNAMIC_CASES:
        f = paper_order(results[case.key].with_["current"].f_dynamic)
        half = case.n // 2
        near, far = (f[:half], f[half + 1:]) if case.side > 0 else (f[half + 1:], f[:half])
        side_ok.append(bool(near.max() > 0 and far.max() == 0 and f[half] == 0))
    n_changed = {v: sum(r[v + "_changed"] for r in rows) for v in VARIANTS}
    view = stat["1"].view
    ev1 = stat["1"].without

    safe_same = [k for k, r in PAPER_SAFE_OPTIMA.items() if safe_min[k] == r]
    safe_diff = [k for k, r in PAPER_SAFE_OPTIMA.items() if safe_min[k] != r]
    smooth_same = [k for k, r in PAPER_SMOOTH_OPTIMA.items() if smooth_min[k] == r]
    smooth_diff = [k for k, r in PAPER_SMOOTH_OPTIMA.items() if smooth_min[k] != r]
    f15_same = [k for k, r in PAPER_STATIC_OPTIMA.items() if ours15[k] == r]
    f15_diff = [k for k, r in PAPER_STATIC_OPTIMA.items() if ours15[k] != r]

    def centre_offset(k, r):
        return abs(r - (stat[k].case.n + 1) // 2)

    outward = [k for k in f15_diff if centre_offset(k, ours15[k]) > centre_offset(k, PAPER_STATIC_OPTIMA[k])]
    f15_detail = "; ".join(f"case {k}: f_z(r{ours15[k]}) = {totals[k][ours15[k] - 1]:.3f}, f_z(r"
                           f"{PAPER_STATIC_OPTIMA[k]}) = {totals[k][PAPER_STATIC_OPTIMA[k] - 1]:.3f}" for k in f15_diff)
    a_c = (rows[0], rows[2])

    def next_to_collision(k, r):  # R = 0 itself, R = 1 on a neighbour (paper order, 1-based r)
        rr = paper_order(stat[k].without.collision)
        return rr[r - 1] == 0 and any(rr[j] for j in (r - 2, r) if 0 <= j < len(rr))

    pattern = [k for k in f15_diff if next_to_collision(k, PAPER_STATIC_OPTIMA[k])
               and not next_to_collision(k, ours15[k])]

    reproduced = [
        f"* Fig. 10a: for R = [0,0,0,1,1,1,1,1,1] and σ = 0.5 the minimum of f_safe is the 2nd candidate: ours "
        f"r{ex['argmin'] + 1} (f_safe = {ex['f_safe'][ex['argmin']]:.4f}, against {ex['f_safe'][0]:.4f} for r1; "
        f"zero padding would give r{ex['argmin_zero_pad'] + 1}).",
    ]
    def near_min(k):  # candidates within 1e-3 of f_safe's minimum
        f = paper_order(stat[k].without.f_safe)
        return "r" + ", r".join(str(i + 1) for i in np.flatnonzero(f <= f.min() + 1e-3))

    if safe_same:
        reproduced.append(
            "* Fig. 10 on our maps: f_safe alone is smallest at " + ", ".join(
                f"r{safe_min[k]} in case {k} (paper r{PAPER_SAFE_OPTIMA[k]}; within 1e-3 of it: {near_min(k)})"
                for k in safe_same) + "; our R differ from the paper's, so this agreement is partly luck.")
    if smooth_same:
        reproduced.append(
            "* Fig. 11: f_smooth is smallest at the centre candidate (ω = 0 is straight, ∫K² = 0): " + ", ".join(
                f"case {k} r{smooth_min[k]}" for k in smooth_same) + ", as in the paper.")
    if f15_same:
        reproduced.append("* Fig. 15: the three-cost optimum matches the paper in case(s) " + ", ".join(
            f"{k} (r{ours15[k]})" for k in f15_same) + ".")
    if side_ok[0]:
        reproduced.append(
            f"* Fig. 19a: with the moving threat on the left (case a) r1-r3 cost much more than the rest: "
            f"f_dynamic(r1, r2, r3) = {fd[0]:.0f}, {fd[1]:.0f}, {fd[2]:.0f} m²/s², r4-r9 = 0. In {sum(side_ok)} "
            "of 8 cases f_dynamic is non-zero only on the moving threat's side.")
    if n_changed["current"] or n_changed["predicted"]:
        reproduced.append(
            f"* Section 5.1 / Table 1: after adding the dynamic threat some optimal paths change: "
            f"{n_changed['current']} of 8 cases with the paper's R, {n_changed['predicted']} of 8 with ours.")
    if a_c[0]["current"] != a_c[1]["current"]:
        reproduced.append(
            f"* Fig. 25 a vs c (case 1, moving threat left vs right): different optimal paths, ours r"
            f"{a_c[0]['current']} vs r{a_c[1]['current']} (paper R), r{a_c[0]['predicted']} vs "
            f"r{a_c[1]['predicted']} (ours).")
    sym = max(cluster_plot_data(n, ROTATED_ALPHA, True, True).symmetry_error for n in (9, 17))
    reproduced += [
        f"* Section 2, Figs. 2-6: every candidate passes O and A; after the rotation of eq. (7) the cluster is "
        f"symmetric about the O → threat line to {sym:.0e} (paper units); unrotated (Figs. 3, 4) it is not.",
        f"* Eq. (21): the paper's weights are safety-focused (β1 > max(β2, β3, β4)): "
        f"{paper.is_safety_focused(paper.PAPER_WEIGHTS)}.",
    ]

    differ = []
    if f15_diff:
        differ.append(
            "* Fig. 15 (three costs, no dynamic threat): the paper's optima are r3, r7, r7, r11 for cases 1-4; "
            f"ours r{ours15['1']}, r{ours15['2']}, r{ours15['3']}, r{ours15['4']}"
            + (f"; in case(s) {', '.join(outward)} ours lies farther out from the threat" if outward else "")
            + f" ({f15_detail}). "
            + (f"In case(s) {', '.join(pattern)} the paper's pick, on our map, is a collision-free candidate next to "
               "a colliding one, which eq. (8)'s Gaussian charges g[1] = "
               f"{paper.gaussian_kernel(paper.SIGMA, 1)[0]:.3f} more f_safe (weight 0.65 after normalisation by "
               "the maximum, reading 15); ours lies farther out, with no colliding neighbour. "
               "With λ1 = λ2 = 0.5 our smoothness and consistency terms do not outweigh that; the paper's "
               "weighting evidently did (its Fig. 9a R makes its r3 such a neighbour too, and it still chose r3 "
               "as \"more stable and safer\")." if pattern else ""))
    if safe_diff:
        differ.append("* Fig. 10: f_safe alone is smallest at " + ", ".join(
            f"r{safe_min[k]} in case {k} (paper r{PAPER_SAFE_OPTIMA[k]})" for k in safe_diff) + " (other maps).")
    if smooth_diff:
        differ.append("* Fig. 11: f_smooth minimum differs in case(s) " + ", ".join(smooth_diff) + ".")
    tie = int((fd == 0).sum())
    differ += [
        f"* Fig. 19a says \"the function value of r6 is the smallest\"; ours is exactly 0 for {tie} candidates "
        "alike (reading 9: a candidate that never crosses the threat's near edge first costs nothing), so there "
        "is no single smallest.",
        "* Fig. 12 (safety + smoothness only) is not drawn: the paper gives no weights for that combination.",
        "* Table 1's rows cannot be compared: our copy of the paper has only its caption.",
    ]

    behaviour = []
    r_caused = {v: [r["case"] for r in rows if r[v + "_changed"] and r[v + "_no_fdyn"] == r[v]] for v in VARIANTS}
    f_caused = {v: [r["case"] for r in rows if r[v + "_changed"] and r[v + "_no_fdyn"] != r[v]] for v in VARIANTS}
    for v in VARIANTS:
        if not n_changed[v]:
            continue
        flips = "; ".join(f"{r['case']}: r{', r'.join(map(str, fl))}" for r in rows
                          if (fl := _flipped(results[r['case']].without.collision,
                                             results[r['case']].with_[v].collision))) or "none"
        behaviour.append(
            f"* {VARIANT_LABEL[v]}: of the {n_changed[v]} changed choices, {len(r_caused[v])} "
            f"({_listing(r_caused[v])}) come from R alone (the same choice with f_dynamic excluded) and "
            f"{len(f_caused[v])} ({_listing(f_caused[v])}) from f_dynamic. Candidates the moving threat makes "
            f"collide in R (R = 1 with it, 0 without): {flips}.")
    for v in VARIANTS:
        close = [(r["case"], r[v + "_gap"]) for r in rows if r[v + "_gap"] < 1.0]
        hits = [r["case"] for r in rows if r[v + "_collision"]]
        if close:
            behaviour.append(
                f"* {VARIANT_LABEL[v]}, flown: the UAV passes the moving threat closer than the env's 1 m safety "
                f"margin in case(s) {', '.join(f'{c} ({g:.2f} m)' for c, g in close)}; "
                + (f"collisions in {', '.join(hits)}." if hits else "no collision.")
                + " R tests contact (threat radius + UAV radius), with no margin.")
        else:
            behaviour.append(f"* {VARIANT_LABEL[v]}, flown: every path keeps at least 1 m from the moving threat.")

    lines = [
        "# The paper's figures, regenerated",
        "",
        "`python -m baselines.paper_figures --out docs/paper/` (deterministic, seed 0) regenerates every file "
        "here from `baselines/paper.py` and the env's paper presets; the docstring of "
        "`baselines/paper_figures.py` says how. In short:",
        "",
        "* **Numbering**: r_1 .. r_N from the UAV's left to its right (the paper's \"top to bottom\", flying left "
        "to right); r_1 is the largest ω. `ClusterEvaluation.index` k (ascending ω) is r_{N-k}.",
        "* **Cases**: 1-4 = (map 1, 9), (map 1, 17), (map 2, 9), (map 2, 17) candidates; dynamic a, b = cases 1, 2 "
        "with the moving threat on the left, c, d = cases 1, 2 right, e, f = cases 3, 4 left, g, h = cases 3, 4 "
        "right (the paper fixes only that Fig. 25 a and c are case 1 on different sides).",
        f"* **Moment of decision**: the route-follower flies until the threats appear (map 1: t = "
        f"{view.time:.1f} s at ({view.uav_position[0]:.1f}, {view.uav_position[1]:.1f}) m, Δx = {ev1.dx:.1f} m, "
        f"α = {math.degrees(ev1.alpha):.0f}°); then `ClusterPilot.pending(view)` evaluates the cluster as the "
        "policy does, ω = the paper's values × (threat radius + UAV radius + 0.5 m) = × "
        f"{float(ev1.omegas[-1]) / 2:.1f} m. `PaperSplinePolicy`, flown through each episode, makes the same "
        "first choice (the script checks it).",
        "* **Cluster plots** (Figs. 1-6) are in the paper's units: threat radius "
        f"{CLUSTER_RADIUS}, {CLUSTER_DX} units to the right of O (and {CLUSTER_DX * 2 / 3:g} up for α = atan(2/3)), "
        "ω unit 1. *Semi-closed* = drawn from "
        "O to x_mid, *closed* = from O to A: our reading of the captions of Fig. 1 (\"in the range of "
        "(x_start, x_mid)\") and Fig. 2 (\"(x_start, x_end)\").",
        "",
        "## Figures",
        "",
        *[f"* [`{f}`]({f}): {text}" for f, text in FIGURE_INDEX],
        "",
        "## Table 1",
        "",
        f"See [`table1.md`](table1.md). The dynamic threat changed the optimal path in {n_changed['current']} of 8 "
        f"cases with the paper's R and in {n_changed['predicted']} of 8 with ours (predicted R).",
        "",
        "## Where our numbers differ from the paper and why",
        "",
        "**Not the paper's maps.** We do not have the paper's map coordinates, threat positions or speeds; "
        "`uav_threat_env/scenarios.py` draws two maps that resemble Figs. 22-25 (10 m per paper unit), with the "
        "static threat centred on the route and the moving threat head-on along the route, 6.5 m to one side. "
        f"So R, and everything after it, is ours: our case 1 has R = {r1} (r1 .. r9) where the paper's Fig. 9a "
        "has [0, 0, 0, 1, 1, 1, 1, 1, 1].",
        "",
        "**Readings of the printed equations** (numbered as in the module docstring of `baselines/paper.py`, "
        "which gives the reasons):",
        "",
        "* (1) eqs. (1)-(2): a = -2ω/Δx³, b = 3ω/Δx²; all candidates meet again at A, x = 1.5 Δx. Δx is the "
        "O-to-threat *distance*: eq. (7) applied to a cluster built with the horizontal x_mid - x_start would put "
        f"its extreme points at cos α = {math.cos(ROTATED_ALPHA):.3f} of the way to the threat, not around it.",
        "* (2) \"|ω| ≥ r surrounds the threat\" is exact only for Δx ≥ 2.52 |ω|; the outer candidates of the "
        "17-cluster pass closer than |ω| beyond x_mid.",
        "* (4) eqs. (8)-(9): the kernel is indexed by the offset; R is 1 outside the cluster, the edge rule that "
        "makes Fig. 10a come out (`fig10a_example.png`).",
        "* (5) eq. (10): ∫K² over local x from O to A; (6) eq. (11): θ_max = π/2 (the paper gives none).",
        "* (7) eq. (12): mean over [x_start, x_mid], distance to the nearest route point, λ1 = λ2 = 0.5 (the paper "
        "gives none); metres and radians added as printed.",
        "* (8) collision points: the first crossing of the moving threat's near swept edge; approaching threats "
        "only.",
        "* (9) eqs. (14) and (19) as printed make f_dynamic ≤ 0 everywhere; we flip the sign, "
        "f = |a| |Δs - S_g|, which is 0 for candidates whose collision point lies beyond the threat's distance.",
        "* (10) eq. (13) saturates at |a| = 5000; (15) eq. (20) divides each sub-cost by its maximum over the "
        "candidates before weighting with β = (0.65, 0.15, 0.1, 0.1).",
        "* The ω unit is threat radius + UAV radius + 0.5 m (the paper uses its map units).",
        "",
        "**Claims we reproduce:**",
        "",
        *reproduced,
        "",
        "**Claims we do not reproduce:**",
        "",
        *differ,
        "",
        "**Worth knowing** (from `table1.md`):",
        "",
        *behaviour,
    ]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------- the CLI
NEEDS_RESULTS = {"fig09", "fig10", "fig11", "fig14", "fig15", "fig19", "fig23", "fig24", "fig25", "table1",
                 "readme"}
OUTPUTS = tuple(CLUSTER_FIGURES) + ("fig09", "fig10a", "fig10", "fig11", "fig14", "fig15", "fig19", "fig23",
                                    "fig24", "fig25", "table1", "readme")
"""Names accepted by ``--only``, in the order they are written."""


def generate(out: Path, only: list[str] | None = None) -> list[Path]:
    """Write the requested outputs (default all) into ``out``; returns the written paths."""
    names = list(OUTPUTS) if only is None else [n for n in OUTPUTS if n in only]
    out.mkdir(parents=True, exist_ok=True)
    results = compute_results() if NEEDS_RESULTS & set(names) else None
    rows = table1_rows(results) if results is not None else None
    written: list[Path] = []
    for name in names:
        if name in CLUSTER_FIGURES:
            written += draw_cluster_figure(out, name)
        elif name == "fig10a":
            written += fig10a_panel(out)
        elif name in ("fig09", "fig10", "fig11", "fig14", "fig15"):
            written += draw_static_costs(out, results, name)
        elif name == "fig19":
            written += draw_fig19(out, results)
        elif name == "fig24":
            written += draw_fig24(out, results)
        elif name in ("fig23", "fig25"):
            written += draw_final_paths(out, results, name)
        elif name == "table1":
            path = out / "table1.md"
            path.write_text(table1_markdown(rows), encoding="utf-8")
            written.append(path)
        elif name == "readme":
            path = out / "README.md"
            path.write_text(readme_markdown(results, rows), encoding="utf-8")
            written.append(path)
    if results is not None:
        for res in results.values():
            res.env.close()
    return written


def _only(value: str) -> list[str]:
    names = [v.strip() for v in value.split(",") if v.strip()]
    bad = [n for n in names if n not in OUTPUTS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"unknown output name(s) {bad or value!r}; valid: {', '.join(OUTPUTS)}")
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.paper_figures", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/paper"), help="output folder (default docs/paper)")
    parser.add_argument("--only", type=_only, default=None,
                        help=f"comma-separated outputs to write (default all): {', '.join(OUTPUTS)}")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    written = generate(args.out, args.only)
    total = 0
    for path in written:
        size = path.stat().st_size
        total += size
        print(f"{path}  {size / 1024:.1f} KB")
    print(f"{len(written)} files, {total / 1024:.0f} KB, {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
