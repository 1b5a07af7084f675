"""The results of a training sweep (``python -m train.sweep``): one row per trial read from its run folder,
written as a CSV and a Markdown table, and the evaluation success of every trial against timesteps,
grouped by configuration with the spread over seeds shaded. Needs no Ray."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from baselines.bench.benchmark import _replace_atomically
from train.learning_curve import load

EVALUATIONS = Path("eval") / "evaluations.npz"
#: The columns of the table before and after the grid's keys.
HEAD = ("trial", "status", "seed")
TAIL = ("timesteps", "final_eval_success", "best_eval_success", "best_at_timesteps", "wall_time_s", "run")


def trial_row(trial: str, status: str, seed: int, grid: dict, run: Path, wall_time_s: float | None) -> dict:
    """A table row of one trial from its run folder's ``eval/evaluations.npz`` (empty fields before its
    first evaluation)."""
    row = {"trial": trial, "status": status, "seed": seed, **grid, "timesteps": "", "final_eval_success": "",
           "best_eval_success": "", "best_at_timesteps": "",
           "wall_time_s": "" if wall_time_s is None else round(float(wall_time_s), 1), "run": str(run)}
    npz = Path(run) / EVALUATIONS
    if npz.is_file():
        curve = load(npz)
        if len(curve["timesteps"]):
            best = int(np.argmax(curve["success"]))
            row.update(timesteps=int(curve["timesteps"][-1]), final_eval_success=float(curve["success"][-1]),
                       best_eval_success=float(curve["success"][best]),
                       best_at_timesteps=int(curve["timesteps"][best]))
    return row


def _text(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return value if isinstance(value, str) else json.dumps(value)


def write_tables(rows: list[dict], grid_keys: list[str], csv_path: Path, md_path: Path) -> None:
    """``rows`` as CSV and as a Markdown table, each written atomically."""
    columns = [*HEAD, *grid_keys, *TAIL]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: _text(row.get(key, "")) for key in columns})
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_text(row.get(key, "")) for key in columns) + " |" for row in rows]
    for path, text in ((csv_path, buffer.getvalue()), (md_path, "\n".join(lines) + "\n")):
        _replace_atomically(Path(path), lambda tmp, text=text: tmp.write_text(text))


def label(grid: dict) -> str:
    """A configuration's name: its grid values (``default`` without a grid)."""
    return ", ".join(f"{key}={_text(value)}" for key, value in grid.items()) or "default"


def plot(rows: list[dict], grid_keys: list[str], path: Path) -> None:
    """Evaluation success against timesteps: per configuration the mean over its seeds (a line), the
    range over seeds (shaded) and each seed (thin), written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[dict]] = {}
    for row in rows:
        groups.setdefault(label({key: row[key] for key in grid_keys}), []).append(row)
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for colour, (name, members) in enumerate(groups.items()):
        by_step: dict[int, list[float]] = {}
        for row in members:
            npz = Path(row["run"]) / EVALUATIONS
            if not npz.is_file():
                continue
            curve = load(npz)
            ax.plot(curve["timesteps"], curve["success"], lw=0.7, alpha=0.5, color=f"C{colour}")
            for t, s in zip(curve["timesteps"], curve["success"]):
                by_step.setdefault(int(t), []).append(float(s))
        if not by_step:
            continue
        steps = np.array(sorted(by_step))
        values = [by_step[t] for t in steps]
        ax.fill_between(steps, [min(v) for v in values], [max(v) for v in values], alpha=0.2, color=f"C{colour}")
        ax.plot(steps, [np.mean(v) for v in values], "o-", ms=3, color=f"C{colour}",
                label=f"{name} ({len(members)} seed{'s' if len(members) != 1 else ''})")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("eval success rate")
    ax.set_ylim(-0.02, 1.02)  # a curve at 0 stays visible
    ax.set_title("sweep: mean over seeds, range shaded, each seed thin")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # no trial has evaluated yet: no curve to name
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    _replace_atomically(Path(path), lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
