"""Learning curves: evaluation success rate against timesteps, from the EvalCallback's evaluations.npz.

    python -m train.learning_curve runs/A/eval/evaluations.npz=LABEL [more ...] [--baseline paper]
                                   [--xlabel TEXT ...] --out docs/learning_curve.png

    python -m train.learning_curve --group "LABEL=A/eval/evaluations.npz,B/eval/evaluations.npz,..." [...]
                                   [--xlabel TEXT ...] --out docs/learning_curve_seeds.png

One panel per run (a candidate agent's timesteps are decisions, a continuous agent's are env steps, so
they do not share an axis): the success rate on the fixed evaluation suite with its 95 % Wilson interval,
and the mean episode return on a second axis. ``--baseline NAME`` draws the success rate of a built-in
policy on the very same evaluation episodes (the run's ``config.yaml``: env settings, episode count).
With ``--group``, one panel per configuration instead: each training seed's curve, their mean, and the
seeds' range (min to max) shaded, at the evaluation timesteps all its seeds share.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from baselines.bench.benchmark import wilson_interval


def load(path: str | Path) -> dict:
    """timesteps, success rate, its interval and mean return of one evaluations.npz."""
    with np.load(path) as data:
        if "successes" not in data:
            raise ValueError(f"{path} has no 'successes' (the env's info['is_success']); was it written by "
                             "python -m train?")
        successes = np.asarray(data["successes"], dtype=float)
        n = successes.shape[1]
        low, high = wilson_interval(successes.sum(axis=1), n)
        return {"timesteps": np.asarray(data["timesteps"]), "success": successes.mean(axis=1), "low": low,
                "high": high, "episodes": n, "reward": np.asarray(data["results"]).mean(axis=1)}


def baseline_success(npz: str | Path, policy: str) -> float:
    """Success rate of built-in ``policy`` on the evaluation episodes of the run that wrote ``npz``."""
    import gymnasium as gym
    import yaml

    from baselines.agents.policies import make_policy
    from train.envs import eval_seeds
    from uav_threat_env import ENV_ID

    config = yaml.safe_load((Path(npz).parent.parent / "config.yaml").read_text())
    env = gym.make(ENV_ID, **config["env_kwargs"])
    successes = []
    for seed in eval_seeds(config["eval"]["episodes"]):
        agent = make_policy(policy, env, seed=seed)
        obs, _ = env.reset(seed=seed)
        while True:
            action, _ = agent.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        successes.append(bool(info["is_success"]))
    env.close()
    return float(np.mean(successes))


def plot(runs: list[tuple[str, str]], out: str | Path, xlabels: list[str] | None = None,
         baseline: str | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    fig, axes = plt.subplots(1, len(runs), figsize=(5.2 * len(runs), 3.8), squeeze=False)
    for i, (ax, (path, label)) in enumerate(zip(axes[0], runs)):
        curve = load(path)
        t = curve["timesteps"]
        ax.fill_between(t, curve["low"], curve["high"], alpha=0.2, color="C0", label="95% Wilson interval")
        ax.plot(t, curve["success"], "o-", color="C0", ms=3, label="success rate")
        if baseline:
            ax.axhline(baseline_success(path, baseline), color="C2", ls=":", lw=1.5,
                       label=f"{baseline} on the same episodes")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(xlabels[i] if xlabels else "timesteps")
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))  # 200k, 1.5M: raw counts overlap
        ax.set_ylabel(f"eval success rate ({curve['episodes']} fixed episodes)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
        twin = ax.twinx()
        twin.plot(t, curve["reward"], "--", color="C1", lw=1, label="mean return")
        twin.set_ylabel("mean episode return", color="C1")
        lines = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
        ax.legend(lines, [line.get_label() for line in lines], loc="lower right", fontsize=8)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def seed_curves(paths: list[str | Path]) -> dict:
    """timesteps shared by every run of ``paths`` and the (runs × timesteps) success rates there."""
    curves = [load(path) for path in paths]
    shared = sorted(set.intersection(*(set(c["timesteps"].tolist()) for c in curves)))
    if not shared:
        raise ValueError(f"the runs {[str(p) for p in paths]} share no evaluation timestep")
    success = np.array([[c["success"][list(c["timesteps"]).index(t)] for t in shared] for c in curves])
    return {"timesteps": np.array(shared), "success": success, "episodes": curves[0]["episodes"]}


def plot_groups(groups: list[tuple[str, list[str]]], out: str | Path, xlabels: list[str] | None = None,
                baseline: str | None = None) -> None:
    """One panel per configuration: seeds' curves, mean and min-max band (and ``baseline`` on the first
    seed's evaluation episodes, which all seeds share)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 3.8), squeeze=False)
    for i, (ax, (label, paths)) in enumerate(zip(axes[0], groups)):
        curves = seed_curves(paths)
        t, success = curves["timesteps"], curves["success"]
        ax.fill_between(t, success.min(axis=0), success.max(axis=0), alpha=0.25, color="C0",
                        label=f"range over {len(paths)} seeds")
        for row in success:
            ax.plot(t, row, "-", color="C0", lw=0.6, alpha=0.5)
        ax.plot(t, success.mean(axis=0), "o-", color="C0", ms=3, label="mean over seeds")
        if baseline:
            ax.axhline(baseline_success(paths[0], baseline), color="C2", ls=":", lw=1.5,
                       label=f"{baseline} on the same episodes")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel(xlabels[i] if xlabels else "timesteps")
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))  # 200k, 1.5M: raw counts overlap
        ax.set_ylabel(f"eval success rate ({curves['episodes']} fixed episodes)")
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m train.learning_curve", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="*", metavar="NPZ[=LABEL]", help="evaluations.npz files, optionally labelled")
    parser.add_argument("--group", action="append", default=[], metavar="LABEL=NPZ,NPZ,...",
                        help="one configuration's seeds (instead of runs)")
    parser.add_argument("--xlabel", action="append", help="x-axis label per run (default: timesteps)")
    parser.add_argument("--baseline", help="a built-in policy (e.g. paper) to draw on the same episodes")
    parser.add_argument("--out", default="docs/learning_curve.png", help="output PNG")
    args = parser.parse_args(argv)
    if bool(args.group) == bool(args.runs):
        parser.error("give either runs or --group configurations, not both or neither")
    if args.group:
        groups = []
        for spec in args.group:
            label, sep, paths = spec.rpartition("=")
            paths = [p for p in paths.split(",") if p]
            if not sep or not label or not paths:
                parser.error(f"--group {spec!r} must look like LABEL=NPZ,NPZ,...")
            for path in paths:
                if not Path(path).is_file():
                    parser.error(f"{path} does not exist")
            groups.append((label, paths))
        if args.xlabel and len(args.xlabel) != len(groups):
            parser.error(f"give one --xlabel per group ({len(groups)}), got {len(args.xlabel)}")
        plot_groups(groups, args.out, args.xlabel, args.baseline)
        print(f"wrote {args.out}")
        return
    runs = []
    for spec in args.runs:
        path, _, label = spec.partition("=")
        if not Path(path).is_file():
            parser.error(f"{path} does not exist")
        runs.append((path, label or Path(path).parent.parent.name))
    if args.xlabel and len(args.xlabel) != len(runs):
        parser.error(f"give one --xlabel per run ({len(runs)}), got {len(args.xlabel)}")
    plot(runs, args.out, args.xlabel, args.baseline)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
