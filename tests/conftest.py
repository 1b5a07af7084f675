"""Hypothesis profiles: ``ci`` (the default) is derandomised, so every machine runs the same examples and a
failure reproduces anywhere; ``explore`` (``HYPOTHESIS_PROFILE=explore``) draws fresh random examples each
run, to look for new counterexamples (``tests/test_env_properties.py`` also scales its example budgets by
``PROPERTY_EXAMPLES_SCALE``); ``mutation`` is ``ci`` without shrinking, for ``tests/mutation_check.py``."""

import os
import shutil
import sys
import tempfile

import pytest
from hypothesis import Phase, settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.register_profile("mutation", derandomize=True, deadline=None, phases=[Phase.explicit, Phase.generate])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_configure(config):
    """Ray's workers at the suite's own priority, and one JAX compilation cache for the run.

    Ray starts its worker processes at niceness 15 (``RAY_worker_niceness``): beside other work at normal
    priority, the other xdist worker included, its tasks and Tune trials then get a few per cent of a core (the
    two-trial sweep test: 29 s at niceness 0 beside two busy loops, 335 s at 15). Set here, before any Ray
    starts, it reaches every Ray the tests start, in this process or a subprocess."""
    os.environ.setdefault("RAY_worker_niceness", "0")
    _jax_cache(config)


def _jax_cache(config):
    """One JAX compilation cache for the whole run, xdist workers and the subprocesses they start included
    (JAX's own variable, and train.fast's, which would otherwise write to the user's cache): tests that compile
    the same program (the core at one batch size, a PPO update) compile it once. A fresh folder per run,
    removed at its end, so a run costs here what it costs on a fresh machine."""
    if "JAX_COMPILATION_CACHE_DIR" not in os.environ:  # the controller (or a plain pytest) makes it
        config._jax_cache = tempfile.mkdtemp(prefix="jax-cache-")
        os.environ.update(JAX_COMPILATION_CACHE_DIR=config._jax_cache, UAV_THREAT_JAX_CACHE=config._jax_cache,
                          JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0.5")


def pytest_unconfigure(config):
    if "ray_cluster" in sys.modules:  # an interrupted run skips the teardown that stops the shared Ray
        sys.modules["ray_cluster"].stop_shared_ray()
    if getattr(config, "_jax_cache", None):
        shutil.rmtree(config._jax_cache, ignore_errors=True)
        for name in ("JAX_COMPILATION_CACHE_DIR", "UAV_THREAT_JAX_CACHE", "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"):
            os.environ.pop(name, None)


#: Test files, and single tests, that start a local Ray: pytest-xdist runs them in one worker one after another
#: (``make test`` passes ``--dist loadgroup``), since two Rays starting at once on two cores can time out.
RAY_FILES = {"test_ray_benchmark.py", "test_sweep.py"}
RAY_TESTS = {"test_bench_script_runs_as_written[bench_ray.py]"}


#: Test files whose module-scoped fixtures cost the most (JAX compiles, a training run, a docs build, the paper's
#: figures): each runs whole on one xdist worker, so the fixture is built once, not once per worker.
HEAVY_FIXTURE_FILES = {"test_functional_core.py", "test_functional_envs.py", "test_paper_figures_cli.py",
                       "test_docs_browser.py", "test_docs_tables.py"}
#: Test files that share the session fixture ``fast_uav_run``: one xdist group, so one worker builds it once.
FAST_RUN_FILES = {"test_fast_train.py", "test_fast_resume.py"}


#: The xdist groups, longest first (seconds of one idle run), then the files of single tests of 10-30 s: they are
#: handed out first, so that the short tests fill the other worker meanwhile and neither worker is left alone
#: with a long test at the end (two 23-s zoo tests last left one worker idle for 46 s).
FIRST = ("fast_uav_run", "ray", "test_functional_core.py", "test_functional_envs.py",  # 130, 120, 80, 70
         "test_paper_figures_cli.py", "test_docs_tables.py", "test_docs_browser.py",  # 30, 25, 20
         "test_zoo.py", "test_bench_scripts.py", "test_benchmark_durability.py", "test_benchmark.py")


def _group(item) -> str | None:
    if item.path.name in RAY_FILES or item.name in RAY_TESTS:
        return "ray"
    if item.path.name in HEAVY_FIXTURE_FILES:
        return item.path.name
    if item.path.name in FAST_RUN_FILES:
        return "fast_uav_run"
    return None


def pytest_collection_modifyitems(config, items):
    groups = {}
    for item in items:
        groups[item] = _group(item)
        if groups[item]:
            item.add_marker(pytest.mark.xdist_group(groups[item]))
    # FIRST's groups and files first, in its order; within the Ray group the tests on the shared Ray after the
    # others (in their order), so that one Ray serves them all and the tests that check that bad input starts no
    # Ray run before it
    rank = {name: k for k, name in enumerate(FIRST)}
    items.sort(key=lambda i: (rank.get(groups[i] or i.path.name, len(rank)), "ray_cluster" in i.fixturenames))


@pytest.fixture
def ray_cluster():
    """The ``ray.init`` context of a local 2-CPU Ray that every test asking for it shares (``tests/ray_cluster.py``);
    stopped after the last of them."""
    from ray_cluster import shared_ray

    return shared_ray()


def pytest_runtest_teardown(item, nextitem):
    if "ray_cluster" in item.fixturenames and (nextitem is None or "ray_cluster" not in nextitem.fixturenames):
        from ray_cluster import stop_shared_ray

        stop_shared_ray()


@pytest.fixture(scope="session")
def fast_uav_run(tmp_path_factory):
    """``tests/fast_uav.py``'s tiny train.fast run: (env, jitted programs, bank cache, (run folder, result))."""
    from fast_uav import build_run

    return build_run(tmp_path_factory.mktemp("fast-uav"))
