"""Write ``table1.md`` and ``README.md`` from the computed cases: the numbers are formatted here, the prose lives in
``table1.md.template`` and ``README.md.template`` only.

A template is the page, then named fragments, each opened by a line ``<!-- fragment: NAME -->``; ``${key}``
placeholders (``string.Template``) take the formatted numbers. Every fragment is filled on every run (whether it
appears or not is decided afterwards), and ``Template.fill`` refuses values that are not exactly the fragment's
placeholders, so an edit of the prose that drops or invents a number fails loudly instead of silently.
"""

from __future__ import annotations

import math
import re
import string
from importlib import resources

import numpy as np

from baselines.bench.paper_figures.cases import (
    CLUSTER_DX,
    CLUSTER_RADIUS,
    DYNAMIC_CASES,
    PAPER_SAFE_OPTIMA,
    PAPER_SMOOTH_OPTIMA,
    PAPER_STATIC_OPTIMA,
    ROTATED_ALPHA,
    STATIC_CASES,
    VARIANT_LABEL,
    VARIANTS,
    CaseResult,
    cluster_plot_data,
    fig10a_example_data,
    paper_order,
    r_index,
)
from baselines.bench.paper_figures.plots import ZOOM_SIDE
from baselines.planners import paper

PAGE = "page"
"""The name of the text before the first fragment."""
_FRAGMENT = re.compile(r"^<!-- fragment: (\w+) -->$", re.M)


class Template:
    """One template file: its page and fragments, and which of them have been filled."""

    def __init__(self, text: str, name: str = "template"):
        parts = _FRAGMENT.split(text)
        self.name = name
        self.fragments = {PAGE: string.Template(parts[0].rstrip("\n"))}
        for key, body in zip(parts[1::2], parts[2::2], strict=True):
            if key in self.fragments:
                raise ValueError(f"{name}: fragment {key!r} defined twice")
            self.fragments[key] = string.Template(body.removeprefix("\n").rstrip("\n"))
        for key, t in self.fragments.items():
            if not t.is_valid():
                raise ValueError(f"{name}: fragment {key!r} has a '$' that is not a ${{placeholder}} (write $$)")
        self.filled: set[str] = set()

    @classmethod
    def load(cls, filename: str) -> Template:
        """A template shipped with this package."""
        return cls(resources.files(__package__).joinpath(filename).read_text(encoding="utf-8"), filename)

    def placeholders(self, fragment: str) -> set[str]:
        return set(self.fragments[fragment].get_identifiers())

    def fill(self, fragment: str, **values) -> str:
        """``fragment`` with its placeholders replaced by ``values``, which must name exactly those placeholders."""
        wanted = self.placeholders(fragment)
        if set(values) != wanted:
            raise KeyError(f"{self.name}, fragment {fragment!r}: no value for {sorted(wanted - set(values))}, "
                           f"no placeholder for {sorted(set(values) - wanted)}")
        self.filled.add(fragment)
        return self.fragments[fragment].substitute(values)

    def page(self, **values) -> str:
        """The filled page (with a final newline), after checking that every fragment has been filled."""
        text = self.fill(PAGE, **values) + "\n"
        unused = set(self.fragments) - self.filled
        if unused:
            raise KeyError(f"{self.name}: fragments never filled: {sorted(unused)}")
        return text


def _r_list(indices) -> str:
    """``[1, 2]`` -> ``"r1, r2"``."""
    return "r" + ", r".join(str(i) for i in indices)


# ------------------------------------------------------------------------------------------- Table 1
def table1_markdown(rows: list[dict], template: Template | None = None) -> str:
    """``table1.md``: the rows of ``cases.table1_rows``."""
    t = template or Template.load("table1.md.template")
    word = {True: t.fill("changed"), False: t.fill("unchanged")}
    choices = [t.fill("choice_row", case=r["case"], static_case=r["static_case"], map=r["map"], n=r["n"],
                      side=r["side"], without=r["without"], current=r["current"],
                      current_changed=word[r["current_changed"]], predicted=r["predicted"],
                      predicted_changed=word[r["predicted_changed"]]) for r in rows]
    flights = [t.fill("flight_row", case=r["case"], without=r["without"], current=r["current"],
                      current_no_fdyn=r["current_no_fdyn"], current_gap=f"{r['current_gap']:.2f}",
                      predicted=r["predicted"], predicted_no_fdyn=r["predicted_no_fdyn"],
                      predicted_gap=f"{r['predicted_gap']:.2f}") for r in rows]
    return t.page(choices="\n".join(choices), flights="\n".join(flights), n_cases=len(rows),
                  changed_current=sum(r["current_changed"] for r in rows),
                  changed_predicted=sum(r["predicted_changed"] for r in rows))


# ------------------------------------------------------------------------------------------- README
def _flipped(before, after) -> list[int]:
    """r_i (1-based, paper order) whose R went from 0 to 1."""
    b, a = paper_order(before), paper_order(after)
    return [i + 1 for i in np.flatnonzero((a == 1) & (b == 0))]


