"""The command line ``python -m baselines.bench.paper_figures [--out DIR] [--only NAME[,NAME]]``.

Writes small PNGs, ``table1.md`` and ``README.md`` into ``--out`` (default ``docs/paper``); ``--only`` limits the
outputs (names in ``OUTPUTS``). Owns which outputs exist and their order; computes, draws and writes through
``cases``, ``plots`` and ``report``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from baselines.bench.paper_figures import cases, plots, report

NEEDS_RESULTS = {"fig09", "fig10", "fig11", "fig14", "fig15", "fig19", "fig23", "fig24", "fig25", "table1",
                 "readme"}
OUTPUTS = tuple(cases.CLUSTER_FIGURES) + ("fig09", "fig10a", "fig10", "fig11", "fig14", "fig15", "fig19", "fig23",
                                          "fig24", "fig25", "table1", "readme")
"""Names accepted by ``--only``, in the order they are written."""


def generate(out: Path, only: list[str] | None = None) -> list[Path]:
    """Write the requested outputs (default all) into ``out``; returns the written paths."""
    names = list(OUTPUTS) if only is None else [n for n in OUTPUTS if n in only]
    out.mkdir(parents=True, exist_ok=True)
    results = cases.compute_results() if NEEDS_RESULTS & set(names) else None
    rows = cases.table1_rows(results) if results is not None else None
    written: list[Path] = []
    for name in names:
        if name in cases.CLUSTER_FIGURES:
            written += plots.draw_cluster_figure(out, name, cases.cluster_figure_data(name))
        elif name == "fig10a":
            written += plots.fig10a_panel(out, cases.fig10a_example_data())
        elif name in ("fig09", "fig10", "fig11", "fig14", "fig15"):
            written += plots.draw_static_costs(out, results, name)
        elif name == "fig19":
            written += plots.draw_fig19(out, results)
        elif name == "fig24":
            written += plots.draw_fig24(out, results)
        elif name in ("fig23", "fig25"):
            written += plots.draw_final_paths(out, results, name)
        elif name == "table1":
            path = out / "table1.md"
            path.write_text(report.table1_markdown(rows), encoding="utf-8")
            written.append(path)
        elif name == "readme":
            path = out / "README.md"
            path.write_text(report.readme_markdown(results, rows), encoding="utf-8")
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
    parser = argparse.ArgumentParser(prog="python -m baselines.bench.paper_figures",
                                     description=sys.modules["baselines.bench.paper_figures"].__doc__.splitlines()[0])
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
