"""Draw the paper's figures from computed data (``cases``): matplotlib on Agg, no pyplot state, small PNGs.

Owns the figures' look (sizes, colours, titles, labels) and their file names; computes nothing it draws.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from PIL import Image

from baselines.bench.paper_figures.cases import (
    CLUSTER_FIGURES,
    DYNAMIC_CASES,
    STATIC_CASES,
    VARIANT_LABEL,
    VARIANTS,
    CaseResult,
    ClusterPlot,
    paper_order,
    r_index,
)
from baselines.planners import paper
from uav_threat_env.render import COLORS, Renderer

DPI = 100
PNG_COLORS = 128
"""PNGs are quantised to this many colours (no dithering): lossless for the charts, tiny for the maps."""
ZOOM_SIDE = 46.0
"""Side (m) of the window of Fig. 25, centred on the static threat."""
RENDER_PX = 600
"""Frame side (px) rendered for the full 100 m map before cropping."""
CLUSTER_FILES = {
    "fig01": "fig01_cluster_semiclosed.png",
    "fig02": "fig02_cluster_closed.png",
    "fig03": "fig03_unrotated_semiclosed.png",
    "fig04": "fig04_unrotated_closed.png",
    "fig05": "fig05_rotated_semiclosed.png",
    "fig06": "fig06_rotated_closed.png",
}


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


def _cluster_title(name: str, n: int) -> str:
    alpha, rotated, closed = CLUSTER_FIGURES[name]
    kind = "closed" if closed else "semi-closed"
    title = f"Fig. {int(name[3:])}{'ab'[n == 17]}: {n} candidates, {kind}, α = {'0' if alpha == 0 else 'atan(2/3)'}"
    if alpha != 0.0:
        title += ", rotated (eq. 7)" if rotated else ", not rotated"
    return title


def _draw_cluster(ax, d: ClusterPlot, ylim: tuple[float, float], title: str) -> None:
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
    ax.set_title(title, fontsize=8)


def draw_cluster_figure(out: Path, name: str, panels: list[ClusterPlot]) -> list[Path]:
    """Figs. 1-6: the 9- and 17-candidate ``panels`` of ``cases.cluster_figure_data(name)`` side by side."""
    fig = _figure(7.6, 4.4, left=0.05, right=0.99, bottom=0.07, top=0.94, wspace=0.12)
    axes = fig.subplots(1, 2)
    ys = np.concatenate([d.candidates[..., 1].ravel() for d in panels])
    ylim = (min(0.0, ys.min() - 0.6), max(10.0, ys.max() + 0.5))  # the same scale in both panels
    for ax, d in zip(axes, panels, strict=True):
        _draw_cluster(ax, d, ylim, _cluster_title(name, len(d.omegas)))
    axes[0].legend(fontsize=6.5, loc="upper left")
    path = out / CLUSTER_FILES[name]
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
    """Figs. 9, 10, 11, 14, 15 (``name`` "fig09" ..): one cost per candidate for the four static cases."""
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
    """Fig. 19: f_dynamic per candidate for the eight dynamic cases (the paper's R)."""
    cases = [(c, results[c.key]) for c in DYNAMIC_CASES]
    path = _cost_grid(out, "fig19_f_dynamic.png", cases,
                      "Fig. 19: dynamic safety cost f_dynamic, eqs. (13)-(19), m²/s² (0: the candidate never "
                      "crosses the moving threat's near edge first)",
                      lambda r: paper_order(r.with_["current"].f_dynamic), mark=lambda r, v: None,
                      ylabel="f_dynamic")
    return [path]


def draw_fig24(out: Path, results) -> list[Path]:
    """Fig. 24: the total cost with the moving threat, both R variants side by side."""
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


def fig10a_panel(out: Path, d: dict) -> list[Path]:
    """Figs. 9a/10a as printed, from ``cases.fig10a_example_data()``."""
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


