"""Every script in ``bench/`` runs as written: ``--help`` (run in this process as ``__main__``, to spare a
process start and its imports per script), then a run at its smallest size in its own process from the
repository root (as the README and ``make bench`` run them). The figures they print are not checked (speed is
measured, never asserted); that they finish, exit 0 and print their headline is.
"""

import contextlib
import io
import os
import runpy
import subprocess
import sys
from pathlib import Path
from unittest import mock

import fast_uav
import pytest

ROOT = Path(__file__).resolve().parent.parent
BENCH = ROOT / "bench"

#: script -> (the smallest run's arguments, a string its output must contain)
SMOKE = {
    "bench_candidate.py": (["--steps", "3", "--repeats", "1"], "env steps per agent step"),
    # tests/fast_uav.py's settings: the run's JAX compilation cache (conftest) compiles their programs once for both
    "bench_fast_ppo.py": (["--repeats", "1", "--updates", "1", "--sb3-timesteps", "64",
                           "--bank-size", str(fast_uav.BANK_SIZE),
                           "--cell", "tiny:" + ";".join([f"n_timesteps={fast_uav.TIMESTEPS}", *fast_uav.SETS])],
                          "tiny"),
    "bench_functional.py": (["--envs", "2", "--steps", "2", "--repeats", "1", "--bank", "2", "--sync-envs", "2",
                             "--time-bank", "1", "--cpu", "-1", "--against", "HEAD"], "speed-up"),
    "bench_env.py": (["--duration", "0.02", "--repeats", "1"], "500 obstacles"),
    "bench_lidar.py": (["--repeat", "1"], "pymunk / numpy"),
    "bench_route.py": (["--maps", "2"], "2 maps"),
    "bench_render.py": (["--duration", "0.02", "--repeats", "1"], "frames/s"),
    "bench_reset.py": (["--repeats", "1", "--duration", "0.02", "--resets", "3"], "reset"),
    "bench_replan.py": (["--repeats", "200", "--warmup", "1"], "evaluate_cluster"),
    "bench_policies.py": (["--episodes", "1", "--repeats", "1"], "paper"),
    "bench_decision_time.py": (["--episodes", "1", "--policies", "paper,dwa"], "dwa"),
    "bench_ray.py": (["--policies", "route-follow", "--episodes", "2", "--workers", "1", "--repeats", "1"],
                     "ray"),
    "bench_train.py": (["--timesteps", "128", "--repeats", "1", "--envs", "1", "--vec-envs", "dummy"], "dummy"),
    "bench_vector.py": (["--envs", "1,2", "--steps", "3", "--repeats", "1", "--no-ppo"], "steps/s"),
    "tune_reactive.py": (["dwa", "--grid", "speed_samples=3,5", "--suites", "static", "--episodes", "1"],
                         "speed_samples"),
}


def test_every_bench_script_has_a_smoke_run():
    assert sorted(SMOKE) == sorted(p.name for p in BENCH.glob("*.py"))


def _run(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})


def _help(script: str) -> str:
    """``python bench/SCRIPT --help``'s output, run in this process (the environment, ``sys.argv`` and
    ``sys.path`` restored after)."""
    out = io.StringIO()
    with mock.patch.dict(os.environ), mock.patch.object(sys, "argv", [str(BENCH / script), "--help"]), \
            mock.patch.object(sys, "path", [str(BENCH), *sys.path]), contextlib.redirect_stdout(out), \
            pytest.raises(SystemExit) as done:
        runpy.run_path(str(BENCH / script), run_name="__main__")
    assert done.value.code in (0, None)
    return out.getvalue()


@pytest.mark.parametrize("script", sorted(SMOKE))
def test_bench_script_runs_as_written(script):
    assert f"usage: {script}" in _help(script)
    args, headline = SMOKE[script]
    done = _run([f"bench/{script}", *args])
    assert done.returncode == 0, done.stderr[-3000:]
    assert headline.lower() in done.stdout.lower(), done.stdout[-3000:]


def test_bench_functional_names_a_revision_git_cannot_show_before_any_work():
    done = _run(["bench/bench_functional.py", "--against", "no-such-revision"], timeout=120)
    assert done.returncode == 2
    assert "--against 'no-such-revision'" in done.stderr and "HEAD~1" in done.stderr
    assert "bank:" not in done.stdout  # nothing was built