def readme_markdown(results: dict[str, CaseResult], rows: list[dict], template: Template | None = None) -> str:
    """``README.md``: how the files were made, an index, and where we differ from the paper (numbers from this
    run)."""
    t = template or Template.load("README.md.template")
    none = t.fill("none")

    def listing(items) -> str:
        return ", ".join(items) if items else none

    stat = {c.key: results[c.key] for c in STATIC_CASES}
    ours15 = {k: r_index(r.without.index, r.case.n) for k, r in stat.items()}
    totals = {k: paper_order(r.without.total) for k, r in stat.items()}
    smooth_min = {k: int(np.argmin(paper_order(r.without.f_smooth))) + 1 for k, r in stat.items()}
    safe_min = {k: int(np.argmin(paper_order(r.without.f_safe))) + 1 for k, r in stat.items()}
    n_changed = {v: sum(r[v + "_changed"] for r in rows) for v in VARIANTS}

    # --- claims we reproduce
    ex = fig10a_example_data()
    fig10a = t.fill("fig10a", argmin=ex["argmin"] + 1, f_min=f"{ex['f_safe'][ex['argmin']]:.4f}",
                    f_r1=f"{ex['f_safe'][0]:.4f}", argmin_zero_pad=ex["argmin_zero_pad"] + 1)

    def near_min(k):  # candidates within 1e-3 of f_safe's minimum
        f = paper_order(stat[k].without.f_safe)
        return _r_list(i + 1 for i in np.flatnonzero(f <= f.min() + 1e-3))

    safe_same = [k for k, r in PAPER_SAFE_OPTIMA.items() if safe_min[k] == r]
    safe_diff = [k for k, r in PAPER_SAFE_OPTIMA.items() if safe_min[k] != r]
    smooth_same = [k for k, r in PAPER_SMOOTH_OPTIMA.items() if smooth_min[k] == r]
    smooth_diff = [k for k, r in PAPER_SMOOTH_OPTIMA.items() if smooth_min[k] != r]
    f15_same = [k for k, r in PAPER_STATIC_OPTIMA.items() if ours15[k] == r]
    f15_diff = [k for k, r in PAPER_STATIC_OPTIMA.items() if ours15[k] != r]
    safe_same_case = {k: t.fill("fig10_same_case", ours=safe_min[k], case=k, paper=r, near=near_min(k))
                      for k, r in PAPER_SAFE_OPTIMA.items()}
    smooth_same_case = {k: t.fill("fig11_same_case", case=k, ours=smooth_min[k]) for k in PAPER_SMOOTH_OPTIMA}
    f15_same_case = {k: t.fill("fig15_same_case", case=k, ours=ours15[k]) for k in PAPER_STATIC_OPTIMA}

    fd = paper_order(results["a"].with_["current"].f_dynamic)
    one_sided = []
    for case in DYNAMIC_CASES:
        f = paper_order(results[case.key].with_["current"].f_dynamic)
        half = case.n // 2
        near, far = (f[:half], f[half + 1:]) if case.side > 0 else (f[half + 1:], f[:half])
        one_sided.append(bool(near.max() > 0 and far.max() == 0 and f[half] == 0))
    a, c = rows[0], rows[2]
    sym = max(cluster_plot_data(n, ROTATED_ALPHA, True, True).symmetry_error for n in (9, 17))
    reproduced = [
        (True, fig10a),
        (bool(safe_same), t.fill("fig10_same", cases=", ".join(safe_same_case[k] for k in safe_same))),
        (bool(smooth_same), t.fill("fig11_same", cases=", ".join(smooth_same_case[k] for k in smooth_same))),
        (bool(f15_same), t.fill("fig15_same", cases=", ".join(f15_same_case[k] for k in f15_same))),
        (one_sided[0], t.fill("fig19a", f_r1=f"{fd[0]:.0f}", f_r2=f"{fd[1]:.0f}", f_r3=f"{fd[2]:.0f}",
                              n_one_sided=sum(one_sided))),
        (bool(n_changed["current"] or n_changed["predicted"]),
         t.fill("table1_changed", changed_current=n_changed["current"], changed_predicted=n_changed["predicted"])),
        (a["current"] != c["current"],
         t.fill("fig25_ac", a_current=a["current"], c_current=c["current"], a_predicted=a["predicted"],
                c_predicted=c["predicted"])),
        (True, t.fill("symmetry", symmetry_error=f"{sym:.0e}")),
        (True, t.fill("eq21", safety_focused=paper.is_safety_focused(paper.PAPER_WEIGHTS))),
    ]

    # --- claims we do not reproduce
    def centre_offset(k, r):
        return abs(r - (stat[k].case.n + 1) // 2)

    def next_to_collision(k, r):  # R = 0 itself, R = 1 on a neighbour (paper order, 1-based r)
        rr = paper_order(stat[k].without.collision)
        return rr[r - 1] == 0 and any(rr[j] for j in (r - 2, r) if 0 <= j < len(rr))

    outward = [k for k in f15_diff if centre_offset(k, ours15[k]) > centre_offset(k, PAPER_STATIC_OPTIMA[k])]
    pattern = [k for k in f15_diff if next_to_collision(k, PAPER_STATIC_OPTIMA[k])
               and not next_to_collision(k, ours15[k])]
    f15_diff_case = {k: t.fill("fig15_diff_case", case=k, ours=ours15[k], f_ours=f"{totals[k][ours15[k] - 1]:.3f}",
                               paper=r, f_paper=f"{totals[k][r - 1]:.3f}") for k, r in PAPER_STATIC_OPTIMA.items()}
    outward_text = t.fill("fig15_diff_outward", cases=", ".join(outward))
    pattern_text = t.fill("fig15_diff_pattern", cases=", ".join(pattern),
                          g1=f"{paper.gaussian_kernel(paper.SIGMA, 1)[0]:.3f}")
    safe_diff_case = {k: t.fill("fig10_diff_case", ours=safe_min[k], case=k, paper=r)
                      for k, r in PAPER_SAFE_OPTIMA.items()}
    differ = [
        (bool(f15_diff), t.fill("fig15_diff", case1=ours15["1"], case2=ours15["2"], case3=ours15["3"],
                                case4=ours15["4"], outward=outward_text if outward else "",
                                detail="; ".join(f15_diff_case[k] for k in f15_diff),
                                pattern=pattern_text if pattern else "")),
        (bool(safe_diff), t.fill("fig10_diff", cases=", ".join(safe_diff_case[k] for k in safe_diff))),
        (bool(smooth_diff), t.fill("fig11_diff", cases=", ".join(smooth_diff))),
        (True, t.fill("fig19a_tie", n_zero=int((fd == 0).sum()))),
        (True, t.fill("fig12")),
        (True, t.fill("table1_rows")),
    ]

    # --- worth knowing
    flips = {v: {r["case"]: _flipped(results[r["case"]].without.collision, results[r["case"]].with_[v].collision)
                 for r in rows} for v in VARIANTS}
    behaviour = []
    for v in VARIANTS:
        from_r = [r["case"] for r in rows if r[v + "_changed"] and r[v + "_no_fdyn"] == r[v]]
        from_fdyn = [r["case"] for r in rows if r[v + "_changed"] and r[v + "_no_fdyn"] != r[v]]
        flip_text = [t.fill("changed_flip", case=case, candidates=_r_list(fl)) for case, fl in flips[v].items()]
        behaviour.append((bool(n_changed[v]), t.fill(
            "changed", variant=VARIANT_LABEL[v], n_changed=n_changed[v], n_from_r=len(from_r),
            from_r=listing(from_r), n_from_fdyn=len(from_fdyn), from_fdyn=listing(from_fdyn),
            flips="; ".join(text for text, fl in zip(flip_text, flips[v].values(), strict=True) if fl) or none)))
    for v in VARIANTS:
        close = [t.fill("flown_close_case", case=r["case"], gap=f"{r[v + '_gap']:.2f}") for r in rows]
        close = [text for text, r in zip(close, rows, strict=True) if r[v + "_gap"] < 1.0]
        hits = [r["case"] for r in rows if r[v + "_collision"]]
        collisions = t.fill("flown_collisions", cases=", ".join(hits))
        no_collision = t.fill("flown_no_collision")
        behaviour.append((bool(close), t.fill("flown_close", variant=VARIANT_LABEL[v], cases=", ".join(close),
                                              collisions=collisions if hits else no_collision)))
        behaviour.append((not close, t.fill("flown_clear", variant=VARIANT_LABEL[v])))

    view = stat["1"].view
    ev1 = stat["1"].without
    return t.page(
        decision_time=f"{view.time:.1f}", decision_x=f"{view.uav_position[0]:.1f}",
        decision_y=f"{view.uav_position[1]:.1f}", decision_dx=f"{ev1.dx:.1f}",
        decision_alpha=f"{math.degrees(ev1.alpha):.0f}", omega_unit=f"{float(ev1.omegas[-1]) / 2:.1f}",
        cluster_radius=CLUSTER_RADIUS, cluster_dx=CLUSTER_DX, cluster_dy=f"{CLUSTER_DX * 2 / 3:g}",
        zoom_side=f"{ZOOM_SIDE:.0f}", changed_current=n_changed["current"], changed_predicted=n_changed["predicted"],
        case1_R=paper_order(stat["1"].without.collision).astype(int).tolist(),
        cos_alpha=f"{math.cos(ROTATED_ALPHA):.3f}",
        reproduced="\n".join(text for shown, text in reproduced if shown),
        differ="\n".join(text for shown, text in differ if shown),
        behaviour="\n".join(text for shown, text in behaviour if shown),
    )
