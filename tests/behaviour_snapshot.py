"""The behaviour snapshot: a fixed benchmark run and the paper figures' numbers, to prove a refactor changed
nothing. ``python tests/behaviour_snapshot.py --record PART`` writes one part (``PARTS``: 0.2's policies and
suites with the paper figures, ``tests/data/behaviour_snapshot.json``; what 0.3 added,
``tests/data/behaviour_snapshot_0_3.json``); ``--check`` reruns every part in full and lists every difference;
the test suite checks a prefix of each.

Benchmark rows keep every column but the timing ones (``benchmark.TIMING_COLUMNS``). What the code computes
exactly on every CPU is compared exactly: outcomes, collision kinds, step counts, seeds, chosen candidates,
feasibility flags (ints, bools, strings, None). Floats are compared with a relative tolerance that fits their
source (``float_tolerance``): numpy, scipy and pymunk give the same floats up to the last bits of their vectorised
kernels on another CPU (seen: 1.6e-15 relative on an episode return), torch's CPU kernels differ more (seen:
3.4e-6 relative on a policy's ``min_clearance``). A behaviour change moves floats far more than that
(``tests/test_behaviour_snapshot.py`` shows a 1e-6 change of the controller's look-ahead caught).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SNAPSHOT = ROOT / "tests" / "data" / "behaviour_snapshot.json"
POLICIES = ("random", "route-follow", "paper", "paper-literal", "sb3:models/ppo_continuous.zip",
            "sb3:models/ppo_candidate.zip")
EPISODES = 20
#: The episode columns the snapshot holds (``benchmark.EPISODE_COLUMNS`` of 0.4, less its timing columns).
RECORDED_COLUMNS = ("policy", "suite", "episode", "seed", "outcome", "collision", "steps", "return", "min_clearance",
                    "episode_cost", "path_length_ratio", "curvature_sq", "max_curvature", "route_deviation",
                    "rms_jerk")


#: The suites the 0.2 snapshot was recorded on. Every suite was at v1 then (``paper`` and ``dense`` now mean v2:
#: ``benchmark_rows`` flies the v1 of each), and the seeds were offsets 0.. of each block: today's validation split.
SUITES = ("clear", "static", "dynamic", "mixed", "multi", "paper")
SPLIT = "validation"
#: What 0.3 added: its policies and models on every suite, and the 0.2 policies on its suites.
POLICIES_0_3 = ("paper-multi", "dwa", "vo", "sb3:models/ppo_lidar.zip", "sb3:models/ppo_candidate_choice.zip")
SUITES_0_3 = ("crossing", "fast", "dense")
#: The snapshot's parts: name -> (file, blocks of (policies, suites) run as benchmarks, with the paper
#: figures' numbers). A later release adds a part rather than re-recording an earlier one.
PARTS = {
    "0.2": (SNAPSHOT, ((POLICIES, SUITES),), True),
    "0.3": (ROOT / "tests" / "data" / "behaviour_snapshot_0_3.json",
            ((POLICIES_0_3, SUITES + SUITES_0_3), (POLICIES, SUITES_0_3)), False),
}


def _suites() -> list[str]:
    return list(SUITES)


def benchmark_rows(policies=POLICIES, episodes: int = EPISODES, workers: int = 2, suites=SUITES) -> list[dict]:
    """Every non-timing column of ``run_benchmark`` for ``policies`` × ``suites`` that the snapshot was recorded
    with (``RECORDED_COLUMNS``: columns added since are not part of it)."""
    from baselines.bench.benchmark import TIMING_COLUMNS, run_benchmark

    cwd = os.getcwd()
    os.chdir(ROOT)  # the model paths are relative to the repository
    try:
        rows = run_benchmark(list(policies), [f"{name}-v1" for name in suites], episodes, workers=workers,
                             progress=False, split=SPLIT)
    finally:
        os.chdir(cwd)
    return [{k: v for k, v in row.items() if k in RECORDED_COLUMNS and k not in TIMING_COLUMNS} for row in rows]


def _floats(values) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def _evaluation(ev) -> dict:
    return {"index": int(ev.index), "f_safe": _floats(ev.f_safe), "f_smooth": _floats(ev.f_smooth),
            "f_coherence": _floats(ev.f_coherence), "f_dynamic": _floats(ev.f_dynamic),
            "total": _floats(ev.total), "feasible": [bool(f) for f in np.asarray(ev.feasible)],
            "candidates": _floats(ev.candidates)}


def paper_numbers() -> dict:
    """Per case of ``baselines.bench.paper_figures``: the evaluations, the f_dynamic-free choices, the flights."""
    from baselines.bench.paper_figures import cases as paper_figures

    results = paper_figures.compute_results()
    cases = {}
    for key, res in results.items():
        cases[key] = {
            "without": _evaluation(res.without),
            "with": {v: _evaluation(ev) for v, ev in res.with_.items()},
            "no_fdyn": {v: int(i) for v, i in res.no_fdyn.items()},
            "flights": {v: {"chosen": int(f.chosen), "trail": _floats(f.trail), "min_gap_moving": f.min_gap_moving,
                            "min_clearance": f.min_clearance, "success": f.success, "collision": f.collision}
                        for v, f in res.flights.items()},
        }
    for res in results.values():
        res.env.close()
    return {"cases": cases, "table1": paper_figures.table1_rows(results)}


def snapshot(part: str = "0.2", episodes: int = EPISODES, workers: int = 2) -> dict:
    _, blocks, with_paper = PARTS[part]
    data = {"episodes": episodes, "blocks": [{"policies": list(p), "suites": list(s)} for p, s in blocks],
            "benchmark": [row for p, s in blocks for row in benchmark_rows(p, episodes, workers, s)]}
    if part == "0.2":  # the layout it was recorded with
        data = {"episodes": episodes, "policies": list(POLICIES), "benchmark": data["benchmark"]}
    if with_paper:
        data["paper"] = paper_numbers()
    return data


def _json(data) -> str:
    return json.dumps(data, indent=None, sort_keys=True, allow_nan=True)


def load(part: str = "0.2") -> dict:
    return json.loads(PARTS[part][0].read_text())


#: Relative tolerance (and absolute, for values near 0) of floats computed by numpy, scipy and pymunk: six orders
#: of magnitude above the cross-CPU differences seen, and below any change of a constant or a term.
NUMPY_RTOL = 1e-9
#: The same for rows of policies that run a torch network (``sb3:`` models): torch's CPU kernels (BLAS, SIMD
#: width) differ by ~1e-6 relative across machines, and the closed loop carries that into the trajectory.
TORCH_RTOL = 1e-3


def float_tolerance(row: dict) -> float:
    """The relative tolerance for the floats of one benchmark row: by who computed its actions."""
    return TORCH_RTOL if str(row.get("policy", "")).startswith("sb3:") else NUMPY_RTOL


def differences(expected, actual, where: str = "", rtol: float = NUMPY_RTOL) -> list[str]:
    """Paths at which two JSON-like values differ: floats within ``rtol`` (relative, and absolute near 0; NaN
    equal to NaN), everything else exactly and of the same type. Benchmark rows take their own tolerance
    (``float_tolerance``)."""
    if isinstance(expected, dict) and isinstance(actual, dict):
        if "policy" in expected and "episode" in expected:
            rtol = float_tolerance(expected)
        out = [f"{where}/{k}: missing" for k in expected if k not in actual]
        out += [f"{where}/{k}: unexpected" for k in actual if k not in expected]
        for k in expected:
            if k in actual:
                out += differences(expected[k], actual[k], f"{where}/{k}", rtol)
        return out
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            return [f"{where}: length {len(expected)} != {len(actual)}"]
        return [d for i, (e, a) in enumerate(zip(expected, actual))
                for d in differences(e, a, f"{where}[{i}]", rtol)]
    if isinstance(expected, float) and isinstance(actual, float):
        if np.isnan(expected) and np.isnan(actual):
            return []
        if math.isclose(expected, actual, rel_tol=rtol, abs_tol=rtol):
            return []
    elif expected == actual and type(expected) is type(actual):
        return []
    return [f"{where}: {expected!r} != {actual!r}"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", choices=list(PARTS), help="write one part's file (a deliberate change only)")
    mode.add_argument("--check", action="store_true", help="rerun every part in full and list the differences")
    args = parser.parse_args(argv)
    if args.record:
        path = PARTS[args.record][0]
        data = json.loads(_json(snapshot(args.record)))  # through JSON, so tuples and lists compare alike
        tmp = path.with_suffix(".tmp")
        tmp.write_text(_json(data))
        os.replace(tmp, path)
        print(f"wrote {path} ({len(data['benchmark'])} episodes)")
        return 0
    diffs = [f"{part}: {d}" for part in PARTS for d in differences(load(part), json.loads(_json(snapshot(part))))]
    print("\n".join(diffs[:50]) or "identical (floats within their tolerances)", f"\n{len(diffs)} differences")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
