"""Record one episode of a policy to a GIF: the command line of ``uav_threat_env.record.record_episode``.

    python -m baselines.bench.record --policy random --seed 3 --out docs/episode.gif
    python -m baselines.bench.record --policy route-follow --seed 3 --threats dynamic --size 300 --out ep.gif
    python -m baselines.bench.record --policy mypkg.planners:MyPolicy --set num_obstacles=20 --out ep.gif
    python -m baselines.bench.record --policy paper-multi --suite multi --episode 3 --out multi3.gif

``--suite NAME --episode K`` flies the benchmark's K-th episode of that suite (its env settings and seed, as
``uav-threat-bench`` runs it); ``--set`` still applies on top.

``--policy`` takes any spec of ``baselines.agents.policies.make_policy`` (the benchmark's): ``random`` (seeded by
``--seed``), ``route-follow``, ``paper``, ``paper-literal``, trained models ``sb3:PATH.zip[:ALGO][:STATS.pkl]``
(torch set to one thread), or ``module:Class`` constructed with the env. Bad arguments (a negative seed, an
unwritable ``--out``, a policy that does not load) exit with status 2 before the episode runs; a full disk
prints "disk full at PATH" and exits with 1 (no partial GIF is left).
"""

from __future__ import annotations

import argparse
import ast
import sys
from typing import Any

import gymnasium as gym

from baselines.agents.policies import env_kwargs_for, make_policy, policy_names
from baselines.agents.sb3_policy import TRUST_FLAG
from baselines.bench.journal import DiskFull, writing
from baselines.bench.suites import SEEDS_PER_SUITE, SUITES
from uav_threat_env import ENV_ID
from uav_threat_env.record import check_writable, record_episode
from uav_threat_env.render import frame_size

#: ``--threats`` presets: (num_static_threats, num_dynamic_threats).
THREAT_PRESETS = {"static": (1, 0), "dynamic": (0, 1), "mixed": (1, 1)}


def _parse_set(items: list[str], parser: argparse.ArgumentParser) -> dict[str, Any]:
    overrides = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            parser.error(f"--set {item!r} must look like key=value (an EnvConfig field name)")
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text  # a bare word, e.g. dynamic_mode=along
        overrides[key.strip()] = value
    return overrides


def _parse_size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    try:
        return (int(w), int(h if sep else w))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r} must be N or WxH in pixels, e.g. 300 or "
                                         "640x480") from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.bench.record", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="random",
                        help=f"{', '.join(policy_names())}, as in uav-threat-bench (default: random)")
    parser.add_argument("--seed", type=int, default=None,
                        help="reset seed, >= 0 (default: 0, or the suite episode's seed with --suite)")
    parser.add_argument("--out", default="episode.gif", help="GIF to write (default: episode.gif)")
    parser.add_argument("--steps", type=int, default=None, help="stop after N steps (default: episode end)")
    parser.add_argument("--threats", choices=sorted(THREAT_PRESETS),
                        help="static: 1 static; dynamic: 1 moving; mixed: 1 of each (default: the env's)")
    parser.add_argument("--suite", choices=list(SUITES),
                        help="fly a benchmark suite's episode (its settings and seed; see --episode)")
    parser.add_argument("--episode", type=int, default=None,
                        help="with --suite: which of its episodes, >= 0 (default: 0)")
    parser.add_argument("--size", type=_parse_size, default=None,
                        help="frame size N or WxH in pixels (default: 600)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="EnvConfig override, repeatable, e.g. --set num_obstacles=20")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(TRUST_FLAG, dest="trust_pickle", action="store_true",
                        help="let an sb3: model be unpickled (only files from a source you trust)")
    args = parser.parse_args(argv)

    if args.suite is None and args.episode is not None:
        parser.error("--episode needs --suite")
    if args.suite is not None and args.threats is not None:
        parser.error("--threats and --suite both choose the threats; give one")
    episode = 0 if args.episode is None else args.episode
    if not 0 <= episode < SEEDS_PER_SUITE:
        parser.error(f"--episode {episode} must be in [0, {SEEDS_PER_SUITE})")
    if args.seed is None:
        args.seed = SUITES[args.suite].seeds(1, offset=episode)[0] if args.suite else 0
    if args.seed < 0:
        parser.error(f"--seed {args.seed} must be >= 0")
    if args.steps is not None and args.steps < 0:
        parser.error(f"--steps {args.steps} must be >= 0")
    if not args.out.lower().endswith(".gif"):
        parser.error(f"--out {args.out!r} must end in .gif")
    try:
        check_writable(args.out)
    except OSError as e:
        parser.error(f"--out {e.strerror}")
    if args.size is not None:
        try:
            frame_size(None, *args.size)
        except ValueError as e:
            parser.error(str(e))
    overrides = _parse_set(args.overrides, parser)
    if args.suite is not None:
        overrides = {**SUITES[args.suite].env_kwargs(episode), **overrides}
    if args.threats is not None:
        overrides.setdefault("num_static_threats", THREAT_PRESETS[args.threats][0])
        overrides.setdefault("num_dynamic_threats", THREAT_PRESETS[args.threats][1])
    try:
        env = gym.make(ENV_ID, **env_kwargs_for(args.policy, overrides))  # a model: on its observation scale
    except (TypeError, ValueError) as e:
        parser.error(str(e))
    try:
        try:
            policy = make_policy(args.policy, env, args.seed, trust_pickle=args.trust_pickle)
        except (ValueError, ImportError, TypeError) as e:
            parser.error(str(e))
        with writing(args.out):  # a full disk: DiskFull naming the GIF
            summary = record_episode(env, policy, args.out, seed=args.seed, max_steps=args.steps, size=args.size,
                                     progress=not args.no_progress)
    except DiskFull as error:
        print(f"{parser.prog}: {error}", file=sys.stderr)
        raise SystemExit(1) from error
    finally:
        env.close()
    end = ("success" if summary.is_success else f"collision: {summary.collision}" if summary.collision
           else "truncated" if summary.truncated else "stopped")
    print(f"wrote {summary.path}: {summary.frames} frames ({summary.steps} steps, {summary.sim_time:.1f} s), "
          f"{summary.size[0]}x{summary.size[1]} px, {summary.bytes / 1e6:.2f} MB; return "
          f"{summary.episode_return:.1f}, {end}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
